// observer_augmentation.cpp: augmented samples, keypoints moving with the
// image, turns, outlines and background replacement.
#include "train/observer_augmentation.h"

#include "geometry/se3.h"
#include "render/image.h"
#include "scratch_folder.h"
#include "util/errors.h"

#include <opencv2/imgproc.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>

namespace hyperservo {
namespace {

ObserverSample squareSample() {
  ObserverSample s;
  s.image = cv::Mat(240, 320, CV_8UC3, cv::Scalar(40, 40, 40));
  cv::rectangle(s.image, cv::Rect(140, 100, 40, 40), cv::Scalar(255, 255, 255), cv::FILLED);
  s.keypoints = {{140, 100}, {179, 100}, {179, 139}, {140, 139}};
  s.labeled = {true, true, true, true};
  return s;
}

TEST(ObserverAugmentation, LeavesTheTrainingSampleUntouched) {
  // Regression: a shallow cv::Mat copy let the warp write into the training set,
  // which degraded epoch after epoch until the network gave up.
  const ObserverSample original = squareSample();
  const cv::Mat pristine = original.image.clone();
  SeededRandom random(3);
  for (int i = 0; i < 20; ++i) augmentSample(original, random);
  EXPECT_EQ(cv::norm(original.image, pristine, cv::NORM_INF), 0.0);
}

TEST(ObserverAugmentation, KeypointsMoveWithTheImage) {
  const ObserverSample original = squareSample();
  SeededRandom random(5);
  for (int i = 0; i < 20; ++i) {
    const ObserverSample a = augmentSample(original, random);
    for (std::size_t k = 0; k < a.keypoints.size(); ++k) {
      if (!a.labeled[k]) continue;
      // Each corner of the white square stays on a bright pixel next to the darker outside.
      const cv::Point p(cvRound(a.keypoints[k].x), cvRound(a.keypoints[k].y));
      cv::Mat gray;
      cv::cvtColor(a.image, gray, cv::COLOR_RGB2GRAY);
      const cv::Rect window(p.x - 3, p.y - 3, 7, 7);
      if ((window & cv::Rect(0, 0, gray.cols, gray.rows)) != window) continue;
      double lo, hi;
      cv::minMaxLoc(gray(window), &lo, &hi);
      EXPECT_GT(hi - lo, 60) << "sample " << i << " keypoint " << k;
    }
  }
}

TEST(ObserverAugmentation, TurnsRollTheObjectAllTheWayRoundAndKeepItInView) {
  // The square near the image's corner: a turn about the image's centre would
  // often push it out; about the keypoints' centre it stays in view. The first
  // corner's direction from the centre covers every quadrant (the +-20 degrees
  // of the plain homography only one), and every corner still sits on the edge.
  ObserverSample original;
  original.image = cv::Mat(240, 320, CV_8UC3, cv::Scalar(40, 40, 40));
  cv::rectangle(original.image, cv::Rect(30, 30, 40, 40), cv::Scalar(255, 255, 255), cv::FILLED);
  original.keypoints = {{30, 30}, {69, 30}, {69, 69}, {30, 69}};
  original.labeled = {true, true, true, true};
  auto quadrants = [&](double turnShare, int& allLabelled) {
    SeededRandom random(23);
    std::set<int> seen;
    allLabelled = 0;
    for (int i = 0; i < 200; ++i) {
      const ObserverSample a = augmentSample(original, random, nullptr, turnShare);
      if (std::count(a.labeled.begin(), a.labeled.end(), true) == 4) ++allLabelled;
      const cv::Point2f centre = 0.25f * (a.keypoints[0] + a.keypoints[1] + a.keypoints[2] + a.keypoints[3]);
      const cv::Point2f d = a.keypoints[0] - centre;
      seen.insert((d.x >= 0 ? 1 : 0) + (d.y >= 0 ? 2 : 0));
      cv::Mat gray;
      cv::cvtColor(a.image, gray, cv::COLOR_RGB2GRAY);
      for (std::size_t k = 0; k < 4; ++k) {
        const cv::Point p(cvRound(a.keypoints[k].x), cvRound(a.keypoints[k].y));
        const cv::Rect window(p.x - 3, p.y - 3, 7, 7);
        if (!a.labeled[k] || (window & cv::Rect(0, 0, gray.cols, gray.rows)) != window) continue;
        double lo, hi;
        cv::minMaxLoc(gray(window), &lo, &hi);
        EXPECT_GT(hi - lo, 60) << "turn share " << turnShare << " sample " << i << " keypoint " << k;
      }
    }
    return seen.size();
  };
  int labelledPlain = 0, labelledTurned = 0;
  EXPECT_EQ(quadrants(0.0, labelledPlain), 1u);
  EXPECT_EQ(quadrants(1.0, labelledTurned), 4u);
  // The turn itself moves no corner out (only the shift and scale do, as without it).
  EXPECT_GT(labelledPlain, 50);
  EXPECT_GT(labelledTurned, 0.85 * labelledPlain);
}

TEST(ObserverAugmentation, TheOutlineIsTheCollisionBoxSeenFromTheLabelledPose) {
  const ObjectModel tag = ObjectModel::loadByNameOrPath("apriltag");
  const CameraModel camera = CameraModel::defaultCamera();
  Pose oMc = Pose::Identity();
  oMc.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix() *
                 Eigen::AngleAxisd(-0.25, Eigen::Vector3d::UnitY()).toRotationMatrix();
  oMc.translation() = Eigen::Vector3d(0.02, -0.01, 0.3);
  const Eigen::VectorXd labels = projectPoints(camera, oMc, tag.points()).pixels;
  const std::vector<cv::Point2f> outline = projectedObjectOutline(camera, tag, labels);
  ASSERT_GE(outline.size(), 4u);
  // Every corner of the box (the tag's plate) lies on the outline or inside it;
  // the keypoints (the black square's corners) lie strictly inside.
  const Eigen::AlignedBox3d box(tag.collisionMin, tag.collisionMax);
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector2d uv =
        *camera.project(oMc.inverse() * box.corner(static_cast<Eigen::AlignedBox3d::CornerType>(i)));
    EXPECT_GE(cv::pointPolygonTest(outline, cv::Point2f(uv.x(), uv.y()), true), -0.01) << "box corner " << i;
  }
  for (int k = 0; k < 4; ++k) {
    EXPECT_GT(cv::pointPolygonTest(outline, cv::Point2f(labels(2 * k), labels(2 * k + 1)), true), 3.0)
        << "keypoint " << k;
  }
  // Labels that fit no rigid view, or an unlabelled keypoint, give no outline.
  Eigen::VectorXd wrong = labels;
  wrong(0) += 30;
  EXPECT_TRUE(projectedObjectOutline(camera, tag, wrong).empty());
  Eigen::VectorXd partial = labels;
  partial(2) = std::nan("");
  EXPECT_TRUE(projectedObjectOutline(camera, tag, partial).empty());
}

TEST(ObserverAugmentation, BackgroundReplacementReachesTheOutline) {
  // A white square (the object) in a 6 px green ring (its table): without an
  // outline the ring lies inside the keypoints' widened hull and is always
  // kept; with the square as outline it is repainted in about half the samples.
  ObserverSample original = squareSample();
  cv::rectangle(original.image, cv::Rect(134, 94, 52, 52), cv::Scalar(0, 255, 0), cv::FILLED);
  cv::rectangle(original.image, cv::Rect(140, 100, 40, 40), cv::Scalar(255, 255, 255), cv::FILLED);
  auto ringKept = [](const ObserverSample& s) {
    SeededRandom random(17);
    int kept = 0;
    for (int i = 0; i < 100; ++i) {
      const ObserverSample a = augmentSample(s, random);
      // Green next to the square: the ring (1,100 px before the warp's
      // scaling by 0.8 to 1.2), not the 1.5 px rim the outline keeps.
      const cv::Rect near = cv::boundingRect(a.keypoints) + cv::Size(20, 20) - cv::Point(10, 10);
      cv::Mat green;
      cv::inRange(a.image(near & cv::Rect(0, 0, a.image.cols, a.image.rows)), cv::Scalar(0, 110, 0),
                  cv::Scalar(60, 255, 60), green);
      if (cv::countNonZero(green) > 500) ++kept;
    }
    return kept;
  };
  EXPECT_GT(ringKept(original), 95);
  original.outline = original.keypoints;
  const int withOutline = ringKept(original);
  EXPECT_GT(withOutline, 30);
  EXPECT_LT(withOutline, 70);
}

TEST(ObserverAugmentation, PhotographsFromNestedFoldersReplaceHalfTheBackgrounds) {
  // A "wallpaper package": one pure red photo in NAME/contents/images/.
  const std::filesystem::path dir = test_support::scratchFolder("hyperservo_background_photos");
  std::filesystem::create_directories(dir / "Red/contents/images");
  RgbImage red;
  red.width = 1200, red.height = 700;
  red.data.resize(static_cast<std::size_t>(red.width) * red.height * 3);
  for (std::size_t i = 0; i < red.data.size(); i += 3) red.data[i] = 230, red.data[i + 1] = 20, red.data[i + 2] = 20;
  saveImage(red, (dir / "Red/contents/images/1200x700.png").string());
  const std::vector<std::string> files = listImageFilesRecursively(dir.string(), "--background-photos");
  ASSERT_EQ(files.size(), 1u);
  const BackgroundPhotos photos(files);
  EXPECT_EQ(photos.size(), 1u);

  // The image's corner (outside the object's widened hull) is red where a
  // photo replaced the background: in about a quarter of the samples (half
  // are replaced, half of those by a photo), and never without photos.
  auto redCorners = [](const BackgroundPhotos* with) {
    SeededRandom random(11);
    const ObserverSample original = squareSample();
    int red = 0;
    for (int i = 0; i < 200; ++i) {
      const ObserverSample a = augmentSample(original, random, with);
      const cv::Scalar corner = cv::mean(a.image(cv::Rect(0, 0, 30, 30)));
      if (corner[0] > 120 && corner[1] < 70 && corner[2] < 70) ++red;
    }
    return red;
  };
  const int withPhotos = redCorners(&photos);
  EXPECT_GT(withPhotos, 25);
  EXPECT_LT(withPhotos, 80);
  EXPECT_LT(redCorners(nullptr), 10);

  // A photo that cannot be read is named.
  std::ofstream(dir / "broken.jpg") << "not a jpeg";
  try {
    BackgroundPhotos broken(std::vector<std::string>{(dir / "broken.jpg").string()});
    FAIL() << "a broken photo was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("broken.jpg"), std::string::npos) << e.what();
  }
  EXPECT_THROW(listImageFilesRecursively((dir / "Red/metadata").string(), "--background-photos"), InputError);
}

TEST(ObserverAugmentation, PrintedBackgroundsAreLinesOfSmallMarksAtAnyTurn) {
  // Printed matter on a table lured the detector's peaks onto its letters; the
  // print background must look like text: many small marks, a minority of ink.
  SeededRandom random(21);
  std::set<int> orientations;
  for (int i = 0; i < 12; ++i) {
    const cv::Mat page = proceduralBackground(BackgroundKind::Print, random, 320, 240);
    ASSERT_EQ(page.size(), cv::Size(320, 240));
    ASSERT_EQ(page.type(), CV_8UC3);
    cv::Mat gray, marks;
    cv::cvtColor(page, gray, cv::COLOR_RGB2GRAY);
    cv::threshold(gray, marks, 0, 255, cv::THRESH_BINARY | cv::THRESH_OTSU);
    // The ink is the minority class whichever way round the page is printed.
    if (cv::countNonZero(marks) > marks.total() / 2) cv::bitwise_not(marks, marks);
    cv::Mat labels, stats, centroids;
    const int components = cv::connectedComponentsWithStats(marks, labels, stats, centroids) - 1;
    EXPECT_GT(components, 20) << "page " << i;
    const double inkShare = static_cast<double>(cv::countNonZero(marks)) / marks.total();
    EXPECT_GT(inkShare, 0.01) << "page " << i;
    EXPECT_LT(inkShare, 0.5) << "page " << i;
    // The lines' direction, from the ink's second moments.
    const cv::Moments m = cv::moments(marks, true);
    orientations.insert(
        static_cast<int>(std::floor((0.5 * std::atan2(2 * m.mu11, m.mu20 - m.mu02) + M_PI / 2) / (M_PI / 4))));
  }
  EXPECT_GE(orientations.size(), 2u) << "every page printed the same way up";
}

}  // namespace
}  // namespace hyperservo
