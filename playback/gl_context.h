// An OpenGL 4.5 core context with no window, behind one small interface so the
// backend can change (OSMesa today; Mesa removed it upstream in 25.1, EGL
// surfaceless is the likely successor). Rendering goes to RenderTarget FBOs, so
// the context's own framebuffer stays tiny.
//
// Threads: a context is current on one thread at a time. llvmpipe reads
// LP_NUM_THREADS once, when the first context of the process is created.
// Exit: Mesa registers atexit handlers (its thread queues) when the first
// context is created; a context destroyed after them crashes. So never destroy
// one from a static whose destructor was registered before the context was
// created (initialise the static from Create's result, or destroy before exit).
// Lifetime: destroy every GL-owning object (GlHandle and the classes holding
// them) before the context, with the context current.
#pragma once

#include <memory>
#include <string>

#include "data/status.h"

namespace mocap {

class GlContext {
 public:
  virtual ~GlContext() = default;

  // Creates a core-profile 4.5 context (3.3 is the minimum accepted), makes it
  // current on this thread and loads the GL entry points. `width` x `height`
  // (pixels, >= 1) is the size of the backend's own framebuffer, unused by
  // RenderTarget. Fails with one line naming the backend and the cause.
  static Status Create(int width, int height, std::unique_ptr<GlContext>* out);

  virtual Status MakeCurrent() = 0;

  int major_version() const { return major_; }
  int minor_version() const { return minor_; }
  bool core_profile() const { return core_; }
  const std::string& version_string() const { return version_; }  // GL_VERSION
  const std::string& renderer_string() const {
    return renderer_;
  }                                                 // GL_RENDERER, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)"
  int max_samples() const { return max_samples_; }  // GL_MAX_SAMPLES (4 on llvmpipe)

 protected:
  // Fills the version fields from the current context; fails below 3.3 core.
  Status QueryVersion(const char* backend);

 private:
  int major_ = 0, minor_ = 0, max_samples_ = 0;
  bool core_ = false;
  std::string version_, renderer_;
};

}  // namespace mocap
