// Blob detection on one 1280x1024 studio frame with 40 markers (2-5 m away,
// radius 1.5-4 px), one core, beside:
//  - the memory-bound floor: a bare pass counting pixels over the threshold
//    (a plain loop, the same with SSE2 compares, and cv::threshold, which also
//    writes a binary image; the tail of the frame past the last 4080-byte block
//    is left out of the SSE2 count);
//  - cv::SimpleBlobDetector on the same frame, at one threshold (the fair
//    comparison) and at its default threshold ladder.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "capture/blobs.h"
#include "playback/studio.h"

namespace mocap {
namespace {

constexpr int kW = 1280, kH = 1024, kMarkers = 40;

// The frame, or an empty vector when the studio could not image it (each case then skips).
const std::vector<uint8_t>& Frame() {
  static const std::vector<uint8_t> frame = []() -> std::vector<uint8_t> {
    CameraRig rig;
    const Eigen::AlignedBox3d box(Eigen::Vector3d(-1.5, 0, -1.5), Eigen::Vector3d(1.5, 1.9, 1.5));
    if (!PlaceStudioCameras(box, 1, kW, kH, 60, 3, &rig).ok()) return {};
    const Camera& camera = rig.cameras[0];
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> ux(20, kW - 20), uy(20, kH - 20), depth(2, 5);
    std::vector<Eigen::Vector3d> markers;
    for (int i = 0; i < kMarkers; ++i) {
      Eigen::Vector2d n;
      if (!UndistortPixel(camera, Eigen::Vector2d(ux(rng), uy(rng)), &n)) return {};
      const double z = depth(rng);
      markers.push_back(camera.cam_from_world.Inverse() * Eigen::Vector3d(n.x() * z, n.y() * z, z));
    }
    MarkerImager imager;
    if (!imager.Create(camera, MarkerImageOptions{}).ok()) return {};
    std::vector<uint8_t> grey(static_cast<size_t>(kW) * kH, 8);
    std::vector<MarkerView> views;
    imager.Render({markers}, markers, {}, {}, grey.data(), &views);
    return grey;
  }();
  return frame;
}

// Pixels as bytes/s, camera frames as items/s (what `mocap bench` reads), MPix/s.
void Rates(benchmark::State& state) {
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()));
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations()) * kW * kH);
  state.counters["MPix/s"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * kW * kH / 1e6, benchmark::Counter::kIsRate);
}

void BM_BlobDetect(benchmark::State& state) {
  const std::vector<uint8_t>& frame = Frame();
  if (frame.empty()) return state.SkipWithError("the studio could not image the frame");
  BlobDetector detector;
  if (!detector.Create(BlobOptions{}).ok()) return state.SkipWithError("BlobDetector::Create failed");
  std::vector<Blob> blobs;
  for (auto _ : state) {
    if (!detector.Detect(frame.data(), kW, kH, kW, &blobs).ok()) return state.SkipWithError("Detect failed");
    benchmark::DoNotOptimize(blobs.data());
  }
  state.counters["blobs"] = static_cast<double>(blobs.size());
  Rates(state);
}
BENCHMARK(BM_BlobDetect)->Unit(benchmark::kMicrosecond)->UseRealTime();

void BM_BlobThresholdFloorLoop(benchmark::State& state) {
  const std::vector<uint8_t>& frame = Frame();
  if (frame.empty()) return state.SkipWithError("the studio could not image the frame");
  const int threshold = BlobOptions{}.threshold;
  for (auto _ : state) {
    const uint8_t* p = frame.data();
    benchmark::DoNotOptimize(p);
    unsigned count = 0;
    for (size_t i = 0; i < frame.size(); ++i) count += p[i] > threshold;
    benchmark::DoNotOptimize(count);
  }
  Rates(state);
}
BENCHMARK(BM_BlobThresholdFloorLoop)->Unit(benchmark::kMicrosecond)->UseRealTime();

