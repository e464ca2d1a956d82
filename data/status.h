// One error policy for the whole project: library functions that a user's file
// or setting can make fail return a Status; assert is for programmer errors.
// A failed Status carries one line: "FILE: PLACE: CAUSE" where possible, which
// the CLI prints as-is before exiting with code 2.
#pragma once

#include <string>
#include <utility>

namespace mocap {

class [[nodiscard]] Status {
 public:
  Status() = default;  // OK
  static Status Ok() { return Status(); }
  static Status Error(std::string message) {
    Status s;
    s.ok_ = false;
    s.message_ = std::move(message);
    return s;
  }
  bool ok() const { return ok_; }
  explicit operator bool() const { return ok_; }
  const std::string& message() const { return message_; }

 private:
  bool ok_ = true;
  std::string message_;
};

// "path: place: cause" (place may be empty).
// One line whatever a file held: the place and the cause often quote the
// file's own text, so control characters become spaces and each part is cut
// to 400 characters (found by fuzz/osim_fuzz: a value spanning many lines).
inline std::string OneLineExcerpt(const std::string& text, size_t max_chars = 400) {
  std::string out = text.size() > max_chars ? text.substr(0, max_chars) + "..." : text;
  for (char& c : out)
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) c = ' ';
  return out;
}

inline Status FileError(const std::string& path, const std::string& place, const std::string& cause) {
  if (place.empty()) return Status::Error(path + ": " + OneLineExcerpt(cause));
  return Status::Error(path + ": " + OneLineExcerpt(place) + ": " + OneLineExcerpt(cause));
}

#define MOCAP_RETURN_IF_ERROR(expr)                \
  do {                                             \
    ::mocap::Status _mocap_status = (expr);        \
    if (!_mocap_status.ok()) return _mocap_status; \
  } while (0)

}  // namespace mocap
