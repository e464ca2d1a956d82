#include "data/io.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <set>

namespace mocap {

Status ReadFileBytes(const std::string& path, std::vector<uint8_t>* bytes, uint64_t max_bytes) {
  bytes->clear();
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return FileError(path, "", std::string("cannot open: ") + std::strerror(errno));
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    return FileError(path, "", "not a regular file");
  }
  if (static_cast<uint64_t>(st.st_size) > max_bytes) {
    ::close(fd);
    return FileError(
        path, "",
        "file is " + std::to_string(st.st_size) + " bytes, more than the " + std::to_string(max_bytes) + " allowed");
  }
  bytes->resize(static_cast<size_t>(st.st_size));
  size_t done = 0;
  while (done < bytes->size()) {
    const ssize_t n = ::read(fd, bytes->data() + done, bytes->size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      ::close(fd);
      return FileError(path, "", std::string("read failed: ") + (n == 0 ? "file shrank" : std::strerror(errno)));
    }
    done += static_cast<size_t>(n);
  }
  ::close(fd);
  return Status::Ok();
}

Status ReadFileText(const std::string& path, std::string* text, uint64_t max_bytes) {
  std::vector<uint8_t> bytes;
  MOCAP_RETURN_IF_ERROR(ReadFileBytes(path, &bytes, max_bytes));
  text->assign(bytes.begin(), bytes.end());
  return Status::Ok();
}

void RemoveStaleTemporaries(const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const pid_t self = ::getpid();
  for (auto it = fs::directory_iterator(dir.empty() ? "." : dir, ec); !ec && it != fs::directory_iterator();
       it.increment(ec)) {
    const std::string name = it->path().filename().string();
    for (size_t p = name.find("tmp-"); p != std::string::npos; p = name.find("tmp-", p + 1)) {
      if (p == 0 || (name[p - 1] != '.' && name[p - 1] != '-')) continue;
      size_t end = p + 4;
      while (end < name.size() && std::isdigit(static_cast<unsigned char>(name[end]))) ++end;
      if (end == p + 4 || end - p - 4 > 9) continue;
      const pid_t pid = static_cast<pid_t>(std::stol(name.substr(p + 4, end - p - 4)));
      if (pid != self && ::kill(pid, 0) != 0 && errno == ESRCH) {
        std::error_code ignored;
        fs::remove_all(it->path(), ignored);
      }
      break;
    }
  }
}

namespace {

// RemoveStaleTemporaries once per folder per process: a folder written file by
// file (the studio's PNG frames) is then not scanned again for every file.
void RemoveStaleTemporariesOnce(const std::string& dir) {
  static std::mutex mutex;
  static std::set<std::string> swept;
  {
    std::lock_guard<std::mutex> lock(mutex);
    if (!swept.insert(dir).second) return;
  }
  RemoveStaleTemporaries(dir);
}

}  // namespace

Status WriteFileAtomic(const std::string& path, std::string_view bytes) {
  static std::atomic<int> counter{0};
  RemoveStaleTemporariesOnce(std::filesystem::path(path).parent_path().string());
  const std::string tmp = path + ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return FileError(path, "", std::string("cannot create: ") + std::strerror(errno));
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const std::string why = std::strerror(errno);
      ::close(fd);
      ::unlink(tmp.c_str());
      return FileError(path, "", "write failed: " + why);
    }
    done += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    const std::string why = std::strerror(errno);
    ::unlink(tmp.c_str());
    return FileError(path, "", "write failed: " + why);
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    ::unlink(tmp.c_str());
    return FileError(path, "", "cannot rename into place: " + why);
  }
  return Status::Ok();
}

std::string FileExtension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

}  // namespace mocap
