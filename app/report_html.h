// report.html: the quality report of a `mocap run` output folder, one
// self-contained page (inline SVG charts and base64 PNG stills; no script, no
// external file), readable offline.
//
// Reads DIR/report.json and the files its entries name (track: markers_file;
// solve: output, subject_file, and markers_file when no track entry names
// one; retarget: output) and, for synthetic takes, TAKE/truth/{markers.c3d,
// motion.glb}. Sections:
//   gates       each stage's gate figures against its budget (the solve's from
//               its entry's `gates` list, as the solve library measured them;
//               the others from the entry where it records one, else the stage
//               code's default, named in the table)
//   cameras     per-camera reprojection RMS: calibration (board corners) and
//               track (marker blobs), px
//   coverage    per marker and frame, present / gap-filled / missing, from the
//               markers file; gap counts; track's measured fractions
//   residuals   solve residual per marker over time: |world_from_segment(FK of
//               the solved motion) * marker_in_segment - measured marker|, mm
//   angles      hip (sagittal, signed), knee and elbow (included-angle)
//               flexion in degrees from FK joint positions, against the truth
//               motion when the take has one
//   feet        retargeted foot heights above the floor (lowest foot joint, mm),
//               the retarget's contacts, and skate per frame (ankle drift from
//               the contact's first frame, mm, as retarget/retarget.h measures it)
//   stills      frames of the retargeted motion in the torus scene (playback/,
//               OSMesa), the same wrap and foot IK as `mocap play`, no jump
//   stages      every stage entry's scalar fields
// A piece whose inputs are absent (no calibrate entry because cameras.yaml came
// with the take, no truth, no GL) becomes a short "not available: why" section,
// not an error. Machine-checkable figures carry data-figure="NAME" attributes
// on their cell (value in the cell text, the unit in the row).
//
// Failure (a one-line Status, "PATH: PLACE: CAUSE"): invalid options, DIR or
// DIR/report.json absent, report.json not JSON or not {"stages": [...]}, the
// write failing. A named file that cannot be read turns its section into
// "not available: <the file's error>". The output is written atomically.
#pragma once

#include <string>

#include "data/status.h"

namespace mocap::app {

struct ReportHtmlOptions {
  std::string out_dir;   // the run's output folder (holds report.json)
  std::string out_file;  // empty: out_dir/report.html
  // The take folder; empty: the parent of the track entry's footage folder
  // (TAKE/videos) when that exists, else no truth.
  std::string take_dir;
  int stills = 3;                             // torus stills, 0..12
  int still_width = 320, still_height = 180;  // px, 16..1920 x 16..1080
  std::string still_camera = "follow";        // "follow" (third person), "orbit" (flies round the ring) or "pov"
  int max_heatmap_columns = 600;              // frames are binned down to this many columns (worst per bin)
  bool IsValid(std::string* error) const;
};

struct ReportHtmlSummary {
  std::string path;  // the report written
  int sections = 0;  // sections with content
  int sections_not_available = 0;
  int charts = 0;  // inline SVGs
  int stills = 0;  // PNGs embedded
  int gates_passed = 0, gates_failed = 0;
  bool truth = false;  // truth files were found and compared
  double seconds = 0;  // wall time of WriteReportHtml
  std::string OneLine() const;
};

Status WriteReportHtml(const ReportHtmlOptions& options, ReportHtmlSummary* summary);

}  // namespace mocap::app
