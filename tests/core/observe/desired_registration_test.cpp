// desired_registration.cpp: near the goal the error is the measured image
// motion, missed frames registered, and when the observer's keypoints stand.
#include "observe/desired_registration.h"

#include "render/renderer.h"
#include "render/scene.h"
#include "scene/episode_sampler.h"
#include "util/errors.h"

#include <gtest/gtest.h>

namespace hyperservo {
namespace {

// An observer's kind of error: a few pixels on some keypoints, different on
// every image.
Eigen::VectorXd withBias(Eigen::VectorXd pixels, const std::vector<double>& bias) {
  for (std::size_t i = 0; i < bias.size(); ++i) pixels(static_cast<Eigen::Index>(i)) += bias[i];
  return pixels;
}

struct Scene {
  ObjectModel tag = ObjectModel::loadByNameOrPath("apriltag");
  CameraModel camera;
  Renderer renderer{camera};
  EpisodeSampler sampler{tag, camera, ProtocolConfig::simulation(), 1};
  void forEpisode(int i) {
    renderer.setScene(buildScene(tag, {SceneKind::Unseen, streamSeed(1, static_cast<std::uint64_t>(i), 41), {}}));
  }
  Eigen::VectorXd truth(const Pose& oMc) const { return projectPoints(camera, oMc, tag.points()).pixels; }
};

const std::vector<double> kDesiredBias{3.0, -2.0, 0.0, 0.0, -1.5, 2.5, 0.0, 1.0};
const std::vector<double> kFrameBias{-2.0, 0.0, 1.0, 3.0, 0.0, -2.5, 2.0, 0.0};

TEST(DesiredImageRegistration, NearTheGoalTheErrorIsTheImageMotionNotTheObserversBias) {
  Scene s;
  DesiredImageRegistration registration(s.camera, s.tag);
  for (int i = 0; i < 8; ++i) {
    s.forEpisode(i);
    const Pose oMd = s.sampler.episode(i).oMd;
    // A few millimetres and a degree from the goal, where the observer's
    // errors would be most of s - s*.
    Twist offset;
    offset << 0.004, -0.003, 0.005, 0.01, -0.015, 0.02;
    const Pose oMc = oMd * se3Exp(offset, 1.0);
    const Eigen::VectorXd sStar = withBias(s.truth(oMd), kDesiredBias);
    registration.setDesired(s.renderer.render(oMd), sStar);
    const Eigen::VectorXd observed = withBias(s.truth(oMc), kFrameBias);
    const RegisteredKeypoints r = registration.refine(s.renderer.render(oMc), observed);
    ASSERT_TRUE(r.registered) << "episode " << i << ": " << r.why;
    const Eigen::VectorXd trueMotion = s.truth(oMc) - s.truth(oMd);
    const double registeredOff = ((r.pixels - sStar) - trueMotion).cwiseAbs().sum();
    const double observerOff = ((observed - sStar) - trueMotion).cwiseAbs().sum();
    EXPECT_LT(registeredOff, 2.0) << "episode " << i << " (L1 over 8 coordinates)";
    EXPECT_GT(observerOff, 10.0);
  }
}

TEST(DesiredImageRegistration, AFrameTheObserverMissedIsRegisteredFromTheLastFramesKeypoints) {
  Scene s;
  s.forEpisode(2);
  const Pose oMd = s.sampler.episode(2).oMd;
  DesiredImageRegistration registration(s.camera, s.tag);
  const Eigen::VectorXd sStar = withBias(s.truth(oMd), kDesiredBias);
  registration.setDesired(s.renderer.render(oMd), sStar);
  Twist step;  // one control step near the goal
  step << 0.002, 0.001, -0.002, 0.0, 0.005, -0.01;
  const Pose oMlast = oMd * se3Exp(step, 2.0), oMc = oMd * se3Exp(step, 1.0);
  // No detection in this frame: the prior is the last frame's keypoints.
  const RegisteredKeypoints r = registration.refine(s.renderer.render(oMc), withBias(s.truth(oMlast), kFrameBias));
  ASSERT_TRUE(r.registered) << r.why;
  EXPECT_LT(((r.pixels - sStar) - (s.truth(oMc) - s.truth(oMd))).cwiseAbs().sum(), 2.0);
}

TEST(DesiredImageRegistration, AtTheGoalTheErrorVanishes) {
  Scene s;
  s.forEpisode(3);
  const Pose oMd = s.sampler.episode(3).oMd;
  const RgbImage desired = s.renderer.render(oMd);
  DesiredImageRegistration registration(s.camera, s.tag);
  const Eigen::VectorXd sStar = withBias(s.truth(oMd), kDesiredBias);
  registration.setDesired(desired, sStar);
  const RegisteredKeypoints r = registration.refine(desired, withBias(s.truth(oMd), kFrameBias));
  ASSERT_TRUE(r.registered) << r.why;
  EXPECT_LT((r.pixels - sStar).cwiseAbs().maxCoeff(), 0.05);
}

TEST(DesiredImageRegistration, FarFromTheGoalOrAgainstTheObserverTheObserversKeypointsStand) {
  Scene s;
  DesiredImageRegistration registration(s.camera, s.tag);
  s.forEpisode(5);
  const EpisodeSpec episode = s.sampler.episode(5);
  const Eigen::VectorXd observed = s.truth(episode.oMc0);
  const RgbImage first = s.renderer.render(episode.oMc0);
  // No desired image yet.
  EXPECT_FALSE(registration.refine(first, observed).registered);
  registration.setDesired(s.renderer.render(episode.oMd), s.truth(episode.oMd));
  // The episode's first frame: far from the desired view, rotated and scaled.
  const RegisteredKeypoints far = registration.refine(first, observed);
  EXPECT_FALSE(far.registered);
  EXPECT_FALSE(far.why.empty());
  EXPECT_EQ(far.pixels, observed);
  // Near the goal, but the observer put keypoint 2 on the wrong corner: its
  // track would disagree with it, so nothing is registered.
  Twist offset;
  offset << 0.003, 0.0, 0.0, 0.0, 0.0, 0.01;
  const Pose oMc = episode.oMd * se3Exp(offset, 1.0);
  Eigen::VectorXd wrong = s.truth(oMc);
  wrong.segment<2>(2) = wrong.segment<2>(4);
  const RegisteredKeypoints against = registration.refine(s.renderer.render(oMc), wrong);
  EXPECT_FALSE(against.registered);
  EXPECT_EQ(against.pixels, wrong);
  // A keypoint the observer did not place.
  Eigen::VectorXd missing = s.truth(oMc);
  missing(0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(registration.refine(s.renderer.render(oMc), missing).registered);
  registration.clear();
  EXPECT_FALSE(registration.hasDesired());
}

TEST(DesiredImageRegistration, BadDesiredImagesAndKeypointsAreRefused) {
  Scene s;
  DesiredImageRegistration registration(s.camera, s.tag);
  const Eigen::VectorXd pixels = s.truth(s.sampler.episode(0).oMd);
  try {
    registration.setDesired(RgbImage(320, 240), pixels);
    FAIL() << "a 320x240 desired image for a 640x480 camera";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("320x240, the camera's is 640x480"), std::string::npos) << e.what();
  }
  try {
    registration.setDesired(s.renderer.render(s.sampler.episode(0).oMd), pixels.head(6));
    FAIL() << "6 numbers for 4 keypoints";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("expected 8 finite numbers"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(registration.hasDesired());
}

}  // namespace
}  // namespace hyperservo
