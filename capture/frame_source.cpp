#include "capture/frame_source.h"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <system_error>

#include "data/io.h"

namespace mocap {
namespace fs = std::filesystem;

namespace {

std::string FrameName(int index) {
  char name[32];
  std::snprintf(name, sizeof(name), "%06d.png", index);
  return name;
}

bool IsVideoExtension(const std::string& ext) {
  return ext == ".mkv" || ext == ".avi" || ext == ".mp4" || ext == ".mov" || ext == ".webm";
}

// Copies the first channel of an 8-bit image into `grey` (rows may be padded).
void CopyFirstChannel(const cv::Mat& image, unsigned char* grey) {
  const int w = image.cols, ch = image.channels();
  for (int v = 0; v < image.rows; ++v) {
    const unsigned char* row = image.ptr<unsigned char>(v);
    unsigned char* out = grey + static_cast<size_t>(v) * w;
    if (ch == 1) {
      std::memcpy(out, row, w);
    } else {
      for (int u = 0; u < w; ++u) out[u] = row[u * ch];
    }
  }
}

}  // namespace

struct FrameSource::Impl {
  cv::VideoCapture video;
  bool is_video = false;
  cv::Mat frame;               // the last decoded frame (video) or PNG decode target
  bool first_pending = false;  // frame holds frame 0, decoded by Open
  std::vector<uint8_t> bytes;  // PNG file contents, reused
};

FrameSource::FrameSource() : impl_(std::make_unique<Impl>()) {}
FrameSource::~FrameSource() = default;
FrameSource::FrameSource(FrameSource&&) noexcept = default;
FrameSource& FrameSource::operator=(FrameSource&&) noexcept = default;

Status FrameSource::Open(const std::string& path) {
  *impl_ = Impl();
  path_ = path;
  width_ = height_ = frame_count_ = next_frame_ = 0;
  std::error_code ec;
  try {
    if (fs::is_directory(path, ec)) {
      // Count 000000.png, 000001.png, ... and insist on no gaps.
      int count = 0, pngs = 0;
      for (const auto& entry : fs::directory_iterator(path, ec))
        if (FileExtension(entry.path().string()) == ".png") ++pngs;
      if (ec) return FileError(path, "", "cannot list the folder: " + ec.message());
      while (count < pngs && fs::exists(fs::path(path) / FrameName(count), ec)) ++count;
      if (count == 0) return FileError(path, "", "no 000000.png: not a folder of PNG frames");
      if (count != pngs)
        return FileError(path, "frame " + std::to_string(count),
                         FrameName(count) + " is missing but " + std::to_string(pngs) + " PNG files are present");
      frame_count_ = count;
      MOCAP_RETURN_IF_ERROR(ReadFileBytes((fs::path(path) / FrameName(0)).string(), &impl_->bytes, uint64_t{1} << 30));
      impl_->frame = cv::imdecode(impl_->bytes, cv::IMREAD_GRAYSCALE);
      if (impl_->frame.empty()) return FileError(path + "/" + FrameName(0), "frame 0", "not a decodable PNG");
    } else {
      if (!fs::is_regular_file(path, ec)) return FileError(path, "", "no such video file or PNG folder");
      impl_->is_video = true;
      if (!impl_->video.open(path, cv::CAP_FFMPEG) || !impl_->video.isOpened())
        return FileError(path, "", "OpenCV cannot open it as a video");
      const double count = impl_->video.get(cv::CAP_PROP_FRAME_COUNT);
      if (!(count >= 1 && count < 1e9)) return FileError(path, "", "the container gives no frame count");
      frame_count_ = static_cast<int>(count);
      if (!impl_->video.read(impl_->frame) || impl_->frame.empty())
        return FileError(path, "frame 0", "cannot decode the first frame");
    }
  } catch (const cv::Exception& e) {
    return FileError(path, "", std::string("OpenCV: ") + e.what());
  } catch (const std::exception& e) {
    return FileError(path, "", e.what());
  }
  if (impl_->frame.depth() != CV_8U) return FileError(path, "frame 0", "not 8-bit");
  width_ = impl_->frame.cols;
  height_ = impl_->frame.rows;
  impl_->first_pending = true;
  return Status::Ok();
}

Status FrameSource::Read(unsigned char* grey) {
  const int index = next_frame_;
  const std::string place = "frame " + std::to_string(index);
  if (width_ == 0) return FileError(path_, place, "not open");
  if (index >= frame_count_)
    return FileError(path_, place, "past the last frame (" + std::to_string(frame_count_) + " frames)");
  try {
    if (impl_->first_pending) {
      impl_->first_pending = false;
    } else if (impl_->is_video) {
      if (!impl_->video.read(impl_->frame) || impl_->frame.empty())
        return FileError(path_, place,
                         "the video ends early: its container claims " + std::to_string(frame_count_) + " frames");
    } else {
      const std::string file = (fs::path(path_) / FrameName(index)).string();
      MOCAP_RETURN_IF_ERROR(ReadFileBytes(file, &impl_->bytes, uint64_t{1} << 30));
      // imdecode's dst overload leaves dst untouched on failure, so decode into
      // a fresh Mat (glibc reuses the freed block: no fresh pages per frame).
      impl_->frame = cv::imdecode(impl_->bytes, cv::IMREAD_GRAYSCALE);
      if (impl_->frame.empty()) return FileError(file, place, "not a decodable PNG");
    }
  } catch (const cv::Exception& e) {
    return FileError(path_, place, std::string("OpenCV: ") + e.what());
  }
  if (impl_->frame.cols != width_ || impl_->frame.rows != height_)
    return FileError(path_, place,
                     "size " + std::to_string(impl_->frame.cols) + "x" + std::to_string(impl_->frame.rows) +
                         " differs from frame 0's " + std::to_string(width_) + "x" + std::to_string(height_));
  if (impl_->frame.depth() != CV_8U) return FileError(path_, place, "not 8-bit");
  CopyFirstChannel(impl_->frame, grey);
  ++next_frame_;
  return Status::Ok();
}

Status ListCameraFootage(const std::string& dir, std::vector<CameraFootage>* footage) {
  footage->clear();
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return FileError(dir, "", "no such folder");
  std::vector<CameraFootage> found;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    const fs::path p = entry.path();
    std::error_code ec2;
    if (entry.is_directory(ec2)) {
      if (fs::exists(p / FrameName(0), ec2)) found.push_back({p.filename().string(), p.string()});
    } else if (IsVideoExtension(FileExtension(p.string()))) {
      found.push_back({p.stem().string(), p.string()});
    }
  }
  if (ec) return FileError(dir, "", "cannot list the folder: " + ec.message());
  std::sort(found.begin(), found.end(), [](const CameraFootage& a, const CameraFootage& b) {
    return a.name < b.name || (a.name == b.name && a.path < b.path);
  });
  for (size_t i = 1; i < found.size(); ++i)
    if (found[i].name == found[i - 1].name)
      return FileError(dir, found[i].name,
                       "two sources for one camera (" + found[i - 1].path + " and " + found[i].path + ")");
  *footage = std::move(found);
  return Status::Ok();
}

}  // namespace mocap
