// Ground truth for a real image sequence from a classical model-based
// tracker (ViSP's vpMbGenericTracker, edges and KLT points): each frame's
// pose of a CAO model, its points projected as keypoints, labelled visible
// where a face that holds them faces the camera and occluded otherwise.
//
//   visp_mbt_truth VIDEO MODEL.cao CONFIG.xml INIT.json OUT_DIR TRAIN_COUNT
//
// INIT.json: {"pixels": [[u, v], ...], "points": [[x, y, z], ...]}, the first
// frame's pixels of a few model points (as ViSP's .init file, clicked once).
// OUT_DIR gets images/ (every frame), object.json (the CAO's points as
// keypoints), camera.json (CONFIG's intrinsics), poses.jsonl, train.json
// (TRAIN_COUNT frames spread over the sequence; the validation split by file
// name, as every annotation set)
// and held_out.json (every other frame), both COCO keypoints.
#include "data/annotations.h"
#include "geometry/camera.h"
#include "util/json_io.h"

#include <visp3/core/vpImageConvert.h>
#include <visp3/core/vpPoint.h>
#include <visp3/mbt/vpMbGenericTracker.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <Eigen/Dense>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace fs = std::filesystem;
using namespace hyperservo;

namespace {

struct CaoModel {
  std::vector<Eigen::Vector3d> points;
  std::vector<std::vector<int>> faces;
};

// The points and the faces (from points) of a CAO file, comments dropped.
CaoModel loadCao(const std::string& file) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error(file + ": cannot open");
  std::vector<double> numbers;
  std::string line;
  std::getline(in, line);  // "V1"
  while (std::getline(in, line)) {
    std::istringstream words(line.substr(0, line.find('#')));
    for (double x; words >> x;) numbers.push_back(x);
  }
  std::size_t at = 0;
  auto next = [&] {
    if (at >= numbers.size()) throw std::runtime_error(file + ": ends early");
    return numbers[at++];
  };
  CaoModel m;
  for (int n = static_cast<int>(next()), i = 0; i < n; ++i) {
    const double x = next(), y = next(), z = next();  // in order: arguments would be read in any order
    m.points.emplace_back(x, y, z);
  }
  for (int n = static_cast<int>(next()), i = 0; i < n; ++i) next(), next();  // lines
  for (int n = static_cast<int>(next()), i = 0; i < n; ++i)                  // faces from lines
    for (int k = static_cast<int>(next()), j = 0; j < k; ++j) next();
  for (int n = static_cast<int>(next()), i = 0; i < n; ++i) {
    std::vector<int> face;
    for (int k = static_cast<int>(next()), j = 0; j < k; ++j) face.push_back(static_cast<int>(next()));
    m.faces.push_back(face);
  }
  return m;
}

