// File I/O with the project's guarantees: reads are bounded, writes are atomic
// (written to a temporary name beside the target, then renamed), so an old
// result is never half-overwritten.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "data/status.h"

namespace mocap {

// Reads a whole file. Refuses files larger than max_bytes (default 2 GiB).
Status ReadFileBytes(const std::string& path, std::vector<uint8_t>* bytes,
                     uint64_t max_bytes = uint64_t{2} << 30);
Status ReadFileText(const std::string& path, std::string* text,
                    uint64_t max_bytes = uint64_t{2} << 30);

// Writes `bytes` to `path` through "path.tmp-<pid>-<n>" + fsync + rename.
// Creates no directories. On failure the target is untouched and the temporary removed.
Status WriteFileAtomic(const std::string& path, std::string_view bytes);

// Lower-case extension with the dot, of the last component ("walk.C3D" -> ".c3d").
std::string FileExtension(const std::string& path);

}  // namespace mocap
