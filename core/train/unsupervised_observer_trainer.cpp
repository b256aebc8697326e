#include "train/unsupervised_observer_trainer.h"

#include "nn/keypoint_autoencoder.h"
#include "nn/model_file.h"
#include "nn/tensor_threads.h"
#include "render/renderer.h"
#include "render/scene.h"
#include "scene/episode_sampler.h"
#include "util/build_info.h"
#include "util/errors.h"
#include "util/json_io.h"
#include "util/seeded_random.h"
#include "util/stage_clock.h"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <memory>
#include <numeric>

namespace hyperservo {

namespace fs = std::filesystem;

namespace {

constexpr int kImagesPerScene = 10;

// Rendered views and their targets, as tensors: images [N, 3, H, W] uint8,
// depth [N, 1, H/2, W/2] float, part classes [N, H/2, W/2] long (0:
// background, 1 + i: the object's mesh i), and each view's true camera pose,
// also as tensors: rotations oRc [N, 3, 3] and centres [N, 3].
struct RenderedViews {
  torch::Tensor images, depth, classes;
  std::vector<Pose> oMc;
  torch::Tensor rotations, centres;
};

// A camera pose on the way from an episode's initial pose to its desired one,
// where a servo's frames are.
Pose viewOnTheWay(const EpisodeSpec& episode, double share) {
  return episode.oMc0 * se3Exp(se3Log(episode.oMc0.inverse() * episode.oMd), share);
}

// The object alone, each of its meshes (parts, at most kMaxParts) flat in a
// colour of its own on black: a render of it is a segmentation.
constexpr int kMaxParts = 7;
RenderScene partScene(const ObjectModel& object) {
  RenderScene scene;
  std::vector<RgbImage> textures;
  scene.meshes = objectMeshes(object, textures);
  for (std::size_t i = 0; i < scene.meshes.size(); ++i) {
    Mesh& mesh = scene.meshes[i];
    const int code = static_cast<int>(std::min<std::size_t>(i, kMaxParts - 1)) + 1;  // 3 bits: red, green, blue
    const Eigen::Vector3f colour(code & 1 ? 1.0f : 0.0f, code & 2 ? 1.0f : 0.0f, code & 4 ? 1.0f : 0.0f);
    std::fill(mesh.colors.begin(), mesh.colors.end(), colour);
    mesh.texture = -1;
    mesh.lit = false;
  }
  scene.clearColor = Eigen::Vector3f::Zero();
  return scene;
}

std::int64_t partAt(const RgbImage& parts, int column, int row) {
  const std::uint8_t* rgb = parts.pixel(column, row);
  return (rgb[0] > 127 ? 1 : 0) | (rgb[1] > 127 ? 2 : 0) | (rgb[2] > 127 ? 4 : 0);
}

RenderedViews renderViews(const UnsupervisedObserverTrainConfig& config, int count, std::uint64_t seed,
                          const KeypointAutoencoderSpec& spec, const std::function<void(long)>& onImage) {
  const int width = spec.inputWidth, height = spec.inputHeight;
  const int targetWidth = width / kReconstructionStride, targetHeight = height / kReconstructionStride;
  RenderedViews views;
  views.images = torch::empty({count, height, width, 3}, torch::kUInt8);
  views.depth = torch::empty({count, 1, targetHeight, targetWidth}, torch::kFloat32);
  views.classes = torch::empty({count, targetHeight, targetWidth}, torch::kLong);
  Renderer scene(config.camera), objectAlone(config.camera);
  objectAlone.setScene(partScene(config.object));
  const EpisodeSampler sampler(config.object, config.camera, config.protocol, seed);
  SeededRandom random(streamSeed(seed, 0, 57));
  const double toCameraX = static_cast<double>(config.camera.width) / targetWidth;
  const double toCameraY = static_cast<double>(config.camera.height) / targetHeight;
  for (int i = 0; i < count; ++i) {
    if (i % kImagesPerScene == 0) {
      scene.setScene(
          buildScene(config.object, {config.scene, streamSeed(seed, static_cast<std::uint64_t>(i), 59), {}}));
    }
    const Pose oMc = viewOnTheWay(sampler.episode(i), random.uniform(0.0, 1.0));
    views.oMc.push_back(oMc);
    const RgbImage image = scene.render(oMc);
    const std::vector<float> depth = scene.depthMap();
    const RgbImage parts = objectAlone.render(oMc);
    const cv::Mat rgb(image.height, image.width, CV_8UC3, const_cast<std::uint8_t*>(image.data.data()));
    cv::Mat small;
    cv::resize(rgb, small, cv::Size(width, height), 0, 0, cv::INTER_AREA);
    std::memcpy(views.images[i].data_ptr<std::uint8_t>(), small.data, static_cast<std::size_t>(width) * height * 3);
    float* depthOut = views.depth[i].data_ptr<float>();
    std::int64_t* classOut = views.classes[i].data_ptr<std::int64_t>();
    for (int v = 0; v < targetHeight; ++v) {
      for (int u = 0; u < targetWidth; ++u) {
        // The camera pixel at the target cell's centre.
        const int cameraU = std::min(config.camera.width - 1, static_cast<int>((u + 0.5) * toCameraX));
        const int cameraV = std::min(config.camera.height - 1, static_cast<int>((v + 0.5) * toCameraY));
        const std::size_t at = static_cast<std::size_t>(cameraV) * config.camera.width + cameraU;
        const double depthM =
            std::clamp(std::isfinite(depth[at]) ? static_cast<double>(depth[at]) : kDepthFarM, kDepthNearM, kDepthFarM);
        depthOut[v * targetWidth + u] = static_cast<float>((depthM - kDepthCentreM) / kDepthScaleM);
        classOut[v * targetWidth + u] = partAt(parts, cameraU, cameraV);
      }
    }
    if (onImage) onImage(i + 1);
  }
  views.images = views.images.permute({0, 3, 1, 2}).contiguous();
  views.rotations = torch::empty({count, 3, 3});
  views.centres = torch::empty({count, 3});
  for (int i = 0; i < count; ++i) {
    for (int r = 0; r < 3; ++r) {
      views.centres[i][r] = views.oMc[i].translation()[r];
      for (int c = 0; c < 3; ++c) views.rotations[i][r][c] = views.oMc[i].linear()(r, c);
    }
  }
  return views;
}

torch::Tensor asInput(const torch::Tensor& images) { return images.to(torch::kFloat32).div(255.0); }

// Detections in camera pixels, [views, 2K], from input-pixel positions [views, K, 2].
Eigen::MatrixXd toCameraPixels(const torch::Tensor& positions, const CameraModel& camera,
                               const KeypointAutoencoderSpec& spec) {
  const torch::Tensor inDouble = positions.to(torch::kFloat64).contiguous();
  const long views = inDouble.size(0), keypoints = inDouble.size(1);
  Eigen::MatrixXd out(views, 2 * keypoints);
  const double* values = inDouble.data_ptr<double>();
  const double sx = static_cast<double>(camera.width) / spec.inputWidth;
  const double sy = static_cast<double>(camera.height) / spec.inputHeight;
  for (long i = 0; i < views; ++i) {
    for (long k = 0; k < keypoints; ++k) {
      out(i, 2 * k) = (values[(i * keypoints + k) * 2] + 0.5) * sx - 0.5;
      out(i, 2 * k + 1) = (values[(i * keypoints + k) * 2 + 1] + 0.5) * sy - 0.5;
    }
  }
  return out;
}

// Six validation images, at least 256 pixels wide, with the keypoints drawn in
// colours fixed per keypoint: what the Train page and a user look at.
void writePreview(const std::string& path, const torch::Tensor& images, const torch::Tensor& positions) {
  const int shown = static_cast<int>(std::min<int64_t>(6, images.size(0)));
  const int height = static_cast<int>(images.size(2)), width = static_cast<int>(images.size(3));
  const int zoom = std::max(1, 256 / width), columns = 3, rows = (shown + columns - 1) / columns;
  cv::Mat sheet(rows * height * zoom, columns * width * zoom, CV_8UC3, cv::Scalar(30, 30, 30));
  const torch::Tensor found = positions.to(torch::kFloat64).contiguous();
  for (int i = 0; i < shown; ++i) {
    const torch::Tensor hwc = images[i].permute({1, 2, 0}).contiguous();
    const cv::Mat rgb(height, width, CV_8UC3, hwc.data_ptr<std::uint8_t>());
    cv::Mat bgr, big;
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    cv::resize(bgr, big, cv::Size(width * zoom, height * zoom), 0, 0, cv::INTER_NEAREST);
    for (int k = 0; k < found.size(1); ++k) {
      const double hue = 180.0 * k / found.size(1);
      cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar(hue, 230, 255)), colour;
      cv::cvtColor(hsv, colour, cv::COLOR_HSV2BGR);
      const cv::Vec3b ink = colour.at<cv::Vec3b>(0, 0);
      const cv::Scalar pen(ink[0], ink[1], ink[2]);
      const cv::Point centre(static_cast<int>(std::lround((found[i][k][0].item<double>() + 0.5) * zoom - 0.5)),
                             static_cast<int>(std::lround((found[i][k][1].item<double>() + 0.5) * zoom - 0.5)));
      cv::circle(big, centre, 5, pen, 2, cv::LINE_AA);
      cv::putText(big, std::to_string(k), centre + cv::Point(6, -6), cv::FONT_HERSHEY_SIMPLEX, 0.4, pen, 1,
                  cv::LINE_AA);
    }
    big.copyTo(
        sheet(cv::Rect((i % columns) * width * zoom, (i / columns) * height * zoom, width * zoom, height * zoom)));
  }
  std::vector<unsigned char> png;
  cv::imencode(".png", sheet, png);
  writeFileAtomically(path, std::string(png.begin(), png.end()));
}

}  // namespace

