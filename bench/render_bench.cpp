// Renderer frame rate at the camera's resolution (640x480 by default), per
// scene style and supersampling: the figure the README and the rendering
// issue report. Poses are the protocol's initial camera poses, so the object
// is in view as in servoing; each scene style is built once, as in a data set
// or an episode, and several table textures are averaged.
//
//   build/bench/render_bench [FRAMES_PER_SCENE (200)] [SCENES (5)]

#include "render/renderer.h"
#include "scene/episode_sampler.h"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

using namespace hyperservo;

int main(int argc, char** argv) {
  const int frames = argc > 1 ? std::atoi(argv[1]) : 200;
  const int scenes = argc > 2 ? std::atoi(argv[2]) : 5;
  if (frames < 1 || scenes < 1) {
    std::fprintf(stderr, "usage: render_bench [FRAMES_PER_SCENE >= 1] [SCENES >= 1]\n");
    return 2;
  }
  const ObjectModel tag = ObjectModel::loadByNameOrPath("apriltag");
  const CameraModel camera;
  const EpisodeSampler sampler(tag, camera, ProtocolConfig::simulation(), 5);
  std::printf("| scene | supersampling | frames | fps (%dx%d) | ms per frame |\n| --- | --- | --- | --- | --- |\n",
              camera.width, camera.height);
  for (int supersampling : {1, 2}) {
    for (const char* kind : {"plain", "lab", "unseen"}) {
      Renderer renderer(camera, supersampling);
      double seconds = 0.0;
      for (int scene = 0; scene < scenes; ++scene) {
        renderer.setScene(buildScene(tag, {sceneKindNamed(kind), static_cast<std::uint64_t>(scene), {}}));
        renderer.render(sampler.episode(0).oMc0);  // the first frame uploads the textures
        const auto start = std::chrono::steady_clock::now();
        for (int i = 0; i < frames; ++i) renderer.render(sampler.episode(i).oMc0);
        seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      }
      const int total = frames * scenes;
      std::printf("| %s | %d | %d | %.1f | %.2f |\n", kind, supersampling, total, total / seconds,
                  1000.0 * seconds / total);
    }
  }
  return 0;
}
