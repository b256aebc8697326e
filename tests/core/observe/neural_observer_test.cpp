// neural_observer.cpp: the rigid check, the views without a prior, steep
// views beyond training, and models that are not this object's observer.
#include "observe/neural_observer.h"

#include "data/synthetic_dataset.h"
#include "nn/model_file.h"
#include "nn/observer_network.h"
#include "observe/heatmap_decoding.h"
#include "render/renderer.h"
#include "scene/episode_sampler.h"
#include "scratch_folder.h"
#include "train/observer_trainer.h"
#include "util/errors.h"

#include <gtest/gtest.h>

#include <array>
#include <filesystem>
#include <fstream>

namespace hyperservo {
namespace {

namespace fs = std::filesystem;

using test_support::scratchFolder;

TEST(NeuralObserver, KeypointsThatFitNoRigidViewOfTheObjectAreCaught) {
  const CameraModel camera = CameraModel::defaultCamera();
  for (const char* name : {"apriltag", "charging_port", "toy_horse"}) {
    const ObjectModel object = ObjectModel::loadByNameOrPath(name);
    const Pose oMc = lookAt(Eigen::Vector3d(0.03, -0.02, 0.25), Eigen::Vector3d(0.02, 0.01, 0.0), 0.7);
    Eigen::VectorXd pixels = projectPoints(camera, oMc, object.points()).pixels;
    EXPECT_LT(rigidReprojectionRmsPx(camera, object, pixels), 0.01) << name;
    pixels(2) += 30.0;  // the second keypoint on another feature
    EXPECT_GT(rigidReprojectionRmsPx(camera, object, pixels), ObserverRules().maximumReprojectionPx) << name;
  }
  // Three keypoints leave PnP nothing to check.
  ObjectModel triangle = ObjectModel::loadByNameOrPath("apriltag");
  triangle.keypoints.pop_back();
  Eigen::VectorXd three(6);
  three << 100, 100, 300, 120, 90, 400;
  EXPECT_EQ(rigidReprojectionRmsPx(camera, triangle, three), 0.0);
}

TEST(NeuralObserver, ViewsMoveOnlyTheAnchorsKeypointsTheyPlaceElsewhere) {
  Eigen::VectorXd truth(8);
  truth << 100, 100, 200, 100, 200, 200, 100, 200;
  std::vector<Eigen::VectorXd> views;
  for (int v = 0; v < 5; ++v) {
    Eigen::VectorXd seen = truth;
    seen(2) += 0.5 * (v - 2);  // small view-to-view scatter
    seen(7) -= 0.3 * (v - 2);
    views.push_back(seen);
  }
  Eigen::VectorXd anchor = views[0];
  views[0].segment<2>(0) += Eigen::Vector2d(12, 10);  // the anchor took an inner corner of the border
  views[1].segment<2>(4) += Eigen::Vector2d(-15, 0);  // another view a look-alike of the third corner
  const Eigen::VectorXd combined = NeuralObserver::combineViews(views);
  // The first corner takes the views' medoid, the truth here; the others
  // keep the anchor's positions exactly, their scatter and all.
  EXPECT_LT((combined.segment<2>(0) - truth.segment<2>(0)).norm(), 1e-9);
  EXPECT_EQ(combined.segment<6>(2), anchor.segment<6>(2));
  // With two views there is no majority: the anchor stands.
  EXPECT_EQ(NeuralObserver::combineViews({views[0], views[2]}), views[0]);
}

TEST(NeuralObserver, EachViewWithoutAPriorSeesTheTagWhereItIs) {
  // The shipped observer on lab renders at desired poses: a view whose
  // intrinsics or mapping back were wrong would be tens of pixels off.
  const ObjectModel tag = ObjectModel::loadByNameOrPath("apriltag");
  const CameraModel camera;
  Renderer renderer(camera);
  const EpisodeSampler sampler(tag, camera, ProtocolConfig::simulation(), 3);
  NeuralObserver observer(std::string(HYPERSERVO_RESOURCES) + "/models/apriltag_observer.hsm", tag, camera);
  const std::vector<NeuralObserver::View> views = NeuralObserver::defaultViewsWithoutPrior();
  std::vector<double> errorSum(views.size() + 1, 0.0);  // each view alone, then all of them
  const int images = 6;
  for (int i = 0; i < images; ++i) {
    renderer.setScene(buildScene(tag, {SceneKind::Lab, static_cast<std::uint64_t>(i), {}}));
    const Pose oMc = sampler.episode(i).oMd;
    const RgbImage image = renderer.render(oMc);
    const Eigen::VectorXd truth = projectPoints(camera, oMc, tag.points()).pixels;
    for (std::size_t v = 0; v <= views.size(); ++v) {
      if (v < views.size())
        observer.setViewsWithoutPrior({views[v]});
      else
        observer.setViewsWithoutPrior(NeuralObserver::defaultViewsWithoutPrior());
      const Observation seen = observer.observe({&image, std::nullopt, std::nullopt});
      ASSERT_TRUE(seen.found) << "image " << i << ", view " << v << ": " << seen.message;
      errorSum[v] += (seen.pixels - truth).reshaped(2, 4).colwise().norm().mean() / images;
    }
  }
  for (std::size_t v = 0; v < views.size(); ++v) {
    std::printf("view %zu (scale %.2f, shift %.0f, %.0f): mean error %.2f px\n", v, views[v].scale, views[v].shift.x(),
                views[v].shift.y(), errorSum[v]);
    EXPECT_LT(errorSum[v], 3.5) << v;
  }
  std::printf("all views: mean error %.2f px\n", errorSum[views.size()]);
  // Together no less precise than the image alone.
  EXPECT_LE(errorSum[views.size()], errorSum[0] + 0.05);
  EXPECT_THROW(observer.setViewsWithoutPrior({}), InputError);
}

TEST(NeuralObserver, FromViewsSteeperThanItsTrainingItAnswersRightOrNotAtAll) {
  // The shipped observer learnt from renders within 35 degrees of the tag's
  // normal. On lab renders 45 to 65 degrees off: found where its training
  // reaches (within ObserverRules::beyondTrainingViewsDeg), each corner
  // visible; beyond, right or refused, never a wrong set.
  const ObjectModel tag = ObjectModel::loadByNameOrPath("apriltag");
  const CameraModel camera;
  Renderer renderer(camera);
  renderer.setScene(buildScene(tag, {SceneKind::Lab, 2, {}}));
  NeuralObserver observer(std::string(HYPERSERVO_RESOURCES) + "/models/apriltag_observer.hsm", tag, camera);
  const double believedDeg = observer.rules().viewLimitDeg(true);
  EXPECT_DOUBLE_EQ(believedDeg,
                   NeuralObserver::kUnrecordedTrainingViewAngleDeg + ObserverRules().beyondTrainingViewsDeg);
  int found = 0;
  // At 75 degrees this model's heatmaps can form a false set that fits a
  // shallower rigid view (136 px off at heading 0): no rule on its answer
  // tells it from a right one. Only training images from such views cure that.
  for (double degrees : {45.0, 55.0, 65.0}) {
    for (double heading : {0.0, 2.0}) {
      const double tilt = degrees * M_PI / 180.0;
      const Eigen::Vector3d eye =
          tag.centroid() + 0.22 * Eigen::Vector3d(std::sin(tilt) * std::cos(heading),
                                                  std::sin(tilt) * std::sin(heading), std::cos(tilt));
      const Pose oMc = lookAt(eye, tag.centroid(), 0.4);
      const RgbImage image = renderer.render(oMc);
      const Eigen::VectorXd truth = projectPoints(camera, oMc, tag.points()).pixels;
      const Observation seen = observer.observe({&image, std::nullopt, std::nullopt});
      if (degrees <= believedDeg) {
        EXPECT_TRUE(seen.found) << degrees << " degrees: " << seen.message;
      }
      if (!seen.found) {  // refused, with its reason: steeper than its training, or no rigid fit
        EXPECT_GT(degrees, believedDeg) << seen.message;
        continue;
      }
      ++found;
      EXPECT_LT((seen.pixels - truth).reshaped(2, 4).colwise().norm().maxCoeff(), 6.0) << degrees;
      for (Visibility v : seen.states) EXPECT_EQ(v, Visibility::Visible) << degrees;
    }
  }
  EXPECT_GE(found, 2);
  // A rules file can widen what it answers for, and it then answers for what it never learnt.
  ObserverRules trusting;
  trusting.beyondTrainingViewsDeg = 60.0;
  observer.setRules(trusting);
  EXPECT_DOUBLE_EQ(observer.rules().trainedViewAngleDeg, NeuralObserver::kUnrecordedTrainingViewAngleDeg);
  EXPECT_DOUBLE_EQ(observer.rules().viewLimitDeg(true), ObserverRules().maximumPlanarViewAngleDeg);
}

TEST(NeuralObserver, WrongModelsAreRefused) {
  const ObjectModel tag = ObjectModel::loadByNameOrPath("apriltag");
  const CameraModel camera;
  // A controller model is not an observer.
  EXPECT_THROW(NeuralObserver(std::string(HYPERSERVO_RESOURCES) + "/models/apriltag_hpn.hsm", tag, camera), InputError);
  EXPECT_THROW(NeuralObserver("", tag, camera), InputError);
  // An observer for 5 keypoints is not one for the 4-corner tag.
  const fs::path dir = scratchFolder("hyperservo_observer_5");
  fs::create_directories(dir);
  const fs::path file = dir / "observer.hsm";
  ObserverNet net(ObserverSpec{"light", 5});
  ModelFile m;
  m.metadata = {{"format", "hyperservo-observer"}, {"backbone", "light"}, {"keypoints", 5}};
  net->exportTo(m);
  m.save(file.string());
  try {
    NeuralObserver(file.string(), tag, camera);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("finds 5 keypoints"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace hyperservo
