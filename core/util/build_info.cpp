#include "util/build_info.h"

namespace hyperservo {

nlohmann::json buildInfoJson() { return {{"version", projectVersion()}, {"commit", sourceCommit()}}; }

}  // namespace hyperservo
