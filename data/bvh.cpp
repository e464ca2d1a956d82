#include "data/bvh.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <string_view>
#include <unordered_map>
#include <utility>

#include "data/io.h"
#include "data/kinematics.h"
#include "data/rotation.h"

namespace mocap {

namespace {

constexpr double kDegrees = 180.0 / M_PI;
constexpr double kCmuMetresPerUnit = 0.056444;
// frames x joints above this is refused before allocating (about 1.9 GB of
// samples); a long real clip, 31 joints x 100k frames, is 3.1M.
constexpr uint64_t kMaxSamples = uint64_t{1} << 25;

constexpr BvhChannel kAllChannels[] = {BvhChannel::kXposition, BvhChannel::kYposition, BvhChannel::kZposition,
                                       BvhChannel::kXrotation, BvhChannel::kYrotation, BvhChannel::kZrotation};

bool IsRotation(BvhChannel c) { return c >= BvhChannel::kXrotation; }
// 0, 1, 2 for X, Y, Z.
int Axis(BvhChannel c) { return static_cast<int>(c) % 3; }

bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v'; }
bool IsBlank(char c) { return c == ' ' || c == '\t' || c == '\f' || c == '\v'; }

bool EqualsIgnoreCase(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    char x = a[i], y = b[i];
    if (x >= 'A' && x <= 'Z') x = static_cast<char>(x - 'A' + 'a');
    if (y >= 'A' && y <= 'Z') y = static_cast<char>(y - 'A' + 'a');
    if (x != y) return false;
  }
  return true;
}

bool ParseChannel(std::string_view token, BvhChannel* channel) {
  for (BvhChannel c : kAllChannels) {
    if (EqualsIgnoreCase(token, BvhChannelName(c))) {
      *channel = c;
      return true;
    }
  }
  return false;
}

// A token as it appears in a one-line message: quoted, bounded, printable.
std::string Quote(std::string_view token) {
  if (token.empty()) return "the end of the file";
  std::string out = "'";
  for (size_t i = 0; i < token.size() && i < 40; ++i) {
    const unsigned char c = static_cast<unsigned char>(token[i]);
    if (c < 0x20 || c == 0x7f) {
      static const char* kHex = "0123456789abcdef";
      out += "\\x";
      out += kHex[c >> 4];
      out += kHex[c & 15];
    } else {
      out += static_cast<char>(c);
    }
  }
  if (token.size() > 40) out += "...";
  return out + "'";
}

// Parses a whole token as a finite double ("+1", ".5", "1e-3" accepted).
enum class NumberResult { kOk, kNotANumber, kNotFinite };
NumberResult ParseDouble(std::string_view token, double* value) {
  const char* first = token.data();
  const char* last = token.data() + token.size();
  if (first != last && *first == '+') ++first;
  if (first == last) return NumberResult::kNotANumber;
  const auto [ptr, ec] = std::from_chars(first, last, *value);
  if (ec == std::errc::result_out_of_range) return NumberResult::kNotFinite;
  if (ec != std::errc() || ptr != last) return NumberResult::kNotANumber;
  return std::isfinite(*value) ? NumberResult::kOk : NumberResult::kNotFinite;
}

// Reads tokens and lines of the text; `line` is 1-based and counts LF, CRLF
// and lone CR as one break each.
class Cursor {
 public:
  explicit Cursor(std::string_view text) : text_(text) {
    if (text_.substr(0, 3) == "\xEF\xBB\xBF") pos_ = 3;  // UTF-8 byte order mark
  }
  int line() const { return line_; }
  bool AtEnd() const { return pos_ >= text_.size(); }
  bool AtLineEnd() const { return AtEnd() || text_[pos_] == '\n' || text_[pos_] == '\r'; }

