#include "data/marker_set.h"

#include <cctype>
#include <cmath>
#include <set>

#include "data/skeleton.h"

namespace mocap {

std::string LabelKey(const std::string& label) {
  std::string s = label;
  const size_t colon = s.rfind(':');
  if (colon != std::string::npos) s = s.substr(colon + 1);
  // Trim blanks (C3D labels are blank-padded).
  const size_t b = s.find_first_not_of(" \t\r\n\0");
  const size_t e = s.find_last_not_of(" \t\r\n\0");
  s = b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

int MarkerSet::Find(const std::string& label) const {
  const std::string key = LabelKey(label);
  for (int i = 0; i < static_cast<int>(markers.size()); ++i) {
    if (LabelKey(markers[i].name) == key) return i;
  }
  for (int i = 0; i < static_cast<int>(markers.size()); ++i) {
    for (const std::string& alias : markers[i].aliases)
      if (LabelKey(alias) == key) return i;
  }
  return -1;
}

Status MarkerSet::Validate(const Skeleton& skeleton) const {
  std::set<std::string> keys;
  for (const MarkerDef& m : markers) {
    const std::string where = "marker '" + m.name + "'";
    if (m.name.empty()) return Status::Error("a marker has no name");
    if (!keys.insert(LabelKey(m.name)).second) return Status::Error(where + ": duplicate name");
    if (skeleton.FindJoint(m.segment) < 0)
      return Status::Error(where + ": segment '" + m.segment + "' is not a joint of the skeleton");
    if (!m.offset.allFinite()) return Status::Error(where + ": offset is not finite");
    if (!(m.weight > 0.0) || !std::isfinite(m.weight)) return Status::Error(where + ": weight must be positive");
    if (!(m.offset_sigma >= 0.0) || !std::isfinite(m.offset_sigma))
      return Status::Error(where + ": offset_sigma must be >= 0 (0: the calibration's default)");
  }
  return Status::Ok();
}

}  // namespace mocap
