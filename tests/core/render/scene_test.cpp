// scene.cpp: what to draw for each built-in object, a clear error for a tag id
// its family lacks, lab and unseen tables from disjoint sets, and their colours.
#include "render/scene.h"

#include <gtest/gtest.h>

#include "util/errors.h"

namespace hyperservo {
namespace {

// What the renderer and the 3D view rely on: per-vertex arrays of one length,
// triangles that index into them, unit normals, textures that exist.
void expectWellFormed(const RenderScene& scene) {
  ASSERT_FALSE(scene.meshes.empty());
  for (const Mesh& mesh : scene.meshes) {
    const std::size_t vertices = mesh.positions.size();
    EXPECT_GT(vertices, 0u);
    EXPECT_EQ(mesh.normals.size(), vertices);
    EXPECT_EQ(mesh.colors.size(), vertices);
    EXPECT_TRUE(mesh.uvs.empty() || mesh.uvs.size() == vertices);
    EXPECT_EQ(mesh.triangles.size() % 3, 0u);
    for (std::uint32_t index : mesh.triangles) ASSERT_LT(index, vertices);
    for (const Eigen::Vector3f& normal : mesh.normals) EXPECT_NEAR(normal.norm(), 1.0f, 1e-4f);
    if (mesh.texture >= 0) {
      ASSERT_LT(mesh.texture, static_cast<int>(scene.textures.size()));
      EXPECT_FALSE(scene.textures[static_cast<std::size_t>(mesh.texture)].empty());
    }
  }
}

TEST(Scene, EveryBuiltInObjectBuildsAWellFormedScene) {
  for (const char* name : {"apriltag", "charging_port", "toy_horse"}) {
    SCOPED_TRACE(name);
    const ObjectModel object = ObjectModel::loadByNameOrPath(name);
    for (SceneKind kind : {SceneKind::Lab, SceneKind::Unseen, SceneKind::Plain})
      expectWellFormed(buildScene(object, {kind, 3, {}}));
  }
}

TEST(Scene, TheSameStyleAndSeedBuildTheSameScene) {
  const ObjectModel port = ObjectModel::loadByNameOrPath("charging_port");
  const RenderScene first = buildScene(port, {SceneKind::Unseen, 11, {}});
  const RenderScene again = buildScene(port, {SceneKind::Unseen, 11, {}});
  EXPECT_EQ(first.description, again.description);
  ASSERT_EQ(first.textures.size(), again.textures.size());
  for (std::size_t i = 0; i < first.textures.size(); ++i) EXPECT_EQ(first.textures[i].data, again.textures[i].data);
  EXPECT_EQ(first.light.direction, again.light.direction);
}

TEST(Scene, ATagIdItsFamilyLacksNamesTheField) {
  ObjectModel tag = ObjectModel::loadByNameOrPath("apriltag");
  tag.appearance["id"] = 5000;  // tag36h11 has 587 codes
  try {
    buildScene(tag, {SceneKind::Lab, 0, {}});
    FAIL() << "an id outside the family was accepted";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("appearance.id: 5000"), std::string::npos) << error.what();
  }
}

TEST(Scene, LabAndUnseenScenesDrawDisjointTables) {
  const ObjectModel tag = ObjectModel::loadByNameOrPath("apriltag");
  for (int seed = 0; seed < 6; ++seed) {
    const RenderScene lab = buildScene(tag, {SceneKind::Lab, static_cast<std::uint64_t>(seed), {}});
    const RenderScene unseen = buildScene(tag, {SceneKind::Unseen, static_cast<std::uint64_t>(seed), {}});
    for (const char* labName : {"wood", "grey_laminate", "cutting_mat"}) EXPECT_NE(unseen.description, labName);
    EXPECT_TRUE(lab.description == "wood" || lab.description == "grey_laminate" || lab.description == "cutting_mat");
  }
}

// The mean colour of a scene's table texture.
Eigen::Vector3d meanTableColour(const RenderScene& scene) {
  const RgbImage& table = scene.textures.back();
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (int y = 0; y < table.height; ++y)
    for (int x = 0; x < table.width; ++x)
      sum += Eigen::Vector3d(table.pixel(x, y)[0], table.pixel(x, y)[1], table.pixel(x, y)[2]);
  return sum / (table.width * table.height);
}

// The tables' shaders once returned Eigen expressions of temporaries that died
// with the lambda: the laminate and the marble came out in any colour.
TEST(Scene, TheGreyLaminateIsGreyAndTheMarbleDark) {
  const ObjectModel tag = ObjectModel::loadByNameOrPath("apriltag");
  int laminates = 0, marbles = 0;
  for (int seed = 0; seed < 40; ++seed) {
    const RenderScene lab = buildScene(tag, {SceneKind::Lab, static_cast<std::uint64_t>(seed), {}});
    if (lab.description == "grey_laminate") {
      const Eigen::Vector3d colour = meanTableColour(lab);
      EXPECT_NEAR(colour.x(), 0.62 * 255, 6) << "seed " << seed;
      EXPECT_NEAR(colour.z(), 0.64 * 255, 6) << "seed " << seed;
      ++laminates;
    }
    const RenderScene unseen = buildScene(tag, {SceneKind::Unseen, static_cast<std::uint64_t>(seed), {}});
    if (unseen.description == "dark_marble") {
      const Eigen::Vector3d colour = meanTableColour(unseen);
      EXPECT_GT(colour.minCoeff(), 0.12 * 255) << "seed " << seed;
      EXPECT_LT(colour.maxCoeff(), 0.45 * 255) << "seed " << seed;
      EXPECT_LT(colour.z() - colour.x(), 12) << "seed " << seed;  // grey-blue, not tinted
      ++marbles;
    }
  }
  EXPECT_GT(laminates, 3);
  EXPECT_GT(marbles, 3);
}

}  // namespace
}  // namespace hyperservo
