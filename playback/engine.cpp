#include "playback/engine.h"

#include <cmath>

namespace mocap {

bool EngineOptions::IsValid(std::string* error) const {
  if (!(std::isfinite(dt) && dt > 0 && dt <= 1.0)) {
    if (error) *error = "dt must be in (0, 1] s";
    return false;
  }
  return true;
}

Status Engine::Create(const EngineOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return Status::Error("Engine: options: " + why);
  options_ = options;
  objects_.clear();
  time_ = 0;
  steps_ = 0;
  return Status::Ok();
}

void Engine::Advance(double seconds) {
  if (!(seconds > 0) || !std::isfinite(seconds)) return;
  const long long n = static_cast<long long>(std::ceil(seconds / options_.dt - 1e-9));
  const double step = seconds / static_cast<double>(std::max(n, 1LL));
  const double start = time_;
  for (long long i = 0; i < std::max(n, 1LL); ++i) {
    const double t = start + i * step;
    for (SimObject* o : objects_) o->Control(t, step);
    for (SimObject* o : objects_) o->Animate(t, step);
    ++steps_;
  }
  time_ = start + seconds;
}

}  // namespace mocap
