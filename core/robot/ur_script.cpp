#include "robot/ur_script.h"

#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace hyperservo::urscript {

std::string speedl(const Twist& v, double acceleration, double angularAcceleration, double duration) {
  char buffer[256];
  std::snprintf(buffer, sizeof buffer, "speedl([%.6f,%.6f,%.6f,%.6f,%.6f,%.6f], %.4f, %.4f, %.4f)\n", v(0), v(1), v(2),
                v(3), v(4), v(5), acceleration, duration, angularAcceleration);
  return buffer;
}

std::string stopl(double deceleration) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "stopl(%.4f)\n", deceleration);
  return buffer;
}

namespace {

std::string trim(const std::string& s) {
  const auto first = s.find_first_not_of(" \t\r");
  if (first == std::string::npos) return {};
  return s.substr(first, s.find_last_not_of(" \t\r") - first + 1);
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
    double x = 0;
    try {
      x = std::stod(token, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != token.size() || !std::isfinite(x))
      throw std::invalid_argument(name + ": \"" + token + "\" is not a number");
    out.push_back(x);
  }
  return out;
}

}  // namespace

std::optional<Command> parseLine(const std::string& raw) {
  const std::string line = trim(raw);
  Command c;
  if (line.rfind("speedl(", 0) == 0) {
    const std::vector<double> a = arguments(line, "speedl");
    if (a.size() < 8 || a.size() > 9)
      throw std::invalid_argument("speedl: expected ([6 speeds], a, t[, aRot]), got " + std::to_string(a.size()) +
                                  " numbers");
    c.kind = Command::Kind::Speedl;
    for (int i = 0; i < 6; ++i) c.twist(i) = a[static_cast<std::size_t>(i)];
    c.acceleration = a[6];
    c.duration = a[7];
    c.angularAcceleration = a.size() == 9 ? a[8] : a[6];
    return c;
  }
  if (line.rfind("stopl(", 0) == 0) {
    const std::vector<double> a = arguments(line, "stopl");
    if (a.empty() || a.size() > 2) throw std::invalid_argument("stopl: expected (a[, aRot])");
    c.kind = Command::Kind::Stopl;
    c.acceleration = a[0];
    c.angularAcceleration = a.size() == 2 ? a[1] : a[0];
    return c;
  }
  return std::nullopt;
}

Pose poseFromUrVector(const std::array<double, 6>& v) {
  Pose M = Pose::Identity();
  M.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
  M.linear() = thetaUToRotation(Eigen::Vector3d(v[3], v[4], v[5]));
  return M;
}

std::array<double, 6> urVectorFromPose(const Pose& M) {
  const Eigen::Vector3d r = rotationToThetaU(M.linear());
  return {M.translation().x(), M.translation().y(), M.translation().z(), r.x(), r.y(), r.z()};
}

}  // namespace hyperservo::urscript
