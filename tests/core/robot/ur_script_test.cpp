// ur_script.cpp: the speedl/stopl lines the driver sends and the emulator
// parses, and the UR pose vector.
#include "robot/ur_script.h"

#include <gtest/gtest.h>

#include <stdexcept>

namespace hyperservo {
namespace {

TEST(UrScript, SpeedlRoundTripsAndMalformedLinesAreRejected) {
  Twist v;
  v << 0.01, -0.02, 0.03, 0.1, -0.2, 0.3;
  const auto c = urscript::parseLine(urscript::speedl(v, 0.5, 1.0, 0.2));
  ASSERT_TRUE(c.has_value());
  EXPECT_EQ(c->kind, urscript::Command::Kind::Speedl);
  EXPECT_TRUE(c->twist.isApprox(v, 1e-6));
  EXPECT_DOUBLE_EQ(c->duration, 0.2);
  EXPECT_DOUBLE_EQ(c->angularAcceleration, 1.0);
  EXPECT_FALSE(urscript::parseLine("textmsg(\"hello\")").has_value());
  EXPECT_THROW(urscript::parseLine("speedl([0.1, x, 0, 0, 0, 0], 0.5, 0.2)"), std::invalid_argument);
  EXPECT_THROW(urscript::parseLine("speedl([0.1, 0, 0], 0.5, 0.2)"), std::invalid_argument);
}

TEST(UrScript, PoseVectorRoundTrips) {
  Pose M = Pose::Identity();
  M.linear() = thetaUToRotation(Eigen::Vector3d(0.3, -1.2, 2.0));
  M.translation() = Eigen::Vector3d(0.1, -0.4, 0.3);
  EXPECT_TRUE(urscript::poseFromUrVector(urscript::urVectorFromPose(M)).isApprox(M, 1e-12));
}

TEST(UrScript, StoplCarriesItsDecelerationAndOtherLinesAreNotCommands) {
  const auto c = urscript::parseLine(urscript::stopl(2.5));
  ASSERT_TRUE(c.has_value());
  EXPECT_EQ(c->kind, urscript::Command::Kind::Stopl);
  EXPECT_DOUBLE_EQ(c->acceleration, 2.5);
  EXPECT_FALSE(urscript::parseLine("").has_value());
  EXPECT_FALSE(urscript::parseLine("def hyperservo():").has_value());
}

}  // namespace
}  // namespace hyperservo
