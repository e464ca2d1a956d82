#include "playback/render_target.h"

#include <cstdio>
#include <cstring>

#include "playback/gl_api.h"

namespace mocap {

namespace {

constexpr const char* kReduceVertex = R"(#version 330 core
void main() {
  // One triangle covering the viewport: (-1,-1), (3,-1), (-1,3).
  vec2 p = vec2(float((gl_VertexID & 1) * 4 - 1), float((gl_VertexID & 2) * 2 - 1));
  gl_Position = vec4(p, 0.0, 1.0);
}
)";

// Output pixel (x, y) (bottom-up, like the source) averages source texels
// [k x, k x + k) x [k y, k y + k): exactly the output pixel's footprint.
// K is a compile-time constant (the loops unroll: 5x faster on llvmpipe than a uniform).
constexpr const char* kReduceFragment = R"(
uniform sampler2D u_source;
uniform int u_grey;
out vec4 o_color;
void main() {
  ivec2 base = ivec2(gl_FragCoord.xy) * K;
  vec4 sum = vec4(0.0);
  for (int y = 0; y < K; ++y)
    for (int x = 0; x < K; ++x) sum += texelFetch(u_source, base + ivec2(x, y), 0);
  vec4 mean = sum / float(K * K);
  if (u_grey != 0) {
    float l = dot(mean.rgb, vec3(0.299, 0.587, 0.114));
    o_color = vec4(l, l, l, 1.0);
  } else {
    o_color = mean;
  }
}
)";

Status CheckFramebuffer(const char* what) {
  const GLenum status = gl::CheckFramebufferStatus(GL_FRAMEBUFFER);
  if (status != GL_FRAMEBUFFER_COMPLETE)
    return Status::Error(std::string("render target: ") + what + " framebuffer is incomplete (status 0x" + [&] {
      char b[8];
      std::snprintf(b, sizeof(b), "%04x", status);
      return std::string(b);
    }() + ")");
  return Status::Ok();
}

GlHandle MakeTexture(GLenum internal_format, GLenum format, int width, int height) {
  GlHandle tex = GlHandle::Make(GlObjectKind::kTexture);
  gl::BindTexture(GL_TEXTURE_2D, tex.id());
  gl::TexImage2D(GL_TEXTURE_2D, 0, static_cast<GLint>(internal_format), width, height, 0, format, GL_UNSIGNED_BYTE,
                 nullptr);
  gl::TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  gl::TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  gl::TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAX_LEVEL, 0);
  gl::TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  gl::TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  gl::BindTexture(GL_TEXTURE_2D, 0);
  return tex;
}

Status MakeTextureFbo(const char* what, GLenum internal_format, GLenum format, int width, int height, GlHandle* fbo,
                      GlHandle* tex) {
  *tex = MakeTexture(internal_format, format, width, height);
  *fbo = GlHandle::Make(GlObjectKind::kFramebuffer);
  gl::BindFramebuffer(GL_FRAMEBUFFER, fbo->id());
  gl::FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, tex->id(), 0);
  return CheckFramebuffer(what);
}

}  // namespace

bool RenderTargetOptions::IsValid(std::string* error) const {
  if (width < 1 || height < 1 || width > 16384 || height > 16384) {
    *error = "size " + std::to_string(width) + "x" + std::to_string(height) + " is out of range 1..16384";
    return false;
  }
  if (msaa_samples != 0 && msaa_samples != 4) {
    *error = "msaa_samples is " + std::to_string(msaa_samples) + "; use 0 or 4";
    return false;
  }
  if (supersample < 1 || supersample > 8) {
    *error = "supersample is " + std::to_string(supersample) + "; use 1..8";
    return false;
  }
  if (static_cast<long long>(width) * supersample > 16384 || static_cast<long long>(height) * supersample > 16384) {
    *error = "supersampled size exceeds 16384 pixels";
    return false;
  }
  return true;
}

