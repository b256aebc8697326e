#pragma once
// A per-process scratch folder under the temporary directory, emptied first,
// so test runs (and parallel CTest processes) never see each other's files.
// The folders go away when the process ends, unless a test failed (then they
// are the evidence) or HYPERSERVO_KEEP_SCRATCH is set: a suite run writes a
// few hundred megabytes of renders, runs and models.

#include <cstdlib>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

#include <gtest/gtest.h>
#include <unistd.h>

namespace hyperservo::test_support {

class ScratchFolders {
 public:
  static ScratchFolders& instance() {
    static ScratchFolders folders;
    return folders;
  }
  void add(const std::filesystem::path& dir) { folders_.push_back(dir); }

  ScratchFolders(const ScratchFolders&) = delete;
  ScratchFolders& operator=(const ScratchFolders&) = delete;

 private:
  ScratchFolders() = default;
  // Constructed during a test, so destroyed before GoogleTest's UnitTest
  // singleton, whose result it reads.
  ~ScratchFolders() {
    if (std::getenv("HYPERSERVO_KEEP_SCRATCH") != nullptr || ::testing::UnitTest::GetInstance()->Failed()) return;
    for (const auto& dir : folders_) {
      std::error_code ignored;
      std::filesystem::remove_all(dir, ignored);
    }
  }
  std::vector<std::filesystem::path> folders_;
};

inline std::filesystem::path scratchFolder(const std::string& name) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / (name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  ScratchFolders::instance().add(dir);
  return dir;
}

}  // namespace hyperservo::test_support
