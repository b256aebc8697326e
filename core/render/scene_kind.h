#pragma once
// The style of a rendered scene, parsed once where a name comes in (a flag, a
// config file, a combo box) and passed on as the enum.
//
//   SceneKind kind = sceneKindNamed("unseen");   // InputError naming "scene" otherwise
//   summary["scene"] = sceneKindName(kind);

#include <string>
#include <vector>

namespace hyperservo {

// Lab draws tables and lights from one set, Unseen from a disjoint set (held
// out from training), Plain has no variation (tests).
enum class SceneKind { Lab, Unseen, Plain };

const char* sceneKindName(SceneKind kind);
SceneKind sceneKindNamed(const std::string& name);  // throws InputError naming the field "scene"
const std::vector<std::string>& sceneKindNames();   // lab, unseen, plain

}  // namespace hyperservo
