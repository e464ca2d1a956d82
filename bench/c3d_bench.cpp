// C3D read speed on the largest shared file (ezc3d_Vicon.c3d, 2.2 MB: 51
// points x 580 frames plus 38 analog channels at 2 kHz, which are skipped),
// beside a plain read() of the same file: the cost of parsing over I/O.
// Both report bytes/s of the file. The file is MOCAP_SHARED_DATA (the path of
// ../shared/data/real)/c3d/ezc3d_Vicon.c3d; where that is absent, a synthetic
// stand-in written once to the temporary folder (51 markers x 580 frames,
// float, no analog: 0.47 MB), named in the case's label.
#include <benchmark/benchmark.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "data/c3d.h"

#ifndef MOCAP_SHARED_DATA
#define MOCAP_SHARED_DATA "../shared/data/real"
#endif

namespace {

const std::string kVicon = std::string(MOCAP_SHARED_DATA) + "/c3d/ezc3d_Vicon.c3d";

// Removes the stand-in at exit.
struct StandIn {
  std::string path;
  ~StandIn() {
    std::error_code ec;
    if (!path.empty()) std::filesystem::remove(path, ec);
  }
};

// The file both cases read: the shared one, or the stand-in ("" when neither).
const std::string& C3dPath() {
  static StandIn stand_in;
  static const std::string path = []() -> std::string {
    std::error_code ec;
    if (std::filesystem::is_regular_file(kVicon, ec)) return kVicon;
    mocap::MarkerTrajectories m;
    m.frame_rate = 100;
    for (int k = 0; k < 51; ++k) m.labels.push_back("M" + std::to_string(k));
    m.Resize(580, 51);
    for (int f = 0; f < 580; ++f)
      for (int k = 0; k < 51; ++k) {
        m.positions[m.Index(f, k)] = Eigen::Vector3d(std::sin(0.01 * f + k), 1 + 0.01 * k, std::cos(0.02 * f));
        m.states[m.Index(f, k)] = mocap::SampleState::kMeasured;
      }
    const std::string out =
        (std::filesystem::temp_directory_path(ec) / ("mocap_bench_" + std::to_string(::getpid()) + ".c3d")).string();
    if (ec || !mocap::WriteC3d(out, m).ok()) return "";
    stand_in.path = out;
    return out;
  }();
  return path;
}

int64_t FileSize(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0 ? static_cast<int64_t>(st.st_size) : -1;
}

void BM_ReadC3dVicon(benchmark::State& state) {
  const std::string& path = C3dPath();
  const int64_t size = path.empty() ? -1 : FileSize(path);
  if (size < 0) {
    state.SkipWithError(("absent, and no stand-in could be written: " + kVicon).c_str());
    return;
  }
  state.SetLabel(path == kVicon ? "ezc3d_Vicon.c3d" : "synthetic stand-in");
  for (auto _ : state) {
    mocap::C3dFile file;
    const mocap::Status s = mocap::ReadC3d(path, &file);
    if (!s.ok()) {
      state.SkipWithError(s.message().c_str());
      return;
    }
    benchmark::DoNotOptimize(file.markers.positions.data());
  }
  state.SetBytesProcessed(state.iterations() * size);
}
BENCHMARK(BM_ReadC3dVicon)->Unit(benchmark::kMillisecond)->UseRealTime();

// Baseline: open + read() of the whole file into a buffer allocated each time
// (ReadC3d allocates its buffer too), nothing parsed.
void BM_PlainReadVicon(benchmark::State& state) {
  const std::string& path = C3dPath();
  const int64_t size = path.empty() ? -1 : FileSize(path);
  if (size < 0) {
    state.SkipWithError(("absent, and no stand-in could be written: " + kVicon).c_str());
    return;
  }
  state.SetLabel(path == kVicon ? "ezc3d_Vicon.c3d" : "synthetic stand-in");
  for (auto _ : state) {
    std::vector<char> buffer(static_cast<size_t>(size));
    const int fd = ::open(path.c_str(), O_RDONLY);
    size_t done = 0;
    while (fd >= 0 && done < buffer.size()) {
      const ssize_t n = ::read(fd, buffer.data() + done, buffer.size() - done);
      if (n <= 0) break;
      done += static_cast<size_t>(n);
    }
    if (fd >= 0) ::close(fd);
    if (done != buffer.size()) {
      state.SkipWithError("short read");
      return;
    }
    benchmark::DoNotOptimize(buffer.data());
  }
  state.SetBytesProcessed(state.iterations() * size);
}
BENCHMARK(BM_PlainReadVicon)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