  void SkipBlanks() {
    while (pos_ < text_.size() && IsBlank(text_[pos_])) ++pos_;
  }
  void SkipLineBreak() {
    if (AtEnd()) return;
    if (text_[pos_] == '\r') {
      ++pos_;
      if (pos_ < text_.size() && text_[pos_] == '\n') ++pos_;
    } else if (text_[pos_] == '\n') {
      ++pos_;
    } else {
      return;
    }
    ++line_;
  }
  void SkipSpace() {
    for (;;) {
      SkipBlanks();
      if (AtEnd() || !AtLineEnd()) return;
      SkipLineBreak();
    }
  }
  // The next whitespace-separated token; empty at the end of the text.
  std::string_view Token() {
    SkipSpace();
    const size_t start = pos_;
    while (pos_ < text_.size() && !IsSpace(text_[pos_])) ++pos_;
    return text_.substr(start, pos_ - start);
  }
  // The next token without consuming it.
  std::string_view PeekToken() {
    const size_t pos = pos_;
    const int line = line_;
    const std::string_view t = Token();
    pos_ = pos;
    line_ = line;
    return t;
  }
  // The rest of the current line, without surrounding blanks.
  std::string_view RestOfLine() {
    SkipBlanks();
    const size_t start = pos_;
    while (!AtLineEnd()) ++pos_;
    size_t end = pos_;
    while (end > start && IsBlank(text_[end - 1])) --end;
    return text_.substr(start, end - start);
  }
  // Line breaks from here to the end, plus one for a last line without one:
  // an upper bound on the lines still to come.
  uint64_t LinesLeft() const {
    uint64_t n = 0;
    for (size_t i = pos_; i < text_.size(); ++i) {
      if (text_[i] == '\n') {
        ++n;
      } else if (text_[i] == '\r' && (i + 1 >= text_.size() || text_[i + 1] != '\n')) {
        ++n;
      }
    }
    return n + 1;
  }
  // The token that starts here (for messages), without consuming it.
  std::string_view WordHere() const {
    size_t end = pos_;
    while (end < text_.size() && !IsSpace(text_[end])) ++end;
    return text_.substr(pos_, end - pos_);
  }
  // Parses one number ending at a blank or line end; leaves the cursor after it.
  NumberResult NumberHere(double* value, std::string_view* token) {
    const size_t start = pos_;
    while (pos_ < text_.size() && !IsSpace(text_[pos_])) ++pos_;
    *token = text_.substr(start, pos_ - start);
    return ParseDouble(*token, value);
  }

 private:
  std::string_view text_;
  size_t pos_ = 0;
  int line_ = 1;
};

struct JointChannels {
  std::vector<BvhChannel> channels;
  int first_value = 0;  // index of the first channel in a motion line
};

class Parser {
 public:
  Parser(const std::string& name, std::string_view text) : name_(name), cur_(text) {}

  Status Run(BvhClip* out, const BvhReadOptions& options) {
    MOCAP_RETURN_IF_ERROR(ParseHierarchy());
    MOCAP_RETURN_IF_ERROR(ChooseUnits(options, out));
    MOCAP_RETURN_IF_ERROR(ParseMotion(out));

    for (Joint& joint : skeleton_.joints) joint.rest_translation *= out->metres_per_unit;
    out->animation.skeleton = std::move(skeleton_);
    out->channels.clear();
    for (JointChannels& jc : channels_) out->channels.push_back(std::move(jc.channels));
    out->animation.source_units = out->unit_name;
    out->animation.units_guessed = out->unit_guessed;
    out->animation.meshes.clear();
    std::string stem = name_.substr(name_.find_last_of('/') + 1);
    if (const size_t dot = stem.find_last_of('.'); dot != std::string::npos && dot > 0) stem.resize(dot);
    out->animation.name = stem;
    // Huge OFFSETs or positions times a given factor can overflow.
    const Status valid = out->animation.Validate();
    if (!valid.ok()) return FileError(name_, "", valid.message());
    return Status::Ok();
  }

 private:
  Status Error(int line, const std::string& cause) const {
    return FileError(name_, "line " + std::to_string(line), cause);
  }

  Status ReadNumber(const char* what, double* value) {
    const std::string_view t = cur_.Token();
    const NumberResult r = ParseDouble(t, value);
    if (r == NumberResult::kOk) return Status::Ok();
    return Error(cur_.line(), std::string(what) + ": " + Quote(t) +
                                  (r == NumberResult::kNotFinite ? " is not a finite number" : " is not a number"));
  }

  // "{" after ROOT / JOINT / End Site, unless it ended the header line.
  Status ExpectOpenBrace(bool brace_on_line, const std::string& what) {
    if (brace_on_line) return Status::Ok();
    const std::string_view t = cur_.Token();
    if (t != "{") return Error(cur_.line(), "expected '{' after " + what + ", found " + Quote(t));
    return Status::Ok();
  }

  // The name after ROOT / JOINT is the rest of its line (names may hold spaces);
  // a trailing "{" opens the joint.
  Status ReadJointName(const char* keyword, std::string* name, bool* brace_on_line) {
    const int line = cur_.line();
    std::string_view rest = cur_.RestOfLine();
    *brace_on_line = false;
    if (!rest.empty() && rest.back() == '{') {
      *brace_on_line = true;
      rest.remove_suffix(1);
      while (!rest.empty() && IsBlank(rest.back())) rest.remove_suffix(1);
    }
    if (rest.empty()) return Error(line, std::string(keyword) + " without a name");
    name->assign(rest);
    return Status::Ok();
  }

