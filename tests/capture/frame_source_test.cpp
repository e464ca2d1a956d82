#include "capture/frame_source.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <vector>

#include "data/io.h"
#include "tests/support/test_paths.h"

namespace mocap {
namespace {

// Frame k: a gradient shifted by k, so every frame and pixel differs.
cv::Mat TestFrame(int k, int w = 64, int h = 48) {
  cv::Mat m(h, w, CV_8UC1);
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) m.at<unsigned char>(v, u) = static_cast<unsigned char>((3 * u + 5 * v + 17 * k) & 255);
  return m;
}

std::string WritePngFolder(const std::string& dir, int frames) {
  std::filesystem::create_directories(dir);
  for (int k = 0; k < frames; ++k) {
    char name[32];
    std::snprintf(name, sizeof(name), "/%06d.png", k);
    EXPECT_TRUE(cv::imwrite(dir + name, TestFrame(k)));
  }
  return dir;
}

std::string WriteVideo(const std::string& path, int frames) {
  cv::VideoWriter writer(path, cv::CAP_FFMPEG, cv::VideoWriter::fourcc('F', 'F', 'V', '1'), 30, cv::Size(64, 48),
                         false);
  EXPECT_TRUE(writer.isOpened());
  for (int k = 0; k < frames; ++k) writer.write(TestFrame(k));
  writer.release();
  return path;
}

void ExpectFrames(const std::string& path, int frames) {
  FrameSource source;
  ASSERT_TRUE(source.Open(path).ok());
  EXPECT_EQ(source.width(), 64);
  EXPECT_EQ(source.height(), 48);
  ASSERT_EQ(source.frame_count(), frames);
  std::vector<unsigned char> grey(64 * 48);
  for (int k = 0; k < frames; ++k) {
    EXPECT_EQ(source.next_frame(), k);
    const Status s = source.Read(grey.data());
    ASSERT_TRUE(s.ok()) << s.message();
    const cv::Mat want = TestFrame(k);
    EXPECT_EQ(0, std::memcmp(grey.data(), want.data, grey.size())) << "frame " << k << " of " << path;
  }
  const Status past = source.Read(grey.data());
  EXPECT_FALSE(past.ok());
  EXPECT_NE(past.message().find("frame 5: past the last frame"), std::string::npos) << past.message();
}

TEST(FrameSource, ReadsPngFoldersAndLosslessVideoExactly) {
  const std::string dir = testing::TempDir();
  ExpectFrames(WritePngFolder(dir + "/cam01", 5), 5);
  ExpectFrames(WriteVideo(dir + "/cam02.mkv", 5), 5);
}

TEST(FrameSource, ListsCameraFootageByName) {
  const std::string dir = testing::TempDir();
  WritePngFolder(dir + "/cam02", 2);
  WriteVideo(dir + "/cam01.mkv", 2);
  ASSERT_TRUE(WriteFileAtomic(dir + "/notes.txt", "x").ok());
  std::filesystem::create_directories(dir + "/empty");
  std::vector<CameraFootage> footage;
  ASSERT_TRUE(ListCameraFootage(dir, &footage).ok());
  ASSERT_EQ(footage.size(), 2u);
  EXPECT_EQ(footage[0].name, "cam01");
  EXPECT_EQ(footage[0].path, dir + "/cam01.mkv");
  EXPECT_EQ(footage[1].name, "cam02");
  EXPECT_EQ(footage[1].path, dir + "/cam02");

  WritePngFolder(dir + "/cam01", 1);
  const Status both = ListCameraFootage(dir, &footage);
  EXPECT_FALSE(both.ok());
  EXPECT_NE(both.message().find("cam01: two sources for one camera"), std::string::npos) << both.message();
  const Status none = ListCameraFootage(dir + "/absent", &footage);
  EXPECT_FALSE(none.ok());
  EXPECT_NE(none.message().find("absent: no such folder"), std::string::npos) << none.message();
}

TEST(FrameSource, BadInputsNameTheFileAndFrame) {
  const std::string dir = testing::TempDir();
  std::vector<unsigned char> grey(64 * 48);
  auto open_fails = [](const std::string& path, const std::string& cause) {
    FrameSource source;
    const Status s = source.Open(path);
    EXPECT_FALSE(s.ok()) << path;
    EXPECT_EQ(s.message().rfind(path, 0), 0u) << s.message();
    EXPECT_NE(s.message().find(cause), std::string::npos) << s.message();
  };
  open_fails(dir + "/absent.mkv", "no such video file or PNG folder");
  std::filesystem::create_directories(dir + "/empty");
  open_fails(dir + "/empty", "no 000000.png");
  ASSERT_TRUE(WriteFileAtomic(dir + "/junk.mkv", "this is not a video").ok());
  open_fails(dir + "/junk.mkv", "");

  // A gap in the PNG numbering.
  WritePngFolder(dir + "/gap", 3);
  std::filesystem::remove(dir + "/gap/000001.png");
  open_fails(dir + "/gap", "frame 1: 000001.png is missing");

  // A frame of another size.
  WritePngFolder(dir + "/resized", 3);
  ASSERT_TRUE(cv::imwrite(dir + "/resized/000002.png", TestFrame(2, 32, 48)));
  {
    FrameSource source;
    ASSERT_TRUE(source.Open(dir + "/resized").ok());
    ASSERT_TRUE(source.Read(grey.data()).ok());
    ASSERT_TRUE(source.Read(grey.data()).ok());
    const Status s = source.Read(grey.data());
    EXPECT_FALSE(s.ok());
    EXPECT_EQ(s.message(), dir + "/resized: frame 2: size 32x48 differs from frame 0's 64x48");
  }
  // A corrupt PNG in the middle.
  WritePngFolder(dir + "/corrupt", 3);
  ASSERT_TRUE(WriteFileAtomic(dir + "/corrupt/000001.png", "not a png").ok());
  {
    FrameSource source;
    ASSERT_TRUE(source.Open(dir + "/corrupt").ok());
    ASSERT_TRUE(source.Read(grey.data()).ok());
    const Status s = source.Read(grey.data());
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message().find("000001.png: frame 1: not a decodable PNG"), std::string::npos) << s.message();
  }
  // A video cut short: every prefix either fails to open or fails on the
  // first frame it cannot deliver, naming the file and frame; never a crash.
  std::vector<uint8_t> bytes;
  ASSERT_TRUE(ReadFileBytes(WriteVideo(dir + "/full.mkv", 20), &bytes).ok());
  int early = 0;
  for (size_t cut = 0; cut < bytes.size(); cut += std::max<size_t>(1, bytes.size() / 23)) {
    const std::string path = dir + "/cut.mkv";
    ASSERT_TRUE(WriteFileAtomic(path, std::string(bytes.begin(), bytes.begin() + cut)).ok());
    FrameSource source;
    if (!source.Open(path).ok()) continue;
    Status s;
    while (s.ok() && source.next_frame() < source.frame_count()) s = source.Read(grey.data());
    if (!s.ok()) {
      ++early;
      EXPECT_EQ(s.message().rfind(path + ": frame " + std::to_string(source.next_frame()) + ": ", 0), 0u)
          << s.message();
    }
  }
  EXPECT_GT(early, 0) << "no truncated video was caught ending early";
}

}  // namespace
}  // namespace mocap
