#include "data/bvh.h"
#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  mocap::BvhClip clip;
  mocap::fuzz::CheckStatus(mocap::ParseBvh("fuzz.bvh", std::string(reinterpret_cast<const char*>(data), size), &clip));
  return 0;
}
