#pragma once
// What built this binary: the project's version and the git commit of its
// sources, recorded in every model's metadata and run folder's config.json.

#include <nlohmann/json.hpp>

namespace hyperservo {

const char* projectVersion();  // e.g. "0.1.0"
// The short commit hash, with "+dirty" for uncommitted changes; "unknown"
// when the sources were not a git checkout.
const char* sourceCommit();
// {"version": ..., "commit": ...}
nlohmann::json buildInfoJson();

}  // namespace hyperservo
