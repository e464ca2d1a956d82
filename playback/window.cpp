#include "playback/window.h"

#include <algorithm>
#include <cstdlib>
#include <cstring>

#ifdef MOCAP_HAVE_WINDOW
#include <SDL.h>
#endif

namespace mocap {

#ifdef MOCAP_HAVE_WINDOW

struct PlaybackWindow::Impl {
  SDL_Window* window = nullptr;
  int width = 0, height = 0;
  bool video = false;
  ~Impl() {
    if (window) SDL_DestroyWindow(window);
    if (video) SDL_QuitSubSystem(SDL_INIT_VIDEO);
  }
};

bool PlaybackWindow::Available() { return true; }

Status PlaybackWindow::Open(const std::string& title, int width, int height) {
  const char* x11 = std::getenv("DISPLAY");
  const char* wayland = std::getenv("WAYLAND_DISPLAY");
  if ((!x11 || !*x11) && (!wayland || !*wayland))
    return Status::Error("window: no display (DISPLAY and WAYLAND_DISPLAY are not set)");
  // The window's framebuffer in plain memory: SDL's default on X11 is an
  // OpenGL texture, which would load libGL beside libOSMesa.
  SDL_SetHint(SDL_HINT_FRAMEBUFFER_ACCELERATION, "0");
  impl_ = std::make_unique<Impl>();
  if (SDL_InitSubSystem(SDL_INIT_VIDEO) != 0)
    return Status::Error(std::string("window: cannot open the display: ") + SDL_GetError());
  impl_->video = true;
  impl_->window =
      SDL_CreateWindow(title.c_str(), SDL_WINDOWPOS_CENTERED, SDL_WINDOWPOS_CENTERED, width, height, SDL_WINDOW_SHOWN);
  if (!impl_->window) return Status::Error(std::string("window: cannot create it: ") + SDL_GetError());
  impl_->width = width;
  impl_->height = height;
  return Status::Ok();
}

Status PlaybackWindow::Present(const unsigned char* rgba) {
  if (!impl_ || !impl_->window) return Status::Error("window: not open");
  SDL_Surface* surface = SDL_GetWindowSurface(impl_->window);
  if (!surface) return Status::Error(std::string("window: no surface: ") + SDL_GetError());
  if (surface->w != impl_->width || surface->h != impl_->height) {  // the window manager resized it: fit, top-left
    SDL_FillRect(surface, nullptr, 0);
  }
  const int w = std::min(surface->w, impl_->width), h = std::min(surface->h, impl_->height);
  if (SDL_LockSurface(surface) != 0) return Status::Error(std::string("window: lock: ") + SDL_GetError());
  const int rc = SDL_ConvertPixels(w, h, SDL_PIXELFORMAT_RGBA32, rgba, impl_->width * 4, surface->format->format,
                                   surface->pixels, surface->pitch);
  SDL_UnlockSurface(surface);
  if (rc != 0) return Status::Error(std::string("window: pixel format: ") + SDL_GetError());
  if (SDL_UpdateWindowSurface(impl_->window) != 0)
    return Status::Error(std::string("window: present: ") + SDL_GetError());
  return Status::Ok();
}

WindowInput PlaybackWindow::Poll() {
  WindowInput in;
  SDL_Event e;
  while (SDL_PollEvent(&e)) {
    switch (e.type) {
      case SDL_QUIT:
        in.quit = true;
        break;
      case SDL_WINDOWEVENT:
        if (e.window.event == SDL_WINDOWEVENT_CLOSE) in.quit = true;
        break;
      case SDL_KEYDOWN:
        if (e.key.keysym.sym == SDLK_ESCAPE || e.key.keysym.sym == SDLK_q) in.quit = true;
        if (e.key.keysym.sym == SDLK_c) in.toggle_camera = true;
        if (e.key.keysym.sym == SDLK_SPACE) in.toggle_pause = true;
        break;
      case SDL_MOUSEBUTTONDOWN:
        if (e.button.button == SDL_BUTTON_LEFT) in.clicks.push_back({e.button.x, e.button.y});
        break;
      default:
        break;
    }
  }
  return in;
}

void PlaybackWindow::SetTitle(const std::string& title) {
  if (impl_ && impl_->window) SDL_SetWindowTitle(impl_->window, title.c_str());
}

#else  // no window support in this build

struct PlaybackWindow::Impl {};
bool PlaybackWindow::Available() { return false; }
Status PlaybackWindow::Open(const std::string&, int, int) {
  return Status::Error("window: this build has no window support (SDL2 was not found at configure time)");
}
Status PlaybackWindow::Present(const unsigned char*) { return Status::Error("window: not open"); }
WindowInput PlaybackWindow::Poll() { return {}; }
void PlaybackWindow::SetTitle(const std::string&) {}

#endif

PlaybackWindow::PlaybackWindow() = default;
PlaybackWindow::~PlaybackWindow() = default;

}  // namespace mocap
