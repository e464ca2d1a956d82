// The OSMesa backend. osmesa.h drags in GL/gl.h, so this file talks to GL only
// through the loader header's functions after the context exists.
#include "playback/gl_context.h"

#include <GL/osmesa.h>

#include <vector>

namespace mocap {
namespace gl {
// From gl_api.h, declared here without its GL headers (they clash with gl.h).
using ProcAddressFn = void (*(*)(const char*))();
Status LoadFunctions(ProcAddressFn get);
}  // namespace gl

// Implemented in gl_query.cpp-free form: version queries through the loader.
Status QueryGlVersion(int* major, int* minor, bool* core, int* max_samples, std::string* version,
                      std::string* renderer);

Status GlContext::QueryVersion(const char* backend) {
  Status s = QueryGlVersion(&major_, &minor_, &core_, &max_samples_, &version_, &renderer_);
  if (!s.ok()) return Status::Error(std::string(backend) + ": " + s.message());
  if (major_ * 10 + minor_ < 33 || !core_)
    return Status::Error(std::string(backend) + ": got OpenGL " + version_ + (core_ ? "" : " (not a core profile)") +
                         "; 3.3 core or newer is required");
  return Status::Ok();
}

namespace {

class OsMesaContext final : public GlContext {
 public:
  ~OsMesaContext() override {
    if (context_ != nullptr) OSMesaDestroyContext(context_);
  }

  Status Init(int width, int height) {
    if (width < 1 || height < 1 || width > 16384 || height > 16384)
      return Status::Error("OSMesa: context size " + std::to_string(width) + "x" + std::to_string(height) +
                           " is out of range 1..16384");
    width_ = width;
    height_ = height;
    const int attribs[] = {OSMESA_FORMAT,
                           OSMESA_RGBA,
                           OSMESA_DEPTH_BITS,
                           24,
                           OSMESA_STENCIL_BITS,
                           0,
                           OSMESA_ACCUM_BITS,
                           0,
                           OSMESA_PROFILE,
                           OSMESA_CORE_PROFILE,
                           OSMESA_CONTEXT_MAJOR_VERSION,
                           4,
                           OSMESA_CONTEXT_MINOR_VERSION,
                           5,
                           0};
    context_ = OSMesaCreateContextAttribs(attribs, nullptr);
    if (context_ == nullptr) {
      // Older Mesa may refuse 4.5: 3.3 core is all the renderer needs.
      const int fallback[] = {OSMESA_FORMAT,
                              OSMESA_RGBA,
                              OSMESA_DEPTH_BITS,
                              24,
                              OSMESA_PROFILE,
                              OSMESA_CORE_PROFILE,
                              OSMESA_CONTEXT_MAJOR_VERSION,
                              3,
                              OSMESA_CONTEXT_MINOR_VERSION,
                              3,
                              0};
      context_ = OSMesaCreateContextAttribs(fallback, nullptr);
    }
    if (context_ == nullptr)
      return Status::Error("OSMesa: OSMesaCreateContextAttribs refused a 4.5 and a 3.3 core-profile context");
    buffer_.assign(static_cast<size_t>(width) * height * 4, 0);
    MOCAP_RETURN_IF_ERROR(MakeCurrent());
    MOCAP_RETURN_IF_ERROR(gl::LoadFunctions(&OSMesaGetProcAddress));
    return QueryVersion("OSMesa");
  }

  Status MakeCurrent() override {
    if (!OSMesaMakeCurrent(context_, buffer_.data(), GL_UNSIGNED_BYTE, width_, height_))
      return Status::Error("OSMesa: OSMesaMakeCurrent failed");
    return Status::Ok();
  }

 private:
  OSMesaContext context_ = nullptr;
  std::vector<unsigned char> buffer_;  // the context's own (unused) colour buffer, RGBA8
  int width_ = 0, height_ = 0;
};

}  // namespace

Status GlContext::Create(int width, int height, std::unique_ptr<GlContext>* out) {
  auto context = std::make_unique<OsMesaContext>();
  MOCAP_RETURN_IF_ERROR(context->Init(width, height));
  *out = std::move(context);
  return Status::Ok();
}

}  // namespace mocap