  int AddJoint(std::string name, int parent, int line) {
    Joint joint;
    joint.name = std::move(name);
    joint.parent = parent;
    joint.type = parent < 0 ? JointType::kFree : JointType::kFixed;  // kBall once it has rotations
    skeleton_.joints.push_back(std::move(joint));
    channels_.emplace_back();
    lines_.push_back(line);
    return skeleton_.num_joints() - 1;
  }

  Status ParseHierarchy() {
    std::string_view t = cur_.Token();
    if (t.empty()) return Error(cur_.line(), "empty file: expected HIERARCHY");
    if (!EqualsIgnoreCase(t, "HIERARCHY"))
      return Error(cur_.line(), "expected HIERARCHY, found " + Quote(t) + " (not a BVH file?)");
    t = cur_.Token();
    if (!EqualsIgnoreCase(t, "ROOT")) return Error(cur_.line(), "expected ROOT, found " + Quote(t));

    struct Open {
      int joint;
      bool end_site;
      bool has_offset;
      bool has_channels;
    };
    std::vector<Open> stack;
    std::unordered_map<std::string, int> joint_by_name;
    std::vector<int> end_sites;
    {
      std::string name;
      bool brace = false;
      const int line = cur_.line();
      MOCAP_RETURN_IF_ERROR(ReadJointName("ROOT", &name, &brace));
      MOCAP_RETURN_IF_ERROR(ExpectOpenBrace(brace, "ROOT '" + name + "'"));
      joint_by_name.emplace(name, 0);
      stack.push_back({AddJoint(std::move(name), -1, line), false, false, false});
    }

    while (!stack.empty()) {
      Open& top = stack.back();
      const std::string& top_name = skeleton_.joints[top.joint].name;
      const std::string where =
          top.end_site ? "the End Site of '" + skeleton_.joints[skeleton_.joints[top.joint].parent].name + "'"
                       : "joint '" + top_name + "'";
      t = cur_.Token();
      const int line = cur_.line();
      if (t.empty()) {
        return Error(line, "the file ends inside " + where + " (opened at line " + std::to_string(lines_[top.joint]) +
                               "): truncated or a '}' is missing");
      }
      if (t == "}") {
        if (!top.has_offset) return Error(line, where + " has no OFFSET");
        stack.pop_back();
      } else if (EqualsIgnoreCase(t, "OFFSET")) {
        if (top.has_offset) return Error(line, where + " has a second OFFSET");
        Eigen::Vector3d offset;
        for (int i = 0; i < 3; ++i) MOCAP_RETURN_IF_ERROR(ReadNumber("OFFSET", &offset[i]));
        skeleton_.joints[top.joint].rest_translation = offset;
        top.has_offset = true;
      } else if (EqualsIgnoreCase(t, "CHANNELS")) {
        if (top.end_site) return Error(line, "an End Site has no CHANNELS");
        if (top.has_channels) return Error(line, where + " has a second CHANNELS");
        MOCAP_RETURN_IF_ERROR(ReadChannels(top.joint, where));
        top.has_channels = true;
      } else if (EqualsIgnoreCase(t, "JOINT") || EqualsIgnoreCase(t, "End")) {
        const bool end_site = !EqualsIgnoreCase(t, "JOINT");
        if (top.end_site) return Error(line, "an End Site cannot have children (a '}' is missing?)");
        if (static_cast<int>(stack.size()) >= kBvhMaxDepth)
          return Error(line, "joints nested deeper than " + std::to_string(kBvhMaxDepth) + " levels");
        std::string name;
        bool brace = false;
        if (end_site) {
          const std::string_view site = cur_.Token();
          if (!EqualsIgnoreCase(site, "Site"))
            return Error(cur_.line(), "expected 'Site' after 'End', found " + Quote(site));
          MOCAP_RETURN_IF_ERROR(ExpectOpenBrace(false, "End Site"));
        } else {
          MOCAP_RETURN_IF_ERROR(ReadJointName("JOINT", &name, &brace));
          MOCAP_RETURN_IF_ERROR(ExpectOpenBrace(brace, "JOINT '" + name + "'"));
          const auto [it, inserted] = joint_by_name.emplace(name, skeleton_.num_joints());
          if (!inserted)
            return Error(
                line, "duplicate joint name '" + name + "' (first at line " + std::to_string(lines_[it->second]) + ")");
        }
        const int joint = AddJoint(std::move(name), top.joint, line);
        if (end_site) end_sites.push_back(joint);
        stack.push_back({joint, end_site, false, false});  // invalidates `top`
      } else if (EqualsIgnoreCase(t, "ROOT") || EqualsIgnoreCase(t, "MOTION")) {
        return Error(line, Quote(t) + " inside " + where + ": a '}' is missing");
      } else {
        return Error(line, "unexpected " + Quote(t) + " in " + where);
      }
    }

    // End Sites are named once every joint name is known, so they never clash.
    for (int j : end_sites) {
      const std::string base = skeleton_.joints[skeleton_.joints[j].parent].name + "_End";
      std::string name = base;
      for (int k = 2; joint_by_name.count(name) != 0; ++k) name = base + std::to_string(k);
      joint_by_name.emplace(name, j);
      skeleton_.joints[j].name = std::move(name);
    }
    return Status::Ok();
  }

