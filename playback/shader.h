// A linked GLSL program (vertex + fragment), move-only. Build failures carry the
// driver's info log folded into one line: "shader 'NAME': fragment stage: 0:12(3): error: ...".
#pragma once

#include <Eigen/Core>
#include <string>

#include "data/status.h"
#include "playback/gl_handle.h"

namespace mocap {

class ShaderProgram {
 public:
  // Needs a current context. `name` is used only in error messages.
  static Status Build(const std::string& name, const std::string& vertex_source, const std::string& fragment_source,
                      ShaderProgram* out);

  void Use() const;
  // -1 when the program has no active uniform `name` (setting -1 is a no-op in GL).
  int Location(const char* name) const;
  unsigned id() const { return program_.id(); }
  explicit operator bool() const { return static_cast<bool>(program_); }

  // Setters for the program in use (call Use() first). `location` from Location().
  static void Set(int location, int value);
  static void Set(int location, float value);
  static void Set(int location, const Eigen::Vector3f& value);
  static void Set(int location, const Eigen::Vector4f& value);
  static void Set(int location, const Eigen::Matrix4f& value);
  // `count` column-major 4x4 matrices, contiguous.
  static void SetMatrices(int location, const Eigen::Matrix4f* values, int count);

 private:
  GlHandle program_;
};

// Folds a multi-line driver log into one line ("a; b; c"), trimmed.
std::string FoldLog(const std::string& log);

}  // namespace mocap
