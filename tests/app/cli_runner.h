#pragma once
// Runs the built `hyperservo` binary as a user would, capturing its output.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include <sys/wait.h>

namespace hyperservo::cli_test {

struct CommandResult {
  int exitCode = -1;
  std::string out, err;
};

inline std::string readFile(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// `hyperservo ARGS` through the shell; stdout and stderr go to scratch files.
inline CommandResult hyperservo(const std::string& args) {
  static int counter = 0;
  const auto scratch = std::filesystem::temp_directory_path();
  const auto tag = std::to_string(::getpid()) + "_" + std::to_string(counter++);
  const auto out = scratch / ("hyperservo_cli_stdout_" + tag), err = scratch / ("hyperservo_cli_stderr_" + tag);
  const std::string command = std::string(HYPERSERVO_BINARY) + " " + args + " >" + out.string() + " 2>" + err.string();
  const int status = std::system(command.c_str());
  CommandResult r{WIFEXITED(status) ? WEXITSTATUS(status) : -1, readFile(out), readFile(err)};
  std::filesystem::remove(out);
  std::filesystem::remove(err);
  return r;
}

// Each (arguments, message) case exits with code 2 and prints the message on stderr.
inline void expectRefused(const std::vector<std::pair<std::string, std::string>>& cases) {
  for (const auto& [args, expected] : cases) {
    const CommandResult r = hyperservo(args);
    EXPECT_EQ(r.exitCode, 2) << args;
    EXPECT_NE(r.err.find(expected), std::string::npos) << args << " -> " << r.err;
  }
}

}  // namespace hyperservo::cli_test
