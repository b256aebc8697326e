#include "scene/episode_sampler.h"

#include <cmath>
#include <stdexcept>

namespace hyperservo {

namespace {
constexpr double kPi = 3.14159265358979323846;
enum Purpose : std::uint64_t { kDesiredPose = 1, kInitialPose = 2, kObservationNoise = 3 };
}  // namespace

EpisodeSampler::EpisodeSampler(ObjectModel object, CameraModel camera, ProtocolConfig protocol, std::uint64_t seed)
    : object_(std::move(object)), camera_(camera), protocol_(protocol), seed_(seed) {}

namespace {
double headingOf(const Pose& oMc) { return std::atan2(oMc.linear()(1, 0), oMc.linear()(0, 0)); }

// x(r) = cos r x0 + sin r y0 for a roll r of `unrolled`; solves for x(r)'s
// projection on the xy plane pointing along (cos h, sin h).
double rollForHeading(const Pose& unrolled, double heading) {
  const Eigen::Vector2d direction(std::cos(heading), std::sin(heading));
  const Eigen::Vector2d xAxis = unrolled.linear().col(0).head<2>(), yAxis = unrolled.linear().col(1).head<2>();
  auto cross = [](const Eigen::Vector2d& lhs, const Eigen::Vector2d& rhs) {
    return lhs.x() * rhs.y() - lhs.y() * rhs.x();
  };
  double roll = std::atan2(-cross(xAxis, direction), cross(yAxis, direction));
  if ((std::cos(roll) * xAxis + std::sin(roll) * yAxis).dot(direction) < 0.0) roll += kPi;
  return roll;
}
}  // namespace

Pose EpisodeSampler::samplePose(SeededRandom& random, double xyRange, double zCentre, double zSpread) const {
  return samplePose(random, xyRange, zCentre, zSpread, 0.0, kPi);
}

Pose EpisodeSampler::samplePose(SeededRandom& random, double xyRange, double zCentre, double zSpread, double heading,
                                double headingRange) const {
  const Eigen::Vector3d centroid = object_.centroid();
  const std::vector<Eigen::Vector3d> points = object_.points();
  const bool anyRoll = headingRange >= kPi;
  for (int attempt = 0; attempt < 10000; ++attempt) {
    const Eigen::Vector3d offset(random.uniform(-xyRange, xyRange), random.uniform(-xyRange, xyRange),
                                 random.uniform(zCentre - zSpread, zCentre + zSpread));
    double roll = random.uniform(-kPi, kPi);
    if (!anyRoll) {
      // The same draw, scaled into the range: the roll whose x axis points
      // along the heading wanted in the object's xy plane.
      const double wanted = heading + roll / kPi * headingRange;
      roll = rollForHeading(lookAt(centroid + offset, centroid, 0.0), wanted);
    }
    const Pose oMc = lookAt(centroid + offset, centroid, roll);
    if (projectPoints(camera_, oMc, points).allInImage) return oMc;
  }
  throw std::runtime_error("object '" + object_.name +
                           "': no sampled camera pose sees every keypoint; is the object "
                           "larger than the camera's field of view?");
}

EpisodeSpec EpisodeSampler::episode(int index) const {
  EpisodeSpec spec;
  spec.index = index;
  if (heldDesired_.empty()) {
    SeededRandom desired(streamSeed(seed_, index, kDesiredPose));
    spec.oMd = samplePose(desired, protocol_.desiredXY, protocol_.desiredZ, protocol_.desiredZSpread);
  } else {
    spec.oMd = heldDesired_[static_cast<std::size_t>(index) % heldDesired_.size()];
  }
  SeededRandom initial(streamSeed(seed_, index, kInitialPose));
  spec.oMc0 = samplePose(initial, protocol_.initialXY, protocol_.initialZ, protocol_.initialZSpread,
                         headingOf(spec.oMd), protocol_.initialRollOffsetRad);
  spec.noiseSeed = streamSeed(seed_, index, kObservationNoise);
  return spec;
}

}  // namespace hyperservo