Status RenderTarget::Create(const RenderTargetOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) return Status::Error("render target: " + error);
  if (!gl::FunctionsLoaded()) return Status::Error("render target: no OpenGL context");
  *this = RenderTarget();
  options_ = options;
  const int rw = render_width(), rh = render_height();
  GLint max_size = 0;
  gl::GetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &max_size);
  if (rw > max_size || rh > max_size)
    return Status::Error("render target: " + std::to_string(rw) + "x" + std::to_string(rh) +
                         " exceeds GL_MAX_RENDERBUFFER_SIZE " + std::to_string(max_size));

  draw_fbo_ = GlHandle::Make(GlObjectKind::kFramebuffer);
  draw_depth_ = GlHandle::Make(GlObjectKind::kRenderbuffer);
  gl::BindRenderbuffer(GL_RENDERBUFFER, draw_depth_.id());
  if (options.msaa_samples > 0) {
    GLint max_samples = 0;
    gl::GetIntegerv(GL_MAX_SAMPLES, &max_samples);
    if (max_samples < options.msaa_samples)
      return Status::Error("render target: " + std::to_string(options.msaa_samples) +
                           "x MSAA requested, the context offers " + std::to_string(max_samples));
    gl::RenderbufferStorageMultisample(GL_RENDERBUFFER, options.msaa_samples, GL_DEPTH_COMPONENT24, rw, rh);
    draw_color_ = GlHandle::Make(GlObjectKind::kRenderbuffer);
    gl::BindRenderbuffer(GL_RENDERBUFFER, draw_color_.id());
    gl::RenderbufferStorageMultisample(GL_RENDERBUFFER, options.msaa_samples, GL_RGBA8, rw, rh);
    gl::BindFramebuffer(GL_FRAMEBUFFER, draw_fbo_.id());
    gl::FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, draw_color_.id());
  } else {
    gl::RenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, rw, rh);
    draw_color_ = MakeTexture(GL_RGBA8, GL_RGBA, rw, rh);
    gl::BindFramebuffer(GL_FRAMEBUFFER, draw_fbo_.id());
    gl::FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, draw_color_.id(), 0);
  }
  gl::FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, draw_depth_.id());
  gl::BindRenderbuffer(GL_RENDERBUFFER, 0);
  MOCAP_RETURN_IF_ERROR(CheckFramebuffer("draw"));

  if (options.msaa_samples > 0)
    MOCAP_RETURN_IF_ERROR(MakeTextureFbo("resolve", GL_RGBA8, GL_RGBA, rw, rh, &resolve_fbo_, &resolve_color_));
  if (options.supersample > 1)
    MOCAP_RETURN_IF_ERROR(
        MakeTextureFbo("downsample", GL_RGBA8, GL_RGBA, options.width, options.height, &rgba_fbo_, &rgba_color_));
  MOCAP_RETURN_IF_ERROR(MakeTextureFbo("grey", GL_R8, GL_RED, options.width, options.height, &grey_fbo_, &grey_color_));
  gl::BindFramebuffer(GL_FRAMEBUFFER, 0);

  empty_vao_ = GlHandle::Make(GlObjectKind::kVertexArray);
  const std::string reduce_source =
      "#version 330 core\n#define K " + std::to_string(options.supersample) + "\n" + kReduceFragment;
  MOCAP_RETURN_IF_ERROR(ShaderProgram::Build("downsample", kReduceVertex, reduce_source, &reduce_));
  loc_grey_ = reduce_.Location("u_grey");
  loc_source_ = reduce_.Location("u_source");

  pack_invert_ = gl::HasExtension("GL_MESA_pack_invert");
  if (!pack_invert_) flip_row_.resize(static_cast<size_t>(options.width) * 4);
  if (options.supersample == 1) rgba_scratch_.resize(static_cast<size_t>(options.width) * options.height * 4);
  MOCAP_RETURN_IF_ERROR(gl::CheckError("creating the render target"));
  created_ = true;
  return Status::Ok();
}

void RenderTarget::Begin(const Eigen::Vector4f& clear_rgba) {
  gl::BindFramebuffer(GL_FRAMEBUFFER, draw_fbo_.id());
  gl::Viewport(0, 0, render_width(), render_height());
  gl::Enable(GL_DEPTH_TEST);
  gl::DepthFunc(GL_LESS);
  gl::DepthMask(GL_TRUE);
  if (options_.msaa_samples > 0) gl::Enable(GL_MULTISAMPLE);
  gl::ClearColor(clear_rgba[0], clear_rgba[1], clear_rgba[2], clear_rgba[3]);
  gl::ClearDepth(1.0);
  gl::Clear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
}

unsigned RenderTarget::ResolvedTexture() {
  if (options_.msaa_samples == 0) return draw_color_.id();
  const int rw = render_width(), rh = render_height();
  gl::BindFramebuffer(GL_READ_FRAMEBUFFER, draw_fbo_.id());
  gl::BindFramebuffer(GL_DRAW_FRAMEBUFFER, resolve_fbo_.id());
  gl::BlitFramebuffer(0, 0, rw, rh, 0, 0, rw, rh, GL_COLOR_BUFFER_BIT, GL_NEAREST);
  return resolve_color_.id();
}

