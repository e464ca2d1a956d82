// C3D reader and writer. Layout (www.c3d.org, "The C3D file format"):
//   block 1        header, 256 16-bit words
//   block P..      parameter section (P = byte 0 of the file): 4 bytes (two
//                  reserved, block count, processor type 83 + n), then groups
//                  and parameters, each: int8 name length (negative = locked),
//                  int8 id (negative = group, positive = parameter of group
//                  |id|), name, int16 offset from that word to the next item
//                  (0 = last), then for a parameter: int8 type, uint8 number
//                  of dimensions, dimensions, data; uint8 description length,
//                  description.
//   block D..      frames: per frame, points (x, y, z, residual word) then
//                  analog samples.
#include "data/c3d.h"

#include <algorithm>
#include <bit>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>

#include "data/io.h"

namespace mocap {
namespace {

constexpr size_t kBlockBytes = 512;
constexpr uint8_t kC3dKey = 0x50;

enum class Processor { kIntel = 84, kDec = 85, kMips = 86 };

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool SameName(const std::string& a, const std::string& b) { return Lower(a) == Lower(b); }

std::string TrimRight(std::string s) {
  while (!s.empty() && (s.back() == ' ' || s.back() == '\0')) s.pop_back();
  return s;
}

std::string Trim(std::string s) {
  s = TrimRight(std::move(s));
  size_t i = 0;
  while (i < s.size() && s[i] == ' ') ++i;
  return s.substr(i);
}

// A file's text as it may appear in a one-line message.
std::string Printable(const std::string& s) {
  std::string out;
  for (char c : s) out += std::isprint(static_cast<unsigned char>(c)) ? c : '?';
  return out;
}

std::string Number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

// metres per file unit, or 0 for an unknown unit.
double MetresPerUnit(const std::string& units) {
  const std::string u = Lower(Trim(units));
  if (u == "mm") return 0.001;
  if (u == "cm") return 0.01;
  if (u == "dm") return 0.1;
  if (u == "m") return 1.0;
  if (u == "in") return 0.0254;
  return 0.0;
}

// The inverse of C3dFileFromWorld without the unit factor.
Eigen::Vector3d WorldAxesFromFile(double x, double y, double z, char up) {
  switch (up) {
    case 'X':
      return {y, x, -z};
    case 'Y':
      return {x, y, z};
    default:
      return {x, z, -y};
  }
}

// Numbers in the file's byte order. Intel: little-endian IEEE; DEC:
// little-endian integers, VAX F-floating reals; SGI/MIPS: big-endian IEEE.
class Decoder {
 public:
  explicit Decoder(Processor p) : processor_(p) {}

  uint16_t U16(const uint8_t* b) const {
    if (processor_ == Processor::kMips) return static_cast<uint16_t>(b[0] << 8 | b[1]);
    return static_cast<uint16_t>(b[1] << 8 | b[0]);
  }
  int16_t I16(const uint8_t* b) const { return static_cast<int16_t>(U16(b)); }

  float F32(const uint8_t* b) const {
    switch (processor_) {
      case Processor::kIntel:
        return std::bit_cast<float>(static_cast<uint32_t>(b[0]) | static_cast<uint32_t>(b[1]) << 8 |
                                    static_cast<uint32_t>(b[2]) << 16 | static_cast<uint32_t>(b[3]) << 24);
      case Processor::kMips:
        return std::bit_cast<float>(static_cast<uint32_t>(b[3]) | static_cast<uint32_t>(b[2]) << 8 |
                                    static_cast<uint32_t>(b[1]) << 16 | static_cast<uint32_t>(b[0]) << 24);
      case Processor::kDec:
        return DecFloat(b);
    }
    return 0.0f;
  }

 private:
  // VAX F-floating: two little-endian 16-bit words, the first holding sign,
  // 8-bit exponent (bias 128) and the high fraction bits, the second the low
  // fraction bits; the value is 0.1fff...(binary) x 2^(e-128), i.e. with the
  // words swapped the bit pattern reads as IEEE (1.fff x 2^(e-127)) times 4.
  // Decoded exactly with ldexp: exponents 255 and 1..2 fall outside IEEE's
  // normal range before the division. e = 0: zero, or with the sign set the
  // "reserved operand", which has no value (NaN).
  static float DecFloat(const uint8_t* b) {
    const uint32_t bits = static_cast<uint32_t>(b[1]) << 24 | static_cast<uint32_t>(b[0]) << 16 |
                          static_cast<uint32_t>(b[3]) << 8 | static_cast<uint32_t>(b[2]);
    const int exponent = static_cast<int>(bits >> 23 & 0xFF);
    const bool negative = bits >> 31;
    if (exponent == 0) return negative ? std::numeric_limits<float>::quiet_NaN() : 0.0f;
    const double magnitude = std::ldexp(1.0 + static_cast<double>(bits & 0x7FFFFF) / 8388608.0, exponent - 129);
    return static_cast<float>(negative ? -magnitude : magnitude);
  }

