// C3D reader/writer. Truth comes from outside the code under test: the
// shared files' MANIFEST (values from an independent reader and ezc3d's test
// suite), hand-worked encodings, and byte-level views and re-encodings of our
// own output written here without the reader's code.
#include "data/c3d.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "data/io.h"
#include "tests/support/test_paths.h"

namespace mocap {
namespace {

// ------------------------------------------------ test-side byte helpers ---
// Everything here reads and writes the Intel layout directly; none of it
// calls the reader.

uint16_t GetU16(const std::string& b, size_t at) {
  return static_cast<uint16_t>(static_cast<uint8_t>(b[at]) | static_cast<uint8_t>(b[at + 1]) << 8);
}
int16_t GetI16(const std::string& b, size_t at) { return static_cast<int16_t>(GetU16(b, at)); }
float GetF32(const std::string& b, size_t at) {
  uint32_t bits = 0;
  for (int k = 0; k < 4; ++k) bits |= static_cast<uint32_t>(static_cast<uint8_t>(b[at + k])) << (8 * k);
  return std::bit_cast<float>(bits);
}
void PutU16At(std::string* b, size_t at, uint16_t v) {
  (*b)[at] = static_cast<char>(v & 0xFF);
  (*b)[at + 1] = static_cast<char>(v >> 8);
}
void PutF32At(std::string* b, size_t at, float v) {
  const uint32_t bits = std::bit_cast<uint32_t>(v);
  for (int k = 0; k < 4; ++k) (*b)[at + k] = static_cast<char>(bits >> (8 * k) & 0xFF);
}

// Encodings of one float for the other processors.
std::array<uint8_t, 4> MipsBytes(float f) {
  const uint32_t bits = std::bit_cast<uint32_t>(f);
  return {static_cast<uint8_t>(bits >> 24), static_cast<uint8_t>(bits >> 16), static_cast<uint8_t>(bits >> 8),
          static_cast<uint8_t>(bits)};
}
// VAX F-floating = IEEE bit pattern of 4f with its two 16-bit words swapped,
// each word little-endian. Zero (either sign) is all zero bits; -0 would be
// VAX's "reserved operand".
std::array<uint8_t, 4> DecBytes(float f) {
  if (f == 0.0f) return {0, 0, 0, 0};
  const uint32_t bits = std::bit_cast<uint32_t>(f * 4.0f);
  const uint16_t high = static_cast<uint16_t>(bits >> 16), low = static_cast<uint16_t>(bits);
  return {static_cast<uint8_t>(high), static_cast<uint8_t>(high >> 8), static_cast<uint8_t>(low),
          static_cast<uint8_t>(low >> 8)};
}

struct Item {
  size_t pos = 0;  // first byte of the item
  int id = 0;      // negative: group
  std::string name;
  std::string group;     // parameters: their group's name
  size_t offset_at = 0;  // the int16 offset word
  int type = 0;
  std::vector<int> dims;
  size_t data_at = 0;
  size_t count = 0;
};

// Items of an Intel parameter section.
std::vector<Item> WalkParameters(const std::string& b) {
  const size_t start = (static_cast<uint8_t>(b[0]) - 1) * 512;
  std::vector<Item> items;
  size_t pos = start + 4;
  while (pos + 2 <= b.size() && b[pos] != 0) {
    Item it;
    it.pos = pos;
    const int n = std::abs(static_cast<int8_t>(b[pos]));
    it.id = static_cast<int8_t>(b[pos + 1]);
    it.name = b.substr(pos + 2, n);
    it.offset_at = pos + 2 + n;
    if (it.id > 0) {
      it.type = static_cast<int8_t>(b[it.offset_at + 2]);
      const int nd = static_cast<uint8_t>(b[it.offset_at + 3]);
      it.count = 1;
      for (int i = 0; i < nd; ++i) {
        it.dims.push_back(static_cast<uint8_t>(b[it.offset_at + 4 + i]));
        it.count *= it.dims.back();
      }
      it.data_at = it.offset_at + 4 + nd;
    }
    items.push_back(it);
    const uint16_t offset = GetU16(b, it.offset_at);
    if (offset == 0) break;
    pos = it.offset_at + offset;
  }
  for (Item& it : items)
    if (it.id > 0)
      for (const Item& g : items)
        if (g.id == -it.id) it.group = g.name;
  return items;
}

Item FindItem(const std::vector<Item>& items, const std::string& group, const std::string& name) {
  for (const Item& it : items)
    if (it.id > 0 && it.group == group && it.name == name) return it;
  ADD_FAILURE() << "no parameter " << group << ":" << name;
  return Item();
}

enum class Target { kDec, kMips };

// Re-encodes an Intel float-storage file (as SerializeC3d writes it: no
// analog data) for another processor, field by field.
std::string Reencode(const std::string& intel, Target target) {
  std::string out = intel;
  auto put_float = [&](size_t at) {
    const float f = GetF32(intel, at);
    const auto bytes = target == Target::kDec ? DecBytes(f) : MipsBytes(f);
    for (int k = 0; k < 4; ++k) out[at + k] = static_cast<char>(bytes[k]);
  };
  auto put_int = [&](size_t at) {  // DEC integers are little-endian like Intel's
    if (target == Target::kMips) std::swap(out[at], out[at + 1]);
  };
  for (int word : {2, 3, 4, 5, 6, 9, 10, 148, 149, 150, 151}) put_int(2 * (word - 1));
  put_float(12);
  put_float(20);
  const size_t start = (static_cast<uint8_t>(intel[0]) - 1) * 512;
  out[start + 3] = static_cast<char>(target == Target::kDec ? 85 : 86);
  for (const Item& it : WalkParameters(intel)) {
    put_int(it.offset_at);
    if (it.type == 2)
      for (size_t i = 0; i < it.count; ++i) put_int(it.data_at + 2 * i);
    if (it.type == 4)
      for (size_t i = 0; i < it.count; ++i) put_float(it.data_at + 4 * i);
  }
  const size_t data_at = (GetU16(intel, 16) - 1) * 512;
  for (size_t at = data_at; at + 4 <= intel.size(); at += 4) put_float(at);
  return out;
}

// Intel float storage -> integer storage with POINT:SCALE = scale (file
// units per count), then optionally another processor's integers.
std::string ToIntegerStorage(const std::string& intel, float scale, int frames, int points) {
  std::string out = intel;
  PutF32At(&out, 12, scale);
  PutF32At(&out, FindItem(WalkParameters(intel), "POINT", "SCALE").data_at, scale);
  const size_t data_at = (GetU16(intel, 16) - 1) * 512;
  out.resize(data_at);
  for (int f = 0; f < frames; ++f)
    for (int i = 0; i < points; ++i) {
      const size_t at = data_at + (static_cast<size_t>(f) * points + i) * 16;
      for (int k = 0; k < 3; ++k) {
        const long v = std::lround(GetF32(intel, at + 4 * k) / scale);
        EXPECT_LE(std::abs(v), 32767) << "test data out of int16 range";
        out.push_back(static_cast<char>(v & 0xFF));
        out.push_back(static_cast<char>((v >> 8) & 0xFF));
      }
      // Residual word: -1 missing; valid: camera mask 0x03, residual 7 counts
      // (0 counts where the float file says interpolated).
      const float residual = GetF32(intel, at + 12);
      const uint16_t r = residual < 0 ? 0xFFFF : residual == 0 ? 0x0300 : 0x0307;
      out.push_back(static_cast<char>(r & 0xFF));
      out.push_back(static_cast<char>(r >> 8));
    }
  out.resize((out.size() + 511) / 512 * 512, '\0');
  return out;
}

std::string IntegersToMips(const std::string& intel_int) {
  std::string out = intel_int;
  for (int word : {2, 3, 4, 5, 6, 9, 10, 148, 149, 150, 151}) std::swap(out[2 * (word - 1)], out[2 * (word - 1) + 1]);
  const auto mips12 = MipsBytes(GetF32(intel_int, 12)), mips20 = MipsBytes(GetF32(intel_int, 20));
  for (int k = 0; k < 4; ++k) {
    out[12 + k] = static_cast<char>(mips12[k]);
    out[20 + k] = static_cast<char>(mips20[k]);
  }
  out[512 + 3] = 86;
  for (const Item& it : WalkParameters(intel_int)) {
    std::swap(out[it.offset_at], out[it.offset_at + 1]);
    if (it.type == 2)
      for (size_t i = 0; i < it.count; ++i) std::swap(out[it.data_at + 2 * i], out[it.data_at + 2 * i + 1]);
    if (it.type == 4)
      for (size_t i = 0; i < it.count; ++i) {
        const auto m = MipsBytes(GetF32(intel_int, it.data_at + 4 * i));
        for (int k = 0; k < 4; ++k) out[it.data_at + 4 * i + k] = static_cast<char>(m[k]);
      }
  }
  for (size_t at = (GetU16(intel_int, 16) - 1) * 512; at + 2 <= out.size(); at += 2) std::swap(out[at], out[at + 1]);
  return out;
}

Status Parse(const std::string& bytes, C3dFile* file, const std::string& name = "t.c3d",
             const C3dReadOptions& options = {}) {
  return ParseC3d(name, reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(), file, options);
}

// Fixed-seed trajectories in metres, Y up, with some missing samples.
MarkerTrajectories MakeMarkers(int frames, int markers, unsigned seed = 7) {
  MarkerTrajectories m;
  m.frame_rate = 100.0;
  m.first_frame = 3;
  m.Resize(frames, markers);
  for (int i = 0; i < markers; ++i) {
    char label[16];
    std::snprintf(label, sizeof label, "M%03d", i);
    m.labels[i] = label;
  }
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  for (int f = 0; f < frames; ++f)
    for (int i = 0; i < markers; ++i) {
      if ((f * 7 + i * 3) % 11 == 5) continue;  // missing
      const size_t k = m.Index(f, i);
      m.positions[k] = Eigen::Vector3d(u(rng), u(rng) + 2.0, u(rng));
      // Some filled (interpolated) samples: residual 0 in the file, read back as filled.
      m.states[k] = (f * 5 + i) % 13 == 2 ? SampleState::kFilled : SampleState::kMeasured;
    }
  return m;
}

void ExpectSameSamples(const MarkerTrajectories& a, const MarkerTrajectories& b, double tol) {
  ASSERT_EQ(a.num_frames, b.num_frames);
  ASSERT_EQ(a.labels, b.labels);
  for (size_t k = 0; k < a.states.size(); ++k) {
    ASSERT_EQ(a.states[k], b.states[k]) << "sample " << k;
    if (a.states[k] == SampleState::kMissing) {
      EXPECT_TRUE(b.positions[k].array().isNaN().all());
      continue;
    }
    for (int c = 0; c < 3; ++c) {
      if (tol == 0.0)
        ASSERT_EQ(a.positions[k][c], b.positions[k][c]) << "sample " << k << " axis " << c;
      else
        ASSERT_NEAR(a.positions[k][c], b.positions[k][c], tol) << "sample " << k << " axis " << c;
    }
  }
}

// A small valid file and its trajectories as read back (so float-exact).
struct Small {
  std::string bytes;
  MarkerTrajectories markers;
};
Small MakeSmall(int frames = 9, int markers = 5) {
  Small s;
  s.bytes = SerializeC3d(MakeMarkers(frames, markers));
  C3dFile file;
  EXPECT_TRUE(Parse(s.bytes, &file).ok());
  s.markers = file.markers;
  return s;
}

// Sum over valid samples of x + y + z in file units and file axes.
double FileChecksum(const MarkerTrajectories& m, double metres_per_unit) {
  double sum = 0.0;
  for (size_t k = 0; k < m.states.size(); ++k)
    if (m.states[k] != SampleState::kMissing)
      sum += C3dFileFromWorld(m.positions[k], m.source_up_axis, metres_per_unit).sum();
  return sum;
}

Eigen::Vector3d FileMm(const C3dFile& f, int frame, int marker) {
  return C3dFileFromWorld(f.markers.position(frame, marker), f.info.up_axis, 0.001);
}

void ExpectFailsWith(const std::string& bytes, const std::string& expected_part, const std::string& name = "bad.c3d") {
  C3dFile file;
  const Status s = Parse(bytes, &file, name);
  ASSERT_FALSE(s.ok()) << "accepted; expected: " << expected_part;
  EXPECT_EQ(s.message().rfind(name + ": ", 0), 0u) << s.message();
  EXPECT_NE(s.message().find(expected_part), std::string::npos) << s.message();
  EXPECT_EQ(s.message().find('\n'), std::string::npos) << s.message();
}

// ---------------------------------------------------------------- axes ---

TEST(C3dAxes, HandWorkedMappings) {
  const Eigen::Vector3d world(1.0, 2.0, 3.0);  // metres, Y up
  // Z up: world = (x, z, -y)  =>  file = (X, -Z, Y).
  EXPECT_EQ(C3dFileFromWorld(world, "Z", 0.001), Eigen::Vector3d(1000, -3000, 2000));
  EXPECT_EQ(C3dFileFromWorld(world, "Y", 1.0), world);
  // X up: world = (y, x, -z)  =>  file = (Y, X, -Z).
  EXPECT_EQ(C3dFileFromWorld(world, "X", 0.5), Eigen::Vector3d(4, 2, -6));

  // A Z-up file's up axis lands on world Y: one marker 1 m up, 0.5 m along -Y.
  MarkerTrajectories m;
  m.frame_rate = 50;
  m.Resize(1, 1);
  m.labels[0] = "A";
  m.positions[0] = {0.25, 1.0, 0.5};
  m.states[0] = SampleState::kMeasured;
  const std::string bytes = SerializeC3d(m);  // mm, Z up
  const size_t data_at = (GetU16(bytes, 16) - 1) * 512;
  EXPECT_FLOAT_EQ(GetF32(bytes, data_at + 0), 250.0f);
  EXPECT_FLOAT_EQ(GetF32(bytes, data_at + 4), -500.0f);
  EXPECT_FLOAT_EQ(GetF32(bytes, data_at + 8), 1000.0f);
}

// -------------------------------------------------------------- writer ---

TEST(C3dWrite, HeaderAndParametersFollowTheSpec) {
  const MarkerTrajectories m = MakeMarkers(9, 5);
  const std::string b = SerializeC3d(m);
  ASSERT_FALSE(b.empty());
  EXPECT_EQ(b.size() % 512, 0u);
  EXPECT_EQ(static_cast<uint8_t>(b[0]), 2);     // parameter block
  EXPECT_EQ(static_cast<uint8_t>(b[1]), 0x50);  // key
  EXPECT_EQ(GetU16(b, 2), 5);                   // word 2: points
  EXPECT_EQ(GetU16(b, 4), 0);                   // word 3: analog measurements
  EXPECT_EQ(GetU16(b, 6), 3);                   // word 4: first frame
  EXPECT_EQ(GetU16(b, 8), 11);                  // word 5: last frame
  EXPECT_EQ(GetF32(b, 12), -1.0f);              // words 7-8: scale, negative = float
  EXPECT_EQ(GetF32(b, 20), 100.0f);             // words 11-12: rate
  EXPECT_EQ(GetU16(b, 298), 12345);             // word 150
  const int blocks = static_cast<uint8_t>(b[512 + 2]);
  EXPECT_EQ(static_cast<uint8_t>(b[512 + 3]), 84);  // Intel
  const int data_start = GetU16(b, 16);             // word 9
  EXPECT_EQ(data_start, 2 + blocks);
  EXPECT_EQ(b.size(), ((data_start - 1) * 512 + 9 * 5 * 16 + 511) / 512 * 512);

  const std::vector<Item> items = WalkParameters(b);
  const auto i16 = [&](const char* g, const char* n) { return GetI16(b, FindItem(items, g, n).data_at); };
  const auto f32 = [&](const char* g, const char* n) { return GetF32(b, FindItem(items, g, n).data_at); };
  EXPECT_EQ(i16("POINT", "USED"), 5);
  EXPECT_EQ(i16("POINT", "FRAMES"), 9);
  EXPECT_EQ(i16("POINT", "DATA_START"), data_start);
  EXPECT_EQ(f32("POINT", "SCALE"), -1.0f);
  EXPECT_EQ(f32("POINT", "RATE"), 100.0f);
  EXPECT_EQ(i16("ANALOG", "USED"), 0);
  const Item start = FindItem(items, "TRIAL", "ACTUAL_START_FIELD");
  EXPECT_EQ(start.dims, std::vector<int>{2});
  EXPECT_EQ(GetI16(b, start.data_at), 3);
  EXPECT_EQ(GetI16(b, start.data_at + 2), 0);
  EXPECT_EQ(GetI16(b, FindItem(items, "TRIAL", "ACTUAL_END_FIELD").data_at), 11);
  const Item labels = FindItem(items, "POINT", "LABELS");
  EXPECT_EQ(labels.type, -1);
  EXPECT_EQ(labels.dims, (std::vector<int>{4, 5}));
  EXPECT_EQ(b.substr(labels.data_at, 8), "M000M001");
  EXPECT_EQ(FindItem(items, "POINT", "DESCRIPTIONS").dims, (std::vector<int>{1, 5}));
  const Item units = FindItem(items, "POINT", "UNITS");
  EXPECT_EQ(b.substr(units.data_at, units.count), "mm");
  EXPECT_EQ(b.substr(FindItem(items, "POINT", "Y_SCREEN").data_at, 2), "+Z");
  EXPECT_EQ(b.substr(FindItem(items, "POINT", "X_SCREEN").data_at, 2), "+X");
  // The last item ends the section with a zero offset, inside the declared blocks.
  EXPECT_EQ(GetU16(b, items.back().offset_at), 0);
  EXPECT_LE(items.back().data_at, 512u * (1 + blocks));

  // Residual words: 1 (x |POINT:SCALE| = 1 mm) for measured samples, 0 for
  // filled (interpolated) ones, -1 for missing ones, whose xyz are 0.
  const size_t data_at = (data_start - 1) * 512;
  int filled = 0;
  for (int f = 0; f < 9; ++f)
    for (int i = 0; i < 5; ++i) {
      const size_t at = data_at + (f * 5 + i) * 16;
      if (m.valid(f, i)) {
        filled += m.state(f, i) == SampleState::kFilled;
        EXPECT_EQ(GetF32(b, at + 12), m.state(f, i) == SampleState::kFilled ? 0.0f : 1.0f);
        const Eigen::Vector3d mm = C3dFileFromWorld(m.position(f, i), "Z", 0.001);
        EXPECT_EQ(GetF32(b, at), static_cast<float>(mm.x()));
        EXPECT_EQ(GetF32(b, at + 4), static_cast<float>(mm.y()));
        EXPECT_EQ(GetF32(b, at + 8), static_cast<float>(mm.z()));
      } else {
        EXPECT_EQ(GetF32(b, at + 12), -1.0f);
        EXPECT_EQ(GetF32(b, at), 0.0f);
      }
    }
  EXPECT_GT(filled, 0);
}

// A file whose valid points all carry residual 0 does not use the residual
// to mark interpolation (the convention needs measured points above 0): its
// points read as measured, not filled.
TEST(C3dRead, AllZeroResidualsMeanMeasured) {
  MarkerTrajectories m = MakeMarkers(10, 4);
  for (SampleState& s : m.states)
    if (s == SampleState::kFilled) s = SampleState::kMeasured;
  std::string b = SerializeC3d(m);
  const size_t data_at = (GetU16(b, 16) - 1) * 512;
  for (size_t k = 0; k < m.states.size(); ++k)
    if (m.states[k] == SampleState::kMeasured) {
      const float zero = 0.0f;
      std::memcpy(&b[data_at + k * 16 + 12], &zero, 4);
    }
  C3dFile file;
  ASSERT_TRUE(Parse(b, &file).ok());
  ExpectSameSamples(m, file.markers, 5e-7);
  // The real Qualisys sample marks its interpolated samples so; CMU and Vicon have none.
}

TEST(C3dWrite, RoundTripIsBitExactInEveryUnitAndAxis) {
  const MarkerTrajectories original = MakeMarkers(20, 6);
  for (const char* units : {"mm", "cm", "dm", "m", "in"})
    for (const char* up : {"X", "Y", "Z"}) {
      SCOPED_TRACE(std::string(units) + " " + up);
      const C3dWriteOptions options{units, up};
      C3dFile first, second;
      ASSERT_TRUE(Parse(SerializeC3d(original, options), &first).ok());
      EXPECT_EQ(first.info.units, units);
      EXPECT_EQ(first.info.up_axis, up);
      EXPECT_EQ(first.markers.source_units, units);
      EXPECT_EQ(first.markers.source_up_axis, up);
      EXPECT_EQ(first.markers.first_frame, 3);
      EXPECT_EQ(first.markers.frame_rate, 100.0);
      // Float precision of the file: 2 m in mm holds ~1.2e-7 relative.
      ExpectSameSamples(original, first.markers, 5e-7);
      ASSERT_TRUE(Parse(SerializeC3d(first.markers, options), &second).ok());
      ExpectSameSamples(first.markers, second.markers, 0.0);
      EXPECT_EQ(first.markers.CountValid(), original.CountValid());
    }
}

TEST(C3dWrite, MoreThan255MarkersUseLabels2) {
  const MarkerTrajectories m = MakeMarkers(3, 300);
  C3dFile file;
  ASSERT_TRUE(Parse(SerializeC3d(m), &file).ok());
  EXPECT_EQ(file.markers.labels, m.labels);
  const C3dParameter* labels = file.info.Find("POINT", "LABELS");
  const C3dParameter* labels2 = file.info.Find("POINT", "LABELS2");
  ASSERT_TRUE(labels && labels2);
  EXPECT_EQ(labels->dimensions, (std::vector<int>{4, 255}));
  EXPECT_EQ(labels2->dimensions, (std::vector<int>{4, 45}));
  EXPECT_EQ(labels2->strings.front(), "M255");
  ASSERT_TRUE(file.info.Find("POINT", "DESCRIPTIONS2"));
  EXPECT_EQ(file.info.Find("POINT", "DESCRIPTIONS2")->strings.size(), 45u);
  ExpectSameSamples(m, file.markers, 5e-7);
}

// Renames a parameter in place (same length), so the reader no longer sees it.
void HideParameter(std::string* b, const std::string& group, const std::string& name) {
  const Item it = FindItem(WalkParameters(*b), group, name);
  (*b)[it.pos + 2] = 'Q';
}

TEST(C3dWrite, MoreThan65535FramesReadBackThroughEachLongCount) {
  MarkerTrajectories m;
  m.frame_rate = 1000.0;
  m.first_frame = 1;
  m.Resize(70000, 1);
  m.labels[0] = "A";
  for (int f = 0; f < m.num_frames; ++f) {
    m.positions[f] = {f * 1e-3, 1.0, 0.0};
    m.states[f] = SampleState::kMeasured;
  }
  std::string b = SerializeC3d(m);
  ASSERT_FALSE(b.empty());
  const std::vector<Item> items = WalkParameters(b);
  EXPECT_EQ(GetU16(b, FindItem(items, "POINT", "FRAMES").data_at), 65535);
  EXPECT_EQ(GetU16(b, 8), 65535);  // header last frame saturates
  const size_t end_at = FindItem(items, "TRIAL", "ACTUAL_END_FIELD").data_at;
  EXPECT_EQ(GetU16(b, end_at) + 65536 * GetU16(b, end_at + 2), 70000);
  EXPECT_EQ(GetF32(b, FindItem(items, "POINT", "LONG_FRAMES").data_at), 70000.0f);

  C3dFile file;
  ASSERT_TRUE(Parse(b, &file).ok());  // TRIAL fields
  EXPECT_EQ(file.info.num_frames, 70000);
  EXPECT_EQ(file.info.first_frame, 1);
  EXPECT_EQ(file.info.last_frame, 70000);
  EXPECT_NEAR(file.markers.position(69999, 0).x(), 69.999, 1e-6);

  HideParameter(&b, "TRIAL", "ACTUAL_END_FIELD");
  ASSERT_TRUE(Parse(b, &file).ok());  // POINT:LONG_FRAMES
  EXPECT_EQ(file.info.num_frames, 70000);
  EXPECT_NEAR(file.markers.position(69999, 0).x(), 69.999, 1e-6);

  HideParameter(&b, "POINT", "LONG_FRAMES");
  ASSERT_TRUE(Parse(b, &file).ok());  // only POINT:FRAMES = 65535 is left
  EXPECT_EQ(file.info.num_frames, 65535);
}

TEST(C3dWrite, RefusesWhatItCannotWrite) {
  MarkerTrajectories m = MakeMarkers(4, 3);
  std::string bytes;
  EXPECT_FALSE(SerializeC3d("x.c3d", m, {"furlong", "Z"}, &bytes).ok());
  EXPECT_TRUE(bytes.empty());
  EXPECT_FALSE(SerializeC3d("x.c3d", m, {"mm", "W"}, &bytes).ok());
  m.labels[1] = std::string(300, 'L');
  EXPECT_FALSE(SerializeC3d("x.c3d", m, {}, &bytes).ok());
  m = MakeMarkers(4, 3);
  m.positions[m.Index(2, 1)] = {1e300, 0, 0};
  m.states[m.Index(2, 1)] = SampleState::kMeasured;
  const Status s = SerializeC3d("x.c3d", m, {}, &bytes);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.message(), "x.c3d: frame 2 marker 'M001': coordinate beyond float range in mm");
  EXPECT_EQ(SerializeC3d(m), "");
  m.positions[m.Index(2, 1)] = {NAN, 0, 0};  // a valid sample must be finite
  EXPECT_FALSE(SerializeC3d("x.c3d", m, {}, &bytes).ok());
}

TEST(C3dWrite, WriteC3dWritesTheSerializedBytes) {
  const MarkerTrajectories m = MakeMarkers(5, 4);
  const std::string path = testing::TempDir() + "/walk.c3d";
  ASSERT_TRUE(WriteC3d(path, m).ok());
  std::vector<uint8_t> bytes;
  ASSERT_TRUE(ReadFileBytes(path, &bytes).ok());
  EXPECT_EQ(std::string(bytes.begin(), bytes.end()), SerializeC3d(m));
  C3dFile file;
  ASSERT_TRUE(ReadC3d(path, &file).ok());
  ExpectSameSamples(m, file.markers, 5e-7);
  const Status s = WriteC3d(testing::TempDir() + "/no/such/dir/x.c3d", m);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("x.c3d"), std::string::npos);
}

