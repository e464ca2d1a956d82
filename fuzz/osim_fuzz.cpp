// OpenSim files: the first byte picks the .osim model, the IK setup XML or a
// .mot/.sto table.
#include "data/mot.h"
#include "data/osim.h"
#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::string text(reinterpret_cast<const char*>(data + 1), size - 1);
  switch (data[0] % 3) {
    case 0: {
      mocap::OsimModel model;
      mocap::fuzz::CheckStatus(mocap::ParseOsimModel("fuzz.osim", text, &model));
      break;
    }
    case 1: {
      mocap::OsimIkSetup setup;
      mocap::fuzz::CheckStatus(mocap::ParseOsimIkSetup("fuzz.xml", text, &setup));
      break;
    }
    default: {
      mocap::MotTable table;
      mocap::fuzz::CheckStatus(mocap::ParseMot("fuzz.mot", text, &table));
    }
  }
  return 0;
}
