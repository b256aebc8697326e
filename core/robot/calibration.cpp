#include "robot/calibration.h"

#include "util/errors.h"

#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>

namespace hyperservo {

namespace {

// OpenCV's predefined ArUco dictionary by its name, e.g. DICT_5X5_100.
cv::Ptr<cv::aruco::Dictionary> charucoDictionary(const std::string& name) {
  static const std::pair<const char*, cv::aruco::PREDEFINED_DICTIONARY_NAME> names[] = {
      {"DICT_4X4_50", cv::aruco::DICT_4X4_50},
      {"DICT_4X4_100", cv::aruco::DICT_4X4_100},
      {"DICT_4X4_250", cv::aruco::DICT_4X4_250},
      {"DICT_4X4_1000", cv::aruco::DICT_4X4_1000},
      {"DICT_5X5_50", cv::aruco::DICT_5X5_50},
      {"DICT_5X5_100", cv::aruco::DICT_5X5_100},
      {"DICT_5X5_250", cv::aruco::DICT_5X5_250},
      {"DICT_5X5_1000", cv::aruco::DICT_5X5_1000},
      {"DICT_6X6_50", cv::aruco::DICT_6X6_50},
      {"DICT_6X6_100", cv::aruco::DICT_6X6_100},
      {"DICT_6X6_250", cv::aruco::DICT_6X6_250},
      {"DICT_6X6_1000", cv::aruco::DICT_6X6_1000},
      {"DICT_7X7_50", cv::aruco::DICT_7X7_50},
      {"DICT_7X7_100", cv::aruco::DICT_7X7_100},
      {"DICT_7X7_250", cv::aruco::DICT_7X7_250},
      {"DICT_7X7_1000", cv::aruco::DICT_7X7_1000},
      {"DICT_ARUCO_ORIGINAL", cv::aruco::DICT_ARUCO_ORIGINAL}};
  for (const auto& [text, id] : names)
    if (name == text) return cv::aruco::getPredefinedDictionary(id);
  throw InputError::ofField(
      "dictionary",
      ": \"" + name +
          "\" is not one of OpenCV's ArUco dictionaries (DICT_4X4_50 ... DICT_7X7_1000, DICT_ARUCO_ORIGINAL)");
}

// "9x6" -> 9, 6; false for anything else.
bool parseColumnsByRows(const std::string& size, int& columns, int& rows) {
  const std::size_t separator = size.find('x');
  if (separator == std::string::npos) return false;
  try {
    std::size_t used = 0;
    columns = std::stoi(size.substr(0, separator), &used);
    if (used != separator) return false;
    rows = std::stoi(size.substr(separator + 1), &used);
    return used == size.size() - separator - 1;
  } catch (const std::exception&) {
    return false;
  }
}

}  // namespace

ChessboardSpec ChessboardSpec::parse(const std::string& size, double squareMeters, const std::string& field) {
  ChessboardSpec spec;
  if (!parseColumnsByRows(size, spec.columns, spec.rows)) {
    throw InputError::ofField(field, ": expected COLUMNSxROWS of inner corners (e.g. 9x6), got \"" + size + "\"");
  }
  if (spec.columns < 3 || spec.rows < 3)
    throw InputError::ofField(field, ": at least 3x3 inner corners, got \"" + size + "\"");
  if (!(squareMeters > 0)) throw InputError::ofField("square", ": expected a positive size in metres");
  spec.squareMeters = squareMeters;
  return spec;
}

ChessboardSpec ChessboardSpec::parse(const std::string& kind, const std::string& size, double squareMeters,
                                     double markerMeters, const std::string& dictionary) {
  ChessboardSpec spec;
  if (kind == "chessboard") {
    spec = parse(size, squareMeters, "board");
  } else {
    // Grids of 2 circles and ChArUco boards of 2 squares are real targets; the chessboard rule is 3.
    if (!parseColumnsByRows(size, spec.columns, spec.rows)) {
      throw InputError::ofField("board", ": expected COLUMNSxROWS (" +
                                             std::string(kind == "charuco" ? "squares" : "circles") + "), got \"" +
                                             size + "\"");
    }
    if (spec.columns < 2 || spec.rows < 2) throw InputError::ofField("board", ": at least 2x2, got \"" + size + "\"");
    if (!(squareMeters > 0)) throw InputError::ofField("square", ": expected a positive size in metres");
    spec.squareMeters = squareMeters;
    if (kind == "circles") {
      spec.kind = TargetKind::Circles;
    } else if (kind == "acircles") {
      spec.kind = TargetKind::AsymmetricCircles;
    } else if (kind == "charuco") {
      spec.kind = TargetKind::Charuco;
      if (!(markerMeters > 0) || markerMeters >= squareMeters) {
        throw InputError::ofField("marker",
                                  ": a ChArUco board needs its marker side, above 0 and below the square side (" +
                                      std::to_string(squareMeters) + " m)");
      }
      spec.markerMeters = markerMeters;
      spec.dictionary = dictionary;
      charucoDictionary(dictionary);  // refuse an unknown name now
    } else {
      throw InputError::ofField("target", ": expected chessboard, circles, acircles or charuco, got \"" + kind + "\"");
    }
  }
  return spec;
}

std::string ChessboardSpec::describe() const {
  static const char* const names[] = {"chessboard", "circle grid", "asymmetric circle grid", "ChArUco board"};
  return std::to_string(columns) + "x" + std::to_string(rows) + " " + names[static_cast<int>(kind)];
}

namespace {

// What one image shows of the target: image points and their target-frame points.
struct TargetView {
  std::vector<cv::Point2f> image;
  std::vector<cv::Point3f> object;
};

std::vector<cv::Point3f> gridPoints(const ChessboardSpec& board) {
  std::vector<cv::Point3f> points;
  const auto spacing = static_cast<float>(board.squareMeters);
  for (int r = 0; r < board.rows; ++r)
    for (int c = 0; c < board.columns; ++c) {
      // The asymmetric grid's rows are offset by half a spacing (OpenCV's layout).
      const float pointX = board.kind == TargetKind::AsymmetricCircles ? static_cast<float>(2 * c + r % 2) * spacing
                                                                       : static_cast<float>(c) * spacing;
      points.emplace_back(pointX, static_cast<float>(r) * spacing, 0.0f);
    }
  return points;
}

cv::Ptr<cv::aruco::CharucoBoard> charucoBoard(const ChessboardSpec& board) {
  return cv::aruco::CharucoBoard::create(board.columns, board.rows, static_cast<float>(board.squareMeters),
                                         static_cast<float>(board.markerMeters), charucoDictionary(board.dictionary));
}

std::optional<TargetView> detect(const std::string& file, const ChessboardSpec& board, cv::Size& size) {
  const cv::Mat gray = cv::imread(file, cv::IMREAD_GRAYSCALE);
  if (gray.empty()) throw InputError(file + ": cannot read the image");
  size = gray.size();
  TargetView view;
  const cv::Size pattern(board.columns, board.rows);
  switch (board.kind) {
    case TargetKind::Chessboard:
      if (!cv::findChessboardCorners(gray, pattern, view.image,
                                     cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE)) {
        return std::nullopt;
      }
      cv::cornerSubPix(gray, view.image, cv::Size(5, 5), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-3));
      view.object = gridPoints(board);
      return view;
    case TargetKind::Circles:
    case TargetKind::AsymmetricCircles: {
      const int flags = board.kind == TargetKind::Circles ? cv::CALIB_CB_SYMMETRIC_GRID : cv::CALIB_CB_ASYMMETRIC_GRID;
      if (!cv::findCirclesGrid(gray, pattern, view.image, flags)) return std::nullopt;
      view.object = gridPoints(board);
      return view;
    }
    case TargetKind::Charuco: {
      const cv::Ptr<cv::aruco::CharucoBoard> charuco = charucoBoard(board);
      std::vector<std::vector<cv::Point2f>> markers;
      std::vector<int> markerIds;
      cv::aruco::detectMarkers(gray, charuco->dictionary, markers, markerIds);
      if (markerIds.empty()) return std::nullopt;
      std::vector<int> cornerIds;
      cv::aruco::interpolateCornersCharuco(markers, markerIds, gray, charuco, view.image, cornerIds);
      // A partial view counts once it holds enough corners for a pose.
      if (cornerIds.size() < 6) return std::nullopt;
      for (int id : cornerIds) view.object.push_back(charuco->chessboardCorners[static_cast<std::size_t>(id)]);
      return view;
    }
  }
  return std::nullopt;
}

cv::Mat toCv(const Eigen::Matrix3d& rotation) {
  cv::Mat matrix(3, 3, CV_64F);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) matrix.at<double>(i, j) = rotation(i, j);
  return matrix;
}

