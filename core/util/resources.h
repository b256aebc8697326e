#pragma once
#include <string>

namespace hyperservo {

// Folder of the shipped resources: $HYPERSERVO_RESOURCES when set, else the
// source tree's resources/ for a build-tree binary, else the installed copy.
std::string resourceDir();
// Path of a file inside resourceDir(), e.g. resourcePath("cameras/default.json").
std::string resourcePath(const std::string& relative);

}  // namespace hyperservo
