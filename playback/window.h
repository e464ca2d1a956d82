// A desktop window that shows frames rendered offscreen (the same OSMesa
// path as the videos: the window only presents the read-back RGBA), with the
// mouse and keys read between frames. SDL2 (X11 or Wayland) presents through
// its software framebuffer, so no second OpenGL library enters the process.
// Built when SDL2 is found (MOCAP_HAVE_WINDOW); otherwise Open says so.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "data/status.h"

namespace mocap {

struct WindowInput {
  struct Click {
    int x = 0, y = 0;  // pixels of the frame, top row 0
  };
  std::vector<Click> clicks;   // left-button presses since the last poll
  bool quit = false;           // window closed, Escape or Q
  bool toggle_camera = false;  // C
  bool toggle_pause = false;   // space
};

class PlaybackWindow {
 public:
  PlaybackWindow();
  ~PlaybackWindow();
  // True when this build can open windows.
  static bool Available();
  // Fails with one line when there is no display or no window support.
  Status Open(const std::string& title, int width, int height);
  // rgba: width*height*4 bytes, top row first.
  Status Present(const unsigned char* rgba);
  WindowInput Poll();
  void SetTitle(const std::string& title);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mocap
