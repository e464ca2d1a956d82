// Camera files: the first byte picks the format (our OpenCV YAML, Pose2Sim
// TOML, Qualisys .qca.txt XML), the rest is the text.
#include "data/camera_files.h"
#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  static const char* const kNames[] = {"fuzz.yaml", "fuzz.toml", "fuzz.qca.txt"};
  const char* name = kNames[data[0] % 3];
  mocap::CameraRig rig;
  mocap::fuzz::CheckStatus(
      mocap::ParseCameraRig(name, std::string(reinterpret_cast<const char*>(data + 1), size - 1), &rig));
  return 0;
}