void RenderTarget::Reduce(unsigned texture, unsigned fbo, bool grey) {
  gl::BindFramebuffer(GL_FRAMEBUFFER, fbo);
  gl::Viewport(0, 0, options_.width, options_.height);
  gl::Disable(GL_DEPTH_TEST);
  gl::Disable(GL_CULL_FACE);
  gl::Disable(GL_BLEND);
  reduce_.Use();
  ShaderProgram::Set(loc_grey_, grey ? 1 : 0);
  ShaderProgram::Set(loc_source_, 0);
  gl::ActiveTexture(GL_TEXTURE0);
  gl::BindTexture(GL_TEXTURE_2D, texture);
  gl::BindVertexArray(empty_vao_.id());
  gl::DrawArrays(GL_TRIANGLES, 0, 3);
  gl::BindVertexArray(0);
  gl::BindTexture(GL_TEXTURE_2D, 0);
}

Status RenderTarget::ReadInto(unsigned fbo, bool grey, unsigned char* out) {
  const int w = options_.width, h = options_.height;
  const size_t row = static_cast<size_t>(w) * (grey ? 1 : 4);
  gl::BindFramebuffer(GL_READ_FRAMEBUFFER, fbo);
  gl::ReadBuffer(GL_COLOR_ATTACHMENT0);
  gl::PixelStorei(GL_PACK_ALIGNMENT, 1);
  if (pack_invert_) gl::PixelStorei(GL_PACK_INVERT_MESA, 1);
  gl::ReadPixels(0, 0, w, h, grey ? GL_RED : GL_RGBA, GL_UNSIGNED_BYTE, out);
  if (pack_invert_) gl::PixelStorei(GL_PACK_INVERT_MESA, 0);
  gl::BindFramebuffer(GL_READ_FRAMEBUFFER, 0);
  if (!pack_invert_) {
    for (int y = 0; y < h / 2; ++y) {
      unsigned char* a = out + static_cast<size_t>(y) * row;
      unsigned char* b = out + static_cast<size_t>(h - 1 - y) * row;
      std::memcpy(flip_row_.data(), a, row);
      std::memcpy(a, b, row);
      std::memcpy(b, flip_row_.data(), row);
    }
  }
  return gl::CheckError("reading the render target back");
}

Status RenderTarget::ReadRgba(unsigned char* rgba, size_t bytes) {
  if (!created_) return Status::Error("render target: ReadRgba before Create");
  const size_t need = static_cast<size_t>(options_.width) * options_.height * 4;
  if (rgba == nullptr || bytes < need)
    return Status::Error("render target: RGBA buffer of " + std::to_string(bytes) + " bytes, needs " +
                         std::to_string(need));
  const unsigned source = ResolvedTexture();
  if (options_.supersample == 1)
    return ReadInto(options_.msaa_samples > 0 ? resolve_fbo_.id() : draw_fbo_.id(), false, rgba);
  Reduce(source, rgba_fbo_.id(), false);
  return ReadInto(rgba_fbo_.id(), false, rgba);
}

Status RenderTarget::ReadGrey(unsigned char* grey, size_t bytes) {
  if (!created_) return Status::Error("render target: ReadGrey before Create");
  const size_t need = static_cast<size_t>(options_.width) * options_.height;
  if (grey == nullptr || bytes < need)
    return Status::Error("render target: grey buffer of " + std::to_string(bytes) + " bytes, needs " +
                         std::to_string(need));
  if (options_.supersample == 1) {
    // Nothing to filter: one RGBA read and a CPU pass are cheaper on llvmpipe than
    // a full-screen GPU pass. Same weights as the shader, rounded to nearest.
    MOCAP_RETURN_IF_ERROR(ReadRgba(rgba_scratch_.data(), rgba_scratch_.size()));
    const size_t n = static_cast<size_t>(options_.width) * options_.height;
    const unsigned char* p = rgba_scratch_.data();
    for (size_t i = 0; i < n; ++i, p += 4)
      grey[i] = static_cast<unsigned char>((299u * p[0] + 587u * p[1] + 114u * p[2] + 500u) / 1000u);
    return Status::Ok();
  }
  Reduce(ResolvedTexture(), grey_fbo_.id(), true);
  return ReadInto(grey_fbo_.id(), true, grey);
}

}  // namespace mocap
