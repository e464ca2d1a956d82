#include "playback/torus_video.h"

#include <unistd.h>

#include <cctype>
#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "data/io.h"

namespace mocap {

namespace fs = std::filesystem;

struct TorusFrameWriter::Impl {
  fs::path out, tmp;
  bool video = false, open = false;
  int width = 0, height = 0, frames = 0;
  cv::VideoWriter writer;
  cv::Mat bgr;
};

TorusFrameWriter::TorusFrameWriter() : impl_(std::make_unique<Impl>()) {}

TorusFrameWriter::~TorusFrameWriter() {
  if (impl_->open) {
    impl_->writer.release();
    std::error_code ec;
    fs::remove_all(impl_->tmp, ec);
  }
}

Status TorusFrameWriter::Open(const std::string& path, int width, int height, double fps) {
  Impl& m = *impl_;
  if (m.open) return Status::Error(path + ": writer already open");
  if (width < 1 || height < 1 || !(fps > 0)) return Status::Error(path + ": bad frame size or rate");
  std::string ext;
  for (char c : fs::path(path).extension().string())
    ext += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  m.out = path;
  m.width = width;
  m.height = height;
  m.video = ext == ".mp4" || ext == ".mkv" || ext == ".avi";
  const std::string tag = ".tmp-" + std::to_string(::getpid());
  std::error_code ec;
  RemoveStaleTemporaries(m.out.parent_path().string());  // what a stopped earlier run left
  if (m.video) {
    m.tmp = m.out.parent_path() / ("." + m.out.stem().string() + tag + ext);
    const auto try_open = [&](const char* name, int fourcc) {
      try {
        if (m.writer.open(m.tmp.string(), cv::CAP_FFMPEG, fourcc, fps, cv::Size(width, height), true)) codec_ = name;
      } catch (const std::exception&) {
      }
      return m.writer.isOpened();
    };
    if (ext == ".mp4") {
      if (!try_open("h264", cv::VideoWriter::fourcc('a', 'v', 'c', '1')))
        try_open("mp4v", cv::VideoWriter::fourcc('m', 'p', '4', 'v'));
    } else if (ext == ".mkv") {
      try_open("ffv1", cv::VideoWriter::fourcc('F', 'F', 'V', '1'));
    } else {
      try_open("mjpg", cv::VideoWriter::fourcc('M', 'J', 'P', 'G'));
    }
    if (!m.writer.isOpened()) {
      fs::remove(m.tmp, ec);
      return Status::Error(path + ": cannot open a video writer for " + ext);
    }
  } else {
    m.tmp = fs::path(m.out.string() + tag);
    fs::create_directories(m.tmp, ec);
    if (ec) return Status::Error(path + ": cannot create " + m.tmp.string() + ": " + ec.message());
    codec_ = "png";
  }
  m.open = true;
  m.frames = 0;
  return Status::Ok();
}

Status TorusFrameWriter::Write(const unsigned char* rgba) {
  Impl& m = *impl_;
  if (!m.open) return Status::Error("TorusFrameWriter: not open");
  const cv::Mat view(m.height, m.width, CV_8UC4, const_cast<unsigned char*>(rgba));
  cv::cvtColor(view, m.bgr, cv::COLOR_RGBA2BGR);
  if (m.video) {
    m.writer.write(m.bgr);
  } else {
    char name[32];
    std::snprintf(name, sizeof(name), "%06d.png", m.frames);
    bool ok = false;
    try {
      ok = cv::imwrite((m.tmp / name).string(), m.bgr);
    } catch (const std::exception&) {
    }
    if (!ok) return Status::Error((m.tmp / name).string() + ": cannot write the PNG");
  }
  ++m.frames;
  return Status::Ok();
}

Status TorusFrameWriter::Finish() {
  Impl& m = *impl_;
  if (!m.open) return Status::Error("TorusFrameWriter: not open");
  if (m.video) m.writer.release();
  std::error_code ec;
  if (!m.video && fs::is_directory(m.out)) {  // replace an old PNG folder only once the new one is complete
    const fs::path old = fs::path(m.out.string() + ".old-" + std::to_string(::getpid()));
    fs::rename(m.out, old, ec);
    if (!ec) fs::rename(m.tmp, m.out, ec);
    std::error_code ignore;
    fs::remove_all(old, ignore);
  } else {
    fs::rename(m.tmp, m.out, ec);
  }
  if (ec) return Status::Error(m.out.string() + ": cannot rename the finished output into place: " + ec.message());
  m.open = false;
  return Status::Ok();
}

}  // namespace mocap
