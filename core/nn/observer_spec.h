#pragma once
// What an observer network is, without LibTorch: its shape, the width of its
// training target, and the backbones and strides there are. The trainer's
// config and the command line use this; the network is in observer_network.h.

#include <nlohmann/json.hpp>

#include <optional>
#include <string>

namespace hyperservo {

struct ObserverSpec {
  std::string backbone = "light";  // light | resnet18
  int keypoints = 4;
  int inputWidth = 320, inputHeight = 240;  // the camera image is resized to this
  int stride = 8;                           // heatmap cell in input pixels
};

// The training target's Gaussian width in input pixels (one stride-8 cell).
constexpr double kHeatmapSigmaPx = 8.0;

// Throws InputError for an unknown backbone, or one without heatmaps at this
// stride (light: 4 or 8, resnet18: 8).
void checkObserverArchitecture(const std::string& backbone, int stride);

// What an observer model file records of its training, read in one place:
// the steepest view of its training images (training_views; none: not
// recorded), and the target peak it learnt hidden keypoints at (visibility;
// 1 where not recorded: it never learnt to tell them).
std::optional<double> recordedTrainingViewAngleDeg(const nlohmann::json& metadata);
double learntOccludedPeak(const nlohmann::json& metadata);

}  // namespace hyperservo