cv::Mat toCv(const Eigen::Vector3d& translation) {
  return (cv::Mat_<double>(3, 1) << translation.x(), translation.y(), translation.z());
}

}  // namespace

std::optional<std::vector<Eigen::Vector2d>> findChessboard(const std::string& imageFile, const ChessboardSpec& board,
                                                           int* width, int* height) {
  cv::Size size;
  const auto view = detect(imageFile, board, size);
  if (width) *width = size.width;
  if (height) *height = size.height;
  if (!view) return std::nullopt;
  std::vector<Eigen::Vector2d> out;
  for (const auto& p : view->image) out.emplace_back(p.x, p.y);
  return out;
}

IntrinsicsResult calibrateIntrinsics(const std::vector<std::string>& imageFiles, const ChessboardSpec& board) {
  IntrinsicsResult result;
  std::vector<std::vector<cv::Point3f>> objectPoints;
  std::vector<std::vector<cv::Point2f>> imagePoints;
  cv::Size size;
  for (const std::string& file : imageFiles) {
    cv::Size imageSize;
    const auto view = detect(file, board, imageSize);
    if (size.area() == 0) size = imageSize;
    if (imageSize != size) {
      throw InputError(file + ": is " + std::to_string(imageSize.width) + "x" + std::to_string(imageSize.height) +
                       ", the first image " + std::to_string(size.width) + "x" + std::to_string(size.height));
    }
    if (!view) {
      result.rejected.push_back(file);
      continue;
    }
    imagePoints.push_back(view->image);
    objectPoints.push_back(view->object);
  }
  if (imagePoints.size() < 3) {
    throw InputError("calibration: the " + board.describe() + " was found in " + std::to_string(imagePoints.size()) +
                     " of " + std::to_string(imageFiles.size()) + " images; at least 3 are needed");
  }
  cv::Mat cameraMatrix, distortion;
  std::vector<cv::Mat> rvecs, tvecs;
  result.rmsPx = cv::calibrateCamera(objectPoints, imagePoints, size, cameraMatrix, distortion, rvecs, tvecs);
  result.imagesUsed = static_cast<int>(imagePoints.size());
  CameraModel& model = result.camera;
  model.width = size.width;
  model.height = size.height;
  model.fx = cameraMatrix.at<double>(0, 0);
  model.fy = cameraMatrix.at<double>(1, 1);
  model.cx = cameraMatrix.at<double>(0, 2);
  model.cy = cameraMatrix.at<double>(1, 2);
  for (int i = 0; i < 5 && i < static_cast<int>(distortion.total()); ++i)
    model.distortion[static_cast<std::size_t>(i)] = distortion.at<double>(i);
  return result;
}