// -------------------------------------------------- processors, storage ---

TEST(C3dRead, DecFloatEncodingIsVaxF) {
  // Hand-worked: 1.0 = 0.1b x 2^1: exponent 129, fraction 0 -> words 0x4080 0x0000.
  EXPECT_EQ(DecBytes(1.0f), (std::array<uint8_t, 4>{0x80, 0x40, 0x00, 0x00}));
  // -2.5 = -0.101b x 2^2: exponent 130, fraction bits 01 -> 0xC120 0x0000.
  EXPECT_EQ(DecBytes(-2.5f), (std::array<uint8_t, 4>{0x20, 0xC1, 0x00, 0x00}));
  // 100 = 0.1100100b x 2^7: exponent 135 -> 0x43C8 0x0000.
  EXPECT_EQ(DecBytes(100.0f), (std::array<uint8_t, 4>{0xC8, 0x43, 0x00, 0x00}));
}

TEST(C3dRead, DecAndMipsFilesReadToTheSameValues) {
  const Small s = MakeSmall(12, 7);
  for (Target target : {Target::kDec, Target::kMips}) {
    const std::string other = Reencode(s.bytes, target);
    ASSERT_NE(other, s.bytes);
    C3dFile file;
    const Status st = Parse(other, &file);
    ASSERT_TRUE(st.ok()) << st.message();
    EXPECT_EQ(file.info.processor, target == Target::kDec ? "DEC" : "SGI/MIPS");
    EXPECT_TRUE(file.info.float_storage);
    EXPECT_EQ(file.info.point_rate, 100.0);
    EXPECT_EQ(file.info.first_frame, 3);
    EXPECT_EQ(file.info.num_frames, 12);
    ExpectSameSamples(s.markers, file.markers, 0.0);
  }
  // The DEC file's POINT:RATE bytes are the hand-worked 100.0 above.
  const std::string dec = Reencode(s.bytes, Target::kDec);
  const size_t at = FindItem(WalkParameters(s.bytes), "POINT", "RATE").data_at;
  EXPECT_EQ(dec.substr(at, 4), std::string("\xC8\x43\x00\x00", 4));
}

