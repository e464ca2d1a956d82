// C3D: header, parameter section and point data, any processor type.
#include "data/c3d.h"
#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  mocap::C3dFile file;
  mocap::fuzz::CheckStatus(mocap::ParseC3d("fuzz.c3d", data, size, &file));
  return 0;
}