double keypointConsistencyRmsPx(const CameraModel& camera, const std::vector<Pose>& oMc, const Eigen::MatrixXd& pixels,
                                std::vector<Eigen::Vector3d>* points) {
  const int views = static_cast<int>(oMc.size());
  const int keypoints = static_cast<int>(pixels.cols() / 2);
  const Eigen::Matrix3d intrinsics = camera.intrinsicMatrix();
  std::vector<Eigen::Matrix<double, 3, 4>> projections;
  for (const Pose& pose : oMc) projections.push_back(intrinsics * pose.inverse().matrix().topRows<3>());
  double squared = 0.0;
  long counted = 0;
  for (int k = 0; k < keypoints; ++k) {
    Eigen::MatrixXd system(2 * views, 4);
    for (int i = 0; i < views; ++i) {
      const double column = pixels(i, 2 * k), row = pixels(i, 2 * k + 1);
      system.row(2 * i) = column * projections[i].row(2) - projections[i].row(0);
      system.row(2 * i + 1) = row * projections[i].row(2) - projections[i].row(1);
    }
    const Eigen::Vector4d point = Eigen::JacobiSVD<Eigen::MatrixXd>(system, Eigen::ComputeFullV).matrixV().col(3);
    if (points != nullptr && std::abs(point.w()) > 1e-12) points->push_back(point.head<3>() / point.w());
    for (int i = 0; i < views; ++i) {
      const Eigen::Vector3d image = projections[i] * point;
      if (std::abs(image.z()) < 1e-12) continue;
      const Eigen::Vector2d seen(pixels(i, 2 * k), pixels(i, 2 * k + 1));
      squared += (image.head<2>() / image.z() - seen).squaredNorm();
      ++counted;
    }
  }
  return counted > 0 ? std::sqrt(squared / counted) : 0.0;
}