std::vector<std::string> handEyeMethods() { return {"tsai", "park", "horaud", "andreff", "daniilidis"}; }

HandEyeResult solveHandEye(const std::vector<Pose>& bMe, const std::vector<Pose>& cMt, const std::string& method) {
  static const std::pair<const char*, cv::HandEyeCalibrationMethod> methods[] = {
      {"tsai", cv::CALIB_HAND_EYE_TSAI},
      {"park", cv::CALIB_HAND_EYE_PARK},
      {"horaud", cv::CALIB_HAND_EYE_HORAUD},
      {"andreff", cv::CALIB_HAND_EYE_ANDREFF},
      {"daniilidis", cv::CALIB_HAND_EYE_DANIILIDIS}};
  std::optional<cv::HandEyeCalibrationMethod> chosen;
  for (const auto& [name, m] : methods)
    if (method == name) chosen = m;
  if (!chosen)
    throw InputError::ofField("method", ": expected tsai, park, horaud, andreff or daniilidis, got \"" + method + "\"");
  if (bMe.size() != cMt.size())
    throw InputError("hand-eye: " + std::to_string(bMe.size()) + " robot poses for " + std::to_string(cMt.size()) +
                     " views");
  if (bMe.size() < 3) throw InputError("hand-eye: at least 3 views are needed, got " + std::to_string(bMe.size()));
  std::vector<cv::Mat> Rg, tg, Rt, tt;
  for (std::size_t i = 0; i < bMe.size(); ++i) {
    Rg.push_back(toCv(Eigen::Matrix3d(bMe[i].linear())));
    tg.push_back(toCv(Eigen::Vector3d(bMe[i].translation())));
    Rt.push_back(toCv(Eigen::Matrix3d(cMt[i].linear())));
    tt.push_back(toCv(Eigen::Vector3d(cMt[i].translation())));
  }
  cv::Mat rotation, translation;
  cv::calibrateHandEye(Rg, tg, Rt, tt, rotation, translation, *chosen);
  HandEyeResult result;
  result.method = method;
  result.views = static_cast<int>(bMe.size());
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) result.eMc.linear()(i, j) = rotation.at<double>(i, j);
    result.eMc.translation()(i) = translation.at<double>(i);
  }
  // Re-orthonormalise (the solvers return a rotation up to numerics).
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(result.eMc.linear(), Eigen::ComputeFullU | Eigen::ComputeFullV);
  result.eMc.linear() = svd.matrixU() * svd.matrixV().transpose();
  // Spread of bMt over the views.
  std::vector<Pose> targets;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < bMe.size(); ++i) {
    targets.push_back(bMe[i] * result.eMc * cMt[i]);
    mean += targets.back().translation();
  }
  mean /= static_cast<double>(targets.size());
  for (const Pose& T : targets) {
    result.translationSpreadMm = std::max(result.translationSpreadMm, 1000.0 * (T.translation() - mean).norm());
    result.rotationSpreadDeg =
        std::max(result.rotationSpreadDeg, rotationAngle(targets[0].inverse() * T) * 180.0 / M_PI);
  }
  return result;
}