  Status ReadChannels(int joint, const std::string& where) {
    const std::string_view count_token = cur_.Token();
    const int line = cur_.line();
    int count = -1;
    const auto [ptr, ec] = std::from_chars(count_token.data(), count_token.data() + count_token.size(), count);
    if (ec != std::errc() || ptr != count_token.data() + count_token.size() || count < 0 || count > 6)
      return Error(line, "CHANNELS count " + Quote(count_token) + " of " + where + " is not 0 to 6");
    JointChannels& jc = channels_[joint];
    for (int i = 0; i < count; ++i) {
      const std::string_view t = cur_.PeekToken();
      BvhChannel c;
      if (!ParseChannel(t, &c)) {
        if (t.empty() || t == "}" || t == "{" || EqualsIgnoreCase(t, "JOINT") || EqualsIgnoreCase(t, "End") ||
            EqualsIgnoreCase(t, "OFFSET") || EqualsIgnoreCase(t, "MOTION")) {
          return Error(line, "CHANNELS of " + where + " says " + std::to_string(count) + " but lists " +
                                 std::to_string(i) + " names");
        }
        cur_.Token();
        return Error(cur_.line(),
                     "unknown channel " + Quote(t) + " in " + where + " (expected Xposition ... Zrotation)");
      }
      cur_.Token();
      if (std::find(jc.channels.begin(), jc.channels.end(), c) != jc.channels.end())
        return Error(cur_.line(), "channel " + std::string(BvhChannelName(c)) + " listed twice in " + where);
      jc.channels.push_back(c);
    }
    BvhChannel extra;
    if (ParseChannel(cur_.PeekToken(), &extra))
      return Error(line, "CHANNELS of " + where + " says " + std::to_string(count) + " but lists more names");
    jc.first_value = total_channels_;
    total_channels_ += count;
    Joint& j = skeleton_.joints[joint];
    if (j.parent >= 0 && std::any_of(jc.channels.begin(), jc.channels.end(), IsRotation)) j.type = JointType::kBall;
    return Status::Ok();
  }

  Status ChooseUnits(const BvhReadOptions& options, BvhClip* out) {
    if (options.metres_per_unit > 0.0) {
      if (!std::isfinite(options.metres_per_unit)) return FileError(name_, "", "metres per unit must be finite");
      out->metres_per_unit = options.metres_per_unit;
      out->unit_guessed = false;
      out->unit_name.clear();
      static const std::pair<double, const char*> kNamed[] = {
          {1.0, "m"}, {0.01, "cm"}, {0.001, "mm"}, {0.0254, "in"}, {kCmuMetresPerUnit, "CMU (0.056444 m)"}};
      for (const auto& [factor, unit] : kNamed)
        if (options.metres_per_unit == factor) out->unit_name = unit;
      if (out->unit_name.empty()) {
        char buf[32];
        const auto r = std::to_chars(buf, buf + sizeof buf, options.metres_per_unit);
        out->unit_name = std::string(buf, r.ptr) + " m per unit";
      }
    } else {
      out->metres_per_unit = GuessBvhUnits(skeleton_, &out->unit_name);
      out->unit_guessed = true;
    }
    return Status::Ok();
  }

