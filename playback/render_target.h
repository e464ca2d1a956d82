// An offscreen framebuffer that is drawn into and read back into caller-owned
// memory, frame after frame, with no allocation after Create().
//
// Antialiasing, selectable and combinable:
//  - msaa_samples = 4: a multisample colour + depth framebuffer, resolved by a
//    blit (llvmpipe offers 4x at most). Centroid error of a 5 px-radius
//    sphere disc: 0.048 px RMS, 0.094 px worst (no antialiasing: 0.10 / 0.15).
//  - supersample = k: everything is drawn at (k*width) x (k*height) and each
//    output pixel is the mean of its k x k block, so an output pixel integrates
//    its exact footprint. k = 4: 0.010 px RMS, 0.020 px worst (tests/playback/sphere_test.cpp).
// The projection from MakeGlCamera works at any k unchanged (it maps to NDC).
//
// Frame protocol: Begin() binds and clears; draw; ReadRgba()/ReadGrey() resolve
// and copy (either or both, any number of times) and leave GL state changed, so
// the next frame starts with Begin() again. Rows come back top row first:
// buffer[(v * width + u) * channels] is OpenCV pixel (u, v).
// Deterministic: the same draws give the same bytes, run after run.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <vector>

#include "data/status.h"
#include "playback/gl_handle.h"
#include "playback/shader.h"

namespace mocap {

struct RenderTargetOptions {
  int width = 640, height = 480;  // output pixels
  int msaa_samples = 0;           // 0 (none) or 4
  int supersample = 1;            // 1..8
  bool IsValid(std::string* error) const;
};

class RenderTarget {
 public:
  // Needs a current context. Allocates every GL object once.
  Status Create(const RenderTargetOptions& options);

  // Binds the (supersampled) draw framebuffer, sets the viewport to it, enables
  // depth testing and clears colour to `clear_rgba` (0..1) and depth to far.
  void Begin(const Eigen::Vector4f& clear_rgba);

  // width*height*4 bytes, RGBA8. Fails when `bytes` is too small.
  Status ReadRgba(unsigned char* rgba, size_t bytes);
  // width*height bytes: luminance 0.299 R + 0.587 G + 0.114 B of the filtered colour.
  Status ReadGrey(unsigned char* grey, size_t bytes);

  const RenderTargetOptions& options() const { return options_; }
  int width() const { return options_.width; }
  int height() const { return options_.height; }
  int render_width() const { return options_.width * options_.supersample; }
  int render_height() const { return options_.height * options_.supersample; }

 private:
  // Resolves MSAA if any; returns the single-sample full-size colour texture.
  unsigned ResolvedTexture();
  // Box-filters `texture` by k into `fbo` (an output-sized framebuffer).
  void Reduce(unsigned texture, unsigned fbo, bool grey);
  Status ReadInto(unsigned fbo, bool grey, unsigned char* out);  // out: width*height*(grey ? 1 : 4)

  RenderTargetOptions options_;
  bool created_ = false;
  bool pack_invert_ = false;                     // GL_MESA_pack_invert present
  GlHandle draw_fbo_, draw_color_, draw_depth_;  // draw_color_: texture, or renderbuffer with MSAA
  GlHandle resolve_fbo_, resolve_color_;         // MSAA only: single-sample full-size texture
  GlHandle rgba_fbo_, rgba_color_;               // supersample > 1: output-size RGBA8
  GlHandle grey_fbo_, grey_color_;               // output-size R8
  GlHandle empty_vao_;                           // full-screen triangle from gl_VertexID
  ShaderProgram reduce_;
  int loc_grey_ = -1, loc_source_ = -1;
  std::vector<unsigned char> flip_row_;      // only without GL_MESA_pack_invert
  std::vector<unsigned char> rgba_scratch_;  // supersample 1: grey is converted from RGBA on the CPU
};

}  // namespace mocap
