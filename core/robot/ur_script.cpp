#include "robot/ur_script.h"

#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace hyperservo::urscript {

std::string speedl(const Twist& twist, double acceleration, double angularAcceleration, double duration) {
  char buffer[256];
  std::snprintf(buffer, sizeof buffer, "speedl([%.6f,%.6f,%.6f,%.6f,%.6f,%.6f], %.4f, %.4f, %.4f)\n", twist(0),
                twist(1), twist(2), twist(3), twist(4), twist(5), acceleration, duration, angularAcceleration);
  return buffer;
}

std::string stopl(double deceleration) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "stopl(%.4f)\n", deceleration);
  return buffer;
}

namespace {

std::string trim(const std::string& text) {
  const auto first = text.find_first_not_of(" \t\r");
  if (first == std::string::npos) return {};
  return text.substr(first, text.find_last_not_of(" \t\r") - first + 1);
}

// The numbers of "name(a, [b, c], d)" in order, brackets ignored.
std::vector<double> arguments(const std::string& line, const std::string& name) {
  const std::size_t open = name.size();
  const std::size_t close = line.rfind(')');
  if (close == std::string::npos || close < open)
    throw std::invalid_argument(name + ": missing ')' in \"" + line + "\"");
  std::string inside = line.substr(open + 1, close - open - 1);
  for (char& c : inside)
    if (c == '[' || c == ']' || c == ',') c = ' ';
  std::istringstream in(inside);
  std::vector<double> out;
  std::string token;
  while (in >> token) {
    std::size_t used = 0;
    double number = 0;
    try {
      number = std::stod(token, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != token.size() || !std::isfinite(number))
      throw std::invalid_argument(name + ": \"" + token + "\" is not a number");
    out.push_back(number);
  }
  return out;
}

}  // namespace

std::optional<Command> parseLine(const std::string& raw) {
  const std::string line = trim(raw);
  Command command;
  if (line.rfind("speedl(", 0) == 0) {
    const std::vector<double> numbers = arguments(line, "speedl");
    if (numbers.size() < 8 || numbers.size() > 9)
      throw std::invalid_argument("speedl: expected ([6 speeds], a, t[, aRot]), got " + std::to_string(numbers.size()) +
                                  " numbers");
    command.kind = Command::Kind::Speedl;
    for (int i = 0; i < 6; ++i) command.twist(i) = numbers[static_cast<std::size_t>(i)];
    command.acceleration = numbers[6];
    command.duration = numbers[7];
    command.angularAcceleration = numbers.size() == 9 ? numbers[8] : numbers[6];
    return command;
  }
  if (line.rfind("stopl(", 0) == 0) {
    const std::vector<double> numbers = arguments(line, "stopl");
    if (numbers.empty() || numbers.size() > 2) throw std::invalid_argument("stopl: expected (a[, aRot])");
    command.kind = Command::Kind::Stopl;
    command.acceleration = numbers[0];
    command.angularAcceleration = numbers.size() == 2 ? numbers[1] : numbers[0];
    return command;
  }
  return std::nullopt;
}

Pose poseFromUrVector(const std::array<double, 6>& vector) {
  Pose pose = Pose::Identity();
  pose.translation() = Eigen::Vector3d(vector[0], vector[1], vector[2]);
  pose.linear() = thetaUToRotation(Eigen::Vector3d(vector[3], vector[4], vector[5]));
  return pose;
}

std::array<double, 6> urVectorFromPose(const Pose& pose) {
  const Eigen::Vector3d thetaU = rotationToThetaU(pose.linear());
  return {pose.translation().x(), pose.translation().y(), pose.translation().z(), thetaU.x(), thetaU.y(), thetaU.z()};
}

}  // namespace hyperservo::urscript
