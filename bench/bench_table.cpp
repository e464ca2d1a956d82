#include "bench/bench_table.h"

#include <benchmark/benchmark.h>
#include <malloc.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <thread>

namespace mocap {

namespace {

// Google Benchmark's instance name without the "/real_time" (and other run
// flag) parts: "BM_RetargetWalk/foot_ik:1".
std::string CaseKey(const benchmark::BenchmarkReporter::Run& run) {
  return run.run_name.args.empty() ? run.run_name.function_name : run.run_name.function_name + "/" + run.run_name.args;
}

// A field of /proc/self/status in KiB ("VmRSS", "VmHWM"); -1 when unreadable.
double StatusKb(const std::string& field) {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(field + ":", 0) == 0) return std::atof(line.c_str() + field.size() + 1);
  return -1;
}

// Starts a new peak-memory window: the freed heap goes back to the kernel
// (malloc_trim), the kernel's high-water mark is reset to what is resident
// now (clear_refs 5). Returns the resident KiB the window starts from, -1 when
// the kernel does not allow the reset.
double StartPeakWindow() {
  malloc_trim(0);
  std::ofstream clear("/proc/self/clear_refs");
  clear << "5";
  clear.close();
  if (!clear) return -1;
  return StatusKb("VmRSS");
}

class KeepRuns : public benchmark::BenchmarkReporter {
 public:
  KeepRuns(bool progress, int expected) : progress_(progress), expected_(expected) { window_kb_ = StartPeakWindow(); }
  bool ReportContext(const Context&) override { return true; }
  // Called after each case: its peak over the window, then a new window for the next case.
  void ReportRuns(const std::vector<Run>& runs) override {
    const double peak_kb = StatusKb("VmHWM");
    for (const Run& run : runs) {
      if (run.run_type != Run::RT_Iteration) continue;
      runs_[CaseKey(run)] = run;
      peak_mb_[CaseKey(run)] = window_kb_ >= 0 && peak_kb >= 0 ? (peak_kb - window_kb_) / 1024 : -1;
      ++done_;
      if (progress_)
        std::fprintf(stderr, "bench: %d/%d %s%s\n", done_, expected_, CaseKey(run).c_str(),
                     run.error_occurred ? " (failed)" : "");
    }
    window_kb_ = StartPeakWindow();
  }
  const std::map<std::string, Run>& runs() const { return runs_; }
  // Resident memory a case added at its peak over what was resident before it, MB (-1: unknown).
  double peak_mb(const std::string& key) const {
    const auto it = peak_mb_.find(key);
    return it == peak_mb_.end() ? -1 : it->second;
  }

 private:
  bool progress_;
  int expected_;
  int done_ = 0;
  double window_kb_ = -1;
  std::map<std::string, Run> runs_;
  std::map<std::string, double> peak_mb_;
};

// The figure of one case, or false with the reason.
bool Figure(const std::map<std::string, benchmark::BenchmarkReporter::Run>& runs, const std::string& key,
            const BenchRowSpec& spec, double* figure, std::string* error) {
  const auto it = runs.find(key);
  if (it == runs.end()) {
    *error = key + ": did not run (not registered in this build)";
    return false;
  }
  if (it->second.error_occurred) {
    *error = key + ": " + it->second.error_message;
    return false;
  }
  const auto counter = it->second.counters.find(spec.counter);
  if (counter == it->second.counters.end() || !(counter->second.value > 0) || !std::isfinite(counter->second.value)) {
    *error = key + ": no " + spec.counter;
    return false;
  }
  *figure = counter->second.value * spec.scale;
  return true;
}

std::string CpuModel() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("model name", 0) == 0) {
      const size_t colon = line.find(':');
      if (colon != std::string::npos) return line.substr(line.find_first_not_of(" \t", colon + 1));
    }
  return "unknown";
}

void Load(double out[3]) {
  if (getloadavg(out, 3) != 3) out[0] = out[1] = out[2] = -1;
}

// A name fits an ERE alternative as it is: the names here use only [A-Za-z0-9_/:].
std::string CaseRegex(const std::set<std::string>& keys) {
  std::string spec = "^(";
  for (const std::string& k : keys) spec += (spec.size() > 2 ? "|" : "") + k;
  return spec + ")(/|$)";
}

}  // namespace

void KeepFreedHeapMemory() {
  mallopt(M_MMAP_THRESHOLD, 32 << 20);  // glibc's largest allowed value on 64-bit
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
}

