// The JSON model files: skeleton, marker set (against the built-in skeleton)
// and AprilTag board; the first byte picks which.
#include "data/board.h"
#include "data/model_files.h"
#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  static const mocap::Skeleton* skeleton = [] {
    auto* s = new mocap::Skeleton;
    if (!mocap::LoadBuiltinSkeleton(s).ok()) std::abort();
    return s;
  }();
  const std::string text(reinterpret_cast<const char*>(data + 1), size - 1);
  switch (data[0] % 3) {
    case 0: {
      mocap::Skeleton out;
      mocap::fuzz::CheckStatus(mocap::ParseSkeletonJson("fuzz.json", text, &out));
      break;
    }
    case 1: {
      mocap::MarkerSet out;
      mocap::fuzz::CheckStatus(mocap::ParseMarkerSetJson("fuzz.json", text, *skeleton, &out));
      break;
    }
    default: {
      mocap::BoardLayout out;
      mocap::fuzz::CheckStatus(mocap::ParseBoardJson("fuzz.json", text, &out));
    }
  }
  return 0;
}