TEST(C3dRead, IntegerStorageIsScaled) {
  const Small s = MakeSmall(10, 6);
  const float scale = 0.25f;  // mm per count; coordinates are within +-4000 mm
  const std::string intel_int = ToIntegerStorage(s.bytes, scale, 10, 6);
  for (const std::string& bytes : {intel_int, IntegersToMips(intel_int)}) {
    C3dFile file;
    const Status st = Parse(bytes, &file);
    ASSERT_TRUE(st.ok()) << st.message();
    EXPECT_FALSE(file.info.float_storage);
    EXPECT_FLOAT_EQ(static_cast<float>(file.info.point_scale), scale);
    // Within half a count, in metres.
    ExpectSameSamples(s.markers, file.markers, scale / 2 * 0.001 * (1 + 1e-6));
  }
  // DEC integers are Intel's; only the processor byte (and the reals) differ.
  std::string dec = intel_int;
  dec[512 + 3] = 85;
  for (size_t at : {size_t{12}, size_t{20}, FindItem(WalkParameters(intel_int), "POINT", "SCALE").data_at,
                    FindItem(WalkParameters(intel_int), "POINT", "RATE").data_at,
                    FindItem(WalkParameters(intel_int), "POINT", "LONG_FRAMES").data_at,
                    FindItem(WalkParameters(intel_int), "ANALOG", "RATE").data_at}) {
    const auto d = DecBytes(GetF32(intel_int, at));
    for (int k = 0; k < 4; ++k) dec[at + k] = static_cast<char>(d[k]);
  }
  C3dFile file;
  ASSERT_TRUE(Parse(dec, &file).ok());
  EXPECT_EQ(file.info.processor, "DEC");
  ExpectSameSamples(s.markers, file.markers, scale / 2 * 0.001 * (1 + 1e-6));
}

