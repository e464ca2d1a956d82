// Parsing of the --units option (BVH has no unit field).
#pragma once

#include <string>

namespace mocap::app {

// "m", "cm", "mm", "in", "cmu" or a positive number of metres per unit; 0 = guess.
// Returns false for anything else.
bool ParseMetresPerUnit(const std::string& text, double* metres_per_unit);

constexpr const char* kUnitsHelp =
    "BVH units: m, cm, mm, in, cmu (0.056444 m) or metres per unit; default: guessed from the skeleton";

}  // namespace mocap::app
