// Running the fmc-svil program from a test: its exit code and output.
#pragma once

#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "tests/support/temp_path.hpp"

namespace fmc::test {

struct CliResult {
  int exit_code = -1;
  std::string out;  // stdout and stderr
};

// Runs `FMC_CLI arguments` (FMC_CLI is the program's path, a compile definition).
inline CliResult run_cli(const std::string& arguments) {
  const std::string command = std::string(FMC_CLI) + " " + arguments + " 2>&1";
  CliResult r;
  FILE* pipe = popen(command.c_str(), "r");
  char buffer[4096];
  while (std::fgets(buffer, sizeof(buffer), pipe) != nullptr) r.out += buffer;
  const int status = pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return r;
}

// A fresh, empty directory under the test temp dir.
inline std::string fresh_temp_dir(const std::string& name) {
  const std::string dir = temp_path("cli_") + name;
  std::system(("rm -rf " + dir + " && mkdir -p " + dir).c_str());
  return dir;
}

inline std::string write_text_file(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
  return path;
}

inline int count_lines(const std::string& text) {
  int n = 0;
  for (const char c : text) n += c == '\n';
  return n;
}

}  // namespace fmc::test