TEST(C3dRead, DataStartParameterWinsOverTheHeader) {
  const Small s = MakeSmall();
  std::string b = s.bytes;
  PutU16At(&b, 16, 77);  // header word 9 lies
  C3dFile file;
  ASSERT_TRUE(Parse(b, &file).ok());
  ExpectSameSamples(s.markers, file.markers, 0.0);
}

TEST(C3dRead, UnitsAreConverted) {
  const Small s = MakeSmall();
  const size_t at = FindItem(WalkParameters(s.bytes), "POINT", "UNITS").data_at;
  for (const auto& [text, factor] : std::vector<std::pair<std::string, double>>{
           {"cm", 10.0}, {"CM", 10.0}, {"dm", 100.0}, {"m ", 1000.0}, {"in", 25.4}}) {
    std::string b = s.bytes;
    b.replace(at, 2, text);
    C3dFile file;
    ASSERT_TRUE(Parse(b, &file).ok()) << text;
    const int f = 1, i = 2;
    ASSERT_TRUE(file.markers.valid(f, i));
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(file.markers.position(f, i)[c], s.markers.position(f, i)[c] * factor, 1e-12 * factor) << text;
  }
}

TEST(C3dRead, UpAxisFromYScreenOrOptions) {
  const MarkerTrajectories m = MakeMarkers(4, 3);
  const std::string y_up = SerializeC3d(m, {"m", "Y"});
  C3dFile file;
  ASSERT_TRUE(Parse(y_up, &file).ok());
  EXPECT_EQ(file.info.up_axis, "Y");
  // Read the same bytes as if Z were up: world = (x, z, -y) of the file's numbers.
  C3dReadOptions options;
  options.up_axis = "Z";
  C3dFile as_z;
  ASSERT_TRUE(Parse(y_up, &as_z, "t.c3d", options).ok());
  EXPECT_EQ(as_z.info.up_axis, "Z");
  const Eigen::Vector3d p = file.markers.position(0, 0), q = as_z.markers.position(0, 0);
  EXPECT_EQ(q, Eigen::Vector3d(p.x(), p.z(), -p.y()));
  options.up_axis = "up";
  EXPECT_FALSE(Parse(y_up, &as_z, "t.c3d", options).ok());
  // The sign of Y_SCREEN is ignored (Qualisys writes "-Z" for Z up).
  std::string minus = y_up;
  minus[FindItem(WalkParameters(y_up), "POINT", "Y_SCREEN").data_at] = '-';
  ASSERT_TRUE(Parse(minus, &as_z).ok());
  EXPECT_EQ(as_z.info.up_axis, "Y");
  // Without Y_SCREEN: Z up.
  HideParameter(&minus, "POINT", "Y_SCREEN");
  ASSERT_TRUE(Parse(minus, &as_z).ok());
  EXPECT_EQ(as_z.info.up_axis, "Z");
}

