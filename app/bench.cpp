// `mocap bench [--json] [--filter REGEX] [--min-time S] [--out FILE] [--list]`:
// the performance table of bench/bench_table.h, each stage's figure beside a
// baseline measured in the same run, and the real-time factor of an 8-camera
// 120 fps take. Text table (Markdown) on stdout, or JSON with --json; --out
// writes the JSON to a file atomically. Exit 1 when a selected row could not
// be measured (the table says why), 2 on bad options.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "app/commands.h"
#include "data/io.h"

#ifdef MOCAP_HAVE_BENCH
#include "bench/bench_table.h"
#endif

namespace mocap::app {

#ifdef MOCAP_HAVE_BENCH
namespace {

// Figures >= 100 to the unit, smaller ones to 3 significant digits.
std::string Figure(double v) {
  char buffer[64];
  if (std::fabs(v) >= 100)
    std::snprintf(buffer, sizeof buffer, "%.0f", v);
  else
    std::snprintf(buffer, sizeof buffer, "%.3g", v);
  return buffer;
}

std::string Peak(double mb) { return mb < 0 ? "?" : Figure(mb); }

std::string Load(const double l[3]) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.2f %.2f %.2f", l[0], l[1], l[2]);
  return buffer;
}

std::string TextTable(const BenchTable& t) {
  std::string s;
  s += "mocap bench: " + t.machine.cpu_model + ", " + std::to_string(t.machine.cores) + " cores; load average " +
       Load(t.machine.load_before) + " before, " + Load(t.machine.load_after) + " after; min time " +
       Figure(t.min_time_s) + " s per case, wall-clock time; " + Figure(t.wall_s) + " s in all\n\n";
  s += "| row | stage | ours | baseline | baseline figure | unit | ours / baseline | peak MB ours / baseline |\n";
  s += "|---|---|---|---|---|---|---|---|\n";
  for (const BenchRow& r : t.rows) {
    const BenchRowSpec& p = r.spec;
    const std::string stage = r.label.empty() ? p.stage : p.stage + " [" + r.label + "]";
    if (r.ok)
      s += "| " + p.id + " | " + stage + " | " + Figure(r.ours) + " | " + p.baseline + " (" + p.kind + ") | " +
           Figure(r.baseline) + " | " + p.unit + " | " + Figure(r.ratio) + " | " + Peak(r.ours_peak_mb) + " / " +
           Peak(r.baseline_peak_mb) + " |\n";
    else
      s += "| " + p.id + " | " + stage + " | not measured: " + r.error + " | " + p.baseline + " (" + p.kind +
           ") | - | " + p.unit + " | - | - |\n";
  }
  s += "\n(floor: the least any implementation pays, a ratio below 1 is expected; rival: another way to do the "
       "same job, above 1 = ours is faster; peak MB: resident memory the case added at its peak over the " +
       Figure(t.rest_mb) + " MB the process held at rest)\n\n";
  const RealTimeFactor& rt = t.realtime;
  s += "Real-time factor, " + std::to_string(RealTimeFactor::kCameras) + " cameras at " +
       Figure(RealTimeFactor::kTakeFps) + " fps, the stages one after another on one core (no video decoding):\n";
  if (!rt.ok) return s + "  not computed: " + rt.missing + "\n";
  s += " ";
  for (size_t i = 0; i < rt.per_frame_ms.size(); ++i)
    s += std::string(i ? " +" : "") + " " + rt.per_frame_ms[i].first + " " + Figure(rt.per_frame_ms[i].second) + " ms";
  s += "\n  = " + Figure(rt.total_ms) + " ms per take frame -> " + Figure(rt.frames_per_s) + " frames/s -> factor " +
       Figure(rt.factor) + " (> 1: faster than real time)\n";
  return s;
}

nlohmann::ordered_json Json(const BenchTable& t) {
  using Json = nlohmann::ordered_json;
  Json j;
  j["min_time_s"] = t.min_time_s;
  j["timing"] = "wall-clock time per iteration (Google Benchmark UseRealTime)";
  j["wall_s"] = t.wall_s;
  j["rest_mb"] = t.rest_mb;
  j["peak_memory"] =
      "ours_peak_mb / baseline_peak_mb: resident memory each case added at its peak over what the "
      "process held before it (malloc_trim, then /proc/self/clear_refs 5 between cases)";
  j["machine"] = {{"cpu_model", t.machine.cpu_model},
                  {"cores", t.machine.cores},
                  {"load_before", {t.machine.load_before[0], t.machine.load_before[1], t.machine.load_before[2]}},
                  {"load_after", {t.machine.load_after[0], t.machine.load_after[1], t.machine.load_after[2]}}};
  j["rows"] = Json::array();
  for (const BenchRow& r : t.rows) {
    Json row = {{"id", r.spec.id},
                {"stage", r.spec.stage},
                {"unit", r.spec.unit},
                {"ours_case", r.spec.ours_case},
                {"baseline_name", r.spec.baseline},
                {"baseline_case", r.spec.baseline_case},
                {"kind", r.spec.kind},
                {"label", r.label},
                {"ok", r.ok}};
    if (r.ok) {
      row["ours"] = r.ours;
      row["baseline"] = r.baseline;
      row["ratio"] = r.ratio;
      row["ours_peak_mb"] = r.ours_peak_mb >= 0 ? Json(r.ours_peak_mb) : Json(nullptr);
      row["baseline_peak_mb"] = r.baseline_peak_mb >= 0 ? Json(r.baseline_peak_mb) : Json(nullptr);
    } else {
      row["ours"] = row["baseline"] = row["ratio"] = nullptr;
      row["error"] = r.error;
    }
    j["rows"].push_back(row);
  }
  const RealTimeFactor& rt = t.realtime;
  Json realtime = {{"cameras", RealTimeFactor::kCameras}, {"take_fps", RealTimeFactor::kTakeFps}, {"ok", rt.ok}};
  realtime["formula"] =
      "ms per take frame = 1000 * (8 / detection + 1 / matching + 1 / labelling + 1 / gap fill + 1 / solve + "
      "1 / retarget), each the row's ours in frames/s; frames_per_s = 1000 / ms; factor = frames_per_s / 120";
  if (rt.ok) {
    Json terms = Json::object();
    for (const auto& [name, ms] : rt.per_frame_ms) terms[name] = ms;
    realtime["per_frame_ms"] = terms;
    realtime["total_ms"] = rt.total_ms;
    realtime["frames_per_s"] = rt.frames_per_s;
    realtime["factor"] = rt.factor;
  } else {
    realtime["missing"] = rt.missing;
  }
  j["realtime"] = realtime;
  return j;
}

}  // namespace
#endif

