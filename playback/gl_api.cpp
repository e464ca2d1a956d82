#include "playback/gl_api.h"

#include <cstdio>
#include <cstring>

#include "playback/gl_handle.h"

namespace mocap {
namespace gl {

#define MOCAP_GL_DEFINE(type, name) type name = nullptr;
MOCAP_GL_FUNCTIONS(MOCAP_GL_DEFINE)
#undef MOCAP_GL_DEFINE

namespace {
bool g_loaded = false;
}

Status LoadFunctions(ProcAddressFn get) {
  if (g_loaded) return Status::Ok();
#define MOCAP_GL_LOAD(type, name)                 \
  name = reinterpret_cast<type>(get("gl" #name)); \
  if (name == nullptr) return Status::Error("OpenGL: entry point gl" #name " is missing");
  MOCAP_GL_FUNCTIONS(MOCAP_GL_LOAD)
#undef MOCAP_GL_LOAD
  g_loaded = true;
  return Status::Ok();
}

bool FunctionsLoaded() { return g_loaded; }

Status CheckError(const char* what) {
  const GLenum first = GetError();
  if (first == GL_NO_ERROR) return Status::Ok();
  for (int i = 0; i < 16 && GetError() != GL_NO_ERROR; ++i) {
  }
  const char* name = "unknown";
  switch (first) {
    case GL_INVALID_ENUM:
      name = "GL_INVALID_ENUM";
      break;
    case GL_INVALID_VALUE:
      name = "GL_INVALID_VALUE";
      break;
    case GL_INVALID_OPERATION:
      name = "GL_INVALID_OPERATION";
      break;
    case GL_INVALID_FRAMEBUFFER_OPERATION:
      name = "GL_INVALID_FRAMEBUFFER_OPERATION";
      break;
    case GL_OUT_OF_MEMORY:
      name = "GL_OUT_OF_MEMORY";
      break;
    default:
      break;
  }
  char code[16];
  std::snprintf(code, sizeof(code), "0x%04x", first);
  return Status::Error(std::string("OpenGL: error ") + code + " (" + name + ") after " + what);
}

bool HasExtension(const char* extension) {
  GLint n = 0;
  GetIntegerv(GL_NUM_EXTENSIONS, &n);
  for (GLint i = 0; i < n; ++i) {
    const auto* e = reinterpret_cast<const char*>(GetStringi(GL_EXTENSIONS, static_cast<GLuint>(i)));
    if (e != nullptr && std::strcmp(e, extension) == 0) return true;
  }
  return false;
}

}  // namespace gl

// Used by GlContext (whose backend file cannot include gl_api.h next to osmesa.h).
Status QueryGlVersion(int* major, int* minor, bool* core, int* max_samples, std::string* version,
                      std::string* renderer) {
  if (!gl::FunctionsLoaded()) return Status::Error("OpenGL entry points are not loaded");
  const auto* v = reinterpret_cast<const char*>(gl::GetString(GL_VERSION));
  const auto* r = reinterpret_cast<const char*>(gl::GetString(GL_RENDERER));
  if (v == nullptr) return Status::Error("glGetString(GL_VERSION) returned nothing (no current context?)");
  *version = v;
  *renderer = r != nullptr ? r : "";
  GLint mask = 0;
  gl::GetIntegerv(GL_MAJOR_VERSION, major);
  gl::GetIntegerv(GL_MINOR_VERSION, minor);
  gl::GetIntegerv(GL_CONTEXT_PROFILE_MASK, &mask);
  gl::GetIntegerv(GL_MAX_SAMPLES, max_samples);
  *core = (mask & GL_CONTEXT_CORE_PROFILE_BIT) != 0;
  return gl::CheckError("querying the context version");
}

GlHandle GlHandle::Make(GlObjectKind kind) {
  if (!gl::FunctionsLoaded()) return GlHandle();
  GLuint id = 0;
  switch (kind) {
    case GlObjectKind::kBuffer:
      gl::GenBuffers(1, &id);
      break;
    case GlObjectKind::kVertexArray:
      gl::GenVertexArrays(1, &id);
      break;
    case GlObjectKind::kTexture:
      gl::GenTextures(1, &id);
      break;
    case GlObjectKind::kFramebuffer:
      gl::GenFramebuffers(1, &id);
      break;
    case GlObjectKind::kRenderbuffer:
      gl::GenRenderbuffers(1, &id);
      break;
    case GlObjectKind::kProgram:
      id = gl::CreateProgram();
      break;
    case GlObjectKind::kShader:
      break;  // needs a stage: made with glCreateShader by ShaderProgram
  }
  return GlHandle(kind, id);
}

void GlHandle::reset() {
  if (id_ == 0) return;
  const GLuint id = id_;
  id_ = 0;
  if (!gl::FunctionsLoaded()) return;
  switch (kind_) {
    case GlObjectKind::kBuffer:
      gl::DeleteBuffers(1, &id);
      break;
    case GlObjectKind::kVertexArray:
      gl::DeleteVertexArrays(1, &id);
      break;
    case GlObjectKind::kTexture:
      gl::DeleteTextures(1, &id);
      break;
    case GlObjectKind::kFramebuffer:
      gl::DeleteFramebuffers(1, &id);
      break;
    case GlObjectKind::kRenderbuffer:
      gl::DeleteRenderbuffers(1, &id);
      break;
    case GlObjectKind::kProgram:
      gl::DeleteProgram(id);
      break;
    case GlObjectKind::kShader:
      gl::DeleteShader(id);
      break;
  }
}

}  // namespace mocap