namespace {

nlohmann::json configJsonOf(const UnsupervisedObserverTrainConfig& config) {
  return {{"observer", "unsupervised"},
          {"object", config.object.name},
          {"keypoints", config.keypoints},
          {"input_width", config.inputWidth},
          {"train_images", config.trainImages},
          {"validation_images", config.validationImages},
          {"scene", sceneKindName(config.scene)},
          {"epochs", config.epochs},
          {"batch_size", config.batchSize},
          {"learning_rate", config.learningRate},
          {"turn_equivariance_weight", config.turnEquivarianceWeight},
          {"multi_view_consistency_weight", config.multiViewWeight},
          {"object_spread_weight", config.objectSpreadWeight},
          {"object_breadth_weight", config.objectBreadthWeight},
          {"separation_sharpness", config.separationSharpness},
          {"class_balanced_segmentation", true},
          {"seed", config.seed},
          {"command", config.command},
          {"hyperservo", buildInfoJson()}};
}

// The mean distance from each point to its nearest other (0 for fewer than two).
double meanNearestNeighbourDistance(const std::vector<Eigen::Vector3d>& points) {
  if (points.size() < 2) return 0.0;
  double sum = 0.0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    double nearest = std::numeric_limits<double>::infinity();
    for (std::size_t j = 0; j < points.size(); ++j) {
      if (j != i) nearest = std::min(nearest, (points[i] - points[j]).norm());
    }
    sum += nearest;
  }
  return sum / static_cast<double>(points.size());
}

