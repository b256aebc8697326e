// neural_controller.cpp: the shipped HPN-NC, run in Eigen, holds still at its
// desired view and moves the camera toward an offset one; models whose weights
// or name do not fit are refused with the file and the reason.
#include "nn/neural_controller.h"

#include <gtest/gtest.h>

#include <limits>

#include <filesystem>

#include "scene/episode_sampler.h"
#include "scene/procedural_object.h"
#include "util/errors.h"
#include "util/seeded_random.h"

#include <unistd.h>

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

// An object-conditioned HPN with small random weights, saved where the test can load it.
std::string randomObjectHpn() {
  const ArchitectureSpec spec{Architecture::ObjectHpn, kObjectKeypointSlots};
  ModelFile file;
  file.metadata = {{"format", "hyperservo-controller"},
                   {"architecture", "ohpn"},
                   {"keypoints", spec.keypoints},
                   {"hidden", spec.hidden},
                   {"ibvs_interaction", ibvsInteractionName(spec.ibvsInteraction)}};
  SeededRandom random(11);
  for (const auto& [name, shape] : parameterLayout(spec)) {
    NamedTensor tensor{name, shape, {}};
    const double scale = 1.0 / std::sqrt(static_cast<double>(shape.size() == 2 ? shape[1] : 64));
    for (std::int64_t i = 0; i < tensor.numel(); ++i)
      tensor.values.push_back(static_cast<float>(random.uniform(-2.0, 2.0) * scale));
    file.tensors.push_back(tensor);
  }
  const std::string path =
      (std::filesystem::temp_directory_path() / ("hyperservo_ohpn_" + std::to_string(::getpid()) + ".hsm")).string();
  file.save(path);
  return path;
}

TEST(NeuralController, AnObjectHpnReadsTheObjectItIsGiven) {
  const TagView view;
  const std::string model = randomObjectHpn();
  const NeuralNetwork network = NeuralNetwork::fromModel(ModelFile::load(model), &view.object);
  std::vector<Eigen::Vector3d> larger = view.object.points();
  for (Eigen::Vector3d& point : larger) point *= 2.0;
  NeuralController asModelled(network, view.camera, view.object.points());
  NeuralController again(network, view.camera, view.object.points());
  NeuralController asLarger(network, view.camera, larger);
  for (NeuralController* controller : {&asModelled, &again, &asLarger}) controller->setDesired(view.desired());
  const ServoState state = view.shifted(25, -10);
  const Twist twist = asModelled.velocity(state);
  EXPECT_TRUE(twist.isApprox(again.velocity(state)));
  EXPECT_GT((twist - asLarger.velocity(state)).norm(), 1e-4) << "the object's keypoints changed nothing";
  // The same as the network on the condition (the keypoints where the desired camera sees them) and the
  // padded keypoints.
  std::vector<Eigen::Vector3d> seen;
  for (const Eigen::Vector3d& point : view.object.points()) seen.push_back(view.oMd.inverse() * point);
  const Eigen::VectorXf condition =
      objectCondition(network.spec(), normalizeKeypoints(view.camera, view.desired().sStar), seen);
  const Eigen::VectorXf current = paddedKeypoints(network.spec(), normalizeKeypoints(view.camera, state.s));
  EXPECT_TRUE(twist.cast<float>().isApprox(network.forward(network.prepare(condition), current), 1e-4f));
  std::filesystem::remove(model);
}

TEST(NeuralController, TheObjectConditionFindsTheDesiredCameraByPnp) {
  const CameraModel camera = CameraModel::defaultCamera();
  const ArchitectureSpec spec{Architecture::ObjectHpn, kObjectKeypointSlots};
  // Three keypoints (P3P's several solutions: the one that centres the object) and five, non-planar.
  for (const std::vector<Eigen::Vector3d>& points :
       {std::vector<Eigen::Vector3d>{{0.04, 0.0, 0.0}, {-0.03, 0.02, 0.0}, {0.0, -0.05, 0.0}},
        std::vector<Eigen::Vector3d>{
            {0.04, 0.0, 0.0}, {-0.03, 0.02, 0.01}, {0.0, -0.05, 0.02}, {0.05, 0.05, 0.0}, {-0.04, -0.03, 0.03}}}) {
    // The desired camera looks at the keypoints' centroid, as a desired view frames its object.
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (const Eigen::Vector3d& point : points) centroid += point / static_cast<double>(points.size());
    const Pose oMd = lookAt(centroid + Eigen::Vector3d(0.03, -0.02, 0.18), centroid, 1.1);
    const Eigen::VectorXd pixels = projectPoints(camera, oMd, points).pixels;
    const std::optional<Eigen::VectorXf> condition = objectConditionForView(spec, camera, points, pixels);
    ASSERT_TRUE(condition.has_value()) << points.size();
    for (std::size_t k = 0; k < points.size(); ++k) {
      const Eigen::Vector3f seen = (kObjectPointScale * (oMd.inverse() * points[k])).cast<float>();
      EXPECT_TRUE(condition->segment<3>(2 * kObjectKeypointSlots + 3 * k).isApprox(seen, 1e-4f))
          << points.size() << " keypoints, slot " << k << ": " << condition->segment<3>(16 + 3 * k).transpose()
          << " vs " << seen.transpose();
    }
  }
}

