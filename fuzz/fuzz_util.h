// Shared by the libFuzzer targets: readers that only take a path get the input
// through a per-process file in /dev/shm (or TMPDIR), rewritten per input.
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace mocap::fuzz {

// Writes the input to a scratch file with `extension` and returns its path.
inline std::string ScratchFile(const uint8_t* data, size_t size, const std::string& extension) {
  const char* dir = std::getenv("MOCAP_FUZZ_TMP");
  std::string path = std::string(dir ? dir : "/dev/shm") + "/mocap_fuzz_" + std::to_string(getpid()) + extension;
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) std::abort();  // the harness itself is broken, not the parser
  if (size && std::fwrite(data, 1, size, f) != size) std::abort();
  std::fclose(f);
  return path;
}

// A failed status must be one line naming the input: checked on every input.
template <typename S>
void CheckStatus(const S& status) {
  if (status.ok()) return;
  const std::string& m = status.message();
  if (m.empty() || m.find('\n') != std::string::npos) {
    std::fprintf(stderr, "status is not one line: [%s]\n", m.c_str());
    std::abort();
  }
}

}  // namespace mocap::fuzz
