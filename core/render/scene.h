#pragma once
// "What to draw" (DESIGN §1, after MuJoCo's mjv_/mjr_ split): a render scene
// is plain data — meshes in the object frame, textures, light, exposure and
// image effects — built once per episode from the object model and a scene
// style. The OSMesa renderer and the workbench's 3D view both draw it.
//
//   RenderScene scene = buildScene(object, camera, SceneStyle{SceneKind::Lab, /*seed=*/3});
//   Renderer renderer(camera.width, camera.height);
//   RgbImage image = renderer.render(scene, oMc);

#include "geometry/camera.h"
#include "render/image.h"
#include "render/scene_kind.h"
#include "scene/object_model.h"

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

namespace hyperservo {

struct Mesh {
  std::vector<Eigen::Vector3f> positions;  // object frame, metres
  std::vector<Eigen::Vector3f> normals;
  std::vector<Eigen::Vector2f> uvs;      // empty when untextured
  std::vector<Eigen::Vector3f> colors;   // per vertex, linear 0..1
  std::vector<std::uint32_t> triangles;  // 3 indices each
  int texture = -1;                      // index into RenderScene::textures
  bool lit = true;
  // Decals lie on another surface (the tag on its plate, holes on the port):
  // layer k > 0 is pulled k depth steps towards the camera so it wins.
  int decalLayer = 0;

  // Appends a planar quad (cornerA to cornerD counter-clockwise seen from its front).
  void addQuad(const Eigen::Vector3f& cornerA, const Eigen::Vector3f& cornerB, const Eigen::Vector3f& cornerC,
               const Eigen::Vector3f& cornerD, const Eigen::Vector3f& color, const Eigen::Vector2f& uvA = {0, 0},
               const Eigen::Vector2f& uvC = {1, 1});
  // An axis-aligned box.
  void addBox(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi, const Eigen::Vector3f& color);
  // A disc (a fan) of `radius` at `centre` facing +z.
  void addDisc(const Eigen::Vector3f& centre, float radius, const Eigen::Vector3f& color, int segments = 32);
  // An ellipsoid with semi-axes `radii`.
  void addEllipsoid(const Eigen::Vector3f& centre, const Eigen::Vector3f& radii, const Eigen::Vector3f& color,
                    int slices = 16, int stacks = 10);
};

struct SceneLight {
  Eigen::Vector3f direction{0.3f, -0.2f, 1.0f};  // towards the light, object frame
  float diffuse = 0.75f;
  float ambient = 0.35f;
  Eigen::Vector3f tint{1, 1, 1};
};

struct RenderScene {
  std::vector<Mesh> meshes;
  std::vector<RgbImage> textures;
  SceneLight light;
  Eigen::Vector3f clearColor{0.1f, 0.1f, 0.1f};
  float exposure = 1.0f;     // multiplies the rendered colours
  float blurSigmaPx = 0.0f;  // Gaussian blur after rendering
  float noiseSigma = 0.0f;   // Gaussian pixel noise (0..255 units)
  std::uint64_t noiseSeed = 0;
  std::string description;  // texture and light names, for annotations
};

// Lab draws tables and lights from one set, Unseen from a disjoint set
// (DESIGN §5), so an observer trained on lab renders meets new ones.
struct SceneStyle {
  SceneKind kind = SceneKind::Lab;
  std::uint64_t seed = 0;
  std::vector<std::string> backgroundImages;  // the user's own table textures (image files)
  // The table's normal in the object frame (unit): +z for an object lying as
  // modelled; another axis lays the table, and turns the light, under
  // another face of the object.
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
};

RenderScene buildScene(const ObjectModel& object, const SceneStyle& style);

// The meshes of the object alone (no table), from its appearance.
std::vector<Mesh> objectMeshes(const ObjectModel& object, std::vector<RgbImage>& textures);

// The AprilTag's cells (1 = white), total_width squared, from libapriltag;
// throws InputError, prefixed with `where` (the object file), for an unknown
// family or id.
std::vector<std::uint8_t> aprilTagCells(const std::string& family, int id, const std::string& where, int& totalWidth,
                                        int& borderWidth);

}  // namespace hyperservo
