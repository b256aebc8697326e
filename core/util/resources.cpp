#include "util/resources.h"

#include <cstdlib>
#include <filesystem>

namespace hyperservo {

std::string resourceDir() {
  if (const char* env = std::getenv("HYPERSERVO_RESOURCES"); env && *env) return env;
  // An installed binary (a .deb into /usr, or any prefix): PREFIX/bin/../share/hyperservo.
  std::error_code error;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", error);
  if (!error) {
    const std::filesystem::path installed = exe.parent_path().parent_path() / "share" / "hyperservo";
    if (std::filesystem::is_directory(installed / "objects")) return installed.string();
  }
  if (std::filesystem::is_directory(HYPERSERVO_RESOURCE_DIR_BUILD)) {
    return HYPERSERVO_RESOURCE_DIR_BUILD;
  }
  return HYPERSERVO_RESOURCE_DIR_INSTALL;
}

std::string resourcePath(const std::string& relative) {
  return (std::filesystem::path(resourceDir()) / relative).string();
}

}  // namespace hyperservo
