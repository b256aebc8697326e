// `hyperservo calibrate camera|hand-eye`: intrinsics from images of a target,
// and the camera's pose on the flange from robot poses and target views.

#include "commands.h"

#include "render/image.h"
#include "robot/calibration.h"
#include "robot/ur_script.h"
#include "util/errors.h"
#include "util/json_io.h"
#include "util/resources.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iostream>

namespace hyperservo::cli {

namespace {

namespace fs = std::filesystem;

// One JSON object per line: {"image": "view0.png", "bMe": [16 numbers]} or,
// as the UR pendant and RTDE give it, {"image": ..., "tcp_pose": [x, y, z, rx, ry, rz]}.
void loadPoses(const std::string& file, const std::string& imagesDir, std::vector<Pose>& poses,
               std::vector<std::string>& images) {
  std::ifstream in(file);
  if (!in) throw InputError(file + ": cannot read the file");
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::string where = file + ":" + std::to_string(number);
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(line);
    } catch (const std::exception& e) {
      throw InputError(where + ": not JSON (" + e.what() + ")");
    }
    if (!j.contains("image") || !j["image"].is_string()) throw InputError(where + ": image: expected a file name");
    const std::string image = (fs::path(imagesDir) / j["image"].get<std::string>()).string();
    if (!fs::exists(image)) throw InputError(where + ": image: no such file " + image);
    auto numbers = [&](const char* key, std::size_t count) {
      if (!j[key].is_array() || j[key].size() != count)
        throw InputError(where + ": " + key + ": expected " + std::to_string(count) + " numbers");
      std::vector<double> v;
      for (const auto& x : j[key]) {
        if (!x.is_number()) throw InputError(where + ": " + key + ": expected numbers");
        v.push_back(x.get<double>());
      }
      return v;
    };
    if (j.contains("bMe")) {
      const std::vector<double> v = numbers("bMe", 16);
      std::array<double, 16> a{};
      std::copy(v.begin(), v.end(), a.begin());
      try {
        poses.push_back(poseFromRowMajor(a));
      } catch (const std::invalid_argument& e) {
        throw InputError(where + ": bMe: " + e.what());
      }
    } else if (j.contains("tcp_pose")) {
      const std::vector<double> v = numbers("tcp_pose", 6);
      poses.push_back(urscript::poseFromUrVector({v[0], v[1], v[2], v[3], v[4], v[5]}));
    } else {
      throw InputError(where + ": expected bMe (16 numbers) or tcp_pose (x, y, z, rx, ry, rz)");
    }
    images.push_back(image);
  }
  if (poses.empty()) throw InputError(file + ": no poses");
}

struct BoardOptions {
  std::string images;
  std::string target = "chessboard";
  double square = 0.025;
  double marker = 0.0;
  std::string dictionary = "DICT_5X5_100";
  std::string board = "9x6";
  std::string out;
  ChessboardSpec spec() const { return ChessboardSpec::parse(target, board, square, marker, dictionary); }
};

void declareBoardOptions(CLI::App* command, BoardOptions& o, const std::string& outHelp) {
  command->add_option("--images", o.images, "the folder of images of the target")->required();
  command
      ->add_option("--target", o.target,
                   "chessboard, circles (a symmetric circle grid), acircles (asymmetric) or charuco")
      ->check(CLI::IsMember({"chessboard", "circles", "acircles", "charuco"}));
  command->add_option(
      "--board", o.board,
      "COLUMNSxROWS: a chessboard's inner corners, a grid's circles per row and column, a ChArUco board's squares");
  command
      ->add_option(
          "--square", o.square,
          "metres: a square's side; for circle grids the spacing of neighbouring centres (acircles: between rows)")
      ->check(CLI::Range(1e-6, 10.0));
  command->add_option("--marker", o.marker, "ChArUco: a marker's side, metres")->check(CLI::Range(0.0, 10.0));
  command->add_option("--dictionary", o.dictionary, "ChArUco: OpenCV's ArUco dictionary");
  command->add_option("--out", o.out, outHelp)->required();
}