TEST(C3dRead, MissingSamplesAreNaNAndNaNInThemIsHarmless) {
  const Small s = MakeSmall();
  std::string b = s.bytes;
  const size_t data_at = (GetU16(b, 16) - 1) * 512;
  int missing = -1;
  for (int k = 0; k < 45 && missing < 0; ++k)
    if (!s.markers.valid(k / 5, k % 5)) missing = k;
  ASSERT_GE(missing, 0);
  PutF32At(&b, data_at + missing * 16, std::numeric_limits<float>::quiet_NaN());
  PutF32At(&b, data_at + missing * 16 + 12, -5.0f);  // any negative residual
  C3dFile file;
  ASSERT_TRUE(Parse(b, &file).ok());
  EXPECT_EQ(file.markers.states[missing], SampleState::kMissing);
  EXPECT_TRUE(std::isnan(file.markers.positions[missing].x()));
  EXPECT_TRUE(file.markers.Validate().ok());
  EXPECT_EQ(file.markers.CountValid(), s.markers.CountValid());
}

// ------------------------------------------------------------ bad input ---

TEST(C3dBadInput, EveryTruncationIsRefused) {
  const Small s = MakeSmall();
  const size_t data_end = (GetU16(s.bytes, 16) - 1) * 512 + 9 * 5 * 16;
  int tried = 0;
  for (size_t len = 0; len < data_end; len += len < 1200 ? 1 : 7) {
    C3dFile file;
    const Status st = Parse(s.bytes.substr(0, len), &file, "cut.c3d");
    ASSERT_FALSE(st.ok()) << "prefix of " << len << " bytes accepted";
    ASSERT_EQ(st.message().rfind("cut.c3d: ", 0), 0u) << st.message();
    ++tried;
  }
  EXPECT_GT(tried, 1300);
  C3dFile file;
  EXPECT_TRUE(Parse(s.bytes.substr(0, data_end), &file).ok());  // the data's last byte is enough
  ExpectFailsWith(s.bytes.substr(0, data_end - 1), "follow (file truncated or counts wrong)");
  ExpectFailsWith(s.bytes.substr(0, 100), "file is 100 bytes, shorter than the 512-byte header");
}

TEST(C3dBadInput, WrongMagic) {
  std::string b = MakeSmall().bytes;
  b[1] = 0x51;
  ExpectFailsWith(b, "header: not a C3D file (second byte is 0x51, expected 0x50)");
  ExpectFailsWith(std::string(4096, 'x'), "not a C3D file");
}

TEST(C3dBadInput, ParameterSectionPointsPastTheEnd) {
  const std::string good = MakeSmall().bytes;
  std::string b = good;
  b[0] = static_cast<char>(200);
  ExpectFailsWith(b, "parameter section, block 200: starts past the end of the file");
  b = good;
  b[0] = 1;
  ExpectFailsWith(b, "parameter section block is 1");
  // POINT:USED's offset sends the walk beyond the file.
  b = good;
  PutU16At(&b, FindItem(WalkParameters(good), "POINT", "USED").offset_at, 0xFFF0);
  ExpectFailsWith(b, "parameter section, block 2: parameter 'USED' points past the end of the file");
  // The group item: the preamble's example message.
  b = good;
  PutU16At(&b, WalkParameters(good).front().offset_at, 0x7FFF);
  ExpectFailsWith(b, "group 'POINT' points past the end of the file");
  // Dimensions that claim more data than exists.
  b = good;
  const Item labels = FindItem(WalkParameters(good), "POINT", "LABELS");
  b[labels.offset_at + 4] = static_cast<char>(255);
  b[labels.offset_at + 5] = static_cast<char>(255);
  ExpectFailsWith(b, "parameter 'LABELS' holds more data than the file has");
}

