// One OpenGL context for a whole test process (llvmpipe reads LP_NUM_THREADS
// once anyway). Header-only so that only test executables that link
// mocap_playback use it.
#pragma once

#include <gtest/gtest.h>

#include <memory>

#include "playback/gl_context.h"

namespace mocap::testing {

// The static is initialised from Create's result, so it is destroyed before
// Mesa's own exit handlers (registered inside Create) run.
inline GlContext* TestGlContext() {
  static std::unique_ptr<GlContext> context = [] {
    std::unique_ptr<GlContext> c;
    const Status status = GlContext::Create(16, 16, &c);
    EXPECT_TRUE(status.ok()) << status.message();
    return c;
  }();
  if (context) {
    EXPECT_TRUE(context->MakeCurrent().ok());
  }
  return context.get();
}

}  // namespace mocap::testing
