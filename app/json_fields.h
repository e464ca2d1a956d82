// Fields of JSON that we wrote but a user may have edited (report.json, a
// subject file): a field that is absent or of another type reads as the
// fallback. nlohmann's value() throws on a wrong type, which would abort the
// command instead of naming the file.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace mocap::app {

inline std::string StringField(const nlohmann::json& o, const char* key, const std::string& fallback = "") {
  if (!o.is_object()) return fallback;
  const auto it = o.find(key);
  return it != o.end() && it->is_string() ? it->get<std::string>() : fallback;
}

inline double NumberField(const nlohmann::json& o, const char* key, double fallback) {
  if (!o.is_object()) return fallback;
  const auto it = o.find(key);
  return it != o.end() && it->is_number() ? it->get<double>() : fallback;
}

}  // namespace mocap::app
