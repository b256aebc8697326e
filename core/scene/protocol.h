#pragma once
// The simulation protocol of the paper (Sec. IV-A and the supplementary
// "System Settings"); every number is a field so a config file can change it.
//
//   ProtocolConfig sim = ProtocolConfig::simulation();   // the paper's sim values
//   ProtocolConfig real = ProtocolConfig::realRobot();   // δs = 200, δt = 1.732 cm
//   ProtocolConfig paper = ProtocolConfig::paperReal();  // the paper's real-robot episodes
//   ProtocolConfig mine = ProtocolConfig::load("my_protocol.json");

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <string>

namespace hyperservo {

struct ProtocolConfig {
  // Desired camera position: centroid + (x, y, z), x, y in ±desiredXY, z in desiredZ ± desiredZSpread.
  double desiredXY = 0.05;
  double desiredZ = 0.15;
  double desiredZSpread = 0.05;
  // Initial camera position, same shape.
  double initialXY = 0.10;
  double initialZ = 0.30;
  double initialZSpread = 0.10;
  // Each pose's roll about its optical axis is uniform in ±π. Below π, the
  // initial camera's heading is instead held within ±this of the desired one's.
  double initialRollOffsetRad = 3.14159265358979323846;

  double stepSeconds = 0.1;
  double velocityLimit = 0.15;                                  // each component of v (m/s) and w (rad/s)
  double keypointTolerancePx = 10.0;                            // δf: sum of |u - u*| + |v - v*|
  int maxSteps = 600;                                           // δs
  double rotationToleranceRad = 3.14159265358979323846 / 36.0;  // δr
  double translationToleranceCm = 0.866;                        // δt
  // Converged when the observed keypoints are within δf of the observed s*
  // (a real robot has no other keypoints); otherwise the true projections.
  bool convergeOnObserved = false;

  // Workspace box in the object frame.
  double workspaceXY = 0.35;
  double workspaceZMin = 0.03;
  double workspaceZMax = 0.60;
  double cameraRadius = 0.02;  // collision sphere of the camera housing

  static ProtocolConfig simulation() { return ProtocolConfig{}; }
  static ProtocolConfig realRobot();
  // The real-robot thresholds on episodes like the paper's real ones (Table
  // IV's PBVS with the true pose: TS 61 ± 26): see docs/protocols.md.
  static ProtocolConfig paperReal();
  // Named preset ("sim", "real", "paper-real") or a JSON file whose fields override the
  // simulation defaults. Throws InputError naming the file and field.
  static ProtocolConfig presetNamed(const std::string& name);  // throws InputError
  static ProtocolConfig loadByNameOrPath(const std::string& nameOrPath);
  static ProtocolConfig load(const std::string& file);
  nlohmann::json toJsonObject() const;
  std::string toJson() const { return toJsonObject().dump(2) + "\n"; }

  bool insideWorkspace(const Eigen::Vector3d& oPosition) const;
};

}  // namespace hyperservo