HandEyeResult calibrateHandEyeFromImages(const std::vector<Pose>& bMe, const std::vector<std::string>& imageFiles,
                                         const CameraModel& camera, const ChessboardSpec& board,
                                         const std::string& method) {
  if (bMe.size() != imageFiles.size()) {
    throw InputError("hand-eye: " + std::to_string(bMe.size()) + " robot poses for " +
                     std::to_string(imageFiles.size()) + " images");
  }
  cv::Mat cameraMatrix = toCv(camera.intrinsicMatrix());
  cv::Mat distortion(1, 5, CV_64F);
  for (int i = 0; i < 5; ++i) distortion.at<double>(i) = camera.distortion[static_cast<std::size_t>(i)];
  std::vector<Pose> cMt;
  for (const std::string& file : imageFiles) {
    cv::Size size;
    const auto view = detect(file, board, size);
    if (!view) throw InputError(file + ": the " + board.describe() + " is not found");
    cv::Mat rvec, tvec;
    cv::solvePnP(view->object, view->image, cameraMatrix, distortion, rvec, tvec);
    cv::Mat rotation;
    cv::Rodrigues(rvec, rotation);
    Pose cMtView = Pose::Identity();
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) cMtView.linear()(i, j) = rotation.at<double>(i, j);
      cMtView.translation()(i) = tvec.at<double>(i);
    }
    cMt.push_back(cMtView);
  }
  return solveHandEye(bMe, cMt, method);
}

}  // namespace hyperservo