TEST(C3dBadInput, UnknownProcessorOrParameterType) {
  const std::string good = MakeSmall().bytes;
  std::string b = good;
  b[512 + 3] = 90;
  ExpectFailsWith(b, "parameter section, block 2: unknown processor type 90");
  b = good;
  b[FindItem(WalkParameters(good), "POINT", "RATE").offset_at + 2] = 3;
  ExpectFailsWith(b, "parameter 'RATE' has unknown type 3");
}

TEST(C3dBadInput, FewerLabelsThanUsed) {
  const std::string good = MakeSmall().bytes;
  std::string b = good;
  b[FindItem(WalkParameters(good), "POINT", "LABELS").offset_at + 5] = 4;  // dims [4, 4]
  ExpectFailsWith(b, "POINT:LABELS: 4 labels for POINT:USED = 5 points");
}

TEST(C3dBadInput, AbsurdCountsAreRefusedBeforeAllocating) {
  const std::string good = MakeSmall().bytes;
  ASSERT_LT(good.size(), 10000u);
  const std::vector<Item> items = WalkParameters(good);
  std::string b = good;
  PutU16At(&b, FindItem(items, "POINT", "USED").data_at, 65535);
  const size_t start = FindItem(items, "TRIAL", "ACTUAL_START_FIELD").data_at;
  const size_t end = FindItem(items, "TRIAL", "ACTUAL_END_FIELD").data_at;
  PutU16At(&b, start, 1);
  PutU16At(&b, start + 2, 0);
  PutU16At(&b, end, 0);
  PutU16At(&b, end + 2, 0x8000);  // last frame 2^31: 2^31 frames
  ExpectFailsWith(b, "2147483648 frames of 65535 points and 0 analog samples need");
  // Same with only the 16-bit counts lying.
  b = good;
  PutU16At(&b, FindItem(items, "POINT", "USED").data_at, 65535);
  PutU16At(&b, FindItem(items, "POINT", "FRAMES").data_at, 65535);
  HideParameter(&b, "TRIAL", "ACTUAL_START_FIELD");
  HideParameter(&b, "POINT", "LONG_FRAMES");
  ExpectFailsWith(b, "65535 frames of 65535 points");
  // A huge analog block per frame.
  b = good;
  PutU16At(&b, FindItem(items, "ANALOG", "USED").data_at, 65535);
  PutF32At(&b, FindItem(items, "ANALOG", "RATE").data_at, 100.0f * 60000);
  ExpectFailsWith(b, "3932100000 analog samples need");
}

TEST(C3dBadInput, NonFiniteCoordinateInAValidSample) {
  const Small s = MakeSmall();
  const size_t data_at = (GetU16(s.bytes, 16) - 1) * 512;
  ASSERT_TRUE(s.markers.valid(2, 1));
  for (float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                    -std::numeric_limits<float>::infinity()})
    for (int axis = 0; axis < 3; ++axis) {
      std::string b = s.bytes;
      PutF32At(&b, data_at + (2 * 5 + 1) * 16 + 4 * axis, bad);
      C3dFile file;
      const Status st = Parse(b, &file, "nan.c3d");
      ASSERT_FALSE(st.ok());
      EXPECT_EQ(st.message(), "nan.c3d: frame 2 marker 'M001': coordinate is not finite");
    }
}

TEST(C3dBadInput, BadRateScaleOrUnits) {
  const std::string good = MakeSmall().bytes;
  const std::vector<Item> items = WalkParameters(good);
  std::string b = good;
  PutF32At(&b, FindItem(items, "POINT", "RATE").data_at, 0.0f);
  ExpectFailsWith(b, "POINT:RATE: frame rate must be positive and finite, got 0");
  b = good;
  PutF32At(&b, FindItem(items, "POINT", "SCALE").data_at, 0.0f);
  ExpectFailsWith(b, "POINT:SCALE: scale is 0");
  b = good;
  // POINT:USED retyped as float: bytes 05 00 10 'N' (value, description length
  // 16, 'N'umber...) read as 0x4E100005 = 2^29 x (1 + 0x100005 / 2^23).
  b[FindItem(items, "POINT", "USED").offset_at + 2] = 4;
  ExpectFailsWith(b, "POINT:USED: count 603980096 is not a whole number in 0..65535");
  b = good;
  b.replace(FindItem(items, "POINT", "UNITS").data_at, 2, "yd");
  ExpectFailsWith(b, "POINT:UNITS: unknown unit 'yd' (expected mm, cm, dm, m or in)");
  b = good;
  PutU16At(&b, FindItem(items, "ANALOG", "USED").data_at, 2);
  PutF32At(&b, FindItem(items, "ANALOG", "RATE").data_at, 150.0f);
  ExpectFailsWith(b, "ANALOG:RATE: analog rate 150 Hz is not a whole multiple of the point rate 100 Hz");
}

TEST(C3dBadInput, RandomByteCorruptionNeverCrashes) {
  const std::string good = MakeSmall().bytes;
  std::mt19937 rng(11);
  int refused = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    std::string b = good;
    const int flips = 1 + trial % 4;
    for (int k = 0; k < flips; ++k) b[rng() % (trial % 2 ? 1100 : b.size())] = static_cast<char>(rng());
    C3dFile file;
    const Status st = Parse(b, &file, "r.c3d");
    if (!st.ok()) {
      ++refused;
      ASSERT_EQ(st.message().rfind("r.c3d: ", 0), 0u);
      ASSERT_EQ(st.message().find('\n'), std::string::npos);
    } else {
      ASSERT_TRUE(file.markers.Validate().ok());
    }
  }
  EXPECT_GT(refused, 0);
}

// ---------------------------------------------------------- real files ---
// Facts from ../shared/data/real/c3d/MANIFEST.md.

TEST(C3dRealFiles, Cmu8502) {
  MOCAP_REAL_FILE(path, "c3d/cmu_85_02.c3d");
  C3dFile f;
  const Status s = ReadC3d(path, &f);
  ASSERT_TRUE(s.ok()) << s.message();
  const std::vector<std::string> names = {
      "LFWT", "RFWT", "LBWT", "RBWT", "LTHI", "LKNE", "LSHN", "LANK", "LHEE", "LMT5", "LTOE", "RTHI", "RKNE", "RSHN",
      "RANK", "RHEE", "RMT5", "RTOE", "CLAV", "STRN", "C7",   "T10",  "RBAC", "LFHD", "RFHD", "LBHD", "RBHD", "LSHO",
      "LUPA", "LELB", "LFRM", "LWRA", "LWRB", "LFIN", "RSHO", "RUPA", "RELB", "RFRM", "RWRA", "RWRB", "RFIN"};
  std::vector<std::string> expected;
  for (const std::string& n : names) expected.push_back("Male:" + n);
  EXPECT_EQ(f.markers.labels, expected);
  EXPECT_EQ(f.info.processor, "Intel");
  EXPECT_TRUE(f.info.float_storage);
  EXPECT_EQ(f.info.point_count, 41);
  EXPECT_EQ(f.info.point_rate, 120.0);
  EXPECT_EQ(f.info.num_frames, 810);
  EXPECT_EQ(f.info.first_frame, 1);
  EXPECT_EQ(f.info.last_frame, 810);
  EXPECT_NEAR(f.markers.duration(), 809.0 / 120.0, 1e-12);
  EXPECT_EQ(f.info.units, "mm");
  EXPECT_EQ(f.info.up_axis, "Z");
  EXPECT_EQ(f.info.analog_channels, 0);
  EXPECT_EQ(f.markers.CountValid(), 33210);
  EXPECT_NEAR(FileChecksum(f.markers, 0.001), 46813787.602289, 1e-3);
  const Eigen::Vector3d lfwt = FileMm(f, 0, 0);
  EXPECT_NEAR(lfwt.x(), 116.397980, 1e-5);
  EXPECT_NEAR(lfwt.y(), 1075.617432, 1e-5);
  EXPECT_NEAR(lfwt.z(), 991.907959, 1e-5);
  ASSERT_TRUE(f.info.Find("SUBJECTS", "USES_PREFIXES"));
  EXPECT_EQ(f.info.Find("SUBJECTS", "USES_PREFIXES")->numbers, std::vector<double>{1});
  // World Y is up: pelvis (4 waist markers) height spans 445..1377 mm.
  double low = 1e9, high = -1e9;
  for (int fr = 0; fr < f.markers.num_frames; ++fr) {
    double y = 0;
    for (int i = 0; i < 4; ++i) y += f.markers.position(fr, i).y() / 4;
    low = std::min(low, y);
    high = std::max(high, y);
  }
  EXPECT_NEAR(low, 0.445, 0.001);
  EXPECT_NEAR(high, 1.377, 0.001);
  EXPECT_TRUE(f.markers.Validate().ok());
}

