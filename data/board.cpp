#include "data/board.h"

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>

#include "data/io.h"

namespace mocap {

namespace {

using nlohmann::json;

// The classic square families, whose black border square is the outermost
// dark ring (reversed_border false). Numbers from apriltag 3.3's tagXXhYY.c.
constexpr TagFamilyInfo kFamilies[] = {
    {"tag36h11", 587, 8, 10},
    {"tag25h9", 35, 7, 9},
    {"tag16h5", 30, 6, 8},
};

constexpr int kMaxTags = 1000;

std::string Num(double v) {
  json j = v;
  return j.dump();
}

}  // namespace

const TagFamilyInfo* FindTagFamily(const std::string& name) {
  for (const TagFamilyInfo& f : kFamilies)
    if (name == f.name) return &f;
  return nullptr;
}

double BoardLayout::cell_size() const {
  const TagFamilyInfo* f = FindTagFamily(family);
  return f ? tag_size / f->width_at_border : 0.0;
}

int BoardLayout::IndexOf(int id) const {
  if (ids.empty()) {
    const int index = id - first_id;
    return index >= 0 && index < num_tags() ? index : -1;
  }
  for (int i = 0; i < static_cast<int>(ids.size()); ++i)
    if (ids[i] == id) return i;
  return -1;
}

Status BoardLayout::Validate() const {
  const TagFamilyInfo* f = FindTagFamily(family);
  if (!f) return Status::Error("family: unsupported tag family '" + family + "' (tag36h11, tag25h9, tag16h5)");
  if (!std::isfinite(tag_size) || !(tag_size > 0))
    return Status::Error("tag_size_m: must be a positive number of metres, got " + Num(tag_size));
  if (cols < 1 || rows < 1) return Status::Error("cols, rows: must be at least 1");
  if (cols > kMaxTags || rows > kMaxTags || cols * rows > kMaxTags)
    return Status::Error("cols, rows: at most " + std::to_string(kMaxTags) + " tags on a board");
  const double cell = cell_size();
  // A relative slack so that a layout written in round millimetres passes.
  const double slack = 1e-9 * tag_size;
  if (!std::isfinite(spacing) || spacing < 2 * cell - slack)
    return Status::Error("spacing_m: must be at least 2 bit cells (" + Num(2 * cell) +
                         " m) so each tag keeps its white quiet ring, got " + Num(spacing));
  if (!std::isfinite(margin) || margin < cell - slack)
    return Status::Error("margin_m: must be at least 1 bit cell (" + Num(cell) + " m), got " + Num(margin));
  if (!std::isfinite(width() + 2 * margin) || !std::isfinite(height() + 2 * margin))
    return Status::Error("the board's extent is not finite");
  if (!ids.empty() && static_cast<int>(ids.size()) != num_tags())
    return Status::Error("ids: " + std::to_string(ids.size()) + " ids for a " + std::to_string(cols) + " x " +
                         std::to_string(rows) + " grid (" + std::to_string(num_tags()) + " tags)");
  std::set<int> seen;
  for (int i = 0; i < num_tags(); ++i) {
    // first_id + index in 64 bits: a huge first_id must not overflow.
    const long long id = ids.empty() ? static_cast<long long>(first_id) + i : ids[i];
    if (id < 0 || id >= f->num_codes)
      return Status::Error((ids.empty() ? std::string("first_id") : "ids[" + std::to_string(i) + "]") + ": id " +
                           std::to_string(id) + " is outside " + family + "'s 0.." + std::to_string(f->num_codes - 1));
    if (!seen.insert(static_cast<int>(id)).second)
      return Status::Error("ids[" + std::to_string(i) + "]: duplicate id " + std::to_string(id));
  }
  return Status::Ok();
}

std::array<Eigen::Vector3d, 4> BoardLayout::TagCorners(int index) const {
  const double x0 = (index % cols) * pitch(), z0 = (index / cols) * pitch(), s = tag_size;
  return {Eigen::Vector3d(x0, 0, z0 + s), Eigen::Vector3d(x0 + s, 0, z0 + s), Eigen::Vector3d(x0 + s, 0, z0),
          Eigen::Vector3d(x0, 0, z0)};
}

std::vector<std::array<Eigen::Vector3d, 4>> BoardLayout::AllTagCorners() const {
  std::vector<std::array<Eigen::Vector3d, 4>> out;
  for (int i = 0; i < num_tags(); ++i) out.push_back(TagCorners(i));
  return out;
}

Rigid3d BoardLayout::BoardFromTag(int index) const {
  Eigen::Matrix3d r;
  // Columns: the tag's x, y, z axes in the board frame (+X, +Z, -Y).
  r << 1, 0, 0,  //
      0, 0, -1,  //
      0, 1, 0;
  const Eigen::Vector3d centre((index % cols) * pitch() + tag_size / 2, 0, (index / cols) * pitch() + tag_size / 2);
  return Rigid3d(Eigen::Quaterniond(r), centre);
}

BoardLayout DefaultBoard() { return BoardLayout(); }

Status ParseBoardJson(const std::string& name, const std::string& text, BoardLayout* board) {
  json doc;
  try {
    doc = json::parse(text);
  } catch (const json::parse_error& e) {
    return FileError(name, "byte " + std::to_string(e.byte), "not valid JSON");
  } catch (const json::exception& e) {  // out_of_range: a number beyond double (found by fuzz/model_json_fuzz)
    return FileError(name, "", std::string("not valid JSON: ") + e.what());
  }
  if (!doc.is_object()) return FileError(name, "", "the top level must be a JSON object");
  static const std::set<std::string> kKeys = {"format",    "family",   "tag_size_m", "cols", "rows",
                                              "spacing_m", "margin_m", "first_id",   "ids"};
  for (auto it = doc.begin(); it != doc.end(); ++it)
    if (!kKeys.count(it.key())) return FileError(name, "\"" + it.key() + "\"", "unknown key");
  if (!doc.contains("format") || doc["format"] != "mocap-board")
    return FileError(name, "\"format\"", "expected \"mocap-board\"");

  BoardLayout out;
  auto get_string = [&](const char* key, std::string* v) -> Status {
    if (!doc.contains(key)) return FileError(name, std::string("\"") + key + "\"", "missing");
    if (!doc[key].is_string()) return FileError(name, std::string("\"") + key + "\"", "must be a string");
    *v = doc[key].get<std::string>();
    return Status::Ok();
  };
  auto get_number = [&](const char* key, double* v) -> Status {
    if (!doc.contains(key)) return FileError(name, std::string("\"") + key + "\"", "missing");
    if (!doc[key].is_number()) return FileError(name, std::string("\"") + key + "\"", "must be a number");
    *v = doc[key].get<double>();
    return Status::Ok();
  };
  auto as_int = [&](const json& v, const std::string& place, int* out_int) -> Status {
    if (!v.is_number_integer()) return FileError(name, place, "must be an integer");
    const long long x = v.get<long long>();
    if (x < std::numeric_limits<int>::min() || x > std::numeric_limits<int>::max())
      return FileError(name, place, "integer out of range");
    *out_int = static_cast<int>(x);
    return Status::Ok();
  };
  auto get_int = [&](const char* key, int* v) -> Status {
    if (!doc.contains(key)) return FileError(name, std::string("\"") + key + "\"", "missing");
    return as_int(doc[key], std::string("\"") + key + "\"", v);
  };
  MOCAP_RETURN_IF_ERROR(get_string("family", &out.family));
  MOCAP_RETURN_IF_ERROR(get_number("tag_size_m", &out.tag_size));
  MOCAP_RETURN_IF_ERROR(get_int("cols", &out.cols));
  MOCAP_RETURN_IF_ERROR(get_int("rows", &out.rows));
  MOCAP_RETURN_IF_ERROR(get_number("spacing_m", &out.spacing));
  MOCAP_RETURN_IF_ERROR(get_number("margin_m", &out.margin));
  const bool has_first = doc.contains("first_id"), has_ids = doc.contains("ids");
  if (has_first == has_ids) return FileError(name, "", "give exactly one of \"first_id\" and \"ids\"");
  if (has_first) MOCAP_RETURN_IF_ERROR(get_int("first_id", &out.first_id));
  if (has_ids) {
    const json& ids = doc["ids"];
    if (!ids.is_array()) return FileError(name, "\"ids\"", "must be an array of integers");
    if (ids.size() > static_cast<size_t>(kMaxTags))
      return FileError(name, "\"ids\"", "more than " + std::to_string(kMaxTags) + " ids");
    out.ids.resize(ids.size());
    for (size_t i = 0; i < ids.size(); ++i)
      MOCAP_RETURN_IF_ERROR(as_int(ids[i], "\"ids\"[" + std::to_string(i) + "]", &out.ids[i]));
    out.first_id = 0;
  }
  const Status valid = out.Validate();
  if (!valid.ok()) return FileError(name, "", valid.message());
  *board = std::move(out);
  return Status::Ok();
}

Status ReadBoardJson(const std::string& path, BoardLayout* board) {
  std::string text;
  MOCAP_RETURN_IF_ERROR(ReadFileText(path, &text, 1 << 20));
  return ParseBoardJson(path, text, board);
}

std::string SerializeBoardJson(const BoardLayout& board) {
  // Insertion order kept so the file reads in the order documented in board.h.
  nlohmann::ordered_json doc;
  doc["format"] = "mocap-board";
  doc["family"] = board.family;
  doc["tag_size_m"] = board.tag_size;
  doc["cols"] = board.cols;
  doc["rows"] = board.rows;
  doc["spacing_m"] = board.spacing;
  doc["margin_m"] = board.margin;
  if (board.ids.empty()) {
    doc["first_id"] = board.first_id;
  } else {
    doc["ids"] = board.ids;
  }
  return doc.dump(2) + "\n";
}

Status WriteBoardJson(const std::string& path, const BoardLayout& board) {
  return WriteFileAtomic(path, SerializeBoardJson(board));
}

}  // namespace mocap