bool BenchTableOptions::IsValid(std::string* error) const {
  if (!(min_time_s > 0) || !(min_time_s <= 60)) {
    *error = "--min-time: " + std::to_string(min_time_s) + " s is outside (0, 60]";
    return false;
  }
  try {
    const std::regex compiled(filter);
    (void)compiled;
  } catch (const std::regex_error& e) {
    *error = "--filter: '" + filter + "' is not a regular expression (" + e.what() + ")";
    return false;
  }
  return true;
}

// The rows. To add one: a case in bench/<stage>_bench.cpp with UseRealTime()
// and SetItemsProcessed/SetBytesProcessed, its baseline beside it, a line
// here, its expected id in tests/app/bench_test.cpp and its row in
// docs/performance.md.
const std::vector<BenchRowSpec>& BenchRowSpecs() {
  static const std::vector<BenchRowSpec> rows = {
      {"detection/threshold-floor", "blob detection, 1280x1024, 40 markers, 1 core", "camera-frames/s", "BM_BlobDetect",
       "threshold count (SSE2 memory pass)", "BM_BlobThresholdFloorSse2", "floor", "items_per_second", 1},
      {"detection/simple-blob", "blob detection, 1280x1024, 40 markers, 1 core", "camera-frames/s", "BM_BlobDetect",
       "cv::SimpleBlobDetector, one threshold", "BM_BlobOpenCVSimpleBlobDetector/1", "rival", "items_per_second", 1},
      {"matching/cv-triangulate", "matching + triangulation, 8 cameras, 41 markers + ghosts, 1 core", "frames/s",
       "BM_Matching8x41", "per-pair cv::triangulatePoints, known correspondences",
       "BM_MatchingBaselineCvTriangulatePairs", "rival", "items_per_second", 1},
      {"labelling/nearest-neighbour", "labelling, 41 markers + 4 ghosts, 600 frames, 1 core", "frames/s",
       "BM_LabelPointClouds", "nearest-neighbour association, seeded", "BM_NearestNeighbourBaseline", "floor",
       "items_per_second", 1},
      {"label/nearest-neighbour", "labelling an unlabelled export, real cmu_85_02, 41 markers, 1 core", "frames/s",
       "BM_LabelTracklets", "nearest-neighbour association over the export, seeded",
       "BM_LabelTrackletsNearestNeighbourFloor", "floor", "items_per_second", 1},
      {"gapfill/spline", "gap fill (trial-chosen) + Butterworth, 41 markers, 1 core", "frames/s", "BM_GapFillAndFilter",
       "spline-only fill + Butterworth", "BM_GapFillSplineBaseline", "floor", "items_per_second", 1},
      {"solve/plain-ceres", "solve with smoother, 300-frame walk, 1 core", "frames/s", "BM_SolveMotion",
       "plain per-frame Ceres AutoDiff", "BM_PlainAutoDiffPerFrame", "rival", "items_per_second", 1},
      {"solve/ceres-same-costs", "solve with smoother, 300-frame walk, 1 core", "frames/s", "BM_SolveMotion",
       "Ceres on the same costs and smoother", "BM_SolveMotionCeres", "rival", "items_per_second", 1},
      {"solve-real/plain-autodiff", "calibration + solve, cmu_85_02 (810 frames, real), 1 core", "frames/s",
       "BM_RealTakeCalibrateAndSolve", "plain per-frame Ceres AutoDiff, same take", "BM_RealTakePlainAutoDiff", "rival",
       "items_per_second", 1},
      {"retarget/plain-fk", "retarget walk onto 'tall', foot IK, 1 core", "frames/s", "BM_RetargetWalk/foot_ik:1",
       "plain FK of the source", "BM_ForwardKinematicsBaseline", "floor", "items_per_second", 1},
      {"render/clear-readback", "render body + 40 markers, 1280x1024 grey (llvmpipe)", "frames/s",
       "BM_RenderBodyAndMarkers/w:1280/h:1024/mode:0", "clear + grey read-back",
       "BM_RenderClearReadbackFloor/w:1280/h:1024/mode:0", "floor", "items_per_second", 1},
      {"playback/clear-readback", "torus scene with character, follow camera, 1280x720 RGBA (llvmpipe)", "frames/s",
       "BM_TorusFrame/1280/720/2", "clear + RGBA read-back", "BM_TorusClearReadBackFloor/1280/720", "floor",
       "items_per_second", 1},
      {"c3d/plain-read", "C3D read (ezc3d_Vicon.c3d, 2.2 MB)", "MB/s", "BM_ReadC3dVicon", "plain read() of the file",
       "BM_PlainReadVicon", "floor", "bytes_per_second", 1e-6},
  };
  return rows;
}