// The points' standard deviation along their second principal direction (0 on one line).
double secondPrincipalSpread(const std::vector<Eigen::Vector3d>& points) {
  if (points.size() < 3) return 0.0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& p : points) covariance += (p - mean) * (p - mean).transpose();
  covariance /= static_cast<double>(points.size());
  const Eigen::Vector3d ascending = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(covariance).eigenvalues();
  return std::sqrt(std::max(0.0, ascending(1)));
}

nlohmann::json epochLogLine(const UnsupervisedObserverEpochLog& entry) {
  return {{"event", "epoch"},
          {"epoch", entry.epoch},
          {"epochs", entry.epochs},
          {"loss", entry.loss},
          {"depth_loss", entry.depthLoss},
          {"segmentation_loss", entry.segmentationLoss},
          {"separation_loss", entry.separationLoss},
          {"inside_loss", entry.insideLoss},
          {"equivariance_loss", entry.equivarianceLoss},
          {"multi_view_loss", entry.multiViewLoss},
          {"spread_loss", entry.spreadLoss},
          {"breadth_loss", entry.breadthLoss},
          {"validation_loss", entry.validationLoss},
          {"consistency_rms_px", entry.consistencyRmsPx},
          {"nearest_keypoint_cm", entry.nearestKeypointCm},
          {"keypoint_breadth_cm", entry.keypointBreadthCm},
          {"wall_s", entry.wallSeconds}};
}

// The run as named steps: render the views once, then per epoch train,
// validate and write the run folder's files.
class UnsupervisedObserverTrainer {
 public:
  UnsupervisedObserverTrainer(const UnsupervisedObserverTrainConfig& config, const std::atomic<bool>* stop);
  UnsupervisedObserverTrainResult run(const UnsupervisedObserverEpochCallback& onEpoch);

 private:
  void trainEpoch(UnsupervisedObserverEpochLog& entry);
  torch::Tensor validate(UnsupervisedObserverEpochLog& entry);  // the validation views' keypoints
  void writeEpoch(UnsupervisedObserverEpochLog& entry, const torch::Tensor& positions);
  ModelFile modelFile(const nlohmann::json& metrics);
  bool stopRequested() const { return stop_ && *stop_; }
  ViewPoses viewPoses(const torch::Tensor& rotations, const torch::Tensor& centres) const;
  // The weighted multi-view and spread terms of a batch at its views' poses;
  // each term's mean over `batches` is added to `entry` when given.
  torch::Tensor viewTerms(const torch::Tensor& positions, const torch::Tensor& rotations, const torch::Tensor& centres,
                          UnsupervisedObserverEpochLog* entry = nullptr, int batches = 1) const;
  void phase(const char* name, long done, long total, const char* unit, int epoch) const {
    if (config_.onPhase) config_.onPhase({epoch, config_.epochs, name, done, total, unit});
  }

  const UnsupervisedObserverTrainConfig& config_;
  const std::atomic<bool>* stop_;
  Stopwatch wall_;
  fs::path dir_;
  KeypointAutoencoderSpec spec_;
  nlohmann::json configJson_;
  RenderedViews train_, validation_;
  torch::Tensor classWeights_;
  double spreadScaleMetres_ = 0.0;
  KeypointAutoencoder net_{nullptr};
  std::unique_ptr<torch::optim::Adam> optimizer_;
  UnsupervisedObserverTrainResult result_;
  std::string log_;
  int batchesPerEpoch_ = 0;
  long batchesDone_ = 0;
};

