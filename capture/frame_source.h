// One camera's frames, in order, as 8-bit grey: from a video file (anything
// OpenCV's VideoCapture reads here: the studio's FFV1 .mkv, .avi, .mp4) or from
// a folder of PNGs named 000000.png, 000001.png, ... (the take layout's camNN/).
//
// Frames land in memory the caller owns (width() * height() bytes, row-major,
// pixel (u, v) at v * width() + u, OpenCV's pixel convention); a video's
// decode buffer is reused across frames (a PNG is decoded into a fresh Mat,
// since OpenCV's in-place imdecode cannot report failure). Colour input is reduced to its first channel (grey
// video decoded as BGR has three equal channels, so this is exact).
//
// Failure modes (one line each, "PATH: frame N: CAUSE"): a path that is neither
// a readable video nor a folder of PNGs, a folder whose names do not run
// 000000.png.. without gaps, a frame that cannot be decoded, a video that ends
// before the frame count its container claims, a frame whose size differs from
// the first frame's.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "data/status.h"

namespace mocap {

class FrameSource {
 public:
  FrameSource();
  ~FrameSource();
  FrameSource(FrameSource&&) noexcept;
  FrameSource& operator=(FrameSource&&) noexcept;

  // Opens a video file or a PNG folder and reads its size (for a video, by
  // decoding the first frame, which Read then returns without decoding again).
  Status Open(const std::string& path);

  const std::string& path() const { return path_; }
  int width() const { return width_; }
  int height() const { return height_; }
  // PNG folder: the number of files. Video: the container's frame count.
  int frame_count() const { return frame_count_; }
  // Index of the frame the next Read returns.
  int next_frame() const { return next_frame_; }

  // Reads frame next_frame() into grey (width() * height() bytes) and advances.
  // Reading past frame_count() fails.
  Status Read(unsigned char* grey);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string path_;
  int width_ = 0, height_ = 0, frame_count_ = 0, next_frame_ = 0;
};

// One camera's footage in a take's folder (calibration/ or videos/).
struct CameraFootage {
  std::string name;  // the camera name: the file or folder stem ("cam01")
  std::string path;  // DIR/cam01.mkv or DIR/cam01
};

// Every camera's footage in `dir`, sorted by name: video files (.mkv .avi .mp4
// .mov .webm) and sub-folders holding 000000.png. Other entries are ignored.
// Fails when dir is not a folder or when one camera has both a video and a
// PNG folder (which one is meant is ambiguous).
Status ListCameraFootage(const std::string& dir, std::vector<CameraFootage>* footage);

}  // namespace mocap
