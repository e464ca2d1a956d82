// The discrete-time engine of the lectures: each frame's elapsed time is cut
// into steps of at most `dt`, and in every step all objects' Control() run
// (reading the shared state of the previous step, deciding forces and
// intentions) before any object's Animate() (integrating its own state over
// the step). Objects that only read others' state in Control() and only write
// their own in Animate() give the same result in any registration order.
//
// Time in seconds. Objects are not owned; they must outlive the engine's use.
#pragma once

#include <string>
#include <vector>

#include "data/status.h"

namespace mocap {

class SimObject {
 public:
  virtual ~SimObject() = default;
  // `t` = time at the step's start, `dt` = its length (> 0), seconds.
  virtual void Control(double t, double dt) = 0;
  virtual void Animate(double t, double dt) = 0;
};

struct EngineOptions {
  double dt = 1.0 / 240.0;  // the largest step, seconds, in (0, 1]
  bool IsValid(std::string* error) const;
};

class Engine {
 public:
  Status Create(const EngineOptions& options);
  void Add(SimObject* object) { objects_.push_back(object); }
  // Advances by `seconds` (>= 0): ceil(seconds / dt) equal steps (so every step
  // is <= dt and frames of equal length take identical steps).
  void Advance(double seconds);
  double time() const { return time_; }
  long long steps() const { return steps_; }
  const EngineOptions& options() const { return options_; }

 private:
  EngineOptions options_;
  std::vector<SimObject*> objects_;
  double time_ = 0;
  long long steps_ = 0;
};

}  // namespace mocap
