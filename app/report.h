// report.json: one file per take (or output folder), {"stages": [ {...}, ... ]},
// one entry per stage with at least "stage" (its name) and "status". Every
// stage that writes a report goes through here, so the file has one shape.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "data/status.h"

namespace mocap::app {

// Adds `entry` (which must carry "stage") to the report at `path`, replacing an
// earlier entry of the same stage and keeping the others; creates the file
// when absent. An existing file that is not such a report is refused, never
// overwritten. Written atomically.
Status UpdateReportStage(const std::string& path, const nlohmann::json& entry);

}  // namespace mocap::app
