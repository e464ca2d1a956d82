// The performance table behind `mocap bench`: every stage's throughput beside
// a baseline measured in the same run, and the end-to-end real-time factor of
// an 8-camera 120 fps take.
//
// The cases are the Google Benchmark functions of bench/*_bench.cpp (one
// source of truth: the same objects are linked into mocap_bench and into
// `mocap`). RunBenchTable runs, in this process, only the cases its selected
// rows name, with a reporter that keeps the results; nothing is printed.
//
// Throughput = items (or bytes) per iteration / wall-clock seconds per
// iteration: every case of the table uses real time (UseRealTime), because
// the rendering cases run on llvmpipe's own threads and the real-time factor
// is about the wall clock. The CPU-bound cases run on one core.
//
// Peak memory: each case's resident high-water mark over what was resident
// before it (see BenchRow).
//
// The heap: KeepFreedHeapMemory() is called first, so memory a case frees is
// reused by its next iteration instead of being returned to the kernel and
// faulted in again. On these VMs a first touch costs about 9 us per 4 KiB page,
// and glibc's default (large blocks mmapped and unmapped per call, the mmap
// threshold adapting to what was freed before) made a per-call allocator such
// as cv::SimpleBlobDetector 40x slower or not depending on which case ran
// before it. With the setting every case runs in its steady state.
//
// Real-time factor, from the "ours" figures of the rows (frames/s each):
//   seconds per take frame = 8 / detection + 1 / matching + 1 / labelling
//                          + 1 / gap fill and filter + 1 / solve + 1 / retarget
//   frames/s = 1 / that sum;   factor = frames/s / 120   (> 1: faster than real time)
// i.e. the stages one after another on one core; video decoding, calibration
// and rendering are not in it.
#pragma once

#include <string>
#include <vector>

#include "data/status.h"

namespace mocap {

struct BenchTableOptions {
  std::string filter;       // ECMAScript regex searched in each row id; empty = every row
  double min_time_s = 1.0;  // Google Benchmark's minimum measuring time per case, seconds; (0, 60]
  bool progress = false;    // one line per finished case on stderr
  bool IsValid(std::string* error) const;
};

// What a row compares: its stage beside a baseline. kind "floor": the least
// any implementation pays (a memory pass, plain FK, a bare read()), so a ratio
// below 1 is expected; kind "rival": another way to do the same job (OpenCV's
// routine, a plain Ceres solve), where a ratio above 1 means ours is faster.
struct BenchRowSpec {
  std::string id;         // e.g. "detection/simple-blob"; what --filter searches
  std::string stage;      // what ours measures, in words
  std::string unit;       // of both figures, e.g. "camera-frames/s"
  std::string ours_case;  // Google Benchmark name without "/real_time", e.g. "BM_BlobDetect"
  std::string baseline;   // the baseline in words
  std::string baseline_case;
  std::string kind;     // "floor" or "rival"
  std::string counter;  // "items_per_second" or "bytes_per_second"
  double scale = 1;     // figure = counter x scale (1e-6 for MB/s)
};

const std::vector<BenchRowSpec>& BenchRowSpecs();

struct BenchRow {
  BenchRowSpec spec;
  bool ok = false;
  std::string error;    // why it could not be measured (when !ok)
  std::string label;    // what the ours case said of itself (Google Benchmark's label), often ""
  double ours = 0;      // spec.unit
  double baseline = 0;  // spec.unit
  double ratio = 0;     // ours / baseline
  // Peak memory: the resident memory each case added at its peak over what the
  // process held before it (freed heap trimmed, the kernel's high-water mark
  // reset between cases), MB; -1 when the kernel allows no reset. A case that
  // reuses what an earlier case of the run set up once (an OpenGL context, a
  // loaded file) does not count that again.
  double ours_peak_mb = -1;
  double baseline_peak_mb = -1;
};

struct RealTimeFactor {
  static constexpr int kCameras = 8;
  static constexpr double kTakeFps = 120;
  bool ok = false;
  std::string missing;  // why not computed (a stage not selected or not measured)
  // The terms of the sum, milliseconds per take frame, in the formula's order.
  std::vector<std::pair<std::string, double>> per_frame_ms;
  double total_ms = 0;
  double frames_per_s = 0;
  double factor = 0;
};

struct BenchMachine {
  std::string cpu_model;              // /proc/cpuinfo "model name"
  int cores = 0;                      // std::thread::hardware_concurrency
  double load_before[3] = {0, 0, 0};  // getloadavg: 1, 5, 15 minutes
  double load_after[3] = {0, 0, 0};
};

struct BenchTable {
  double min_time_s = 0;
  double wall_s = 0;   // the whole run
  double rest_mb = 0;  // resident memory of the process before the first case, MB
  BenchMachine machine;
  std::vector<BenchRow> rows;  // the selected rows, in BenchRowSpecs order
  RealTimeFactor realtime;
  int rows_failed() const;
  std::string OneLine() const;
};

// Runs the selected rows' cases. Fails (one line) on invalid options or a
// filter that selects no row. Rows whose cases could not run (no OpenGL
// context, a shared data file absent) come back with ok = false and the reason;
// that is not a failure of this function.
Status RunBenchTable(const BenchTableOptions& options, BenchTable* table);

// mallopt: blocks up to 32 MiB from the heap (never mmapped per call), no trim
// below 512 MiB free. Process-wide; for benchmark processes only.
void KeepFreedHeapMemory();

// The real-time factor from measured rows (also used by RunBenchTable).
RealTimeFactor ComputeRealTimeFactor(const std::vector<BenchRow>& rows);

}  // namespace mocap
