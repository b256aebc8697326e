// Calibration on synthetic chessboard photographs: a board texture warped by
// the exact homography K [r1 r2 t] of a known pose, so the truth is known.
#include "robot/calibration.h"

#include "scratch_folder.h"

#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <gtest/gtest.h>

namespace hyperservo {
namespace {

const ChessboardSpec kBoard{9, 6, 0.02};

// The image of the board (inner corner (c, r) at (c, r) * square in the target
// frame) seen from a camera at cMt.
void writeBoardImage(const CameraModel& camera, const Pose& cMt, const std::string& file) {
  const int S = 40, margin = 1;  // texture pixels per square, white squares around the board
  const int squaresX = kBoard.columns + 1 + 2 * margin, squaresY = kBoard.rows + 1 + 2 * margin;
  cv::Mat texture(squaresY * S, squaresX * S, CV_8UC1, cv::Scalar(255));
  for (int y = 0; y < kBoard.rows + 1; ++y)
    for (int x = 0; x < kBoard.columns + 1; ++x)
      if ((x + y) % 2 == 0) texture(cv::Rect((x + margin) * S, (y + margin) * S, S, S)).setTo(0);
  // Texture pixel centre -> target metres; the first inner corner sits at (margin + 1) * S.
  const double q = kBoard.squareMeters;
  const cv::Matx33d toMetres(q / S, 0, (0.5 / S - 1 - margin) * q, 0, q / S, (0.5 / S - 1 - margin) * q, 0, 0, 1);
  const Eigen::Matrix3d K = camera.intrinsicMatrix();
  cv::Matx33d plane;
  for (int i = 0; i < 3; ++i) {
    plane(i, 0) = cMt.linear()(i, 0);
    plane(i, 1) = cMt.linear()(i, 1);
    plane(i, 2) = cMt.translation()(i);
  }
  cv::Matx33d Kcv;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) Kcv(i, j) = K(i, j);
  cv::Mat image;
  cv::warpPerspective(texture, image, cv::Mat(Kcv * plane * toMetres), cv::Size(camera.width, camera.height),
                      cv::INTER_AREA, cv::BORDER_CONSTANT, cv::Scalar(128));
  cv::imwrite(file, image);
}

// A camera 0.35 m from the board's centre, tilted by (ax, ay) and rolled by rz.
Pose viewOfBoard(double ax, double ay, double rz) {
  const Eigen::Vector3d centre(kBoard.columns / 2.0 * kBoard.squareMeters, kBoard.rows / 2.0 * kBoard.squareMeters, 0);
  const Eigen::Matrix3d R =
      (Eigen::AngleAxisd(ax, Eigen::Vector3d::UnitX()) * Eigen::AngleAxisd(ay, Eigen::Vector3d::UnitY()) *
       Eigen::AngleAxisd(rz, Eigen::Vector3d::UnitZ()))
          .toRotationMatrix();
  Pose tMc = Pose::Identity();
  tMc.linear() = R;
  tMc.translation() = centre - R.col(2) * 0.35;  // optical axis through the centre
  return tMc.inverse();
}

TEST(Calibration, IntrinsicsFromChessboardImages) {
  const auto dir = test_support::scratchFolder("calib_intrinsics");
  std::filesystem::create_directories(dir);
  CameraModel truth;
  truth.fx = 520;
  truth.fy = 515;
  truth.cx = 322;
  truth.cy = 236;
  std::vector<std::string> files;
  int i = 0;
  for (double ax : {-0.35, 0.0, 0.35})
    for (double ay : {-0.3, 0.05, 0.3}) {
      files.push_back((dir / ("board" + std::to_string(i) + ".png")).string());
      writeBoardImage(truth, viewOfBoard(ax, ay, 0.2 * (i % 3 - 1)), files.back());
      ++i;
    }
  files.push_back((dir / "blank.png").string());
  cv::imwrite(files.back(), cv::Mat(480, 640, CV_8UC1, cv::Scalar(90)));
  const IntrinsicsResult r = calibrateIntrinsics(files, kBoard);
  EXPECT_EQ(r.imagesUsed, 9);
  ASSERT_EQ(r.rejected.size(), 1u);
  EXPECT_EQ(r.rejected[0], files.back());
  EXPECT_LT(r.rmsPx, 0.5);
  EXPECT_NEAR(r.camera.fx, truth.fx, 0.01 * truth.fx);
  EXPECT_NEAR(r.camera.fy, truth.fy, 0.01 * truth.fy);
  EXPECT_NEAR(r.camera.cx, truth.cx, 3.0);
  EXPECT_NEAR(r.camera.cy, truth.cy, 3.0);
  EXPECT_EQ(r.camera.width, 640);
}

// The image of a planar target texture, `toMetres` taking its pixel centres to
// target-frame metres, seen from a camera at cMt.
void writeTargetImage(const CameraModel& camera, const Pose& cMt, const cv::Mat& texture, const cv::Matx33d& toMetres,
                      const std::string& file) {
  const Eigen::Matrix3d K = camera.intrinsicMatrix();
  cv::Matx33d plane, Kcv;
  for (int i = 0; i < 3; ++i) {
    plane(i, 0) = cMt.linear()(i, 0);
    plane(i, 1) = cMt.linear()(i, 1);
    plane(i, 2) = cMt.translation()(i);
    for (int j = 0; j < 3; ++j) Kcv(i, j) = K(i, j);
  }
  cv::Mat image;
  cv::warpPerspective(texture, image, cv::Mat(Kcv * plane * toMetres), cv::Size(camera.width, camera.height),
                      cv::INTER_AREA, cv::BORDER_CONSTANT, cv::Scalar(128));
  cv::imwrite(file, image);
}

// Nine views of `target` from a camera with `truth`'s intrinsics, and the
// intrinsics calibrated back from them.
IntrinsicsResult calibrateFromNineViews(const CameraModel& truth, const ChessboardSpec& target, const cv::Mat& texture,
                                        const cv::Matx33d& toMetres, const Eigen::Vector3d& centre,
                                        const std::string& name) {
  const auto dir = test_support::scratchFolder("calib_" + name);
  std::filesystem::create_directories(dir);
  std::vector<std::string> files;
  int i = 0;
  for (double ax : {-0.35, 0.0, 0.35})
    for (double ay : {-0.3, 0.05, 0.3}) {
      const Eigen::Matrix3d R =
          (Eigen::AngleAxisd(ax, Eigen::Vector3d::UnitX()) * Eigen::AngleAxisd(ay, Eigen::Vector3d::UnitY()) *
           Eigen::AngleAxisd(0.2 * (i % 3 - 1), Eigen::Vector3d::UnitZ()))
              .toRotationMatrix();
      Pose tMc = Pose::Identity();
      tMc.linear() = R;
      tMc.translation() = centre - R.col(2) * 0.35;
      files.push_back((dir / (name + std::to_string(i) + ".png")).string());
      writeTargetImage(truth, tMc.inverse(), texture, toMetres, files.back());
      ++i;
    }
  return calibrateIntrinsics(files, target);
}

CameraModel skewedTruth() {
  CameraModel truth;
  truth.fx = 520, truth.fy = 515, truth.cx = 322, truth.cy = 236;
  return truth;
}

void expectIntrinsicsOf(const IntrinsicsResult& r, const CameraModel& truth, int views) {
  EXPECT_EQ(r.imagesUsed, views);
  EXPECT_LT(r.rmsPx, 0.5);
  EXPECT_NEAR(r.camera.fx, truth.fx, 0.01 * truth.fx);
  EXPECT_NEAR(r.camera.fy, truth.fy, 0.01 * truth.fy);
  EXPECT_NEAR(r.camera.cx, truth.cx, 3.0);
  EXPECT_NEAR(r.camera.cy, truth.cy, 3.0);
}

TEST(Calibration, IntrinsicsFromSymmetricAndAsymmetricCircleGrids) {
  const CameraModel truth = skewedTruth();
  for (const char* kind : {"circles", "acircles"}) {
    SCOPED_TRACE(kind);
    const ChessboardSpec grid =
        ChessboardSpec::parse(kind, kind == std::string("circles") ? "7x5" : "4x9", 0.02, 0, "");
    // Black dots of 0.6 spacing on white, 40 texture pixels per spacing, one spacing of margin.
    const int S = 40;
    double width = 0, height = 0;
    std::vector<cv::Point2d> centres;
    for (int r = 0; r < grid.rows; ++r)
      for (int c = 0; c < grid.columns; ++c) {
        const double x = grid.kind == TargetKind::AsymmetricCircles ? 2 * c + r % 2 : c;
        centres.emplace_back((x + 1) * S, (r + 1) * S);
        width = std::max(width, (x + 2) * S);
        height = std::max(height, (r + 2.0) * S);
      }
    cv::Mat texture(static_cast<int>(height), static_cast<int>(width), CV_8UC1, cv::Scalar(255));
    for (const cv::Point2d& p : centres)
      cv::circle(texture, p, static_cast<int>(0.3 * S), cv::Scalar(0), cv::FILLED, cv::LINE_AA);
    const double q = grid.squareMeters;
    const cv::Matx33d toMetres(q / S, 0, (0.5 / S - 1) * q, 0, q / S, (0.5 / S - 1) * q, 0, 0, 1);
    const Eigen::Vector3d centre((width / S / 2 - 1) * q, (height / S / 2 - 1) * q, 0);
    expectIntrinsicsOf(calibrateFromNineViews(truth, grid, texture, toMetres, centre, kind), truth, 9);
  }
}

TEST(Calibration, IntrinsicsFromAChArUcoBoard) {
  const CameraModel truth = skewedTruth();
  const ChessboardSpec board = ChessboardSpec::parse("charuco", "8x6", 0.025, 0.018, "DICT_5X5_100");
  const cv::Ptr<cv::aruco::CharucoBoard> charuco = cv::aruco::CharucoBoard::create(
      8, 6, 0.025f, 0.018f, cv::aruco::getPredefinedDictionary(cv::aruco::DICT_5X5_100));
  cv::Mat drawn;
  charuco->draw(cv::Size(8 * 60, 6 * 60), drawn, 0, 1);
  cv::Mat texture;
  cv::copyMakeBorder(drawn, texture, 60, 60, 60, 60, cv::BORDER_CONSTANT, cv::Scalar(255));
  // Where OpenCV drew its corners, from its own detector on the flat texture:
  // the texture-to-board homography follows whatever convention it drew in.
  std::vector<std::vector<cv::Point2f>> markers;
  std::vector<int> ids, cornerIds;
  std::vector<cv::Point2f> corners;
  cv::aruco::detectMarkers(texture, charuco->dictionary, markers, ids);
  cv::aruco::interpolateCornersCharuco(markers, ids, texture, charuco, corners, cornerIds);
  ASSERT_GE(cornerIds.size(), 30u);
  std::vector<cv::Point2f> boardXy;
  for (int id : cornerIds) boardXy.emplace_back(charuco->chessboardCorners[id].x, charuco->chessboardCorners[id].y);
  const cv::Matx33d toMetres(cv::findHomography(corners, boardXy));
  expectIntrinsicsOf(calibrateFromNineViews(truth, board, texture, toMetres, Eigen::Vector3d(0.1, 0.075, 0), "charuco"),
                     truth, 9);
}

// Core names the field; the command line names it by its flag (as train_command_test checks for --stride).
TEST(Calibration, TargetsAreRefusedByFieldWhenTheyMakeNoSense) {
  auto errorOf = [](const std::string& kind, const std::string& size, double square, double marker,
                    const std::string& dictionary) {
    try {
      ChessboardSpec::parse(kind, size, square, marker, dictionary);
    } catch (const InputError& e) {
      return e.field() + " | " + e.what();
    }
    return std::string();
  };
  EXPECT_EQ(errorOf("charuco", "8x6", 0.025, 0, "DICT_5X5_100")
                .find("marker | marker: a ChArUco board needs its marker side"),
            0u);
  EXPECT_NE(errorOf("charuco", "8x6", 0.025, 0.03, "DICT_5X5_100").find("below the square side (0.025"),
            std::string::npos);
  EXPECT_EQ(errorOf("charuco", "8x6", 0.025, 0.018, "DICT_9X9").find("dictionary | dictionary: \"DICT_9X9\""), 0u);
  EXPECT_EQ(errorOf("circles", "1x5", 0.02, 0, "").find("board | board: at least 2x2"), 0u);
  EXPECT_EQ(
      errorOf("dots", "4x4", 0.02, 0, "").find("target | target: expected chessboard, circles, acircles or charuco"),
      0u);
  EXPECT_EQ(errorOf("chessboard", "9x6", 0.02, 0, ""), "");
}

TEST(Calibration, TooFewBoardsIsAClearError) {
  const auto dir = test_support::scratchFolder("calib_few");
  std::filesystem::create_directories(dir);
  const std::string blank = (dir / "blank.png").string();
  cv::imwrite(blank, cv::Mat(480, 640, CV_8UC1, cv::Scalar(90)));
  try {
    calibrateIntrinsics({blank, blank, blank}, kBoard);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("found in 0 of 3 images"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ChessboardSpec::parse("9by6", 0.02, "board"), InputError);
  EXPECT_THROW(calibrateIntrinsics({(dir / "missing.png").string()}, kBoard), InputError);
}

// Flange poses around a fixed target, the camera at eMc on the flange.
struct HandEyeScene {
  Pose eMc = Pose::Identity(), bMt = Pose::Identity();
  std::vector<Pose> bMe, cMt;
  HandEyeScene() {
    eMc.linear() = Eigen::AngleAxisd(0.1, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
    eMc.translation() = Eigen::Vector3d(0.01, -0.05, 0.03);
    bMt.translation() = Eigen::Vector3d(0.3, -0.4, 0.0);
    const double views[][3] = {{-0.3, 0, 0},       {0.3, 0.1, 0.2},  {0, -0.3, -0.2},     {0.2, 0.3, 0.4},
                               {-0.2, -0.2, -0.3}, {0.1, -0.1, 0.5}, {-0.1, 0.25, -0.45}, {0.25, -0.25, 0.1}};
    for (const auto& v : views) {
      const Pose tMc = viewOfBoard(v[0], v[1], v[2]).inverse();
      cMt.push_back(tMc.inverse());
      bMe.push_back(bMt * tMc * eMc.inverse());
    }
  }
};

TEST(Calibration, HandEyeEveryMethodRecoversExactData) {
  const HandEyeScene scene;
  for (const std::string& method : handEyeMethods()) {
    const HandEyeResult r = solveHandEye(scene.bMe, scene.cMt, method);
    const double errorMm = 1000.0 * (r.eMc.translation() - scene.eMc.translation()).norm();
    if (method == "andreff") {
      // OpenCV 4.6's Andreff solver misses on these views (33 cm); the spread
      // of the target's poses must say so, so that a user sees it.
      EXPECT_GT(r.translationSpreadMm, 0.1 * errorMm) << method;
      continue;
    }
    EXPECT_LT(errorMm, 0.1) << method;
    EXPECT_LT(rotationAngle(r.eMc.inverse() * scene.eMc), 1e-4) << method;
    EXPECT_LT(r.translationSpreadMm, 0.1) << method;
  }
  EXPECT_THROW(solveHandEye(scene.bMe, scene.cMt, "magic"), InputError);
}

TEST(Calibration, HandEyeFromImagesWithinAMillimetre) {
  const HandEyeScene scene;
  const auto dir = test_support::scratchFolder("calib_handeye");
  std::filesystem::create_directories(dir);
  const CameraModel camera = CameraModel::defaultCamera();
  std::vector<std::string> files;
  for (std::size_t i = 0; i < scene.cMt.size(); ++i) {
    files.push_back((dir / ("view" + std::to_string(i) + ".png")).string());
    writeBoardImage(camera, scene.cMt[i], files.back());
  }
  const HandEyeResult r = calibrateHandEyeFromImages(scene.bMe, files, camera, kBoard, "park");
  EXPECT_LT(1000.0 * (r.eMc.translation() - scene.eMc.translation()).norm(), 1.0);
  EXPECT_LT(rotationAngle(r.eMc.inverse() * scene.eMc) * 180 / M_PI, 0.3);
}

}  // namespace
}  // namespace hyperservo
