#include "nn/observer_spec.h"

#include "util/errors.h"

namespace hyperservo {

void checkObserverArchitecture(const std::string& backbone, int stride) {
  if (backbone != "light" && backbone != "resnet18") {
    throw InputError::ofField("backbone", ": expected light or resnet18, got \"" + backbone + "\"");
  }
  if (backbone == "light" && stride != 4 && stride != 8) {
    throw InputError::ofField("stride",
                              ": the light backbone has heatmaps at stride 4 or 8, not " + std::to_string(stride));
  }
  if (backbone == "resnet18" && stride != 8) {
    throw InputError::ofField("stride",
                              ": the resnet18 backbone has heatmaps at stride 8, not " + std::to_string(stride));
  }
}

namespace {

std::optional<double> recordedNumber(const nlohmann::json& metadata, const char* section, const char* field) {
  if (!metadata.is_object()) return std::nullopt;
  const nlohmann::json& part = metadata.value(section, nlohmann::json::object());
  if (!part.is_object() || !part.contains(field) || !part[field].is_number()) return std::nullopt;
  return part[field].get<double>();
}

}  // namespace

std::optional<double> recordedTrainingViewAngleDeg(const nlohmann::json& metadata) {
  return recordedNumber(metadata, "training_views", "max_view_angle_deg");
}

double learntOccludedPeak(const nlohmann::json& metadata) {
  return recordedNumber(metadata, "visibility", "occluded_peak").value_or(1.0);
}

}  // namespace hyperservo