UnsupervisedObserverTrainer::UnsupervisedObserverTrainer(const UnsupervisedObserverTrainConfig& config,
                                                         const std::atomic<bool>* stop)
    : config_(config), stop_(stop), dir_(config.outDir), configJson_(configJsonOf(config)) {
  if (config.keypoints < 2 || config.keypoints > 32) {
    throw InputError::ofField("keypoints", ": expected 2 to 32, got " + std::to_string(config.keypoints));
  }
  if (config.trainImages < config.batchSize || config.validationImages < 6) {
    throw InputError::ofField("images", ": expected at least one batch (" + std::to_string(config.batchSize) +
                                            ") of training images and 6 validation images");
  }
  spec_.inputWidth = config.inputWidth;
  spec_.inputHeight = static_cast<int>(
      std::lround(static_cast<double>(config.inputWidth) * config.camera.height / config.camera.width));
  if (!keypointAutoencoderTakesInput(spec_.inputWidth, spec_.inputHeight)) {
    throw InputError::ofField("input_width", ": expected a multiple of 32 whose height at the camera's aspect (" +
                                                 std::to_string(config.camera.width) + " x " +
                                                 std::to_string(config.camera.height) + ") is a multiple of 8, got " +
                                                 std::to_string(spec_.inputWidth) + " x " +
                                                 std::to_string(spec_.inputHeight));
  }
  torch::manual_seed(config.seed);
  fs::create_directories(dir_);
  spec_.keypoints = config.keypoints;
  std::vector<RgbImage> textures;
  spec_.parts = static_cast<int>(std::min<std::size_t>(objectMeshes(config.object, textures).size(), kMaxParts));
  writeFileAtomically((dir_ / "config.json").string(), configJson_.dump(2) + "\n");

  const long totalImages = config.trainImages + config.validationImages;
  train_ = renderViews(config, config.trainImages, config.seed, spec_,
                       [&](long done) { phase("render", done, totalImages, "images", 0); });
  // Validation views come from episodes of another seed: other poses and tables.
  validation_ = renderViews(config, config.validationImages, streamSeed(config.seed, 1, 61), spec_,
                            [&](long done) { phase("render", config.trainImages + done, totalImages, "images", 0); });
  // Each class weighs the inverse of its share of the training cells (at most
  // 50): the handle, a few cells of each view, counts as much as the body.
  const torch::Tensor counts =
      torch::bincount(train_.classes.flatten(), {}, spec_.parts + 1).to(torch::kFloat32).clamp_min(1.0);
  classWeights_ = (counts.sum() / (counts * static_cast<double>(spec_.parts + 1))).clamp_max(50.0);
  spreadScaleMetres_ = std::max(1e-3, (config.object.collisionMax - config.object.collisionMin).norm() / 8.0);

  net_ = KeypointAutoencoder(spec_);
  optimizer_ = std::make_unique<torch::optim::Adam>(net_->parameters(), torch::optim::AdamOptions(config.learningRate));
  result_.bestValidationLoss = std::numeric_limits<double>::infinity();
  batchesPerEpoch_ = config.trainImages / config.batchSize;
}

// The renderer draws a pinhole without distortion, so rays need only the intrinsics.
ViewPoses UnsupervisedObserverTrainer::viewPoses(const torch::Tensor& rotations, const torch::Tensor& centres) const {
  ViewPoses poses;
  poses.rotations = rotations;
  poses.centres = centres;
  poses.fx = config_.camera.fx;
  poses.fy = config_.camera.fy;
  poses.cx = config_.camera.cx;
  poses.cy = config_.camera.cy;
  poses.cameraPerInputX = static_cast<double>(config_.camera.width) / spec_.inputWidth;
  poses.cameraPerInputY = static_cast<double>(config_.camera.height) / spec_.inputHeight;
  return poses;
}

torch::Tensor UnsupervisedObserverTrainer::viewTerms(const torch::Tensor& positions, const torch::Tensor& rotations,
                                                     const torch::Tensor& centres, UnsupervisedObserverEpochLog* entry,
                                                     int batches) const {
  torch::Tensor total = torch::zeros({}, positions.options());
  if (config_.multiViewWeight <= 0.0 && config_.objectSpreadWeight <= 0.0 && config_.objectBreadthWeight <= 0.0) {
    return total;
  }
  const ViewPoses poses = viewPoses(rotations, centres);
  // One triangulation serves every term: the spread's and breadth's gradients run through it, the multi-view term
  // holds it fixed.
  const torch::Tensor points = triangulatedObjectPoints(positions, poses);
  if (config_.multiViewWeight > 0.0) {
    const torch::Tensor multiView =
        multiViewConsistencyLoss(positions, points, poses, spec_.inputWidth, spec_.inputHeight);
    if (entry) entry->multiViewLoss += multiView.item<double>() / batches;
    total = total + config_.multiViewWeight * multiView;
  }
  if (config_.objectSpreadWeight > 0.0) {
    const torch::Tensor spread = objectPointSpreadLoss(points, centres, spreadScaleMetres_);
    if (entry) entry->spreadLoss += spread.item<double>() / batches;
    total = total + config_.objectSpreadWeight * spread;
  }
  if (config_.objectBreadthWeight > 0.0) {
    const torch::Tensor breadth = objectPointBreadthLoss(points, centres, spreadScaleMetres_);
    if (entry) entry->breadthLoss += breadth.item<double>() / batches;
    total = total + config_.objectBreadthWeight * breadth;
  }
  return total;
}

