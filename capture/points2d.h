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

#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "capture/blobs.h"
#include "data/status.h"

namespace mocap {

struct Point2d {
  int frame = 0;
  std::string label;
  double x = 0, y = 0;          // pixels
  double confidence = 1;        // [0, 1]
  bool visible = true;          // truth only
  double visible_fraction = 1;  // truth only
};

struct Points2d {
  enum class Kind { kPoints, kTruth };
  Kind kind = Kind::kPoints;
  bool has_confidence = false;  // kPoints: a fifth column was read / is written
  std::vector<Point2d> points;  // file order
};

// Reads either kind; the header (or, without one, the column count) says which.
Status ReadPoints2dCsv(const std::string& path, Points2d* points);

// The same reading one line at a time, for files too large to hold: memory
// stays at one line. Open reads up to the first point (the header, if any,
// sets kind() and has_confidence()); Next returns false at the end of the file
// or on a bad line (then status() names "PATH: line N: CAUSE").
class Points2dReader {
 public:
  Status Open(const std::string& path);
  bool Next(Point2d* point);
  const Status& status() const { return status_; }
  Points2d::Kind kind() const { return kind_; }
  bool has_confidence() const { return columns_ == 5; }
  int line() const { return line_no_; }  // of the last point read
  const std::string& path() const { return path_; }

 private:
  bool ReadLine(std::string* line);                     // the next line, trimmed; false at the end or on a read error
  bool Parse(const std::string& line, Point2d* point);  // one data line; false (status_ set) when bad
  std::string path_;
  std::FILE* file_ = nullptr;
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> owner_{nullptr, &std::fclose};
  Status status_ = Status::Ok();
  Points2d::Kind kind_ = Points2d::Kind::kPoints;
  int columns_ = 0;
  int line_no_ = 0;
  bool pending_ = false;  // the first data line, read by Open, is in pending_point_
  Point2d pending_point_;
  std::string buffer_;
  std::unique_ptr<char, void (*)(void*)> line_buffer_{nullptr, &std::free};  // getline's
  size_t line_capacity_ = 0;
};
// Writes `points` in its kind's layout with a header line, atomically; numbers
// with 6 decimals. Refuses labels with a comma, quote or line break and
// non-finite numbers (NaN x, y only in an invisible truth row).
Status WritePoints2dCsv(const std::string& path, const Points2d& points);

// Appends one frame's blobs as anonymous points (label "", confidence = quality)
// and sets has_confidence: what `mocap track` keeps of the detection stage.
void AppendBlobs(int frame, const std::vector<Blob>& blobs, Points2d* points);

}  // namespace mocap
