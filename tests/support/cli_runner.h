// Runs the built `mocap` executable and captures what it printed.
#pragma once

#include <string>
#include <vector>

namespace mocap::testing {

struct CliResult {
  int exit_code = -1;  // the process exit status; 128 + signal when killed
  std::string out;     // stdout
  std::string err;     // stderr
};

CliResult RunMocap(const std::vector<std::string>& args);
// The path of the built `mocap` executable.
std::string MocapBinary();

}  // namespace mocap::testing
