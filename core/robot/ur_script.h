#pragma once
// The URScript the driver sends on port 30002 and the emulator runs, and the
// UR pose vector [x, y, z, rx, ry, rz] (rotation vector) of RTDE.
//
//   socket.sendAll(urscript::speedl(twist, 0.5, 1.0, 0.2));  // "speedl([...], 0.5, 0.2, 1.0)\n"
//   std::optional<urscript::Command> c = urscript::parseLine("stopl(2.0)");

#include "geometry/se3.h"

#include <array>
#include <optional>
#include <string>

namespace hyperservo::urscript {

std::string speedl(const Twist& flangeTwist, double acceleration, double angularAcceleration, double duration);
std::string stopl(double deceleration);

struct Command {
  enum class Kind { Speedl, Stopl } kind = Kind::Stopl;
  Twist twist = Twist::Zero();
  double acceleration = 0.0, duration = 0.0, angularAcceleration = 0.0;
};
// nullopt for lines that are not speedl/stopl (def, end, blank, others);
// throws std::invalid_argument for a malformed speedl/stopl.
std::optional<Command> parseLine(const std::string& line);

Pose poseFromUrVector(const std::array<double, 6>& vector);
std::array<double, 6> urVectorFromPose(const Pose& pose);

}  // namespace hyperservo::urscript
