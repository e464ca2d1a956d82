#include "tests/support/test_paths.h"

#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <iterator>

namespace mocap::testing {

std::string RealFile(const std::string& relative) {
  const std::string path = std::string(MOCAP_TEST_DATA) + "/data/real/" + relative;
  return std::filesystem::exists(path) ? path : std::string();
}

std::string SharedFile(const std::string& relative) {
  const std::string path = std::string(MOCAP_SHARED_DATA) + "/" + relative;
  return std::filesystem::exists(path) ? path : std::string();
}

std::string TestFile(const std::string& relative) { return std::string(MOCAP_TEST_DATA) + "/" + relative; }

std::string SourceFile(const std::string& relative) { return std::string(MOCAP_SOURCE_DIR) + "/" + relative; }

std::string TempDir() {
  static std::atomic<int> counter{0};
  const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = info ? std::string(info->test_suite_name()) + "." + info->name() : "test";
  for (char& c : name)
    if (c == '/') c = '_';
  const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                    ("mocap-test-" + std::to_string(::getpid())) /
                                    (name + "-" + std::to_string(counter++));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir.string();
}

void WriteBytes(const std::string& path, const std::string& bytes) {
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent);
  std::ofstream(path, std::ios::binary) << bytes;
}

std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

}  // namespace mocap::testing