TEST(C3dRealFiles, EzC3dQualisys) {
  MOCAP_SHARED_OR_SKIP(path, "c3d/ezc3d_Qualisys.c3d");
  C3dFile f;
  const Status s = ReadC3d(path, &f);
  ASSERT_TRUE(s.ok()) << s.message();
  const std::vector<std::string> labels = {
      "L_IAS",   "L_IPS", "R_IPS", "R_IAS",   "SNJ",     "SXS",     "TV8",   "CV7",   "R_SCAP",  "L_HDF",   "L_HDB",
      "R_HDB",   "R_HDF", "L_FTC", "L_WAND1", "L_FLE",   "L_FME",   "L_FAX", "L_TTC", "L_WAND2", "L_FAL",   "L_TAM",
      "L_FCC",   "L_FM1", "L_FM5", "R_FTC",   "R_WAND1", "R_FLE",   "R_FME", "R_FAX", "R_TTC",   "R_WAND2", "R_FAL",
      "R_TAM",   "R_FCC", "R_FM1", "R_FM5",   "L_HM5",   "L_HM2",   "L_UHE", "L_RSP", "L_WAND4", "L_HLE",   "L_HME",
      "L_WAND3", "R_HM5", "R_HM2", "R_UHE",   "R_RSP",   "R_WAND4", "R_HLE", "R_HME", "R_WAND3", "L_SAJ",   "R_SAJ"};
  EXPECT_EQ(f.markers.labels, labels);
  EXPECT_EQ(f.info.processor, "Intel");
  EXPECT_TRUE(f.info.float_storage);
  EXPECT_FLOAT_EQ(static_cast<float>(f.info.point_scale), -0.076232255f);
  EXPECT_EQ(f.info.point_rate, 200.0);
  EXPECT_EQ(f.info.num_frames, 340);
  EXPECT_EQ(f.info.first_frame, 705);  // ezc3d: 704 0-based
  EXPECT_EQ(f.info.last_frame, 1044);
  EXPECT_EQ(f.markers.first_frame, 705);
  EXPECT_EQ(f.info.units, "mm");
  EXPECT_EQ(f.info.up_axis, "Z");  // Y_SCREEN is "-Z"
  EXPECT_EQ(f.info.analog_channels, 69);
  EXPECT_EQ(f.info.analog_rate, 2000.0);
  EXPECT_EQ(f.info.analog_samples_per_frame, 10);
  ASSERT_TRUE(f.info.Find("FORCE_PLATFORM", "USED"));
  EXPECT_EQ(f.info.Find("FORCE_PLATFORM", "USED")->numbers, std::vector<double>{2});
  EXPECT_EQ(f.info.Find("FORCE_PLATFORM", "TYPE")->numbers.size(), 2u);
  EXPECT_EQ(f.info.Find("FORCE_PLATFORM", "ZERO")->numbers, (std::vector<double>{0, 0}));
  EXPECT_EQ(f.info.Find("FORCE_PLATFORM", "CORNERS")->numbers.size(), 24u);
  EXPECT_EQ(f.info.Find("FORCE_PLATFORM", "ORIGIN")->numbers.size(), 6u);
  EXPECT_EQ(f.info.Find("FORCE_PLATFORM", "CHANNEL")->numbers.size(), 12u);
  EXPECT_EQ(f.info.Find("ANALOG", "GEN_SCALE")->numbers, std::vector<double>{1});
  ASSERT_TRUE(f.info.Find("MANUFACTURER", "COMPANY"));
  EXPECT_EQ(f.info.Find("MANUFACTURER", "COMPANY")->strings.at(0), "Qualisys");
  EXPECT_EQ(f.info.Find("MANUFACTURER", "SOFTWARE")->strings.at(0), "Qualisys Track Manager");
  EXPECT_EQ(f.info.Find("MANUFACTURER", "VERSION")->numbers, (std::vector<double>{2, 17, 3720}));
  EXPECT_EQ(f.markers.CountValid(), 18700);
  EXPECT_NEAR(FileChecksum(f.markers, 0.001), 35694479.006539, 1e-3);
  const Eigen::Vector3d ias = FileMm(f, 0, 0);
  EXPECT_NEAR(ias.x(), -220.122620, 1e-5);
  EXPECT_NEAR(ias.y(), 306.424805, 1e-5);
  EXPECT_NEAR(ias.z(), 846.336121, 1e-5);
  // Gait: pelvis at ~0.86 m on world Y, walking ~2.5 m along +X.
  auto pelvis = [&](int fr) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (int i = 0; i < 4; ++i) c += f.markers.position(fr, i) / 4;
    return c;
  };
  EXPECT_NEAR(pelvis(0).y(), 0.86, 0.08);
  EXPECT_NEAR(pelvis(339).x() - pelvis(0).x(), 2.5, 0.3);
}

