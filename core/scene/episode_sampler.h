#pragma once
// Seeded episodes: the same (seed, index) gives the same desired and initial
// camera poses on every machine and for every controller.
//
//   EpisodeSampler sampler(object, camera, ProtocolConfig::simulation(), /*seed=*/1);
//   EpisodeSpec e = sampler.episode(17);   // e.oMd, e.oMc0

#include "geometry/camera.h"
#include "geometry/se3.h"
#include "scene/object_model.h"
#include "scene/protocol.h"
#include "util/seeded_random.h"

#include <cstdint>
#include <vector>

namespace hyperservo {

struct EpisodeSpec {
  int index = 0;
  Pose oMd;                     // desired camera pose
  Pose oMc0;                    // initial camera pose
  std::uint64_t noiseSeed = 0;  // seeds the observation noise of this episode
};

class EpisodeSampler {
 public:
  EpisodeSampler(ObjectModel object, CameraModel camera, ProtocolConfig protocol, std::uint64_t seed);
  EpisodeSpec episode(int index) const;
  // Holds the desired pose: episode i uses fixed[i % size] (fine-tuning for
  // fixed desired poses, paper Fig. 7). Initial poses stay random.
  void holdDesiredPoses(std::vector<Pose> fixed) { heldDesired_ = std::move(fixed); }

  // A camera pose at centroid + (x, y, z) looking at the centroid with a
  // uniform roll, resampled until every keypoint is in view. Throws
  // std::runtime_error when 10,000 draws never see every keypoint.
  Pose samplePose(SeededRandom& random, double xyRange, double zCentre, double zSpread) const;
  // The same with the camera's heading (its x axis's direction in the
  // object's xy plane) within ±headingRange of `heading`.
  Pose samplePose(SeededRandom& random, double xyRange, double zCentre, double zSpread, double heading,
                  double headingRange) const;

 private:
  ObjectModel object_;
  CameraModel camera_;
  ProtocolConfig protocol_;
  std::uint64_t seed_;
  std::vector<Pose> heldDesired_;
};

}  // namespace hyperservo
