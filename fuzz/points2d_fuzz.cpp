// 2D centroid / truth CSV files (capture/points2d.h).
#include "capture/points2d.h"
#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = mocap::fuzz::ScratchFile(data, size, ".csv");
  mocap::Points2d points;
  mocap::fuzz::CheckStatus(mocap::ReadPoints2dCsv(path, &points));
  return 0;
}
