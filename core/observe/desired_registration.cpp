#include "observe/desired_registration.h"

#include "util/errors.h"
#include "util/stage_clock.h"

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include <cmath>
#include <vector>

namespace hyperservo {

struct DesiredImageRegistration::Desired {
  std::vector<cv::Mat> pyramid;
  std::vector<cv::Point2f> points;
  Eigen::VectorXd pixels;
};

namespace {

std::vector<cv::Mat> grayPyramid(const RgbImage& image, const DesiredRegistrationOptions& options) {
  const cv::Mat rgb(image.height, image.width, CV_8UC3, const_cast<std::uint8_t*>(image.data.data()));
  cv::Mat gray;
  cv::cvtColor(rgb, gray, cv::COLOR_RGB2GRAY);
  std::vector<cv::Mat> pyramid;
  cv::buildOpticalFlowPyramid(gray, pyramid, cv::Size(options.windowPx, options.windowPx), options.pyramidLevels);
  return pyramid;
}

}  // namespace

DesiredImageRegistration::DesiredImageRegistration(CameraModel camera, ObjectModel object,
                                                   DesiredRegistrationOptions options)
    : camera_(std::move(camera)), object_(std::move(object)), options_(options) {}

DesiredImageRegistration::~DesiredImageRegistration() = default;

void DesiredImageRegistration::setDesired(const RgbImage& image, const Eigen::VectorXd& pixels) {
  if (image.width != camera_.width || image.height != camera_.height) {
    throw InputError("desired image: " + std::to_string(image.width) + "x" + std::to_string(image.height) +
                     ", the camera's is " + std::to_string(camera_.width) + "x" + std::to_string(camera_.height));
  }
  if (pixels.size() != static_cast<Eigen::Index>(2 * object_.size()) || !pixels.allFinite()) {
    throw InputError("desired keypoints: expected " + std::to_string(2 * object_.size()) + " finite numbers for " +
                     object_.name);
  }
  auto desired = std::make_unique<Desired>();
  desired->pyramid = grayPyramid(image, options_);
  for (Eigen::Index k = 0; 2 * k + 1 < pixels.size(); ++k) {
    desired->points.emplace_back(static_cast<float>(pixels(2 * k)), static_cast<float>(pixels(2 * k + 1)));
  }
  desired->pixels = pixels;
  desired_ = std::move(desired);
}

void DesiredImageRegistration::clear() { desired_.reset(); }

bool DesiredImageRegistration::hasDesired() const { return desired_ != nullptr; }

RegisteredKeypoints DesiredImageRegistration::refine(const RgbImage& frame, const Eigen::VectorXd& observed) const {
  RegisteredKeypoints result;
  result.pixels = observed;
  if (!desired_) {
    result.why = "no desired image";
    return result;
  }
  if (observed.size() != desired_->pixels.size() || !observed.allFinite()) {
    result.why = "the observer did not place every keypoint";
    return result;
  }
  if (frame.width != camera_.width || frame.height != camera_.height) {
    result.why = "the frame's size is not the camera's";
    return result;
  }
  const std::vector<cv::Mat> framePyramid = grayPyramid(frame, options_);
  const cv::Size window(options_.windowPx, options_.windowPx);
  const cv::TermCriteria criteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01);
  std::vector<cv::Point2f> tracked, back;
  for (Eigen::Index k = 0; 2 * k + 1 < observed.size(); ++k) {
    tracked.emplace_back(static_cast<float>(observed(2 * k)), static_cast<float>(observed(2 * k + 1)));
  }
  back = desired_->points;
  std::vector<unsigned char> status, backStatus;
  std::vector<float> error;
  cv::calcOpticalFlowPyrLK(desired_->pyramid, framePyramid, desired_->points, tracked, status, error, window,
                           options_.pyramidLevels, criteria, cv::OPTFLOW_USE_INITIAL_FLOW);
  cv::calcOpticalFlowPyrLK(framePyramid, desired_->pyramid, tracked, back, backStatus, error, window,
                           options_.pyramidLevels, criteria, cv::OPTFLOW_USE_INITIAL_FLOW);
  Eigen::VectorXd registered = observed;
  for (std::size_t k = 0; k < tracked.size(); ++k) {
    const auto row = static_cast<Eigen::Index>(2 * k);
    if (!status[k] || !backStatus[k]) {
      result.why = "keypoint " + std::to_string(k + 1) + " was not tracked";
      return result;
    }
    if (std::hypot(back[k].x - desired_->points[k].x, back[k].y - desired_->points[k].y) >
        options_.maxForwardBackwardPx) {
      result.why = "keypoint " + std::to_string(k + 1) + " failed the forward-backward check";
      return result;
    }
    if (std::hypot(tracked[k].x - observed(row), tracked[k].y - observed(row + 1)) > options_.maxDisagreementPx) {
      result.why = "keypoint " + std::to_string(k + 1) + " was tracked far from the observer's";
      return result;
    }
    // s* + the measured motion of the desired image's point.
    registered(row) = desired_->pixels(row) + (tracked[k].x - desired_->points[k].x);
    registered(row + 1) = desired_->pixels(row + 1) + (tracked[k].y - desired_->points[k].y);
  }
  if (rigidReprojectionRmsPx(camera_, object_, registered) > options_.maxReprojectionPx) {
    result.why = "the registered keypoints fit no rigid view of the object";
    return result;
  }
  result.pixels = registered;
  result.registered = true;
  return result;
}

std::optional<RegisteredKeypoints> DesiredImageRegistration::frameKeypoints(
    const RgbImage& frame, const Observation& seen, const std::optional<Eigen::VectorXd>& previous) const {
  if (!seen.found && !previous) return std::nullopt;
  const StageTimer timer("registration");
  RegisteredKeypoints keypoints = refine(frame, seen.found ? seen.pixels : *previous);
  if (!seen.found && !keypoints.registered) return std::nullopt;
  return keypoints;
}

}  // namespace hyperservo
