// scene_kind.cpp: scene kinds by name, and a bad name refused naming the field.
#include "render/scene_kind.h"

#include "util/errors.h"

#include <gtest/gtest.h>

namespace hyperservo {
namespace {

TEST(SceneKind, EveryNameParsesBackToItsKind) {
  for (const std::string& name : sceneKindNames()) EXPECT_EQ(sceneKindName(sceneKindNamed(name)), name);
  EXPECT_EQ(sceneKindNamed("unseen"), SceneKind::Unseen);
  EXPECT_EQ(sceneKindNames().size(), 3u);
}

TEST(SceneKind, AnUnknownNameIsAnErrorOfTheSceneField) {
  try {
    sceneKindNamed("mars");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "scene");
    EXPECT_EQ(std::string(e.what()), "scene: expected lab, unseen or plain, got \"mars\"");
    EXPECT_EQ(e.rest(), ": expected lab, unseen or plain, got \"mars\"");
  }
}

}  // namespace
}  // namespace hyperservo
