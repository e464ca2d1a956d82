// C3D read speed on the largest shared file (ezc3d_Vicon.c3d, 2.2 MB: 51
// points x 580 frames plus 38 analog channels at 2 kHz, which are skipped),
// beside a plain read() of the same file: the cost of parsing over I/O.
// Both report bytes/s of the file. Needs MOCAP_SHARED_DATA (the path of
// ../shared/data/real); skips with an error when the file is absent.
#include <benchmark/benchmark.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <string>
#include <vector>

#include "data/c3d.h"

#ifndef MOCAP_SHARED_DATA
#define MOCAP_SHARED_DATA "../shared/data/real"
#endif

namespace {

const std::string kVicon = std::string(MOCAP_SHARED_DATA) + "/c3d/ezc3d_Vicon.c3d";

int64_t FileSize(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0 ? static_cast<int64_t>(st.st_size) : -1;
}

void BM_ReadC3dVicon(benchmark::State& state) {
  const int64_t size = FileSize(kVicon);
  if (size < 0) {
    state.SkipWithError(("absent: " + kVicon).c_str());
    return;
  }
  for (auto _ : state) {
    mocap::C3dFile file;
    const mocap::Status s = mocap::ReadC3d(kVicon, &file);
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
  const int64_t size = FileSize(kVicon);
  if (size < 0) {
    state.SkipWithError(("absent: " + kVicon).c_str());
    return;
  }
  for (auto _ : state) {
    std::vector<char> buffer(static_cast<size_t>(size));
    const int fd = ::open(kVicon.c_str(), O_RDONLY);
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