  Processor processor_;
};

struct RawParameter {
  int group_id = 0;
  C3dParameter parameter;
};

// Walks the parameter section starting at byte `start` (block `first_block`).
// Items must lie inside the file; the walk stops at a zero name length, a zero
// offset, or the end of the section's declared blocks.
Status ParseParameters(const std::string& name, const uint8_t* data, size_t size, size_t start, int first_block,
                       const Decoder& dec, std::vector<C3dParameter>* out) {
  const size_t declared_blocks = data[start + 2];
  size_t section_end = size;
  if (declared_blocks > 0) section_end = std::min(size, start + declared_blocks * kBlockBytes);
  auto place = [&](size_t at) {
    return "parameter section, block " + std::to_string(first_block + (at - start) / kBlockBytes);
  };

  std::vector<std::pair<int, std::string>> groups;
  std::vector<RawParameter> raw;
  size_t pos = start + 4;
  while (pos + 2 <= section_end) {
    const int name_length = static_cast<int8_t>(data[pos]);
    const int id = static_cast<int8_t>(data[pos + 1]);
    if (name_length == 0) break;
    const size_t n = static_cast<size_t>(std::abs(name_length));
    const size_t offset_at = pos + 2 + n;
    if (offset_at + 2 > size) return FileError(name, place(pos), "item runs past the end of the file");
    const std::string item_name(reinterpret_cast<const char*>(data + pos + 2), n);
    const std::string what = (id < 0 ? "group '" : "parameter '") + Printable(item_name) + "'";
    // Read unsigned: an item may exceed 32767 bytes, and no item points backwards.
    const size_t offset = dec.U16(data + offset_at);
    const bool last = offset == 0;
    const size_t next = offset_at + offset;
    if (!last && next > size) return FileError(name, place(pos), what + " points past the end of the file");
    const size_t bound = last ? size : next;
    auto description_at = [&](size_t at) {
      if (at >= bound) return std::string();
      const size_t len = std::min<size_t>(data[at], bound - at - 1);
      return TrimRight(std::string(reinterpret_cast<const char*>(data + at + 1), len));
    };

    if (id < 0) {
      groups.emplace_back(-id, item_name);
    } else if (id > 0) {
      if (offset_at + 4 > bound) return FileError(name, place(pos), what + " is cut short");
      RawParameter r;
      r.group_id = id;
      C3dParameter& p = r.parameter;
      p.name = item_name;
      p.type = static_cast<int8_t>(data[offset_at + 2]);
      const size_t num_dims = data[offset_at + 3];
      const size_t dims_at = offset_at + 4;
      if (dims_at + num_dims > bound) return FileError(name, place(pos), what + " is cut short");
      size_t element_bytes = 0;
      switch (p.type) {
        case -1:
        case 1:
          element_bytes = 1;
          break;
        case 2:
          element_bytes = 2;
          break;
        case 4:
          element_bytes = 4;
          break;
        default:
          return FileError(name, place(pos),
                           what + " has unknown type " + std::to_string(p.type) + " (expected -1, 1, 2 or 4)");
      }
      const size_t data_at = dims_at + num_dims;
      const size_t available = bound - data_at;
      // The product of up to 255 dimensions of up to 255 each: a zero makes it
      // empty; otherwise stop as soon as it exceeds what the file holds.
      for (size_t i = 0; i < num_dims; ++i) p.dimensions.push_back(data[dims_at + i]);
      size_t count = 1;
      if (std::find(p.dimensions.begin(), p.dimensions.end(), 0) != p.dimensions.end()) count = 0;
      for (size_t i = 0; i < num_dims && count > 0; ++i) {
        count *= p.dimensions[i];
        if (count * element_bytes > available)
          return FileError(name, place(pos), what + " holds more data than the file has");
      }
      const uint8_t* v = data + data_at;
      if (p.type == -1) {
        const size_t width = num_dims == 0 ? 1 : p.dimensions[0];
        if (width > 0)
          for (size_t c = 0; c < count / width; ++c)
            p.strings.push_back(TrimRight(std::string(reinterpret_cast<const char*>(v + c * width), width)));
      } else {
        p.numbers.reserve(count);
        for (size_t i = 0; i < count; ++i) {
          if (p.type == 1) p.numbers.push_back(static_cast<int8_t>(v[i]));
          if (p.type == 2) p.numbers.push_back(dec.I16(v + 2 * i));
          if (p.type == 4) p.numbers.push_back(dec.F32(v + 4 * i));
        }
      }
      p.description = description_at(data_at + count * element_bytes);
      raw.push_back(std::move(r));
    }
    // id 0 belongs to nothing: skipped.
    if (last) break;
    pos = next;
  }

  out->clear();
  out->reserve(raw.size());
  for (RawParameter& r : raw) {
    for (const auto& [gid, gname] : groups)
      if (gid == r.group_id) {
        r.parameter.group = gname;
        break;
      }
    out->push_back(std::move(r.parameter));
  }
  return Status::Ok();
}

// A count stored as int16 but meant as unsigned (POINT:USED, FRAMES, ...), or a float.
bool CountParameter(const C3dParameter* p, double* value) {
  if (p == nullptr || p->numbers.empty()) return false;
  double v = p->numbers[0];
  if (p->type == 2 && v < 0) v += 65536;
  if (p->type == 1 && v < 0) v += 256;
  *value = v;
  return true;
}

bool FirstNumber(const C3dParameter* p, double* value) {
  if (p == nullptr || p->numbers.empty()) return false;
  *value = p->numbers[0];
  return true;
}

// TRIAL:ACTUAL_START_FIELD / ACTUAL_END_FIELD: two uint16 words, low first.
bool LongField(const C3dParameter* p, uint64_t* value) {
  if (p == nullptr || p->type != 2 || p->numbers.size() < 2) return false;
  const auto word = [](double v) { return static_cast<uint64_t>(static_cast<uint16_t>(static_cast<int>(v))); };
  *value = word(p->numbers[0]) | word(p->numbers[1]) << 16;
  return true;
}

}  // namespace

const C3dParameter* C3dInfo::Find(const std::string& group, const std::string& name) const {
  for (const C3dParameter& p : parameters)
    if (SameName(p.name, name) && SameName(p.group, group)) return &p;
  return nullptr;
}

Eigen::Vector3d C3dFileFromWorld(const Eigen::Vector3d& point_in_world, const std::string& up_axis,
                                 double metres_per_unit) {
  const Eigen::Vector3d& w = point_in_world;
  Eigen::Vector3d f;
  if (up_axis == "X")
    f = {w.y(), w.x(), -w.z()};
  else if (up_axis == "Y")
    f = w;
  else
    f = {w.x(), -w.z(), w.y()};
  return f / metres_per_unit;
}

Status ParseC3d(const std::string& name, const uint8_t* data, size_t size, C3dFile* out,
                const C3dReadOptions& options) {
  *out = C3dFile();
  C3dInfo& info = out->info;
  if (!options.up_axis.empty() && options.up_axis != "X" && options.up_axis != "Y" && options.up_axis != "Z")
    return FileError(name, "read options", "up axis '" + Printable(options.up_axis) + "' is not X, Y or Z");

  // --- header and parameter section ---
  if (size < kBlockBytes)
    return FileError(name, "header", "file is " + std::to_string(size) + " bytes, shorter than the 512-byte header");
  if (data[1] != kC3dKey) {
    char found[8];
    std::snprintf(found, sizeof found, "0x%02X", data[1]);
    return FileError(name, "header", std::string("not a C3D file (second byte is ") + found + ", expected 0x50)");
  }
  const int parameter_block = data[0];
  if (parameter_block < 2)
    return FileError(name, "header",
                     "parameter section block is " + std::to_string(parameter_block) + " (it must follow the header)");
  const size_t parameter_start = static_cast<size_t>(parameter_block - 1) * kBlockBytes;
  const std::string parameter_place = "parameter section, block " + std::to_string(parameter_block);
  if (parameter_start + 4 > size)
    return FileError(name, parameter_place, "starts past the end of the file (" + std::to_string(size) + " bytes)");
  const int processor_code = data[parameter_start + 3];
  if (processor_code < 84 || processor_code > 86)
    return FileError(
        name, parameter_place,
        "unknown processor type " + std::to_string(processor_code) + " (expected 84 Intel, 85 DEC or 86 SGI/MIPS)");
  const Processor processor = static_cast<Processor>(processor_code);
  info.processor = processor == Processor::kIntel ? "Intel" : processor == Processor::kDec ? "DEC" : "SGI/MIPS";
  const Decoder dec(processor);
  MOCAP_RETURN_IF_ERROR(ParseParameters(name, data, size, parameter_start, parameter_block, dec, &info.parameters));

  // Header words, numbered from 1 as in the specification.
  auto word = [&](int n) { return dec.U16(data + 2 * (n - 1)); };
  auto header_float = [&](int n) { return dec.F32(data + 2 * (n - 1)); };
  auto find = [&](const char* g, const char* p) { return info.Find(g, p); };

  // A 16-bit count: the parameter when present (whole, 0..65535), else the header word.
  auto count = [&](const char* g, const char* p, int header_value, int* out_count) {
    double v = 0.0;
    *out_count = header_value;
    if (!CountParameter(find(g, p), &v)) return Status::Ok();
    if (!(v >= 0.0 && v <= 65535.0) || v != std::floor(v))
      return FileError(name, std::string(g) + ":" + p, "count " + Number(v) + " is not a whole number in 0..65535");
    *out_count = static_cast<int>(v);
    return Status::Ok();
  };

  // --- counts, rates, storage ---
  double value = 0.0;
  MOCAP_RETURN_IF_ERROR(count("POINT", "USED", word(2), &info.point_count));
  double scale = header_float(7);
  if (FirstNumber(find("POINT", "SCALE"), &value)) scale = value;
  info.point_scale = scale;
  if (!std::isfinite(scale) || scale == 0.0)
    return FileError(name, "POINT:SCALE",
                     "scale is " + Number(scale) + " (negative for float data, positive for integer data)");
  info.float_storage = scale < 0;
  double rate = header_float(11);
  if (FirstNumber(find("POINT", "RATE"), &value)) rate = value;
  info.point_rate = rate;
  if (!(rate > 0.0) || !std::isfinite(rate))
    return FileError(name, "POINT:RATE", "frame rate must be positive and finite, got " + Number(rate));

  // Frames: see the header comment for the order.
  const uint64_t header_first = word(4), header_last = word(5);
  uint64_t frames = header_last >= header_first ? header_last - header_first + 1 : 0;
  const C3dParameter* frames_param = find("POINT", "FRAMES");
  double frames_value = 0.0;
  const bool has_frames = CountParameter(frames_param, &frames_value);
  if (has_frames) {
    if (!(frames_value >= 0.0) || frames_value > 4294967295.0)
      return FileError(name, "POINT:FRAMES", "frame count " + Number(frames_value) + " is out of range");
    frames = static_cast<uint64_t>(frames_value);
  }
  uint64_t first = header_first;
  uint64_t trial_start = 0, trial_end = 0;
  const bool has_trial = LongField(find("TRIAL", "ACTUAL_START_FIELD"), &trial_start) &&
                         LongField(find("TRIAL", "ACTUAL_END_FIELD"), &trial_end) && trial_end >= trial_start;
  bool has_long = false;
  uint64_t long_frames = 0;
  if (has_trial) {
    has_long = true;
    long_frames = trial_end - trial_start + 1;
    first = trial_start;
  } else if (FirstNumber(find("POINT", "LONG_FRAMES"), &value) && value >= 0.0 && value <= 4294967295.0) {
    has_long = true;
    long_frames = static_cast<uint64_t>(value);
  }
  if (has_long && (!has_frames || long_frames > 65535)) frames = long_frames;

  // Analog channels, only to skip their bytes.
  if (find("ANALOG", "USED") != nullptr) {
    MOCAP_RETURN_IF_ERROR(count("ANALOG", "USED", 0, &info.analog_channels));
    if (FirstNumber(find("ANALOG", "RATE"), &value)) {
      info.analog_rate = value;
    } else {
      info.analog_rate = word(10) * rate;
    }
    if (info.analog_channels > 0) {
      const double ratio = info.analog_rate / rate;
      if (!std::isfinite(ratio) || ratio < 0.5 || ratio > 65535.0 || std::abs(ratio - std::round(ratio)) > 1e-3)
        return FileError(name, "ANALOG:RATE",
                         "analog rate " + Number(info.analog_rate) + " Hz is not a whole multiple of the point rate " +
                             Number(rate) + " Hz");
      info.analog_samples_per_frame = static_cast<int>(std::lround(ratio));
    }
  } else {
    // No ANALOG group: header word 3 = channels x samples per frame, word 10 = samples.
    const int per_frame = word(10);
    info.analog_samples_per_frame = word(3) > 0 ? std::max(per_frame, 1) : 0;
    info.analog_channels = word(3) > 0 ? word(3) / info.analog_samples_per_frame : 0;
    info.analog_rate = info.analog_samples_per_frame * rate;
  }
  if (!count("EVENT", "USED", word(151), &info.num_events).ok()) info.num_events = word(151);  // events are not used

  // --- units and axes ---
  const C3dParameter* units = find("POINT", "UNITS");
  info.units = units && !units->strings.empty() && !Trim(units->strings[0]).empty() ? Trim(units->strings[0]) : "mm";
  const double metres_per_unit = MetresPerUnit(info.units);
  if (metres_per_unit == 0.0)
    return FileError(name, "POINT:UNITS",
                     "unknown unit '" + Printable(info.units) + "' (expected mm, cm, dm, m or in)");
  info.up_axis = "Z";
  if (!options.up_axis.empty()) {
    info.up_axis = options.up_axis;
  } else if (const C3dParameter* y_screen = find("POINT", "Y_SCREEN"); y_screen && !y_screen->strings.empty()) {
    const std::string s = Trim(y_screen->strings[0]);
    if (!s.empty()) {
      const char axis = static_cast<char>(std::toupper(static_cast<unsigned char>(s.back())));
      if (axis == 'X' || axis == 'Y' || axis == 'Z') info.up_axis = std::string(1, axis);
    }
  }

  // --- data size, checked before anything is allocated ---
  int data_start = 0;
  MOCAP_RETURN_IF_ERROR(count("POINT", "DATA_START", word(9), &data_start));
  const uint64_t value_bytes = info.float_storage ? 4 : 2;
  const uint64_t point_bytes = 4 * value_bytes;
  const uint64_t frame_bytes =
      static_cast<uint64_t>(info.point_count) * point_bytes +
      static_cast<uint64_t>(info.analog_channels) * info.analog_samples_per_frame * value_bytes;
  size_t data_offset = 0;
  if (frame_bytes > 0 && frames > 0) {
    const std::string data_place = "data section, block " + std::to_string(data_start);
    if (data_start < 2) return FileError(name, data_place, "the data must start after the header");
    data_offset = static_cast<size_t>(data_start - 1) * kBlockBytes;
    const uint64_t after = data_offset < size ? size - data_offset : 0;
    // Divided rather than multiplied: frames x frame bytes can exceed 64 bits.
    if (frames > after / frame_bytes)
      return FileError(name, data_place,
                       std::to_string(frames) + " frames of " + std::to_string(info.point_count) + " points and " +
                           std::to_string(static_cast<uint64_t>(info.analog_channels) * info.analog_samples_per_frame) +
                           " analog samples need " +
                           Number(static_cast<double>(frames) * static_cast<double>(frame_bytes)) + " bytes, but " +
                           std::to_string(after) + " follow (file truncated or counts wrong)");
  }
  // With nothing stored per frame the file cannot back a frame count, and a
  // lying one would make every reader of the result loop over empty frames
  // (fuzzing found 855 million in a 676-byte file): at most the 16-bit header's range.
  if (frame_bytes == 0 && frames > 65535)
    return FileError(name, "POINT:FRAMES",
                     std::to_string(frames) +
                         " frames but no point or analog data to hold them (at most 65535 "
                         "frames without data)");

  // Only now, so that a lying count is reported as not fitting the file.
  if (first + frames > static_cast<uint64_t>(std::numeric_limits<int>::max()))
    return FileError(
        name, "POINT:FRAMES",
        "frames " + std::to_string(first) + ".." + std::to_string(first + frames - 1) + " exceed the supported range");
  info.num_frames = static_cast<int>(frames);
  info.first_frame = static_cast<int>(first);
  info.last_frame = static_cast<int>(first + frames) - 1;

  // --- labels ---
  std::vector<std::string> labels;
  for (int k = 1;; ++k) {
    const C3dParameter* p = find("POINT", k == 1 ? "LABELS" : ("LABELS" + std::to_string(k)).c_str());
    if (p == nullptr) break;
    labels.insert(labels.end(), p->strings.begin(), p->strings.end());
    if (labels.size() >= static_cast<size_t>(info.point_count)) break;
  }
  if (labels.size() < static_cast<size_t>(info.point_count))
    return FileError(
        name, "POINT:LABELS",
        std::to_string(labels.size()) + " labels for POINT:USED = " + std::to_string(info.point_count) + " points");
  labels.resize(info.point_count);

  // --- points ---
  MarkerTrajectories& m = out->markers;
  m.frame_rate = rate;
  m.first_frame = info.first_frame;
  m.source_units = info.units;
  m.source_up_axis = info.up_axis;
  m.Resize(info.num_frames, info.point_count);
  m.labels = std::move(labels);
  const char up = info.up_axis[0];
  // Integer data times the scale in float precision: the file's values are
  // then exactly representable as floats and a float write reproduces them.
  const float int_scale = static_cast<float>(scale);
  const int markers = info.point_count;
  // Residual 0 on a valid point marks it interpolated or computed (the C3D
  // convention; we write filled samples so), a positive one measured. A file
  // whose valid points all have residual 0 does not use the convention: its
  // points are read as measured.
  bool any_positive = false;
  for (int f = 0; f < info.num_frames && !any_positive; ++f) {
    const uint8_t* frame = data + data_offset + static_cast<size_t>(f) * frame_bytes;
    for (int i = 0; i < markers && !any_positive; ++i) {
      const uint8_t* p = frame + static_cast<size_t>(i) * point_bytes;
      any_positive = info.float_storage ? dec.F32(p + 12) > 0.0f : (dec.I16(p + 6) >= 0 && (dec.I16(p + 6) & 0xFF) > 0);
    }
  }
  for (int f = 0; f < info.num_frames; ++f) {
    const uint8_t* frame = data + data_offset + static_cast<size_t>(f) * frame_bytes;
    for (int i = 0; i < markers; ++i) {
      const uint8_t* p = frame + static_cast<size_t>(i) * point_bytes;
      float x, y, z;
      bool filled = false;
      if (info.float_storage) {
        // The residual float's integer part packs camera mask and residual;
        // only its sign matters here. NaN says nothing valid either.
        const float residual = dec.F32(p + 12);
        if (!(residual >= 0.0f)) continue;
        filled = any_positive && residual == 0.0f;
        x = dec.F32(p);
        y = dec.F32(p + 4);
        z = dec.F32(p + 8);
        if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z))
          return FileError(name, "frame " + std::to_string(f) + " marker '" + Printable(m.labels[i]) + "'",
                           "coordinate is not finite");
      } else {
        // High byte camera mask, low byte residual; negative word = invalid.
        if (dec.I16(p + 6) < 0) continue;
        filled = any_positive && (dec.I16(p + 6) & 0xFF) == 0;
        x = static_cast<float>(dec.I16(p)) * int_scale;
        y = static_cast<float>(dec.I16(p + 2)) * int_scale;
        z = static_cast<float>(dec.I16(p + 4)) * int_scale;
      }
      const size_t index = m.Index(f, i);
      m.positions[index] = WorldAxesFromFile(x, y, z, up) * metres_per_unit;
      m.states[index] = filled ? SampleState::kFilled : SampleState::kMeasured;
    }
  }
  return Status::Ok();
}