  Status ParseMotion(BvhClip* out) {
    std::string_view t = cur_.Token();
    if (t.empty()) return Error(cur_.line(), "the file ends after the hierarchy: no MOTION section");
    if (EqualsIgnoreCase(t, "ROOT"))
      return Error(cur_.line(), "a second ROOT: files with several roots are not supported");
    if (!EqualsIgnoreCase(t, "MOTION"))
      return Error(cur_.line(), "expected MOTION after the hierarchy, found " + Quote(t));

    std::string_view value;
    MOCAP_RETURN_IF_ERROR(ReadLabel({"Frames"}, &value));
    const int frames_line = cur_.line();
    int64_t frames = -1;
    const auto [ptr, ec] = std::from_chars(value.data(), value.data() + value.size(), frames);
    if (ec != std::errc() || ptr != value.data() + value.size() || frames < 0 || frames > INT32_MAX)
      return Error(frames_line, "Frames: " + Quote(value) + " is not a frame count");

    MOCAP_RETURN_IF_ERROR(ReadLabel({"Frame", "Time"}, &value));
    double frame_time = 0.0;
    if (ParseDouble(value, &frame_time) != NumberResult::kOk || !(frame_time > 0.0))
      return Error(cur_.line(), "Frame Time: " + Quote(value) + " is not a positive number of seconds");
    cur_.SkipBlanks();
    if (!cur_.AtLineEnd()) return Error(cur_.line(), "unexpected " + Quote(cur_.WordHere()) + " after the frame time");
    cur_.SkipLineBreak();

    // Every frame is one line: bound the count by the text before allocating.
    const uint64_t lines_left = cur_.AtEnd() ? 0 : cur_.LinesLeft();
    if (static_cast<uint64_t>(frames) > lines_left) {
      return Error(frames_line, "Frames: " + std::to_string(frames) + " but the file holds at most " +
                                    std::to_string(lines_left) + " motion lines (truncated?)");
    }
    const int num_joints = skeleton_.num_joints();
    if (static_cast<uint64_t>(frames) * static_cast<uint64_t>(num_joints) > kMaxSamples) {
      return Error(frames_line, std::to_string(frames) + " frames of " + std::to_string(num_joints) +
                                    " joints is more than this reader holds (" + std::to_string(kMaxSamples) +
                                    " samples)");
    }

    out->frame_time = frame_time;
    Motion& motion = out->animation.motion;
    motion.frame_rate = 1.0 / frame_time;
    motion.num_frames = static_cast<int>(frames);
    motion.num_joints = num_joints;
    motion.rotations.assign(static_cast<size_t>(frames) * num_joints, Eigen::Quaterniond::Identity());
    motion.translations.assign(motion.rotations.size(), Eigen::Vector3d::Zero());

    // Per joint: the Euler order of its rotation channels, when it has three.
    std::vector<std::string> orders(num_joints);
    for (int j = 0; j < num_joints; ++j) {
      for (BvhChannel c : channels_[j].channels)
        if (IsRotation(c)) orders[j] += static_cast<char>('X' + Axis(c));
    }

    const double mpu = out->metres_per_unit;
    std::vector<double> values(total_channels_);
    for (int f = 0; f < frames; ++f) {
      MOCAP_RETURN_IF_ERROR(ReadFrame(f, static_cast<int>(frames), &values));
      for (int j = 0; j < num_joints; ++j) {
        const JointChannels& jc = channels_[j];
        Eigen::Vector3d translation = skeleton_.joints[j].rest_translation;
        Eigen::Vector3d angles;
        int k = 0;
        for (size_t i = 0; i < jc.channels.size(); ++i) {
          const double v = values[jc.first_value + i];
          if (IsRotation(jc.channels[i])) {
            angles[k++] = v / kDegrees;
          } else {
            translation[Axis(jc.channels[i])] = v;
          }
        }
        Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
        if (k == 3) {
          rotation = QuaternionFromEuler(angles, orders[j]);
        } else {
          for (int i = 0; i < k; ++i)
            rotation =
                rotation * Eigen::Quaterniond(Eigen::AngleAxisd(angles[i], Eigen::Vector3d::Unit(orders[j][i] - 'X')));
          rotation = Canonical(rotation);
        }
        motion.rotation(f, j) = rotation;
        motion.translation(f, j) = translation * mpu;
      }
    }
    cur_.SkipSpace();
    if (!cur_.AtEnd()) {
      return Error(cur_.line(), "more motion lines than Frames: " + std::to_string(frames) + " (found " +
                                    Quote(cur_.WordHere()) + ")");
    }
    return Status::Ok();
  }

