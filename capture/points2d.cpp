#include "capture/points2d.h"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string_view>

#include "data/io.h"

namespace mocap {
namespace {

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

void Split(std::string_view line, std::vector<std::string_view>* fields) {
  fields->clear();
  size_t begin = 0;
  while (true) {
    const size_t comma = line.find(',', begin);
    fields->push_back(
        Trim(line.substr(begin, comma == std::string_view::npos ? std::string_view::npos : comma - begin)));
    if (comma == std::string_view::npos) break;
    begin = comma + 1;
  }
}

bool ParseDouble(std::string_view s, double* v) {
  if (s.empty()) return false;
  if (s.front() == '+') s.remove_prefix(1);
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), *v);
  return ec == std::errc() && end == s.data() + s.size();
}

bool ParseInt(std::string_view s, int* v) {
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), *v);
  return !s.empty() && ec == std::errc() && end == s.data() + s.size();
}

bool BadLabel(std::string_view label) { return label.find_first_of(",\"\r\n") != std::string_view::npos; }

std::string Number(double v) {
  if (!std::isfinite(v)) return "nan";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6f", v);
  return buf;
}

}  // namespace

Status Points2dReader::Open(const std::string& path) {
  path_ = path;
  status_ = Status::Ok();
  columns_ = 0;
  line_no_ = 0;
  pending_ = false;
  kind_ = Points2d::Kind::kPoints;
  {
    // Same checks as every reader: a regular file that can be opened.
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec)) {
      if (!std::filesystem::exists(path, ec))
        return status_ = FileError(path, "", "cannot open: No such file or directory");
      return status_ = FileError(path, "", "not a regular file");
    }
  }
  owner_.reset(std::fopen(path.c_str(), "rb"));
  file_ = owner_.get();
  if (file_ == nullptr) return status_ = FileError(path, "", std::string("cannot open: ") + std::strerror(errno));
  std::vector<std::string_view> fields;
  std::string line;
  while (ReadLine(&line)) {
    if (line.empty()) continue;
    Split(line, &fields);
    if (fields[0] == "frame") {
      const bool base = fields.size() >= 4 && fields[1] == "label" && fields[2] == "x" && fields[3] == "y";
      if (base && fields.size() == 4) {
        columns_ = 4;
      } else if (base && fields.size() == 5 && fields[4] == "confidence") {
        columns_ = 5;
      } else if (base && fields.size() == 6 && fields[4] == "visible" && fields[5] == "visible_fraction") {
        columns_ = 6;
      } else {
        return status_ = FileError(path, "line " + std::to_string(line_no_),
                                   "unknown header (expected frame,label,x,y[,confidence] or "
                                   "frame,label,x,y,visible,visible_fraction)");
      }
      kind_ = columns_ == 6 ? Points2d::Kind::kTruth : Points2d::Kind::kPoints;
      return status_;
    }
    if (fields.size() != 4 && fields.size() != 5)
      return status_ = FileError(path, "line " + std::to_string(line_no_),
                                 "without a header a line must have 4 or 5 columns (frame,label,x,y[,confidence]), "
                                 "not " +
                                     std::to_string(fields.size()));
    columns_ = static_cast<int>(fields.size());
    if (!Parse(line, &pending_point_)) return status_;
    pending_ = true;
    return status_;
  }
  if (status_.ok()) status_ = FileError(path, "", "no header and no points");
  return status_;
}

bool Points2dReader::ReadLine(std::string* line) {
  line->clear();
  if (file_ == nullptr) return false;
  char* data = line_buffer_.release();
  const ssize_t n = ::getline(&data, &line_capacity_, file_);
  line_buffer_.reset(data);
  if (n < 0) {
    if (std::ferror(file_))
      status_ =
          FileError(path_, "line " + std::to_string(line_no_ + 1), std::string("read failed: ") + std::strerror(errno));
    return false;
  }
  ++line_no_;
  std::string_view text(data, static_cast<size_t>(n));
  if (!text.empty() && text.back() == '\n') text.remove_suffix(1);
  *line = std::string(Trim(text));
  return true;
}

bool Points2dReader::Next(Point2d* point) {
  if (!status_.ok()) return false;
  if (pending_) {
    pending_ = false;
    *point = std::move(pending_point_);
    return true;
  }
  while (ReadLine(&buffer_)) {
    if (buffer_.empty()) continue;
    return Parse(buffer_, point);
  }
  return false;
}

