#include "app/report.h"

#include <filesystem>

#include "app/json_fields.h"
#include "data/io.h"

namespace mocap::app {

Status UpdateReportStage(const std::string& path, const nlohmann::json& entry) {
  const std::string stage = StringField(entry, "stage");
  nlohmann::json report = {{"stages", nlohmann::json::array()}};
  std::error_code ec;
  if (std::filesystem::exists(path, ec)) {
    std::string text;
    MOCAP_RETURN_IF_ERROR(ReadFileText(path, &text, uint64_t{256} << 20));
    report = nlohmann::json::parse(text, nullptr, false);
    if (!report.is_object() || (report.contains("stages") && !report["stages"].is_array()))
      return FileError(path, "", "not a mocap report ({\"stages\": [...]}); move it away to write a new one");
    if (!report.contains("stages")) report["stages"] = nlohmann::json::array();
  }
  nlohmann::json stages = nlohmann::json::array();
  for (const nlohmann::json& s : report["stages"])
    if (StringField(s, "stage") != stage) stages.push_back(s);
  stages.push_back(entry);
  report["stages"] = stages;
  return WriteFileAtomic(path, report.dump(2) + "\n");
}

}  // namespace mocap::app