  // "Frames:" / "Frame Time:" with or without a space before the colon, and
  // the value glued to the colon or not.
  Status ReadLabel(std::initializer_list<const char*> words, std::string_view* value) {
    std::string label;
    for (const char* w : words) label += (label.empty() ? "" : " ") + std::string(w);
    size_t i = 0;
    for (const char* w : words) {
      std::string_view t = cur_.Token();
      const bool last = ++i == words.size();
      const size_t n = std::string_view(w).size();
      if (t.size() < n || !EqualsIgnoreCase(t.substr(0, n), w) || (!last && t.size() != n))
        return Error(cur_.line(), "expected '" + label + ":', found " + Quote(t));
      if (!last) continue;
      t.remove_prefix(n);
      if (t.empty()) t = cur_.Token();
      if (t.empty() || t[0] != ':') return Error(cur_.line(), "expected '" + label + ":'");
      t.remove_prefix(1);
      if (t.empty()) {
        cur_.SkipBlanks();
        if (cur_.AtLineEnd()) return Error(cur_.line(), "'" + label + ":' without a value");
        t = cur_.Token();
      }
      *value = t;
    }
    return Status::Ok();
  }

  // One motion line of exactly total_channels_ values. Blank lines between
  // frames are skipped when there are channels.
  Status ReadFrame(int frame, int frames, std::vector<double>* values) {
    // Built only for a message: this runs once per motion line.
    const auto what = [&] { return "frame " + std::to_string(frame + 1) + " of " + std::to_string(frames); };
    if (total_channels_ > 0) {
      for (;;) {
        cur_.SkipBlanks();
        if (cur_.AtEnd())
          return Error(cur_.line(), "the motion ends before " + what() + " (Frames: says more than the file holds)");
        if (!cur_.AtLineEnd()) break;
        cur_.SkipLineBreak();
      }
    }
    const int line = cur_.line();
    for (int i = 0; i < total_channels_; ++i) {
      cur_.SkipBlanks();
      if (cur_.AtLineEnd()) {
        return Error(line, what() + " has " + std::to_string(i) + " values, the hierarchy declares " +
                               std::to_string(total_channels_) + " channels");
      }
      std::string_view token;
      const NumberResult r = cur_.NumberHere(&(*values)[i], &token);
      if (r != NumberResult::kOk) {
        return Error(line, what() + ", value " + std::to_string(i + 1) + ": " + Quote(token) +
                               (r == NumberResult::kNotFinite ? " is not a finite number" : " is not a number"));
      }
    }
    cur_.SkipBlanks();
    if (!cur_.AtLineEnd()) {
      return Error(line,
                   what() + " has more than the " + std::to_string(total_channels_) + " values the hierarchy declares");
    }
    if (total_channels_ == 0 && cur_.AtEnd())
      return Error(line, "the motion ends before " + what() + " (Frames: says more than the file holds)");
    cur_.SkipLineBreak();
    return Status::Ok();
  }

  const std::string& name_;
  Cursor cur_;
  Skeleton skeleton_;                    // in file units until Run scales it
  std::vector<JointChannels> channels_;  // per joint
  std::vector<int> lines_;               // per joint: the line of its ROOT / JOINT / End
  int total_channels_ = 0;
};

// ---------------------------------------------------------------- writing

void AppendNumber(double v, std::string* out) {
  if (std::abs(v) < 1e-12) v = 0.0;  // no "-0" or "1e-17" noise
  char buf[40];
  const auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, 10);
  out->append(buf, r.ptr);
}

void AppendIndent(int depth, std::string* out) { out->append(static_cast<size_t>(std::min(depth, 24)), '\t'); }

std::string CleanName(const std::string& name) {
  std::string out = name;
  for (char& c : out)
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) c = '_';
  return out;
}

std::vector<BvhChannel> RotationChannels(const std::string& order) {
  std::vector<BvhChannel> out;
  for (char c : order) {
    const int axis = (c == 'X' || c == 'x') ? 0 : (c == 'Y' || c == 'y') ? 1 : 2;
    out.push_back(static_cast<BvhChannel>(static_cast<int>(BvhChannel::kXrotation) + axis));
  }
  return out;
}

