#include "util/resources.h"

#include <cstdlib>
#include <filesystem>

namespace hyperservo {

std::string resourceDir() {
  if (const char* env = std::getenv("HYPERSERVO_RESOURCES"); env && *env) return env;
  if (std::filesystem::is_directory(HYPERSERVO_RESOURCE_DIR_BUILD)) {
    return HYPERSERVO_RESOURCE_DIR_BUILD;
  }
  return HYPERSERVO_RESOURCE_DIR_INSTALL;
}

std::string resourcePath(const std::string& relative) {
  return (std::filesystem::path(resourceDir()) / relative).string();
}

}  // namespace hyperservo