bool Points2dReader::Parse(const std::string& text, Point2d* out) {
  std::vector<std::string_view> fields;
  Split(text, &fields);
  const std::string place = "line " + std::to_string(line_no_);
  auto fail = [&](const std::string& why) {
    status_ = FileError(path_, place, why);
    return false;
  };
  if (static_cast<int>(fields.size()) != columns_)
    return fail(std::to_string(fields.size()) + " columns, expected " + std::to_string(columns_));
  Point2d p;
  if (!ParseInt(fields[0], &p.frame) || p.frame < 0)
    return fail("frame '" + std::string(fields[0]) + "' is not an integer >= 0");
  if (fields[1].find('"') != std::string_view::npos) return fail("quoted labels are not supported");
  p.label = std::string(fields[1]);
  if (!ParseDouble(fields[2], &p.x) || !ParseDouble(fields[3], &p.y)) return fail("x or y is not a number");
  if (std::isinf(p.x) || std::isinf(p.y)) return fail("x or y is infinite");
  const bool missing = std::isnan(p.x) || std::isnan(p.y);
  if (columns_ == 5) {
    if (!ParseDouble(fields[4], &p.confidence) || !(p.confidence >= 0 && p.confidence <= 1))
      return fail("confidence '" + std::string(fields[4]) + "' is not a number in [0, 1]");
  }
  if (columns_ == 6) {
    if (fields[4] != "0" && fields[4] != "1") return fail("visible '" + std::string(fields[4]) + "' is not 0 or 1");
    p.visible = fields[4] == "1";
    if (!ParseDouble(fields[5], &p.visible_fraction) || !(p.visible_fraction >= 0 && p.visible_fraction <= 1))
      return fail("visible_fraction '" + std::string(fields[5]) + "' is not a number in [0, 1]");
    if (missing && p.visible) return fail("a visible marker without a finite x, y");
  } else if (missing) {
    return fail("x or y is NaN");
  }
  *out = std::move(p);
  return true;
}

Status ReadPoints2dCsv(const std::string& path, Points2d* points) {
  Points2dReader reader;
  MOCAP_RETURN_IF_ERROR(reader.Open(path));
  Points2d out;
  out.kind = reader.kind();
  out.has_confidence = reader.has_confidence();
  Point2d p;
  while (reader.Next(&p)) out.points.push_back(std::move(p));
  MOCAP_RETURN_IF_ERROR(reader.status());
  *points = std::move(out);
  return Status::Ok();
}

Status WritePoints2dCsv(const std::string& path, const Points2d& points) {
  const bool truth = points.kind == Points2d::Kind::kTruth;
  std::string out = truth ? "frame,label,x,y,visible,visible_fraction\n"
                          : (points.has_confidence ? "frame,label,x,y,confidence\n" : "frame,label,x,y\n");
  for (size_t i = 0; i < points.points.size(); ++i) {
    const Point2d& p = points.points[i];
    const std::string place = "point " + std::to_string(i);
    if (p.frame < 0) return FileError(path, place, "negative frame");
    if (BadLabel(p.label)) return FileError(path, place, "label '" + p.label + "' has a comma, quote or line break");
    const bool finite = std::isfinite(p.x) && std::isfinite(p.y);
    if (!finite && !(truth && !p.visible && !std::isinf(p.x) && !std::isinf(p.y)))
      return FileError(path, place, "x or y is not finite");
    out += std::to_string(p.frame) + ',' + p.label + ',' + Number(p.x) + ',' + Number(p.y);
    if (truth) {
      if (!(p.visible_fraction >= 0 && p.visible_fraction <= 1))
        return FileError(path, place, "visible_fraction outside [0, 1]");
      out += std::string(p.visible ? ",1," : ",0,") + Number(p.visible_fraction);
    } else if (points.has_confidence) {
      if (!(p.confidence >= 0 && p.confidence <= 1)) return FileError(path, place, "confidence outside [0, 1]");
      out += ',' + Number(p.confidence);
    }
    out += '\n';
  }
  return WriteFileAtomic(path, out);
}

void AppendBlobs(int frame, const std::vector<Blob>& blobs, Points2d* points) {
  points->has_confidence = true;
  for (const Blob& b : blobs) {
    Point2d p;
    p.frame = frame;
    p.x = b.x;
    p.y = b.y;
    p.confidence = std::clamp(b.quality, 0.0, 1.0);
    points->points.push_back(std::move(p));
  }
}

}  // namespace mocap