void UnsupervisedObserverTrainer::trainEpoch(UnsupervisedObserverEpochLog& entry) {
  net_->train();
  const int batches = batchesPerEpoch_, batchSize = config_.batchSize;
  const long totalBatches = static_cast<long>(batches) * config_.epochs;
  const torch::Tensor order = torch::randperm(config_.trainImages, torch::kLong);
  for (int b = 0; b < batches && !stopRequested(); ++b) {
    // KOVIS's schedules: the Gaussians sharpen over the first half, and
    // the reconstruction's loss narrows to its hardest 30 % of cells.
    const double progress = static_cast<double>(batchesDone_) / std::max<long>(1, totalBatches - 1);
    const double precision = 1.0 + 1.5 * std::min(1.0, 2.0 * progress);
    const double keepShare = std::max(1.0 - progress, 0.3);
    const double rate = config_.learningRate * (0.01 + 0.99 * 0.5 * (1.0 + std::cos(M_PI * progress)));
    for (auto& group : optimizer_->param_groups()) static_cast<torch::optim::AdamOptions&>(group.options()).lr(rate);
    const torch::Tensor index = order.narrow(0, static_cast<int64_t>(b) * batchSize, batchSize);
    // Light jitter: each image's contrast and brightness.
    torch::Tensor images = asInput(train_.images.index_select(0, index));
    images = (images * torch::empty({batchSize, 1, 1, 1}).uniform_(0.8, 1.2) +
              torch::empty({batchSize, 1, 1, 1}).uniform_(-0.06, 0.06))
                 .clamp(0.0, 1.0);
    const KeypointBottleneck bottleneck = net_->encode(images, precision);
    const UnsupervisedLoss loss =
        unsupervisedKeypointLoss(bottleneck, net_->decode(bottleneck.maps), train_.depth.index_select(0, index),
                                 train_.classes.index_select(0, index), keepShare, spec_.inputWidth, spec_.inputHeight,
                                 classWeights_, config_.separationSharpness);
    torch::Tensor total = loss.total;
    if (config_.turnEquivarianceWeight > 0.0) {
      const torch::Tensor angles = torch::empty({batchSize}).uniform_(-M_PI, M_PI);
      const torch::Tensor ofTurned = net_->keypointPositions(turnedImages(images, angles));
      const torch::Tensor equivariance = turnEquivarianceLoss(
          ofTurned, turnedPositions(bottleneck.positions, angles, spec_.inputWidth, spec_.inputHeight),
          spec_.inputWidth, spec_.inputHeight);
      entry.equivarianceLoss += equivariance.item<double>() / batches;
      total = total + config_.turnEquivarianceWeight * equivariance;
    }
    total = total + viewTerms(bottleneck.positions, train_.rotations.index_select(0, index),
                              train_.centres.index_select(0, index), &entry, batches);
    optimizer_->zero_grad();
    total.backward();
    optimizer_->step();
    entry.loss += loss.total.item<double>() / batches;
    entry.depthLoss += loss.depth.item<double>() / batches;
    entry.segmentationLoss += loss.segmentation.item<double>() / batches;
    entry.separationLoss += loss.separation.item<double>() / batches;
    entry.insideLoss += loss.inside.item<double>() / batches;
    ++batchesDone_;
    phase("train", b + 1, batches, "batches", entry.epoch);
  }
}

