#include "scene/protocol.h"

#include "util/json_io.h"

#include <cmath>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace hyperservo {

namespace {

// One table of (JSON name, field) pairs drives loading and saving alike.
template <typename Visitor>
void visitFields(ProtocolConfig& config, Visitor&& visit) {
  visit("desired_xy_m", config.desiredXY);
  visit("desired_z_m", config.desiredZ);
  visit("desired_z_spread_m", config.desiredZSpread);
  visit("initial_xy_m", config.initialXY);
  visit("initial_z_m", config.initialZ);
  visit("initial_z_spread_m", config.initialZSpread);
  visit("initial_roll_offset_rad", config.initialRollOffsetRad);
  visit("step_s", config.stepSeconds);
  visit("velocity_limit", config.velocityLimit);
  visit("keypoint_tolerance_px", config.keypointTolerancePx);
  visit("max_steps", config.maxSteps);
  visit("rotation_tolerance_rad", config.rotationToleranceRad);
  visit("translation_tolerance_cm", config.translationToleranceCm);
  visit("converge_on_observed", config.convergeOnObserved);
  visit("workspace_xy_m", config.workspaceXY);
  visit("workspace_z_min_m", config.workspaceZMin);
  visit("workspace_z_max_m", config.workspaceZMax);
  visit("camera_radius_m", config.cameraRadius);
}

}  // namespace

ProtocolConfig ProtocolConfig::realRobot() {
  ProtocolConfig config;
  config.maxSteps = 200;
  config.translationToleranceCm = 1.732;
  return config;
}

ProtocolConfig ProtocolConfig::paperReal() {
  ProtocolConfig config = realRobot();
  config.convergeOnObserved = true;
  // Fitted on development seed 2 so that PBVS with the true pose takes the
  // paper's Table IV steps (bench/SEEDS.md, docs/protocols.md): the initial
  // camera near the desired one's height, its heading within 15 degrees.
  config.desiredXY = 0.04;
  config.desiredZ = 0.15;
  config.desiredZSpread = 0.04;
  config.initialXY = 0.03;
  config.initialZ = 0.15;
  config.initialZSpread = 0.03;
  config.initialRollOffsetRad = 15.0 * 3.14159265358979323846 / 180.0;
  return config;
}

namespace {

using PresetMaker = ProtocolConfig (*)();

// The named presets, in the order messages list them.
const std::vector<std::pair<std::string, PresetMaker>>& presets() {
  static const std::vector<std::pair<std::string, PresetMaker>> all{{"sim", &ProtocolConfig::simulation},
                                                                    {"real", &ProtocolConfig::realRobot},
                                                                    {"paper-real", &ProtocolConfig::paperReal}};
  return all;
}

PresetMaker findPreset(const std::string& name) {
  for (const auto& [preset, make] : presets())
    if (preset == name) return make;
  return nullptr;
}

std::string presetList() {
  std::string known;
  for (const auto& preset : presets()) known += (known.empty() ? "" : ", ") + preset.first;
  return known;
}

}  // namespace

ProtocolConfig ProtocolConfig::presetNamed(const std::string& name) {
  if (const PresetMaker make = findPreset(name)) return make();
  throw InputError("unknown protocol preset '" + name + "' (" + presetList() + ")");
}

ProtocolConfig ProtocolConfig::loadByNameOrPath(const std::string& nameOrPath) {
  if (findPreset(nameOrPath)) return presetNamed(nameOrPath);
  return load(nameOrPath);
}

ProtocolConfig ProtocolConfig::load(const std::string& file) {
  const JsonDocument doc = JsonDocument::load(file);
  const JsonField root = doc.root();
  root.requireObject();
  ProtocolConfig config = simulation();
  if (root.has("preset")) {
    const std::string preset = root.string("preset");
    if (!findPreset(preset)) root.member("preset").fail("unknown preset '" + preset + "' (" + presetList() + ")");
    config = presetNamed(preset);
  }
  std::map<std::string, bool> known{{"preset", true}};
  visitFields(config, [&](const char* name, auto& field) {
    known[name] = true;
    if (!root.has(name)) return;
    using T = std::decay_t<decltype(field)>;
    if constexpr (std::is_same_v<T, bool>) {
      field = root.boolean(name);
    } else if constexpr (std::is_same_v<T, int>) {
      field = root.positiveInteger(name);
    } else {
      field = root.number(name);
      if (field < 0.0) root.member(name).fail("must not be negative");
    }
  });
  for (const auto& item : root.raw().items()) {
    if (!known.count(item.key())) root.member(item.key()).fail("unknown protocol field");
  }
  if (config.initialRollOffsetRad > 3.14159265358979323846 + 1e-9) {
    root.member("initial_roll_offset_rad").fail("must be at most pi");
  }
  if (config.stepSeconds <= 0.0) root.member("step_s").fail("must be positive");
  if (config.workspaceZMin >= config.workspaceZMax) {
    root.member("workspace_z_min_m").fail("must be below workspace_z_max_m");
  }
  return config;
}

nlohmann::json ProtocolConfig::toJsonObject() const {
  nlohmann::json document;
  ProtocolConfig copy = *this;
  visitFields(copy, [&](const char* name, auto& field) { document[name] = field; });
  return document;
}

bool ProtocolConfig::insideWorkspace(const Eigen::Vector3d& point) const {
  return std::abs(point.x()) <= workspaceXY && std::abs(point.y()) <= workspaceXY && point.z() >= workspaceZMin &&
         point.z() <= workspaceZMax;
}

}  // namespace hyperservo
