#pragma once
// Runs the orthocal binary as a user would, capturing its exit code, stdout and stderr.

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

namespace orthocal::testing {

struct RunResult {
  int exit_code = -1;
  std::string out, err;
};

inline std::string ReadWholeFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// `args` is passed through the shell after the binary's path.
inline RunResult RunOrthocal(const std::string& args) {
  // ctest runs test processes in parallel: every call gets files of its own.
  static int calls = 0;
  const std::string stem = ::testing::TempDir() + "/orthocal_" + std::to_string(getpid()) + "_" +
                           std::to_string(++calls);
  const std::string out = stem + ".out", err = stem + ".err";
  const std::string command =
      std::string(ORTHOCAL_BINARY) + " " + args + " >" + out + " 2>" + err + " </dev/null";
  const int status = std::system(command.c_str());
  RunResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = ReadWholeFile(out);
  r.err = ReadWholeFile(err);
  std::remove(out.c_str());
  std::remove(err.c_str());
  return r;
}

}  // namespace orthocal::testing
