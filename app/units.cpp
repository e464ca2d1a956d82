#include "app/units.h"

#include <charconv>
#include <cmath>

namespace mocap::app {

bool ParseMetresPerUnit(const std::string& text, double* metres_per_unit) {
  if (text.empty() || text == "auto") return *metres_per_unit = 0.0, true;
  if (text == "m") return *metres_per_unit = 1.0, true;
  if (text == "cm") return *metres_per_unit = 0.01, true;
  if (text == "mm") return *metres_per_unit = 0.001, true;
  if (text == "in") return *metres_per_unit = 0.0254, true;
  if (text == "cmu") return *metres_per_unit = 0.056444, true;
  double v = 0.0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || end != text.data() + text.size() || !std::isfinite(v) || v <= 0.0) return false;
  *metres_per_unit = v;
  return true;
}

}  // namespace mocap::app