void RegisterBench(CLI::App& app, int* exit_code) {
  CLI::App* cmd =
      app.add_subcommand("bench", "The performance table: every stage beside its baseline, measured in the same run");
  auto json = std::make_shared<bool>(false);
  auto list = std::make_shared<bool>(false);
  auto filter = std::make_shared<std::string>();
  auto min_time = std::make_shared<double>(1.0);
  auto out = std::make_shared<std::string>();
  cmd->add_flag("--json", *json, "Print the table as JSON instead of text");
  cmd->add_option("--filter", *filter, "Only the rows whose id matches this regular expression (see --list)");
  cmd->add_option("--min-time", *min_time, "Minimum measuring time per case, seconds (default 1)");
  cmd->add_option("--out", *out, "Also write the JSON to this file (atomically)");
  cmd->add_flag("--list", *list, "List the row ids and exit");
  cmd->callback([=]() {
#ifdef MOCAP_HAVE_BENCH
    if (*list) {
      for (const BenchRowSpec& r : BenchRowSpecs())
        std::printf("%s: %s vs %s\n", r.id.c_str(), r.stage.c_str(), r.baseline.c_str());
      *exit_code = 0;
      return;
    }
    BenchTableOptions options;
    options.filter = *filter;
    options.min_time_s = *min_time;
    options.progress = isatty(STDERR_FILENO) != 0;
    std::string error;
    if (!options.IsValid(&error)) {
      *exit_code = ReportError(error);
      return;
    }
    if (!out->empty()) {
      std::error_code ec;
      const std::filesystem::path parent = std::filesystem::absolute(*out, ec).parent_path();
      if (ec || !std::filesystem::is_directory(parent, ec)) {
        *exit_code = ReportError(*out + ": --out: the folder does not exist");
        return;
      }
    }
    BenchTable table;
    Status st = RunBenchTable(options, &table);
    if (st.ok() && !out->empty()) st = WriteFileAtomic(*out, Json(table).dump(2) + "\n");
    if (!st.ok()) {
      *exit_code = ReportError(st.message());
      return;
    }
    const std::string text = *json ? Json(table).dump(2) + "\n" : TextTable(table);
    std::fwrite(text.data(), 1, text.size(), stdout);
    std::fflush(stdout);
    if (table.rows_failed() > 0) {
      for (const BenchRow& r : table.rows)
        if (!r.ok) {
          std::fprintf(stderr, "mocap: bench: %d of %zu rows not measured (first: %s: %s)\n", table.rows_failed(),
                       table.rows.size(), r.spec.id.c_str(), r.error.c_str());
          break;
        }
      *exit_code = 1;
      return;
    }
    *exit_code = 0;
#else
    (void)json, (void)list;
    *exit_code = ReportError("bench: this build has no Google Benchmark (install libbenchmark-dev, rebuild)");
#endif
  });
}

}  // namespace mocap::app