int runCalibrateCamera(const BoardOptions& o) {
  const ChessboardSpec board = o.spec();
  const std::string& out = o.out;
  const double square = o.square;
  const IntrinsicsResult r = calibrateIntrinsics(listImageFiles(o.images, "--images " + o.images), board);
  nlohmann::json camera = r.camera.toJsonObject();
  camera["calibration"] = {
      {"rms_px", r.rmsPx},      {"images_used", r.imagesUsed},
      {"rejected", r.rejected}, {"board", std::to_string(board.columns) + "x" + std::to_string(board.rows)},
      {"target", o.target},     {"square_m", square}};
  writeFileAtomically(out, camera.dump(2) + "\n");
  std::cout << nlohmann::json{{"out", out},
                              {"rms_px", r.rmsPx},
                              {"images_used", r.imagesUsed},
                              {"rejected", r.rejected.size()},
                              {"fx", r.camera.fx},
                              {"fy", r.camera.fy},
                              {"cx", r.camera.cx},
                              {"cy", r.camera.cy}}
                   .dump()
            << std::endl;
  return 0;
}

struct HandEyeOptions {
  HandEyeOptions() : intrinsics(resourcePath("cameras/default.json")) {}
  BoardOptions board;
  std::string poses;
  std::string intrinsics;
  std::string method = "park";
};

int runCalibrateHandEye(const HandEyeOptions& o) {
  const ChessboardSpec board = o.board.spec();
  const std::string& out = o.board.out;
  const CameraModel camera = CameraModel::load(o.intrinsics);
  std::vector<Pose> poses;
  std::vector<std::string> images;
  loadPoses(o.poses, o.board.images, poses, images);
  const HandEyeResult r = calibrateHandEyeFromImages(poses, images, camera, board, o.method);
  const nlohmann::json result = {{"eMc", poseToRowMajor(r.eMc)},
                                 {"method", r.method},
                                 {"views", r.views},
                                 {"target_spread_mm", r.translationSpreadMm},
                                 {"target_spread_deg", r.rotationSpreadDeg}};
  writeFileAtomically(out, result.dump(2) + "\n");
  std::cout << result.dump() << std::endl;
  if (r.translationSpreadMm > 5.0) {
    std::cerr << "hyperservo calibrate hand-eye: warning: the target moves by " << r.translationSpreadMm
              << " mm between views under this eMc; check the poses' order or try another --method\n";
  }
  return 0;
}

}  // namespace

void declareCalibrate(CommandLine& cli) {
  CLI::App* calibrate = addCommandGroup(
      cli, "calibrate",
      "camera intrinsics, or the hand-eye transform eMc, from images of a chessboard, circle grid or ChArUco board",
      "expected camera or hand-eye");

  auto camera = std::make_shared<BoardOptions>();
  CLI::App* cameraCommand =
      calibrate->add_subcommand("camera", "intrinsics from images of a calibration target -> a camera JSON");
  declareBoardOptions(cameraCommand, *camera, "the camera JSON to write");
  cli.onRun(cameraCommand, [camera] { return runCalibrateCamera(*camera); });

  auto handEye = std::make_shared<HandEyeOptions>();
  CLI::App* handEyeCommand = calibrate->add_subcommand(
      "hand-eye", "eMc from flange poses and views of a fixed target -> a JSON for servo --hand-eye");
  declareBoardOptions(handEyeCommand, handEye->board, "the hand-eye JSON to write");
  handEyeCommand
      ->add_option("--poses", handEye->poses,
                   "JSON lines: {\"image\", \"bMe\" (16 numbers) | \"tcp_pose\" (x, y, z, rx, ry, rz)}")
      ->required();
  handEyeCommand->add_option("--intrinsics", handEye->intrinsics, "the camera JSON");
  handEyeCommand->add_option("--method", handEye->method, "OpenCV's hand-eye method")
      ->check(CLI::IsMember({"tsai", "park", "horaud", "andreff", "daniilidis"}));
  cli.onRun(handEyeCommand, [handEye] { return runCalibrateHandEye(*handEye); });
}

}  // namespace hyperservo::cli