#if defined(__SSE2__)
// The same count, 16 pixels per compare (GCC 12 at -O2 leaves the plain loop scalar).
void BM_BlobThresholdFloorSse2(benchmark::State& state) {
  const std::vector<uint8_t>& frame = Frame();
  if (frame.empty()) return state.SkipWithError("the studio could not image the frame");
  const __m128i bias = _mm_set1_epi8(static_cast<char>(0x80));
  const __m128i thr = _mm_set1_epi8(static_cast<char>(BlobOptions{}.threshold ^ 0x80));
  for (auto _ : state) {
    const uint8_t* p = frame.data();
    benchmark::DoNotOptimize(p);
    uint64_t count = 0;
    for (size_t i = 0; i + 16 * 255 <= frame.size(); i += 16 * 255) {
      __m128i acc = _mm_setzero_si128();  // per-byte counts, at most 255 per block
      for (int k = 0; k < 255; ++k) {
        const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + i + 16 * k));
        acc = _mm_sub_epi8(acc, _mm_cmpgt_epi8(_mm_xor_si128(v, bias), thr));
      }
      const __m128i sums = _mm_sad_epu8(acc, _mm_setzero_si128());
      count += static_cast<uint64_t>(_mm_cvtsi128_si32(sums)) + static_cast<uint64_t>(_mm_extract_epi16(sums, 4));
    }
    benchmark::DoNotOptimize(count);
  }
  Rates(state);
}
BENCHMARK(BM_BlobThresholdFloorSse2)->Unit(benchmark::kMicrosecond)->UseRealTime();
#endif

void BM_BlobThresholdFloorOpenCV(benchmark::State& state) {
  if (Frame().empty()) return state.SkipWithError("the studio could not image the frame");
  cv::setNumThreads(1);
  const cv::Mat src(kH, kW, CV_8UC1, const_cast<uint8_t*>(Frame().data()));
  cv::Mat dst(kH, kW, CV_8UC1);
  for (auto _ : state) {
    cv::threshold(src, dst, BlobOptions{}.threshold, 255, cv::THRESH_BINARY);
    benchmark::DoNotOptimize(dst.data);
  }
  Rates(state);
}
BENCHMARK(BM_BlobThresholdFloorOpenCV)->Unit(benchmark::kMicrosecond)->UseRealTime();

// range(0): 1 = a single threshold (ours), 0 = OpenCV's default ladder 50..220 step 10.
void BM_BlobOpenCVSimpleBlobDetector(benchmark::State& state) {
  if (Frame().empty()) return state.SkipWithError("the studio could not image the frame");
  cv::setNumThreads(1);
  const cv::Mat src(kH, kW, CV_8UC1, const_cast<uint8_t*>(Frame().data()));
  cv::SimpleBlobDetector::Params params;
  params.blobColor = 255;
  params.minArea = 3;
  params.maxArea = 5000;
  params.minCircularity = 0.5f;
  params.minDistBetweenBlobs = 2;
  params.filterByInertia = false;
  params.filterByConvexity = false;
  if (state.range(0) == 1) {
    params.minThreshold = static_cast<float>(BlobOptions{}.threshold);
    params.maxThreshold = params.minThreshold + 1;
    params.thresholdStep = 10;
    params.minRepeatability = 1;
  }
  cv::Ptr<cv::SimpleBlobDetector> detector = cv::SimpleBlobDetector::create(params);
  std::vector<cv::KeyPoint> keypoints;
  try {
    for (auto _ : state) {
      detector->detect(src, keypoints);
      benchmark::DoNotOptimize(keypoints.data());
    }
  } catch (const cv::Exception& e) {
    state.SkipWithError(e.what());
    return;
  }
  state.counters["blobs"] = static_cast<double>(keypoints.size());
  Rates(state);
}
BENCHMARK(BM_BlobOpenCVSimpleBlobDetector)->Arg(1)->Arg(0)->Unit(benchmark::kMicrosecond)->UseRealTime();

}  // namespace
}  // namespace mocap