std::vector<BvhChannel> DefaultChannels(const Animation& animation, int j, const std::string& order) {
  const Joint& joint = animation.skeleton.joints[j];
  const Motion& m = animation.motion;
  std::vector<BvhChannel> out;
  bool moves = j == 0, rotates = j == 0 || joint.type != JointType::kFixed;
  for (int f = 0; f < m.num_frames && !(moves && rotates); ++f) {
    // Below 1e-9 m / rad the difference is far under what the file keeps.
    if ((m.translation(f, j) - joint.rest_translation).norm() > 1e-9) moves = true;
    if (AngleBetween(m.rotation(f, j), Eigen::Quaterniond::Identity()) > 1e-9) rotates = true;
  }
  if (moves) out = {BvhChannel::kXposition, BvhChannel::kYposition, BvhChannel::kZposition};
  if (rotates)
    for (BvhChannel c : RotationChannels(order)) out.push_back(c);
  return out;
}

// How one joint's channels are filled: its Euler order (the rotation channels'
// axes, completed with the missing ones) and, per channel, the axis or angle.
struct WritePlan {
  std::vector<BvhChannel> channels;
  std::string order;             // 3 axes
  std::vector<int> angle_index;  // per channel: index into the Euler angles, or -1
};

WritePlan PlanJoint(std::vector<BvhChannel> channels) {
  WritePlan plan;
  plan.channels = std::move(channels);
  for (BvhChannel c : plan.channels) {
    if (IsRotation(c)) {
      plan.angle_index.push_back(static_cast<int>(plan.order.size()));
      plan.order += static_cast<char>('X' + Axis(c));
    } else {
      plan.angle_index.push_back(-1);
    }
  }
  for (char a : {'X', 'Y', 'Z'})
    if (plan.order.find(a) == std::string::npos) plan.order += a;
  return plan;
}

}  // namespace

const char* BvhChannelName(BvhChannel channel) {
  switch (channel) {
    case BvhChannel::kXposition:
      return "Xposition";
    case BvhChannel::kYposition:
      return "Yposition";
    case BvhChannel::kZposition:
      return "Zposition";
    case BvhChannel::kXrotation:
      return "Xrotation";
    case BvhChannel::kYrotation:
      return "Yrotation";
    case BvhChannel::kZrotation:
      return "Zrotation";
  }
  return "?";
}

double GuessBvhUnits(const Skeleton& skeleton, std::string* unit_name) {
  std::vector<Rigid3d> rest;
  RestPose(skeleton, &rest);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY), hi = Eigen::Vector3d::Constant(-INFINITY);
  for (const Rigid3d& t : rest) {
    lo = lo.cwiseMin(t.translation);
    hi = hi.cwiseMax(t.translation);
  }
  const double extent = rest.empty() ? 0.0 : (hi - lo).maxCoeff();
  struct Unit {
    double below;  // extents under this (file units) pick this unit
    double metres_per_unit;
    const char* name;
  };
  static constexpr Unit kUnits[] = {{6.0, 1.0, "m"},
                                    {37.0, kCmuMetresPerUnit, "CMU (0.056444 m)"},
                                    {88.0, 0.0254, "in"},
                                    {450.0, 0.01, "cm"},
                                    {INFINITY, 0.001, "mm"}};
  const Unit* unit = &kUnits[3];  // no extent (or NaN): cm
  if (extent > 0.0) {
    for (const Unit& u : kUnits) {
      if (extent < u.below) {
        unit = &u;
        break;
      }
    }
    if (!(extent < INFINITY)) unit = &kUnits[4];
  }
  if (unit_name != nullptr) *unit_name = unit->name;
  return unit->metres_per_unit;
}

Status ParseBvh(const std::string& name, const std::string& text, BvhClip* out, const BvhReadOptions& options) {
  *out = BvhClip();
  Parser parser(name, text);
  return parser.Run(out, options);
}

Status ReadBvh(const std::string& path, BvhClip* out, const BvhReadOptions& options) {
  std::string text;
  MOCAP_RETURN_IF_ERROR(ReadFileText(path, &text));
  return ParseBvh(path, text, out, options);
}

bool BvhWriteOptions::IsValid(std::string* error) const {
  std::string why;
  if (!(metres_per_unit > 0.0) || !std::isfinite(metres_per_unit)) {
    why = "metres_per_unit must be positive and finite";
  } else if (!IsValidEulerOrder(rotation_order)) {
    why = "rotation_order '" + rotation_order + "' is not three distinct axes of XYZ";
  } else {
    for (size_t j = 0; j < channels.size() && why.empty(); ++j) {
      for (size_t i = 0; i < channels[j].size() && why.empty(); ++i) {
        if (std::find(channels[j].begin(), channels[j].begin() + i, channels[j][i]) != channels[j].begin() + i)
          why = "channels of joint " + std::to_string(j) + " list " + BvhChannelName(channels[j][i]) + " twice";
      }
    }
  }
  if (error != nullptr) *error = why;
  return why.empty();
}