// Of P3P's poses, the condition must take the true one for nearly every
// protocol view of a three-keypoint object (dev objects 1500000 on; "looks down
// on the table most", the first rule, got 83 % of these).
TEST(NeuralController, TheConditionOfAThreeKeypointObjectFindsTheTrueDesiredCamera) {
  const CameraModel camera = CameraModel::defaultCamera();
  const ArchitectureSpec spec{Architecture::ObjectHpn, kObjectKeypointSlots};
  int views = 0, right = 0;
  for (std::uint64_t seed = 1500000; seed < 1500400; ++seed) {
    const ObjectModel object = proceduralObject(seed);
    if (object.size() != 3) continue;
    const std::vector<Eigen::Vector3d> points = object.points();
    EpisodeSampler sampler(object, camera, ProtocolConfig::simulation(), 3);
    for (int i = 0; i < 5; ++i) {
      const Pose oMd = sampler.episode(i).oMd;
      const std::optional<Eigen::VectorXf> condition =
          objectConditionForView(spec, camera, points, projectPoints(camera, oMd, points).pixels);
      ++views;
      if (!condition) continue;
      bool same = true;
      for (std::size_t k = 0; k < points.size(); ++k) {
        const Eigen::Vector3f seen = (kObjectPointScale * (oMd.inverse() * points[k])).cast<float>();
        same = same && (condition->segment<3>(2 * kObjectKeypointSlots + 3 * k) - seen).norm() < 1e-3f;
      }
      right += same;
    }
  }
  EXPECT_GT(views, 250);
  EXPECT_GE(right, 0.97 * views) << right << " of " << views;
}

TEST(NeuralController, AnObjectHpnRestsAtEveryGoal) {
  const TagView view;
  const std::string model = randomObjectHpn();
  const NeuralNetwork network = NeuralNetwork::fromModel(ModelFile::load(model), &view.object);
  for (double scale : {0.5, 1.0, 2.0}) {
    std::vector<Eigen::Vector3d> points = view.object.points();
    for (Eigen::Vector3d& point : points) point *= scale;
    NeuralController controller(network, view.camera, points);
    controller.setDesired(view.desired());
    EXPECT_LT(controller.velocity(view.shifted(0, 0)).norm(), 1e-5) << scale;  // float rounding of two paths
    EXPECT_GT(controller.velocity(view.shifted(20, 0)).norm(), 1e-3) << scale;
  }
  std::filesystem::remove(model);
}

TEST(NeuralController, AnObjectHpnWithoutADesiredPoseStandsStill) {
  const TagView view;
  const std::string model = randomObjectHpn();
  NeuralController controller(NeuralNetwork::fromModel(ModelFile::load(model), &view.object), view.camera,
                              view.object.points());
  DesiredObservation lost = view.desired();
  lost.sStar(0) = std::numeric_limits<double>::quiet_NaN();  // PnP has nothing to go on
  controller.setDesired(lost);
  EXPECT_TRUE(controller.velocity(view.shifted(10, 0)).isZero());
  controller.setDesired(view.desired());
  EXPECT_FALSE(controller.velocity(view.shifted(10, 0)).isZero());
  std::filesystem::remove(model);
}

TEST(NeuralController, AnObjectHpnTakesUpToEightKeypoints) {
  const TagView view;
  const std::string model = randomObjectHpn();
  const ControllerContext context{view.camera, ObjectModel::loadByNameOrPath("charging_port")};
  EXPECT_NE(makeAnyController("ohpn", context, model), nullptr);
  nlohmann::json nine = {{"name", "nine"}, {"keypoints", nlohmann::json::array()}};
  for (int k = 0; k < 9; ++k)
    nine["keypoints"].push_back({{"name", "k" + std::to_string(k)}, {"position", {0.01 * k, 0.013 * k * k, 0.0}}});
  const ControllerContext tooMany{view.camera, ObjectModel::parse(nine, "nine.json")};
  try {
    makeAnyController("ohpn", tooMany, model);
    FAIL() << "a nine-keypoint object was accepted";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("model takes up to 8 keypoints but object \"nine\" has 9"),
              std::string::npos)
        << error.what();
  }
  std::filesystem::remove(model);
}

}  // namespace
}  // namespace hyperservo
