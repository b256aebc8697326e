#pragma once
// A per-process scratch folder under the temporary directory, emptied first,
// so test runs (and parallel CTest processes) never see each other's files.

#include <filesystem>
#include <string>

#include <unistd.h>

namespace hyperservo::test_support {

inline std::filesystem::path scratchFolder(const std::string& name) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / (name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  return dir;
}

}  // namespace hyperservo::test_support
