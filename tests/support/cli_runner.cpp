#include "tests/support/cli_runner.h"

#include <sys/wait.h>

#include <cstdio>
#include <fstream>
#include <sstream>

#include "tests/support/test_paths.h"

namespace mocap::testing {

namespace {
std::string ShellQuote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}
std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
}  // namespace

std::string MocapBinary() { return MOCAP_BIN; }

CliResult RunMocap(const std::vector<std::string>& args) {
  const std::string dir = TempDir();
  std::string cmd = ShellQuote(MOCAP_BIN);
  for (const std::string& a : args) cmd += " " + ShellQuote(a);
  cmd += " </dev/null >" + ShellQuote(dir + "/out") + " 2>" + ShellQuote(dir + "/err");
  CliResult r;
  const int status = std::system(cmd.c_str());
  if (status != -1 && WIFEXITED(status))
    r.exit_code = WEXITSTATUS(status);
  else if (status != -1 && WIFSIGNALED(status))
    r.exit_code = 128 + WTERMSIG(status);
  r.out = Slurp(dir + "/out");
  r.err = Slurp(dir + "/err");
  return r;
}

}  // namespace mocap::testing