std::string SerializeBvh(const Animation& animation, const BvhWriteOptions& options) {
  if (!options.IsValid(nullptr) || !animation.Validate().ok()) return "";
  const Skeleton& skeleton = animation.skeleton;
  const Motion& motion = animation.motion;
  const int n = skeleton.num_joints();
  const double units_per_metre = 1.0 / options.metres_per_unit;

  std::vector<WritePlan> plans;
  plans.reserve(n);
  const bool given = options.channels.size() == static_cast<size_t>(n);
  for (int j = 0; j < n; ++j)
    plans.push_back(PlanJoint(given ? options.channels[j] : DefaultChannels(animation, j, options.rotation_order)));
  std::vector<std::vector<int>> children(n);
  for (int j = 1; j < n; ++j) children[skeleton.joints[j].parent].push_back(j);

  std::string out = "HIERARCHY\n";
  std::vector<int> order;  // joints with channels, in file order
  // Depth-first without recursion: (joint, next child to visit).
  std::vector<std::pair<int, size_t>> stack = {{0, 0}};
  auto open = [&](int j, int depth) {
    const bool end_site = j != 0 && children[j].empty() && plans[j].channels.empty();
    AppendIndent(depth, &out);
    out += end_site ? std::string("End Site") : (j == 0 ? "ROOT " : "JOINT ") + CleanName(skeleton.joints[j].name);
    out += '\n';
    AppendIndent(depth, &out);
    out += "{\n";
    AppendIndent(depth + 1, &out);
    out += "OFFSET";
    for (int i = 0; i < 3; ++i) {
      out += ' ';
      AppendNumber(skeleton.joints[j].rest_translation[i] * units_per_metre, &out);
    }
    out += '\n';
    if (end_site) return;
    AppendIndent(depth + 1, &out);
    out += "CHANNELS " + std::to_string(plans[j].channels.size());
    for (BvhChannel c : plans[j].channels) out += std::string(" ") + BvhChannelName(c);
    out += '\n';
    order.push_back(j);
  };
  open(0, 0);
  while (!stack.empty()) {
    auto& [j, next] = stack.back();
    const int depth = static_cast<int>(stack.size()) - 1;
    if (next < children[j].size()) {
      const int child = children[j][next++];
      open(child, depth + 1);
      stack.emplace_back(child, 0);  // invalidates j, next
    } else {
      AppendIndent(depth, &out);
      out += "}\n";
      stack.pop_back();
    }
  }

  out += "MOTION\nFrames: " + std::to_string(motion.num_frames) + "\nFrame Time: ";
  AppendNumber(1.0 / motion.frame_rate, &out);
  out += '\n';
  // Euler angles of the previous frame, to keep each curve continuous
  // (adding whole turns never changes the rotation).
  std::vector<Eigen::Vector3d> previous(n, Eigen::Vector3d::Zero());
  for (int f = 0; f < motion.num_frames; ++f) {
    bool first_value = true;
    for (int j : order) {
      const WritePlan& plan = plans[j];
      Eigen::Vector3d angles = EulerFromQuaternion(motion.rotation(f, j), plan.order) * kDegrees;
      for (int i = 0; i < 3; ++i) {
        if (f > 0) angles[i] += 360.0 * std::round((previous[j][i] - angles[i]) / 360.0);
      }
      previous[j] = angles;
      for (size_t i = 0; i < plan.channels.size(); ++i) {
        if (!first_value) out += ' ';
        first_value = false;
        const double v = plan.angle_index[i] >= 0 ? angles[plan.angle_index[i]]
                                                  : motion.translation(f, j)[Axis(plan.channels[i])] * units_per_metre;
        AppendNumber(v, &out);
      }
    }
    out += '\n';
  }
  return out;
}

Status WriteBvh(const std::string& path, const Animation& animation, const BvhWriteOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return FileError(path, "", "BVH write options: " + why);
  if (!options.channels.empty() && options.channels.size() != static_cast<size_t>(animation.skeleton.num_joints())) {
    return FileError(path, "",
                     "BVH write options: channels for " + std::to_string(options.channels.size()) +
                         " joints, the skeleton has " + std::to_string(animation.skeleton.num_joints()));
  }
  const Status valid = animation.Validate();
  if (!valid.ok()) return FileError(path, "", "cannot write this animation: " + valid.message());
  return WriteFileAtomic(path, SerializeBvh(animation, options));
}

}  // namespace mocap
