// neural_controller.cpp: the shipped HPN-NC, run in Eigen, holds still at its
// desired view and moves the camera toward an offset one; models whose weights
// or name do not fit are refused with the file and the reason.
#include "nn/neural_controller.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "util/errors.h"

namespace hyperservo {
namespace {

const std::string kShippedHpn = std::string(HYPERSERVO_RESOURCES) + "/models/apriltag_hpn.hsm";

struct TagView {
  CameraModel camera = CameraModel::defaultCamera();
  ObjectModel object = ObjectModel::loadByNameOrPath("apriltag");
  Pose oMd = lookAt({0.02, -0.01, 0.2}, {0, 0, 0}, 0.3);

  DesiredObservation desired() const {
    const Projection projection = projectPoints(camera, oMd, object.points());
    return {projection.pixels, projection.depths, oMd};
  }
  // The desired view with every keypoint moved by (du, dv) pixels.
  ServoState shifted(double du, double dv) const {
    const Projection projection = projectPoints(camera, oMd, object.points());
    ServoState state{projection.pixels, projection.depths, oMd};
    for (Eigen::Index k = 0; k + 1 < state.s.size(); k += 2) state.s(k) += du, state.s(k + 1) += dv;
    return state;
  }
};

NeuralController shippedHpn(const TagView& view) {
  return NeuralController(NeuralNetwork::fromModel(ModelFile::load(kShippedHpn), &view.object), view.camera);
}

TEST(NeuralController, ShippedHpnHoldsStillAtItsDesiredView) {
  const TagView view;
  NeuralController controller = shippedHpn(view);
  controller.setDesired(view.desired());
  const Twist twist = controller.velocity(view.shifted(0, 0));
  EXPECT_LT(twist.head<3>().norm(), 0.01) << twist.transpose();
  EXPECT_LT(twist.tail<3>().norm(), 0.05) << twist.transpose();
}

// The keypoints right of (below) where they should be: the camera moves right
// (down), along its +x (+y), to bring them back.
TEST(NeuralController, ShippedHpnMovesTheCameraTowardAnOffsetView) {
  const TagView view;
  NeuralController controller = shippedHpn(view);
  controller.setDesired(view.desired());
  const Twist still = controller.velocity(view.shifted(0, 0));
  EXPECT_GT(controller.velocity(view.shifted(40, 0))(0) - still(0), 0.005);
  EXPECT_GT(controller.velocity(view.shifted(0, 40))(1) - still(1), 0.005);
  EXPECT_LT(controller.velocity(view.shifted(-40, 0))(0) - still(0), -0.005);
}

TEST(NeuralController, NonFiniteWeightsAreRefusedNamingTheTensor) {
  ModelFile file = ModelFile::load(kShippedHpn);
  file.tensors[0].values[3] = std::numeric_limits<float>::quiet_NaN();
  try {
    NeuralNetwork::fromModel(file);
    FAIL() << "a NaN weight was accepted";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("tensor " + file.tensors[0].name + " holds non-finite values"),
              std::string::npos)
        << error.what();
  }
}

TEST(NeuralController, AModelOfAnotherArchitectureIsRefusedByName) {
  const TagView view;
  const ControllerContext context{view.camera, view.object};
  try {
    makeAnyController("fcn", context, kShippedHpn);
    FAIL() << "an HPN model was taken for an FCN";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("model is a hpn controller, not fcn"), std::string::npos) << error.what();
  }
  EXPECT_THROW(makeAnyController("hpn", context, ""), InputError);
  EXPECT_THROW(makeAnyController("pbvs", context, kShippedHpn), InputError);
}

}  // namespace
}  // namespace hyperservo