Status ReadC3d(const std::string& path, C3dFile* out, const C3dReadOptions& options) {
  std::vector<uint8_t> bytes;
  MOCAP_RETURN_IF_ERROR(ReadFileBytes(path, &bytes));
  return ParseC3d(path, bytes.data(), bytes.size(), out, options);
}

// ---------------------------------------------------------------- writer ---
namespace {

void PutU16(std::string* s, uint16_t v) {
  s->push_back(static_cast<char>(v & 0xFF));
  s->push_back(static_cast<char>(v >> 8));
}

void PutF32(std::string* s, float v) {
  const uint32_t bits = std::bit_cast<uint32_t>(v);
  for (int k = 0; k < 4; ++k) s->push_back(static_cast<char>(bits >> (8 * k) & 0xFF));
}

void SetU16(std::string* s, size_t at, uint16_t v) {
  (*s)[at] = static_cast<char>(v & 0xFF);
  (*s)[at + 1] = static_cast<char>(v >> 8);
}

void SetF32(std::string* s, size_t at, float v) {
  const uint32_t bits = std::bit_cast<uint32_t>(v);
  for (int k = 0; k < 4; ++k) (*s)[at + k] = static_cast<char>(bits >> (8 * k) & 0xFF);
}

// Builds the items of an Intel parameter section (without its 4-byte header).
class ParameterWriter {
 public:
  void Group(int id, const std::string& name, const std::string& description) {
    std::string body;
    Description(&body, description);
    Item(static_cast<int8_t>(-id), name, body);
  }
  void Int16(int group, const std::string& name, const std::vector<int>& values, std::vector<int> dims,
             const std::string& description) {
    std::string data;
    for (int v : values) PutU16(&data, static_cast<uint16_t>(v));
    Parameter(group, name, 2, dims, data, description);
  }
  void Float(int group, const std::string& name, float value, const std::string& description) {
    std::string data;
    PutF32(&data, value);
    Parameter(group, name, 4, {}, data, description);
  }
  // A char matrix [width, count] (or [width] for a single string).
  void Strings(int group, const std::string& name, const std::vector<std::string>& strings, int width, bool matrix,
               const std::string& description) {
    std::string data;
    for (const std::string& s : strings) {
      std::string padded = s.substr(0, width);
      padded.resize(width, ' ');
      data += padded;
    }
    std::vector<int> dims = {width};
    if (matrix) dims.push_back(static_cast<int>(strings.size()));
    Parameter(group, name, -1, dims, data, description);
  }
  // The items; the last item's offset is 0, as the specification says.
  std::string Finish() {
    if (last_offset_at_ != std::string::npos) SetU16(&bytes_, last_offset_at_, 0);
    return bytes_;
  }

