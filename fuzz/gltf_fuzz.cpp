// glTF/GLB through tinygltf and our skin/animation extraction. The first byte
// picks the container so one corpus covers both.
#include "data/gltf.h"
#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const bool glb = size >= 4 && data[0] == 'g' && data[1] == 'l' && data[2] == 'T' && data[3] == 'F';
  const std::string path = mocap::fuzz::ScratchFile(data, size, glb ? ".glb" : ".gltf");
  mocap::Animation animation;
  mocap::fuzz::CheckStatus(mocap::ReadGltf(path, &animation));
  return 0;
}