// The full loss at the final schedule, and the keypoints' consistency.
torch::Tensor UnsupervisedObserverTrainer::validate(UnsupervisedObserverEpochLog& entry) {
  net_->eval();
  torch::NoGradGuard noGrad;
  std::vector<torch::Tensor> found;
  double lossSum = 0.0;
  int chunks = 0;
  for (int first = 0; first < config_.validationImages; first += config_.batchSize) {
    const int size = std::min(config_.batchSize, config_.validationImages - first);
    const KeypointBottleneck bottleneck = net_->encode(asInput(validation_.images.narrow(0, first, size)), 2.5);
    lossSum +=
        unsupervisedKeypointLoss(bottleneck, net_->decode(bottleneck.maps), validation_.depth.narrow(0, first, size),
                                 validation_.classes.narrow(0, first, size), 1.0, spec_.inputWidth, spec_.inputHeight,
                                 classWeights_, config_.separationSharpness)
            .total.item<double>() +
        viewTerms(bottleneck.positions, validation_.rotations.narrow(0, first, size),
                  validation_.centres.narrow(0, first, size))
            .item<double>();
    ++chunks;
    found.push_back(bottleneck.positions);
    phase("validate", first + size, config_.validationImages, "images", entry.epoch);
  }
  entry.validationLoss = lossSum / chunks;
  const torch::Tensor positions = torch::cat(found, 0);
  std::vector<Eigen::Vector3d> points;
  entry.consistencyRmsPx = keypointConsistencyRmsPx(config_.camera, validation_.oMc,
                                                    toCameraPixels(positions, config_.camera, spec_), &points);
  entry.nearestKeypointCm = meanNearestNeighbourDistance(points) * 100.0;
  entry.keypointBreadthCm = secondPrincipalSpread(points) * 100.0;
  return positions;
}

ModelFile UnsupervisedObserverTrainer::modelFile(const nlohmann::json& metrics) {
  ModelFile file;
  nlohmann::json names = nlohmann::json::array();
  for (int k = 0; k < spec_.keypoints; ++k) names.push_back("kp" + std::to_string(k));
  file.metadata = {{"format", kUnsupervisedObserverFormat},
                   {"keypoints", spec_.keypoints},
                   {"parts", spec_.parts},
                   {"keypoint_names", names},
                   {"input_width", spec_.inputWidth},
                   {"input_height", spec_.inputHeight},
                   {"object", config_.object.toJson()},
                   {"camera", config_.camera.toJsonObject()},
                   {"training", configJson_},
                   {"metrics", metrics}};
  net_->exportTo(file);
  return file;
}

// best.hsm, preview.png and metrics.json when the validation loss is the
// smallest yet; last.hsm and log.jsonl each epoch.
void UnsupervisedObserverTrainer::writeEpoch(UnsupervisedObserverEpochLog& entry, const torch::Tensor& positions) {
  entry.wallSeconds = wall_.seconds();
  const nlohmann::json metrics = {{"epoch", entry.epoch},
                                  {"validation_loss", entry.validationLoss},
                                  {"consistency_rms_px", entry.consistencyRmsPx},
                                  {"nearest_keypoint_cm", entry.nearestKeypointCm},
                                  {"keypoint_breadth_cm", entry.keypointBreadthCm},
                                  {"validation_images", config_.validationImages}};
  if (entry.validationLoss < result_.bestValidationLoss) {
    entry.best = true;
    result_.bestValidationLoss = entry.validationLoss;
    result_.bestConsistencyRmsPx = entry.consistencyRmsPx;
    modelFile(metrics).save((dir_ / "best.hsm").string());
    result_.bestModelPath = (dir_ / "best.hsm").string();
    result_.previewPath = (dir_ / "preview.png").string();
    writePreview(result_.previewPath, validation_.images, positions);
    writeFileAtomically((dir_ / "metrics.json").string(), metrics.dump(2) + "\n");
  }
  modelFile(metrics).save((dir_ / "last.hsm").string());
  log_ += epochLogLine(entry).dump() + "\n";
  writeFileAtomically((dir_ / "log.jsonl").string(), log_);
}

UnsupervisedObserverTrainResult UnsupervisedObserverTrainer::run(const UnsupervisedObserverEpochCallback& onEpoch) {
  for (int epoch = 0; epoch < config_.epochs; ++epoch) {
    UnsupervisedObserverEpochLog entry;
    entry.epoch = epoch + 1;
    entry.epochs = config_.epochs;
    if (!stopRequested()) trainEpoch(entry);
    if (stopRequested()) {  // an epoch cut short is not written
      result_.stopped = true;
      break;
    }
    writeEpoch(entry, validate(entry));
    result_.epochsDone = entry.epoch;
    if (onEpoch && !onEpoch(entry)) {
      result_.stopped = entry.epoch < config_.epochs;
      break;
    }
  }
  return result_;
}

}  // namespace

UnsupervisedObserverTrainResult trainUnsupervisedObserver(const UnsupervisedObserverTrainConfig& config,
                                                          const UnsupervisedObserverEpochCallback& onEpoch,
                                                          const std::atomic<bool>* stop) {
  const TensorThreadsDuringRun threads(config.threads);
  return UnsupervisedObserverTrainer(config, stop).run(onEpoch);
}

}  // namespace hyperservo
