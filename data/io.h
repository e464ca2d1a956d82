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
Status ReadFileBytes(const std::string& path, std::vector<uint8_t>* bytes, uint64_t max_bytes = uint64_t{2} << 30);
Status ReadFileText(const std::string& path, std::string* text, uint64_t max_bytes = uint64_t{2} << 30);

// Writes `bytes` to `path` through "path.tmp-<pid>-<n>" + fsync + rename.
// Creates no directories. On failure the target is untouched and the temporary removed.
Status WriteFileAtomic(const std::string& path, std::string_view bytes);

// Removes what interrupted earlier runs left in `dir`: entries whose name
// carries ".tmp-<pid>" or "-tmp-<pid>" (the temporaries of WriteFileAtomic, the
// video writers and the studio) for a pid that is no longer running. Called
// before writing into a folder, so a run stopped by SIGINT or SIGKILL leaves
// its debris only until the next run (WriteFileAtomic sweeps its target's
// folder the first time it writes there). Errors are ignored.
void RemoveStaleTemporaries(const std::string& dir);

// Lower-case extension with the dot, of the last component ("walk.C3D" -> ".c3d").
std::string FileExtension(const std::string& path);

}  // namespace mocap
