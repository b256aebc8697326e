// core/data/synthetic_dataset: `render`'s labelled images, from the protocol's poses or from all round.
#include "data/synthetic_dataset.h"

#include "data/annotations.h"
#include "geometry/se3.h"
#include "scratch_folder.h"
#include "util/errors.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>

namespace hyperservo {
namespace {

namespace fs = std::filesystem;

using test_support::scratchFolder;

std::vector<nlohmann::json> poseLines(const fs::path& dir) {
  std::vector<nlohmann::json> lines;
  std::ifstream in(dir / "poses.jsonl");
  for (std::string line; std::getline(in, line);) lines.push_back(nlohmann::json::parse(line));
  return lines;
}

Pose poseOf(const nlohmann::json& line) {
  Pose oMc = Pose::Identity();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) oMc.matrix()(r, c) = line.at("oMc").at(4 * r + c).get<double>();
  return oMc;
}

TEST(SyntheticDataset, ViewsFromAllRoundLookAtTheObjectFromTheAnglesAskedOverTheFaceItRestsOn) {
  const fs::path dir = scratchFolder("hyperservo_dataset_all_round");
  DatasetConfig c;
  c.object = ObjectModel::loadByNameOrPath("toy_horse");
  c.count = 24;
  c.scene = SceneKind::Plain;
  c.seed = 8;
  c.restingFaces = {-Eigen::Vector3d::UnitY(), -Eigen::Vector3d::UnitZ()};  // standing on its hooves, or lying
  c.viewAnglesDeg = std::make_pair(45.0, 75.0);
  c.outDir = dir.string();
  const DatasetSummary summary = renderDataset(c, {});
  ASSERT_EQ(summary.images, 24);
  const AnnotationSet set = AnnotationSet::loadCoco((dir / "annotations.json").string(), c.object);
  const std::vector<nlohmann::json> lines = poseLines(dir);
  ASSERT_EQ(lines.size(), 24u);
  int standing = 0, hiddenBehindTheFarFlank = 0, behindTheFarFlank = 0;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const Pose oMc = poseOf(lines[i]);
    const Eigen::Vector3d face(lines[i]["resting_face"][0], lines[i]["resting_face"][1], lines[i]["resting_face"][2]);
    ASSERT_TRUE(face.isApprox(-Eigen::Vector3d::UnitY()) || face.isApprox(-Eigen::Vector3d::UnitZ()))
        << face.transpose();
    standing += face.isApprox(-Eigen::Vector3d::UnitY());
    // The optical axis is the line of sight to the point looked at: within the angles off the table's normal.
    const double offDeg = std::acos(std::clamp(-oMc.linear().col(2).dot(-face), -1.0, 1.0)) * 180.0 / M_PI;
    EXPECT_GE(offDeg, 45.0 - 1e-6) << i;
    EXPECT_LE(offDeg, 75.0 + 1e-6) << i;
    // Every keypoint in view, labelled visible or hidden.
    int hidden = 0;
    for (const KeypointLabel& label : set.image(static_cast<int>(i)).keypoints) {
      EXPECT_TRUE(label.labeled()) << i;
      hidden += label.visibility == Visibility::Occluded;
    }
    // Standing, seen from the flank its keypoints are not on (they lie at z 0.023 to 0.035 of a 0.04 body).
    if (face.isApprox(-Eigen::Vector3d::UnitY()) && oMc.translation().z() < -0.05) {
      ++behindTheFarFlank;
      hiddenBehindTheFarFlank += hidden > 0;
    }
    if (face.isApprox(-Eigen::Vector3d::UnitZ())) EXPECT_GT(oMc.translation().z(), 0.0) << i;  // above the table
  }
  EXPECT_GT(standing, 4);
  EXPECT_LT(standing, 20);
  ASSERT_GT(behindTheFarFlank, 0);
  EXPECT_EQ(hiddenBehindTheFarFlank, behindTheFarFlank);
  EXPECT_GT(summary.keypointsOccluded, 0);
}

TEST(SyntheticDataset, BadViewAnglesAndFacesAreRefusedBeforeAnythingIsWritten) {
  const fs::path dir = scratchFolder("hyperservo_dataset_bad");
  DatasetConfig c;
  c.object = ObjectModel::loadByNameOrPath("toy_horse");
  c.count = 2;
  c.outDir = (dir / "out").string();
  c.viewAnglesDeg = std::make_pair(60.0, 30.0);
  EXPECT_THROW(renderDataset(c, {}), InputError);
  c.viewAnglesDeg = std::make_pair(10.0, 90.0);  // in the table's plane
  EXPECT_THROW(renderDataset(c, {}), InputError);
  c.viewAnglesDeg.reset();
  c.restingFaces = {Eigen::Vector3d::Zero()};
  EXPECT_THROW(renderDataset(c, {}), InputError);
  c.restingFaces.clear();
  EXPECT_THROW(renderDataset(c, {}), InputError);
  c.restingFaces = {-Eigen::Vector3d::UnitY()};  // standing, seen from the protocol's poses: from below the table
  EXPECT_THROW(renderDataset(c, {}), InputError);
  EXPECT_FALSE(fs::exists(dir / "out" / "annotations.json"));
}

}  // namespace
}  // namespace hyperservo
