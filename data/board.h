// The AprilTag calibration board: a grid of square fiducials printed on a flat
// white sheet. Plain value type, its JSON form (board.json) and its geometry.
//
// Board frame (metres), the frame calibration solves for and the world frame
// once the board lies on the floor (world_from_board = identity):
//   origin  the outer corner of the black border of the first tag (row 0,
//           col 0) that is top-left when the printed face is viewed upright;
//   +X      along the columns (to the right on the printed face);
//   +Z      along the rows (downwards on the printed face);
//   +Y      out of the printed face, towards whoever looks at it: a board lying
//           face-up on the floor has its plane at y = 0 with normal +Y (Y up).
// So every printed point is (x, 0, z); the black square of the tag at (col, row)
// spans x in [col*pitch, col*pitch + tag_size], z in [row*pitch, row*pitch +
// tag_size], pitch = tag_size + spacing. The white sheet extends `margin` beyond
// the outer tags' black borders: x in [-margin, width() + margin], same for z.
//
// Tag ids run row-major: index = row * cols + col; id = ids[index] when `ids`
// is given, else first_id + index.
//
// board.json (all lengths in metres):
//   {"format": "mocap-board", "family": "tag36h11", "tag_size_m": 0.12,
//    "cols": 6, "rows": 4, "spacing_m": 0.04, "margin_m": 0.04,
//    "first_id": 0}                  // or "ids": [row-major list of cols*rows ids]
//
// To add a tag family: a row in kFamilies (board.cpp) with its code count and
// widths, the apriltag create/destroy pair in playback/studio_board.cpp (and in
// capture's detector), and a test in tests/data/board_test.cpp.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "data/rigid.h"
#include "data/status.h"

namespace mocap {

// What the board needs to know of an AprilTag family.
struct TagFamilyInfo {
  const char* name;     // "tag36h11"
  int num_codes;        // valid ids: 0 .. num_codes - 1
  int width_at_border;  // cells across the black border square (8 for tag36h11)
  int total_width;      // cells across the printed tag with its white quiet ring (10)
};
// nullptr for an unsupported family. Supported: tag36h11, tag25h9, tag16h5.
const TagFamilyInfo* FindTagFamily(const std::string& name);

struct BoardLayout {
  std::string family = "tag36h11";
  double tag_size = 0.12;  // edge of the black border square, m
  int cols = 6, rows = 4;
  double spacing = 0.04;  // white gap between neighbouring black squares, m
  double margin = 0.04;   // white sheet beyond the outer black squares, m
  int first_id = 0;       // used when `ids` is empty
  std::vector<int> ids;   // optional explicit row-major ids (cols * rows of them)

  int num_tags() const { return cols * rows; }
  double pitch() const { return tag_size + spacing; }
  // Extent of the tag grid from the origin (black borders only), m.
  double width() const { return cols * tag_size + (cols - 1) * spacing; }   // along X
  double height() const { return rows * tag_size + (rows - 1) * spacing; }  // along Z
  // Edge of one bit cell, m (tag_size / width_at_border); 0 for an unknown family.
  double cell_size() const;

  int IdAt(int index) const { return ids.empty() ? first_id + index : ids[index]; }
  // Row-major index of the tag with this id, or -1 when it is not on the board.
  int IndexOf(int id) const;

  // Known family; finite positive tag size; cols, rows >= 1 and at most 1000
  // tags; spacing >= 2 cells and margin >= 1 cell (each tag keeps the white
  // quiet ring the detector needs); ids unique, within the family's codes, and
  // cols * rows of them when given. One line naming the field on failure.
  Status Validate() const;

  // The 4 corners of the black square of tag `index` in the board frame, in the
  // apriltag detector's order (apriltag_detection_t::p, counter-clockwise as
  // seen in an image with y down): bottom-left, bottom-right, top-right,
  // top-left of the upright printed tag. That is, for the square
  // [x0, x0+s] x [z0, z0+s]: (x0, 0, z0+s), (x0+s, 0, z0+s), (x0+s, 0, z0), (x0, 0, z0).
  // Also the order of cv::SOLVEPNP_IPPE_SQUARE's object points. index in [0, num_tags()).
  std::array<Eigen::Vector3d, 4> TagCorners(int index) const;
  // Every tag's corners, indexed like the tags (row-major).
  std::vector<std::array<Eigen::Vector3d, 4>> AllTagCorners() const;
  // The tag frame of apriltag's pose estimate and of IPPE_SQUARE: origin at the
  // tag centre, x right, y down the printed tag, z into the sheet (= -Y), so
  // that corner k is board_from_tag * (s/2 * (-1, 1, 0), (1, 1, 0), (1, -1, 0), (-1, -1, 0))[k].
  Rigid3d BoardFromTag(int index) const;
};

// The built-in board: 6 x 4 tag36h11 tags, ids 0-23, 0.12 m squares 0.04 m
// apart, 0.04 m white margin: a 1.00 m x 0.68 m sheet. Sized for 1280x1024
// cameras with a ~60 degree field of view (fx about 1100 px) 3-5 m away: a tag
// spans 26-44 px and a bit cell 3.3-5.5 px there.
BoardLayout DefaultBoard();

// board.json. Parse/Read validate; messages are one line "PATH: PLACE: CAUSE".
Status ParseBoardJson(const std::string& name, const std::string& text, BoardLayout* board);
Status ReadBoardJson(const std::string& path, BoardLayout* board);
std::string SerializeBoardJson(const BoardLayout& board);
Status WriteBoardJson(const std::string& path, const BoardLayout& board);  // atomic

}  // namespace mocap