TEST(C3dRealFiles, EzC3dVicon) {
  MOCAP_SHARED_OR_SKIP(path, "c3d/ezc3d_Vicon.c3d");
  C3dFile f;
  const Status s = ReadC3d(path, &f);
  ASSERT_TRUE(s.ok()) << s.message();
  std::vector<std::string> labels;
  for (const char* n : {"gauche_ext", "gauche_int", "droite_int", "droite_ext", "avant_gauche", "avant_droit",
                        "arriere_droit", "arriere_gauche"})
    labels.push_back(std::string("boite:") + n);
  for (const char* n :
       {"ASISr",    "ASISl",   "PSISr",   "PSISl",    "STERr",     "STERl",   "STER",     "XIPH",     "T1",
        "T10",      "CLAV_SC", "CLAVm",   "CLAV_ant", "CLAV_post", "CLAVl",   "CLAV_AC",  "ACRO_tip", "SCAP_AA",
        "SCAPl",    "SCAPm",   "SCAP_CP", "SCAP_RS",  "SCAP_SA",   "SCAP_IA", "DELT",     "ARMl",     "ARMm",
        "ARMp_up",  "ARMp_do", "EPICl",   "EPICm",    "LARMm",     "LARMl",   "LARM_elb", "LARM_ant", "STYLr",
        "STYLr_up", "STYLu",   "WRIST",   "INDEX",    "LASTC",     "MEDH",    "LATH"})
    labels.push_back(std::string("Daphnee:") + n);
  EXPECT_EQ(f.markers.labels, labels);
  EXPECT_EQ(f.info.processor, "Intel");
  EXPECT_EQ(f.info.point_count, 51);
  EXPECT_FLOAT_EQ(static_cast<float>(f.info.point_scale), -0.0099999998f);
  EXPECT_EQ(f.info.point_rate, 100.0);
  EXPECT_EQ(f.info.num_frames, 580);
  EXPECT_EQ(f.info.first_frame, 1);  // ezc3d: 0 0-based
  EXPECT_EQ(f.info.last_frame, 580);
  EXPECT_EQ(f.info.units, "mm");
  EXPECT_EQ(f.info.up_axis, "Z");
  EXPECT_EQ(f.info.analog_channels, 38);
  EXPECT_EQ(f.info.analog_rate, 2000.0);
  EXPECT_EQ(f.info.analog_samples_per_frame, 20);  // 760 measurements per frame
  EXPECT_EQ(f.info.num_events, 0);
  EXPECT_EQ(f.info.Find("FORCE_PLATFORM", "USED")->numbers, std::vector<double>{0});
  EXPECT_EQ(f.info.Find("FORCE_PLATFORM", "ZERO")->numbers, (std::vector<double>{1, 0}));
  EXPECT_TRUE(f.info.Find("FORCE_PLATFORM", "CORNERS")->numbers.empty());
  EXPECT_EQ(f.info.Find("POINT", "DESCRIPTIONS")->strings.size(), 51u);
  EXPECT_EQ(f.info.Find("ANALOG", "LABELS")->strings.size(), 38u);
  EXPECT_EQ(f.info.Find("MANUFACTURER", "COMPANY")->strings.at(0), "Vicon");
  EXPECT_EQ(f.info.Find("MANUFACTURER", "SOFTWARE")->strings.at(0), "Vicon Nexus");
  EXPECT_EQ(f.info.Find("MANUFACTURER", "VERSION_LABEL")->strings.at(0), "2.4.0.91647h");
  int groups = 0;
  {
    std::vector<std::string> seen;
    for (const C3dParameter& p : f.info.parameters)
      if (std::find(seen.begin(), seen.end(), p.group) == seen.end()) seen.push_back(p.group);
    groups = static_cast<int>(seen.size());
  }
  EXPECT_EQ(groups, 9);
  // ezc3d's asserted values, in file units and axes.
  EXPECT_DOUBLE_EQ(FileMm(f, 0, 0).x(), 44.16278839111328);
  EXPECT_NEAR(FileMm(f, 0, 0).y(), -276.861938, 1e-5);
  EXPECT_NEAR(FileMm(f, 0, 0).z(), 675.696838, 1e-5);
  EXPECT_DOUBLE_EQ(FileMm(f, 579, 50).z(), 99.682586669921875);
  EXPECT_NEAR(FileChecksum(f.markers, 0.001), 42506014.918278672, 1e-3);
  // Gaps: SCAP_CP is valid in 84.1% of the frames.
  const int scap_cp = 8 + 20;
  ASSERT_EQ(f.markers.labels[scap_cp], "Daphnee:SCAP_CP");
  int valid = 0;
  for (int fr = 0; fr < 580; ++fr) valid += f.markers.valid(fr, scap_cp);
  EXPECT_NEAR(valid / 580.0, 0.841, 0.0005);
  EXPECT_TRUE(f.markers.Validate().ok());
}

TEST(C3dRealFiles, PyCgmSampleStatic) {
  MOCAP_REAL_FILE(path, "c3d/pycgm_Sample_Static.c3d");
  C3dFile f;
  const Status s = ReadC3d(path, &f);
  ASSERT_TRUE(s.ok()) << s.message();
  const std::vector<std::string> markers = {"LFHD", "RFHD", "LBHD", "RBHD", "C7",   "T10",  "CLAV", "STRN", "RBAK",
                                            "LSHO", "LELB", "LWRA", "LWRB", "LFIN", "RSHO", "RELB", "RWRA", "RWRB",
                                            "RFIN", "LASI", "RASI", "LPSI", "RPSI", "LTHI", "LKNE", "LTIB", "LANK",
                                            "LHEE", "LTOE", "RTHI", "RKNE", "RTIB", "RANK", "RHEE", "RTOE"};
  ASSERT_EQ(f.markers.num_markers(), 141);
  EXPECT_EQ(std::vector<std::string>(f.markers.labels.begin(), f.markers.labels.begin() + 35), markers);
  EXPECT_EQ(f.markers.labels[35], "HEDO");
  EXPECT_EQ(f.markers.labels[35 + 76], "*111");
  EXPECT_EQ(f.markers.labels[35 + 76 + 3], "*114");
  EXPECT_EQ(f.markers.labels[115], "LHipAngles");
  EXPECT_EQ(f.markers.labels[140], "RFootProgressAngles");
  EXPECT_EQ(f.info.point_rate, 100.0);
  EXPECT_EQ(f.info.num_frames, 275);
  EXPECT_EQ(f.info.first_frame, 1);
  EXPECT_EQ(f.info.units, "mm");
  EXPECT_EQ(f.info.Find("POINT", "ANGLE_UNITS")->strings.at(0), "deg");
  EXPECT_EQ(f.info.Find("POINT", "ANGLES")->strings.size(), 26u);
  EXPECT_EQ(f.info.analog_channels, 10);
  EXPECT_EQ(f.info.analog_rate, 100.0);
  EXPECT_EQ(f.info.analog_samples_per_frame, 1);
  EXPECT_NEAR(FileChecksum(f.markers, 0.001), 45959862.197679, 1e-3);
  const Eigen::Vector3d lfhd = FileMm(f, 0, 0);
  EXPECT_NEAR(lfhd.x(), 174.574921, 1e-5);
  EXPECT_NEAR(lfhd.y(), 324.513031, 1e-5);
  EXPECT_NEAR(lfhd.z(), 1728.943970, 1e-5);
  // A static trial: the pelvis (LASI RASI LPSI RPSI) barely moves.
  auto pelvis = [&](int fr) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (int i = 19; i < 23; ++i) c += f.markers.position(fr, i) / 4;
    return c;
  };
  EXPECT_LT((pelvis(274) - pelvis(0)).norm(), 0.02);
}

TEST(C3dRealFiles, ViconRoundTripIsBitExact) {
  MOCAP_SHARED_OR_SKIP(path, "c3d/ezc3d_Vicon.c3d");
  C3dFile original, again;
  ASSERT_TRUE(ReadC3d(path, &original).ok());
  const std::string out = testing::TempDir() + "/vicon.c3d";
  ASSERT_TRUE(WriteC3d(out, original.markers).ok());
  ASSERT_TRUE(ReadC3d(out, &again).ok());
  ExpectSameSamples(original.markers, again.markers, 0.0);
  EXPECT_EQ(again.markers.first_frame, original.markers.first_frame);
  EXPECT_EQ(again.markers.frame_rate, original.markers.frame_rate);
  EXPECT_NEAR(FileChecksum(again.markers, 0.001), 42506014.918278672, 1e-3);
}

}  // namespace
}  // namespace mocap
