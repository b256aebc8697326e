#pragma once
// Camera intrinsics from chessboard images (cv::calibrateCamera) and the
// hand-eye transform eMc from robot flange poses and views of a fixed target
// (cv::calibrateHandEye, the method selectable).
//
//   ChessboardSpec board{9, 6, 0.025};                   // inner corners, square (m)
//   IntrinsicsResult in = calibrateIntrinsics(files, board);
//   HandEyeResult he = calibrateHandEyeFromImages(flangePoses, files, in.camera, board, "park");

#include "geometry/camera.h"
#include "geometry/se3.h"

#include <optional>
#include <string>
#include <vector>

namespace hyperservo {

// The targets labs own: a chessboard, a symmetric or asymmetric circle grid
// (OpenCV's and ViSP's dot targets) or a ChArUco board.
enum class TargetKind { Chessboard, Circles, AsymmetricCircles, Charuco };

struct ChessboardSpec {
  // Chessboard: inner corners; circle grids: circles per row and per column;
  // ChArUco: squares.
  int columns = 9, rows = 6;
  // The side of a square; for circle grids the distance between neighbouring
  // centres (asymmetric: between rows, half the spacing within a row, as OpenCV's sample).
  double squareMeters = 0.025;
  TargetKind kind = TargetKind::Chessboard;
  double markerMeters = 0.0;                // ChArUco: the side of a marker
  std::string dictionary = "DICT_5X5_100";  // ChArUco: OpenCV's predefined dictionary
  // "9x6" -> columns 9, rows 6; throws InputError naming `field`.
  static ChessboardSpec parse(const std::string& size, double squareMeters, const std::string& field);
  // kind: chessboard | circles | acircles | charuco. Throws InputError naming the fields (board, square, marker,
  // dictionary, target).
  static ChessboardSpec parse(const std::string& kind, const std::string& size, double squareMeters,
                              double markerMeters, const std::string& dictionary);
  std::string describe() const;  // "9x6 chessboard", for messages
};

// The board's inner corners in one image, sub-pixel refined, in OpenCV's
// row-major order; nullopt when the board is not found.
std::optional<std::vector<Eigen::Vector2d>> findChessboard(const std::string& imageFile, const ChessboardSpec& board,
                                                           int* width = nullptr, int* height = nullptr);

struct IntrinsicsResult {
  CameraModel camera;
  double rmsPx = 0.0;
  int imagesUsed = 0;
  std::vector<std::string> rejected;  // images without a board
};
// Throws InputError when fewer than 3 images show the board, or sizes differ.
IntrinsicsResult calibrateIntrinsics(const std::vector<std::string>& imageFiles, const ChessboardSpec& board);

struct HandEyeResult {
  Pose eMc = Pose::Identity();
  std::string method;
  int views = 0;
  // Spread of the target's pose in the base frame, bMe * eMc * cMt, over the
  // views (zero for perfect data): how well eMc explains them.
  double translationSpreadMm = 0.0, rotationSpreadDeg = 0.0;
};
std::vector<std::string> handEyeMethods();  // tsai, park, horaud, andreff, daniilidis
// From flange poses bMe_i and target poses in the camera cMt_i.
HandEyeResult solveHandEye(const std::vector<Pose>& bMe, const std::vector<Pose>& cMt, const std::string& method);
// The target poses by PnP on the target in each image; images without it
// are an InputError naming the file.
HandEyeResult calibrateHandEyeFromImages(const std::vector<Pose>& bMe, const std::vector<std::string>& imageFiles,
                                         const CameraModel& camera, const ChessboardSpec& board,
                                         const std::string& method);

}  // namespace hyperservo