// Whether point k lies on a face that turns towards the camera (outward
// normals: away from the model's centre).
std::vector<bool> visibleCorners(const CaoModel& m, const Eigen::Matrix4d& cMo) {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& p : m.points) centre += p;
  centre /= static_cast<double>(m.points.size());
  const Eigen::Matrix3d R = cMo.topLeftCorner<3, 3>();
  const Eigen::Vector3d camera = -R.transpose() * cMo.topRightCorner<3, 1>();  // camera centre, object frame
  std::vector<bool> visible(m.points.size(), false);
  for (const auto& face : m.faces) {
    const Eigen::Vector3d a = m.points[face[0]], b = m.points[face[1]], c = m.points[face[2]];
    Eigen::Vector3d normal = (b - a).cross(c - a).normalized();
    if (normal.dot(a - centre) < 0) normal = -normal;
    if (normal.dot(camera - a) <= 0.0) continue;
    for (int k : face) visible[k] = true;
  }
  return visible;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 7) {
    std::fprintf(stderr, "usage: %s VIDEO MODEL.cao CONFIG.xml INIT.json OUT_DIR TRAIN_COUNT\n", argv[0]);
    return 2;
  }
  try {
    const std::string video = argv[1], cao = argv[2], config = argv[3], init = argv[4];
    const fs::path out = argv[5];
    const int trainCount = std::stoi(argv[6]);
    const CaoModel model = loadCao(cao);
    fs::create_directories(out / "images");

    vpMbGenericTracker tracker(std::getenv("MBT_EDGES_ONLY")
                                   ? int(vpMbGenericTracker::EDGE_TRACKER)
                                   : int(vpMbGenericTracker::EDGE_TRACKER | vpMbGenericTracker::KLT_TRACKER));
    tracker.loadConfigFile(config, false);
    tracker.loadModel(cao);
    tracker.setDisplayFeatures(false);
    vpCameraParameters cam;
    tracker.getCameraParameters(cam);
    // A model point's pixel at pose cMo (CONFIG's pinhole camera, no distortion).
    auto project = [&](const Eigen::Matrix4d& cMo, const Eigen::Vector3d& point) {
      const Eigen::Vector3d p = cMo.topLeftCorner<3, 3>() * point + cMo.topRightCorner<3, 1>();
      return Eigen::Vector2d(cam.get_u0() + cam.get_px() * p.x() / p.z(), cam.get_v0() + cam.get_py() * p.y() / p.z());
    };

    cv::VideoCapture capture(video);
    if (!capture.isOpened()) throw std::runtime_error(video + ": cannot open");
    cv::Mat frame, grey;
    vpImage<unsigned char> I;  // one image for the whole sequence: the tracker keeps a pointer to it
    std::vector<Eigen::Matrix4d> poses;
    std::vector<std::string> files;
    int width = 0, height = 0;
    for (int index = 0; capture.read(frame); ++index) {
      width = frame.cols, height = frame.rows;
      cv::cvtColor(frame, grey, cv::COLOR_BGR2GRAY);
      vpImageConvert::convert(grey, I);
      if (index == 0) {
        const JsonDocument doc = JsonDocument::load(init);
        // The first pose from the clicked points (OpenCV's PnP), then the tracker from there.
        std::vector<cv::Point2d> pixels;
        std::vector<cv::Point3d> points;
        const JsonField px = doc.root().member("pixels"), pts = doc.root().member("points");
        for (std::size_t i = 0; i < px.arraySize(); ++i) {
          pixels.emplace_back(px.element(i).element(0).asNumber(), px.element(i).element(1).asNumber());
          points.emplace_back(pts.element(i).element(0).asNumber(), pts.element(i).element(1).asNumber(),
                              pts.element(i).element(2).asNumber());
        }
        const cv::Matx33d K(cam.get_px(), 0, cam.get_u0(), 0, cam.get_py(), cam.get_v0(), 0, 0, 1);
        cv::Mat rvec, tvec;
        if (!cv::solvePnP(points, pixels, K, cv::noArray(), rvec, tvec, false, cv::SOLVEPNP_SQPNP)) {
          throw std::runtime_error(init + ": PnP found no pose for the clicked points");
        }
        std::vector<cv::Point2d> back;
        cv::projectPoints(points, rvec, tvec, K, cv::noArray(), back);
        double rms = 0;
        for (std::size_t i = 0; i < back.size(); ++i) rms += std::pow(cv::norm(back[i] - pixels[i]), 2);
        std::printf("first pose: the clicked points within %.1f px (RMS)\n", std::sqrt(rms / back.size()));
        cv::Mat R;
        cv::Rodrigues(rvec, R);
        vpHomogeneousMatrix first;
        for (int r = 0; r < 3; ++r) {
          for (int c = 0; c < 3; ++c) first[r][c] = R.at<double>(r, c);
          first[r][3] = tvec.at<double>(r);
        }
        tracker.initFromPose(I, first);
      } else {
        tracker.track(I);
      }
      vpHomogeneousMatrix cMo;
      tracker.getPose(cMo);
      Eigen::Matrix4d M;
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) M(r, c) = cMo[r][c];
      poses.push_back(M);
      char name[32];
      std::snprintf(name, sizeof name, "%05d.png", index);
      files.push_back(name);
      cv::imwrite((out / "images" / name).string(), frame);
      // Every tenth frame with the tracked model drawn over it, to check the truth by eye.
      if (index % 10 == 0) {
        cv::Mat check = frame.clone();
        for (const Eigen::Vector3d& point : model.points) {
          const Eigen::Vector2d uv = project(M, point);
          cv::circle(check, cv::Point2d(uv.x(), uv.y()), 5, cv::Scalar(0, 0, 255), 2);
        }
        cv::imwrite((out / ("check_" + std::string(name))).string(), check);
      }
    }
    if (poses.empty()) throw std::runtime_error(video + ": no frames");

    // The object and the camera, in our files.
    nlohmann::json keypoints = nlohmann::json::array();
    for (std::size_t k = 0; k < model.points.size(); ++k) {
      static const char* colours[] = {"#e6194b", "#3cb44b", "#4363d8", "#f58231",
                                      "#911eb4", "#46f0f0", "#f032e6", "#bcf60c"};
      keypoints.push_back({{"name", "corner_" + std::to_string(k)},
                           {"position", {model.points[k].x(), model.points[k].y(), model.points[k].z()}},
                           {"color", colours[k % 8]}});
    }
    writeFileAtomically(
        (out / "object.json").string(),
        nlohmann::json{{"name", fs::path(cao).stem().string()}, {"keypoints", keypoints}}.dump(2) + "\n");
    writeFileAtomically((out / "camera.json").string(), nlohmann::json{{"width", width},
                                                                       {"height", height},
                                                                       {"fx", cam.get_px()},
                                                                       {"fy", cam.get_py()},
                                                                       {"cx", cam.get_u0()},
                                                                       {"cy", cam.get_v0()}}
                                                                .dump(2) +
                                                            "\n");
    const ObjectModel object = ObjectModel::load((out / "object.json").string());

    // Labels from the tracked poses; TRAIN_COUNT frames spread evenly for training.
    AnnotationSet train(object), heldOut(object);
    std::string poseLines;
    const int frames = static_cast<int>(poses.size());
    std::vector<bool> chosen(frames, false);
    for (int i = 0; i < trainCount && i < frames; ++i) chosen[static_cast<std::size_t>(i * frames / trainCount)] = true;
    for (int f = 0; f < frames; ++f) {
      const std::vector<bool> visible = visibleCorners(model, poses[f]);
      AnnotationSet& set = chosen[f] ? train : heldOut;
      const int image = set.addImage(files[f], width, height);
      for (std::size_t k = 0; k < model.points.size(); ++k) {
        const Eigen::Vector2d uv = project(poses[f], model.points[k]);
        KeypointLabel label;
        label.u = uv.x();
        label.v = uv.y();
        label.visibility = visible[k] ? Visibility::Visible : Visibility::Occluded;
        set.setLabel(image, static_cast<int>(k), label);
      }
      nlohmann::json row = nlohmann::json::array();
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) row.push_back(poses[f](r, c));
      poseLines += nlohmann::json{{"file", files[f]}, {"cMo", row}}.dump() + "\n";
    }
    writeFileAtomically((out / "poses.jsonl").string(), poseLines);
    train.saveCoco((out / "train.json").string());
    heldOut.saveCoco((out / "held_out.json").string());
    std::printf("%d frames, %d for training, %d held out\n", frames, train.size(), heldOut.size());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "visp_mbt_truth: %s\n", e.what());
    return 1;
  }
  return 0;
}
