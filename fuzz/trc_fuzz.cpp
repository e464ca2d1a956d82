#include "data/trc.h"
#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  mocap::MarkerTrajectories markers;
  mocap::fuzz::CheckStatus(
      mocap::ParseTrc("fuzz.trc", std::string(reinterpret_cast<const char*>(data), size), &markers));
  return 0;
}
