#include "render/scene_kind.h"

#include "util/errors.h"

namespace hyperservo {

const char* sceneKindName(SceneKind kind) {
  switch (kind) {
    case SceneKind::Lab:
      return "lab";
    case SceneKind::Unseen:
      return "unseen";
    case SceneKind::Plain:
      return "plain";
  }
  return "lab";
}

SceneKind sceneKindNamed(const std::string& name) {
  for (SceneKind kind : {SceneKind::Lab, SceneKind::Unseen, SceneKind::Plain}) {
    if (name == sceneKindName(kind)) return kind;
  }
  throw InputError::ofField("scene", ": expected lab, unseen or plain, got \"" + name + "\"");
}

const std::vector<std::string>& sceneKindNames() {
  static const std::vector<std::string> names = {"lab", "unseen", "plain"};
  return names;
}

}  // namespace hyperservo