 private:
  static void Description(std::string* body, const std::string& description) {
    const std::string d = description.substr(0, 255);
    body->push_back(static_cast<char>(d.size()));
    *body += d;
  }
  void Parameter(int group, const std::string& name, int type, const std::vector<int>& dims, const std::string& data,
                 const std::string& description) {
    std::string body;
    body.push_back(static_cast<char>(static_cast<int8_t>(type)));
    body.push_back(static_cast<char>(dims.size()));
    for (int d : dims) body.push_back(static_cast<char>(static_cast<uint8_t>(d)));
    body += data;
    Description(&body, description);
    Item(static_cast<int8_t>(group), name, body);
  }
  void Item(int8_t id, const std::string& name, const std::string& body) {
    bytes_.push_back(static_cast<char>(name.size()));
    bytes_.push_back(static_cast<char>(id));
    bytes_ += name;
    last_offset_at_ = bytes_.size();
    // From the offset word to the next item (checked to fit in 16 bits by the caller).
    PutU16(&bytes_, static_cast<uint16_t>(2 + body.size()));
    bytes_ += body;
  }

  std::string bytes_;
  size_t last_offset_at_ = std::string::npos;
};

constexpr int kPointGroup = 1, kAnalogGroup = 2, kTrialGroup = 3;

// LABELS, LABELS2, ... (or DESCRIPTIONS, ...): at most 255 strings each, and
// at most ~32000 bytes so the item offset stays a positive int16 for readers
// that read it signed.
void WriteStringList(ParameterWriter* w, const std::string& base, const std::vector<std::string>& strings, int width,
                     const std::string& description) {
  const size_t per_item = std::min<size_t>(255, std::max<size_t>(1, 32000 / std::max(width, 1)));
  size_t begin = 0;
  int k = 1;
  do {
    const size_t end = std::min(strings.size(), begin + per_item);
    const std::vector<std::string> chunk(strings.begin() + begin, strings.begin() + end);
    w->Strings(kPointGroup, k == 1 ? base : base + std::to_string(k), chunk, width, true, description);
    begin = end;
    ++k;
  } while (begin < strings.size());
}

std::string BuildParameters(const MarkerTrajectories& markers, const C3dWriteOptions& options, int data_start) {
  const int n = markers.num_markers();
  const int64_t first = std::max(markers.first_frame, 1);
  const int64_t last = first + markers.num_frames - 1;
  int width = 1;
  for (const std::string& l : markers.labels) width = std::max<int>(width, static_cast<int>(l.size()));

  ParameterWriter w;
  w.Group(kPointGroup, "POINT", "3-D point parameters");
  w.Int16(kPointGroup, "USED", {n}, {}, "Number of points");
  w.Float(kPointGroup, "SCALE", -1.0f, "Negative: float storage");
  w.Float(kPointGroup, "RATE", static_cast<float>(markers.frame_rate), "Frames per second");
  w.Int16(kPointGroup, "FRAMES", {std::min(markers.num_frames, 65535)}, {}, "Number of frames (65535: see TRIAL)");
  w.Float(kPointGroup, "LONG_FRAMES", static_cast<float>(markers.num_frames), "Number of frames");
  w.Int16(kPointGroup, "DATA_START", {data_start}, {}, "First block of the 3-D data");
  w.Strings(kPointGroup, "UNITS", {options.units}, static_cast<int>(options.units.size()), false,
            "Units of the point coordinates");
  WriteStringList(&w, "LABELS", markers.labels, width, "Point labels");
  WriteStringList(&w, "DESCRIPTIONS", std::vector<std::string>(n), 1, "Point descriptions");
  w.Strings(kPointGroup, "X_SCREEN", {options.up_axis == "X" ? "+Y" : "+X"}, 2, false, "Screen right axis");
  w.Strings(kPointGroup, "Y_SCREEN", {"+" + options.up_axis}, 2, false, "Screen up axis");
  w.Group(kAnalogGroup, "ANALOG", "Analog data parameters");
  w.Int16(kAnalogGroup, "USED", {0}, {}, "Number of analog channels");
  w.Float(kAnalogGroup, "RATE", static_cast<float>(markers.frame_rate), "Analog samples per second");
  w.Group(kTrialGroup, "TRIAL", "Trial parameters");
  const auto words = [](int64_t v) {
    return std::vector<int>{static_cast<int>(v & 0xFFFF), static_cast<int>(v >> 16 & 0xFFFF)};
  };
  w.Int16(kTrialGroup, "ACTUAL_START_FIELD", words(first), {2}, "First frame (low, high word)");
  w.Int16(kTrialGroup, "ACTUAL_END_FIELD", words(last), {2}, "Last frame (low, high word)");
  return w.Finish();
}

}  // namespace

