// Move-only ownership of one OpenGL object name. Public headers hold these
// instead of GL types: the id is a plain unsigned, the kind says how to delete it.
// Lifetime: the owning context must be current when a live handle is destroyed
// or reset; destroy GL-owning objects before their GlContext.
#pragma once

#include <utility>

namespace mocap {

enum class GlObjectKind { kBuffer, kVertexArray, kTexture, kFramebuffer, kRenderbuffer, kProgram, kShader };

class GlHandle {
 public:
  GlHandle() = default;
  GlHandle(GlObjectKind kind, unsigned id) : kind_(kind), id_(id) {}
  GlHandle(GlHandle&& other) noexcept : kind_(other.kind_), id_(std::exchange(other.id_, 0u)) {}
  GlHandle& operator=(GlHandle&& other) noexcept {
    if (this != &other) {
      reset();
      kind_ = other.kind_;
      id_ = std::exchange(other.id_, 0u);
    }
    return *this;
  }
  GlHandle(const GlHandle&) = delete;
  GlHandle& operator=(const GlHandle&) = delete;
  ~GlHandle() { reset(); }

  // Creates a fresh object of `kind` (glGen*/glCreate*); 0 when no context is current.
  static GlHandle Make(GlObjectKind kind);

  unsigned id() const { return id_; }
  explicit operator bool() const { return id_ != 0; }
  void reset();

 private:
  GlObjectKind kind_ = GlObjectKind::kBuffer;
  unsigned id_ = 0;
};

}  // namespace mocap
