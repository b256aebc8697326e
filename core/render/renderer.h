#pragma once
// Offscreen rendering of a RenderScene through OSMesa (Mesa's llvmpipe, no
// display, no GPU), pixel-exact with the CameraModel: a point that projects
// to (u, v) is drawn centred on pixel (u, v), pixel centres at integers as in
// OpenCV. Edges are anti-aliased by supersampling. Every OSMesa call runs
// on a thread the renderer owns, so any thread may use it, the GUI thread of
// a Qt program that draws OpenGL widgets included: its context is never
// current on the caller's thread.
//
//   Renderer renderer(camera);
//   renderer.setScene(buildScene(object, {"lab", 7}));
//   RgbImage image = renderer.render(oMc);

#include "geometry/camera.h"
#include "geometry/se3.h"
#include "render/scene.h"

#include <memory>
#include <vector>

namespace hyperservo {

class Renderer {
 public:
  // `supersampling` s draws s x s samples per pixel (1 is fastest; 2
  // anti-aliases edges).
  explicit Renderer(const CameraModel& camera, int supersampling = 1);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Uploads meshes and textures; later frames reuse them.
  void setScene(const RenderScene& scene);
  RgbImage render(const Pose& oMc);
  // Depth (metres along the optical axis) of the nearest surface drawn at
  // pixel (pixelU, pixelV) by the last render; +infinity where only background shows.
  double surfaceDepth(double pixelU, double pixelV) const;
  // The last render's depth at every pixel (row-major, camera size), as
  // surfaceDepth gives it, read in one pass.
  std::vector<float> depthMap() const;
  const CameraModel& camera() const { return camera_; }

 private:
  struct Context;
  std::unique_ptr<Context> context_;
  CameraModel camera_;
  int supersampling_;
  RenderScene scene_;
};

}  // namespace hyperservo