Status SerializeC3d(const std::string& name, const MarkerTrajectories& markers, const C3dWriteOptions& options,
                    std::string* bytes) {
  bytes->clear();
  if (Status s = markers.Validate(); !s.ok()) return FileError(name, "markers", s.message());
  const double metres_per_unit = MetresPerUnit(options.units);
  if (metres_per_unit == 0.0 || options.units != Trim(options.units) || options.units.size() > 255)
    return FileError(name, "write options",
                     "unknown unit '" + Printable(options.units) + "' (expected mm, cm, dm, m or in)");
  if (options.up_axis != "X" && options.up_axis != "Y" && options.up_axis != "Z")
    return FileError(name, "write options", "up axis '" + Printable(options.up_axis) + "' is not X, Y or Z");
  if (markers.num_markers() > 65535)
    return FileError(name, "POINT:USED", std::to_string(markers.num_markers()) + " markers; C3D holds at most 65535");
  for (const std::string& l : markers.labels)
    if (l.size() > 255)
      return FileError(name, "POINT:LABELS", "label '" + Printable(l.substr(0, 40)) + "...' is over 255 characters");
  if (!(markers.frame_rate <= std::numeric_limits<float>::max()))
    return FileError(name, "POINT:RATE", "frame rate beyond float range");

  // Parameter section size does not depend on the DATA_START value: build
  // once to size it, then with the real block number.
  const size_t param_bytes = 4 + BuildParameters(markers, options, 0).size();
  const size_t param_blocks = (param_bytes + kBlockBytes - 1) / kBlockBytes;
  if (param_blocks > 255)
    return FileError(name, "parameter section",
                     std::to_string(param_blocks) + " blocks needed; C3D allows at most 255");
  const int data_start = 2 + static_cast<int>(param_blocks);
  const std::string items = BuildParameters(markers, options, data_start);

  const int64_t first = std::max(markers.first_frame, 1);
  const int64_t last = first + markers.num_frames - 1;
  std::string& out = *bytes;
  out.assign(kBlockBytes * (1 + param_blocks), '\0');
  // Header (words numbered from 1).
  out[0] = 2;
  out[1] = static_cast<char>(kC3dKey);
  SetU16(&out, 2, static_cast<uint16_t>(markers.num_markers()));
  SetU16(&out, 4, 0);  // analog measurements per frame
  SetU16(&out, 6, static_cast<uint16_t>(std::min<int64_t>(first, 65535)));
  SetU16(&out, 8, static_cast<uint16_t>(std::clamp<int64_t>(last, 0, 65535)));
  SetU16(&out, 10, 0);  // maximum interpolation gap
  SetF32(&out, 12, -1.0f);
  SetU16(&out, 16, static_cast<uint16_t>(data_start));
  SetU16(&out, 18, 1);  // analog samples per frame (no channels)
  SetF32(&out, 20, static_cast<float>(markers.frame_rate));
  SetU16(&out, 2 * 149, 12345);  // word 150: 4-character event labels
  SetU16(&out, 2 * 150, 0);      // word 151: no events
  // Parameter section.
  out[kBlockBytes + 0] = 1;
  out[kBlockBytes + 1] = static_cast<char>(kC3dKey);
  out[kBlockBytes + 2] = static_cast<char>(param_blocks);
  out[kBlockBytes + 3] = static_cast<char>(Processor::kIntel);
  std::copy(items.begin(), items.end(), out.begin() + kBlockBytes + 4);

  // Points, in file units and axes.
  const int n = markers.num_markers();
  out.reserve(out.size() + static_cast<size_t>(markers.num_frames) * n * 16 + kBlockBytes);
  for (int f = 0; f < markers.num_frames; ++f)
    for (int i = 0; i < n; ++i) {
      const size_t index = markers.Index(f, i);
      if (markers.states[index] == SampleState::kMissing) {
        for (int k = 0; k < 3; ++k) PutF32(&out, 0.0f);
        PutF32(&out, -1.0f);
        continue;
      }
      const Eigen::Vector3d p = C3dFileFromWorld(markers.positions[index], options.up_axis, metres_per_unit);
      if (!(p.cwiseAbs().maxCoeff() <= std::numeric_limits<float>::max())) {
        bytes->clear();
        return FileError(name, "frame " + std::to_string(f) + " marker '" + Printable(markers.labels[i]) + "'",
                         "coordinate beyond float range in " + options.units);
      }
      for (int k = 0; k < 3; ++k) PutF32(&out, static_cast<float>(p[k]));
      // Residual 0: interpolated (filled); 1 (x |POINT:SCALE|, 1 unit): measured or filtered from measured.
      PutF32(&out, markers.states[index] == SampleState::kFilled ? 0.0f : 1.0f);
    }
  out.resize((out.size() + kBlockBytes - 1) / kBlockBytes * kBlockBytes, '\0');
  return Status::Ok();
}

std::string SerializeC3d(const MarkerTrajectories& markers, const C3dWriteOptions& options) {
  std::string bytes;
  if (!SerializeC3d("C3D", markers, options, &bytes).ok()) return std::string();
  return bytes;
}

Status WriteC3d(const std::string& path, const MarkerTrajectories& markers, const C3dWriteOptions& options) {
  std::string bytes;
  MOCAP_RETURN_IF_ERROR(SerializeC3d(path, markers, options, &bytes));
  return WriteFileAtomic(path, bytes);
}

}  // namespace mocap
