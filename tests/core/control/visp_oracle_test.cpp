// Our IBVS and PBVS laws against ViSP 3.5's vpServo on random cases.
#include "control/controller.h"
#include "control/ibvs.h"
#include "control/pbvs.h"

#include <gtest/gtest.h>

#include <visp3/core/vpHomogeneousMatrix.h>
#include <visp3/visual_features/vpFeaturePoint.h>
#include <visp3/visual_features/vpFeatureThetaU.h>
#include <visp3/visual_features/vpFeatureTranslation.h>
#include <visp3/vs/vpServo.h>

#include <random>

namespace hyperservo {
namespace {

vpHomogeneousMatrix toVisp(const Pose& M) {
  vpHomogeneousMatrix H;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) H[r][c] = M.matrix()(r, c);
  return H;
}

Twist fromVisp(const vpColVector& v) {
  Twist t;
  for (int i = 0; i < 6; ++i) t(i) = v[i];
  return t;
}

// Random episode-like poses of the AprilTag protocol.
struct RandomCase {
  Pose oMd, oMc;
};
std::vector<RandomCase> randomCases(int count) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<RandomCase> cases;
  while (static_cast<int>(cases.size()) < count) {
    const Pose oMd = lookAt({0.05 * u(rng), 0.05 * u(rng), 0.15 + 0.05 * u(rng)}, {0, 0, 0}, M_PI * u(rng));
    const Pose oMc = lookAt({0.1 * u(rng), 0.1 * u(rng), 0.3 + 0.1 * u(rng)}, {0, 0, 0}, M_PI * u(rng));
    cases.push_back({oMd, oMc});
  }
  return cases;
}

class VispOracle : public ::testing::Test {
 protected:
  CameraModel camera = CameraModel::defaultCamera();
  ObjectModel object = ObjectModel::loadByNameOrPath("apriltag");
  const double lambda = 0.4;
};

TEST_F(VispOracle, IbvsMatchesVpServoForEveryDepthChoice) {
  const std::pair<const char*, vpServo::vpServoIteractionMatrixType> kinds[] = {
      {"ibvs-current", vpServo::CURRENT}, {"ibvs-desired", vpServo::DESIRED}, {"ibvs-mean", vpServo::MEAN}};
  for (const auto& [name, vispKind] : kinds) {
    auto ours = makeController(name, {camera, object, lambda});
    for (const RandomCase& c : randomCases(50)) {
      const Projection d = projectPoints(camera, c.oMd, object.points());
      const Projection s = projectPoints(camera, c.oMc, object.points());
      ours->setDesired({d.pixels, d.depths, c.oMd});
      const Twist v = ours->velocity({s.pixels, s.depths, c.oMc});

      vpServo task;
      task.setServo(vpServo::EYEINHAND_CAMERA);
      task.setInteractionMatrixType(vispKind, vpServo::PSEUDO_INVERSE);
      task.setLambda(lambda);
      std::vector<vpFeaturePoint> p(object.size()), pd(object.size());
      for (std::size_t i = 0; i < object.size(); ++i) {
        const Eigen::Vector2d x = camera.pixelToNormalized(s.pixels.segment<2>(2 * i));
        const Eigen::Vector2d xd = camera.pixelToNormalized(d.pixels.segment<2>(2 * i));
        p[i].buildFrom(x.x(), x.y(), s.depths(i));
        pd[i].buildFrom(xd.x(), xd.y(), d.depths(i));
        task.addFeature(p[i], pd[i]);
      }
      const Twist expected = fromVisp(task.computeControlLaw());
      EXPECT_NEAR((v - expected).norm(), 0.0, 1e-9 * std::max(1.0, expected.norm())) << name;
    }
  }
}

TEST_F(VispOracle, PbvsMatchesVpServoOnTranslationAndThetaU) {
  PbvsController ours(lambda);
  for (const RandomCase& c : randomCases(100)) {
    ours.setDesired({Eigen::VectorXd(), Eigen::VectorXd(), c.oMd});
    const Twist v = ours.velocity({Eigen::VectorXd(), Eigen::VectorXd(), c.oMc});

    const vpHomogeneousMatrix cdMc = toVisp(c.oMd.inverse() * c.oMc);
    vpFeatureTranslation t(vpFeatureTranslation::cdMc);
    vpFeatureThetaU tu(vpFeatureThetaU::cdRc);
    t.buildFrom(cdMc);
    tu.buildFrom(cdMc);
    vpServo task;
    task.setServo(vpServo::EYEINHAND_CAMERA);
    task.setInteractionMatrixType(vpServo::CURRENT);
    task.setLambda(lambda);
    task.addFeature(t);
    task.addFeature(tu);
    const Twist expected = fromVisp(task.computeControlLaw());
    EXPECT_NEAR((v - expected).norm(), 0.0, 1e-9);
  }
}

TEST_F(VispOracle, PbvsCentroidMatchesVpServoOnObjectTranslation) {
  PbvsCentroidController ours(object, lambda);
  Pose oMcentroid = Pose::Identity();
  oMcentroid.translation() = object.centroid();
  for (const RandomCase& c : randomCases(100)) {
    ours.setDesired({Eigen::VectorXd(), Eigen::VectorXd(), c.oMd});
    const Twist v = ours.velocity({Eigen::VectorXd(), Eigen::VectorXd(), c.oMc});

    const vpHomogeneousMatrix cMo = toVisp(c.oMc.inverse() * oMcentroid);
    const vpHomogeneousMatrix cdMo = toVisp(c.oMd.inverse() * oMcentroid);
    const vpHomogeneousMatrix cdMc = toVisp(c.oMd.inverse() * c.oMc);
    vpFeatureTranslation t(vpFeatureTranslation::cMo), td(vpFeatureTranslation::cMo);
    vpFeatureThetaU tu(vpFeatureThetaU::cdRc);
    t.buildFrom(cMo);
    td.buildFrom(cdMo);
    tu.buildFrom(cdMc);
    vpServo task;
    task.setServo(vpServo::EYEINHAND_CAMERA);
    task.setInteractionMatrixType(vpServo::CURRENT);
    task.setLambda(lambda);
    task.addFeature(t, td);
    task.addFeature(tu);
    const Twist expected = fromVisp(task.computeControlLaw());
    EXPECT_NEAR((v - expected).norm(), 0.0, 1e-9);
  }
}

}  // namespace
}  // namespace hyperservo