int BenchTable::rows_failed() const {
  int n = 0;
  for (const BenchRow& r : rows) n += !r.ok;
  return n;
}

std::string BenchTable::OneLine() const {
  std::ostringstream s;
  s << rows.size() << " rows (" << rows_failed() << " not measured) in " << std::lround(wall_s) << " s; ";
  if (realtime.ok)
    s << "real-time factor " << realtime.factor << " (8 cameras, 120 fps)";
  else
    s << "no real-time factor: " << realtime.missing;
  return s.str();
}

RealTimeFactor ComputeRealTimeFactor(const std::vector<BenchRow>& rows) {
  struct Term {
    const char* name;
    const char* ours_case;
    double count;
  };
  const Term terms[] = {{"detection x 8 cameras", "BM_BlobDetect", RealTimeFactor::kCameras},
                        {"matching + triangulation", "BM_Matching8x41", 1},
                        {"labelling", "BM_LabelPointClouds", 1},
                        {"gap fill + filter", "BM_GapFillAndFilter", 1},
                        {"solve", "BM_SolveMotion", 1},
                        {"retarget", "BM_RetargetWalk/foot_ik:1", 1}};
  RealTimeFactor rt;
  for (const Term& t : terms) {
    const BenchRow* found = nullptr;
    for (const BenchRow& r : rows)
      if (r.ok && r.spec.ours_case == t.ours_case) found = &r;
    if (found == nullptr) {
      rt.missing = std::string(t.name) + " not measured in this run";
      rt.per_frame_ms.clear();
      return rt;
    }
    rt.per_frame_ms.emplace_back(t.name, 1e3 * t.count / found->ours);
    rt.total_ms += rt.per_frame_ms.back().second;
  }
  rt.ok = true;
  rt.frames_per_s = 1e3 / rt.total_ms;
  rt.factor = rt.frames_per_s / RealTimeFactor::kTakeFps;
  return rt;
}

Status RunBenchTable(const BenchTableOptions& options, BenchTable* table) {
  std::string error;
  if (!options.IsValid(&error)) return Status::Error(error);
  *table = BenchTable();
  table->min_time_s = options.min_time_s;
  const std::regex filter(options.filter);
  std::set<std::string> keys;
  for (const BenchRowSpec& spec : BenchRowSpecs()) {
    if (!options.filter.empty() && !std::regex_search(spec.id, filter)) continue;
    BenchRow row;
    row.spec = spec;
    table->rows.push_back(row);
    keys.insert(spec.ours_case);
    keys.insert(spec.baseline_case);
  }
  if (table->rows.empty()) return Status::Error("--filter: '" + options.filter + "' selects no row");

  table->machine.cpu_model = CpuModel();
  table->machine.cores = static_cast<int>(std::thread::hardware_concurrency());
  Load(table->machine.load_before);
  KeepFreedHeapMemory();
  table->rest_mb = StatusKb("VmRSS") / 1024;
  const auto start = std::chrono::steady_clock::now();

  // Google Benchmark keeps its settings in global flags: set them each run.
  std::string min_time = "--benchmark_min_time=" + std::to_string(options.min_time_s);
  std::string program = "mocap bench";
  char* argv[] = {program.data(), min_time.data(), nullptr};
  int argc = 2;
  benchmark::Initialize(&argc, argv);
  KeepRuns reporter(options.progress, static_cast<int>(keys.size()));
  benchmark::RunSpecifiedBenchmarks(&reporter, CaseRegex(keys));

  table->wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  Load(table->machine.load_after);
  for (BenchRow& row : table->rows) {
    std::string why;
    if (!Figure(reporter.runs(), row.spec.ours_case, row.spec, &row.ours, &why) ||
        !Figure(reporter.runs(), row.spec.baseline_case, row.spec, &row.baseline, &why)) {
      row.error = why;
      row.ours = row.baseline = 0;
      continue;
    }
    row.label = reporter.runs().at(row.spec.ours_case).report_label;
    row.ours_peak_mb = reporter.peak_mb(row.spec.ours_case);
    row.baseline_peak_mb = reporter.peak_mb(row.spec.baseline_case);
    row.ok = true;
    row.ratio = row.ours / row.baseline;
  }
  table->realtime = ComputeRealTimeFactor(table->rows);
  return Status::Ok();
}

}  // namespace mocap
