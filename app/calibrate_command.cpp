// `hyperservo calibrate camera|hand-eye`: intrinsics from chessboard images,
// and the camera's pose on the flange from robot poses and target views.

#include "cli_args.h"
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
void loadPoses(const std::string& file, const std::string& imagesDir, std::vector<Pose>& poses, std::vector<std::string>& images) {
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
      if (!j[key].is_array() || j[key].size() != count) throw InputError(where + ": " + key + ": expected " + std::to_string(count) + " numbers");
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

}  // namespace

int runCalibrate(int argc, char** argv) {
  if (argc < 1) throw InputError("calibrate: expected camera or hand-eye");
  const std::string what = argv[0];
  CliArgs args(argc - 1, argv + 1);
  const std::string imagesDir = args.required("--images");
  const double square = args.number("--square", 0.025, 1e-6, 10.0);
  const ChessboardSpec board = ChessboardSpec::parse(args.value("--board", "9x6"), square, "--board");
  const std::string out = args.required("--out");
  if (what == "camera") {
    args.finish();
    const IntrinsicsResult r = calibrateIntrinsics(listImageFiles(imagesDir, "--images " + imagesDir), board);
    nlohmann::json camera = r.camera.toJsonObject();
    camera["calibration"] = {{"rms_px", r.rmsPx}, {"images_used", r.imagesUsed}, {"rejected", r.rejected},
                             {"board", std::to_string(board.columns) + "x" + std::to_string(board.rows)}, {"square_m", square}};
    writeFileAtomically(out, camera.dump(2) + "\n");
    std::cout << nlohmann::json{{"out", out}, {"rms_px", r.rmsPx}, {"images_used", r.imagesUsed},
                                {"rejected", r.rejected.size()}, {"fx", r.camera.fx}, {"fy", r.camera.fy},
                                {"cx", r.camera.cx}, {"cy", r.camera.cy}}.dump()
              << std::endl;
    return 0;
  }
  if (what == "hand-eye") {
    const std::string posesFile = args.required("--poses");
    const CameraModel camera = CameraModel::load(args.value("--intrinsics", resourcePath("cameras/default.json")));
    const std::string method = args.value("--method", "park");
    args.finish();
    std::vector<Pose> poses;
    std::vector<std::string> images;
    loadPoses(posesFile, imagesDir, poses, images);
    const HandEyeResult r = calibrateHandEyeFromImages(poses, images, camera, board, method);
    const nlohmann::json result = {{"eMc", poseToRowMajor(r.eMc)}, {"method", r.method}, {"views", r.views},
                                   {"target_spread_mm", r.translationSpreadMm}, {"target_spread_deg", r.rotationSpreadDeg}};
    writeFileAtomically(out, result.dump(2) + "\n");
    std::cout << result.dump() << std::endl;
    if (r.translationSpreadMm > 5.0) {
      std::cerr << "hyperservo calibrate hand-eye: warning: the target moves by " << r.translationSpreadMm
                << " mm between views under this eMc; check the poses' order or try another --method\n";
    }
    return 0;
  }
  throw InputError("calibrate: expected camera or hand-eye, got \"" + what + "\"");
}

}  // namespace hyperservo::cli
