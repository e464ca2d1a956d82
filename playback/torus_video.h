// Frames out of the torus scene to disk: an H.264 .mp4 (mp4v when OpenCV's
// FFmpeg lacks an H.264 encoder), an FFV1 .mkv, an MJPG .avi, or any other
// path = a folder of PNGs (000000.png ...). Written under a temporary name in
// the same folder and renamed into place by Finish(), so an old output is never
// half-overwritten; destroyed unfinished, it removes the temporary.
#pragma once

#include <memory>
#include <string>

#include "data/status.h"

namespace mocap {

class TorusFrameWriter {
 public:
  TorusFrameWriter();
  ~TorusFrameWriter();
  Status Open(const std::string& path, int width, int height, double fps);
  // rgba: width*height*4 bytes, top row first.
  Status Write(const unsigned char* rgba);
  Status Finish();
  const std::string& codec() const { return codec_; }  // "h264", "mp4v", "ffv1", "mjpg" or "png"

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string codec_;
};

}  // namespace mocap
