// 2D points per camera as CSV: the labelled 2D tracks of `mocap triangulate
// --points2d FILE.csv` (CONTRACT.md) and the studio's truth
// TAKE/truth/points2d/camNN.csv (playback/studio.h).
//
//   frame,label,x,y[,confidence]                      points2d (header optional)
//   frame,label,x,y,visible,visible_fraction          studio truth (header required)
//
// frame: integer >= 0. label: any text without a comma, quote or line break;
// empty = an anonymous blob. x, y: pixels, OpenCV convention (pixel centres at
// integers). confidence in [0, 1] (1 when the column is absent). visible 0|1,
// visible_fraction in [0, 1]; in the truth, x and y may be "nan" (marker behind
// the camera) and then visible must be 0; elsewhere they must be finite.
// Blank lines and a trailing CR are accepted. Any other bad line fails the
// whole read with "PATH: line N: CAUSE".
#pragma once

#include <string>
#include <vector>

#include "capture/blobs.h"
#include "data/status.h"

namespace mocap {

struct Point2d {
  int frame = 0;
  std::string label;
  double x = 0, y = 0;           // pixels
  double confidence = 1;         // [0, 1]
  bool visible = true;           // truth only
  double visible_fraction = 1;   // truth only
};

struct Points2d {
  enum class Kind { kPoints, kTruth };
  Kind kind = Kind::kPoints;
  bool has_confidence = false;  // kPoints: a fifth column was read / is written
  std::vector<Point2d> points;  // file order
};

// Reads either kind; the header (or, without one, the column count) says which.
Status ReadPoints2dCsv(const std::string& path, Points2d* points);
// Writes `points` in its kind's layout with a header line, atomically; numbers
// with 6 decimals. Refuses labels with a comma, quote or line break and
// non-finite numbers (NaN x, y only in an invisible truth row).
Status WritePoints2dCsv(const std::string& path, const Points2d& points);

// Appends one frame's blobs as anonymous points (label "", confidence = quality)
// and sets has_confidence: what `mocap track` keeps of the detection stage.
void AppendBlobs(int frame, const std::vector<Blob>& blobs, Points2d* points);

}  // namespace mocap
