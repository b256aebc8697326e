#include "robot/ur_dashboard.h"

#include "robot/robot.h"
#include "robot/simulated_ur5.h"

#include <algorithm>
#include <cctype>

namespace hyperservo {

const char kDashboardGreeting[] = "Connected: Universal Robots Dashboard Server";

namespace {

std::string lower(std::string text) {
  std::transform(text.begin(), text.end(), text.begin(),
                 [](unsigned char character) { return static_cast<char>(std::tolower(character)); });
  return text;
}

std::string trimmed(const std::string& text) {
  const auto first = text.find_first_not_of(" \t\r\n");
  if (first == std::string::npos) return {};
  return text.substr(first, text.find_last_not_of(" \t\r\n") - first + 1);
}

bool startsWith(const std::string& text, const std::string& prefix) { return lower(text).rfind(lower(prefix), 0) == 0; }

}  // namespace

DashboardReply RobotDashboard::expect(const std::string& command, const std::string& acceptedPrefix) {
  DashboardReply reply;
  reply.text = send(command);
  reply.accepted = startsWith(reply.text, acceptedPrefix);
  return reply;
}

std::string RobotDashboard::value(const std::string& command, const std::string& prefix) {
  const std::string reply = send(command);
  if (!startsWith(reply, prefix)) throw RobotError("dashboard: '" + command + "' answered '" + reply + "'");
  return trimmed(reply.substr(prefix.size()));
}

namespace {
// The state-changing commands and how the controller's reply starts when it accepts one.
const std::pair<const char*, const char*> kCommands[] = {{"power on", "Powering on"},
                                                         {"power off", "Powering off"},
                                                         {"brake release", "Brake releasing"},
                                                         {"unlock protective stop", "Protective stop releasing"},
                                                         {"close safety popup", "closing safety popup"}};
}  // namespace

DashboardReply RobotDashboard::command(const std::string& name) {
  for (const auto& [command, accepted] : kCommands) {
    if (name == command) return expect(command, accepted);
  }
  throw RobotError("dashboard: unknown command '" + name + "'");
}

DashboardReply RobotDashboard::powerOn() { return command("power on"); }
DashboardReply RobotDashboard::powerOff() { return command("power off"); }
DashboardReply RobotDashboard::brakeRelease() { return command("brake release"); }
DashboardReply RobotDashboard::unlockProtectiveStop() { return command("unlock protective stop"); }
DashboardReply RobotDashboard::closeSafetyPopup() { return command("close safety popup"); }
std::string RobotDashboard::robotMode() { return value("robotmode", "Robotmode:"); }
std::string RobotDashboard::safetyStatus() { return value("safetystatus", "Safetystatus:"); }

DashboardClient::DashboardClient(std::string host, int port, double timeoutSeconds)
    : host_(std::move(host)), port_(port), timeout_(timeoutSeconds) {}

void DashboardClient::connect() {
  socket_ = TcpSocket::connectTo(host_, port_, timeout_);
  pending_.clear();
  const std::string greeting = readLine();
  if (!startsWith(greeting, "Connected")) {
    socket_.close();
    throw RobotError("dashboard " + host_ + ":" + std::to_string(port_) + ": not a Dashboard server (it said '" +
                     greeting + "')");
  }
}

void DashboardClient::disconnect() { socket_.close(); }

std::string DashboardClient::readLine() {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_);
  std::uint8_t buffer[512];
  for (;;) {
    const std::size_t end = pending_.find('\n');
    if (end != std::string::npos) {
      const std::string line = trimmed(pending_.substr(0, end));
      pending_.erase(0, end + 1);
      return line;
    }
    const double left = std::chrono::duration<double>(deadline - std::chrono::steady_clock::now()).count();
    if (left <= 0) {
      socket_.close();
      throw RobotError("dashboard " + host_ + ":" + std::to_string(port_) + ": no reply within " +
                       std::to_string(timeout_) + " s");
    }
    const std::size_t received = socket_.receiveSome(buffer, sizeof buffer, left);
    pending_.append(reinterpret_cast<const char*>(buffer), received);
  }
}

std::string DashboardClient::send(const std::string& command) {
  if (!socket_.valid()) connect();
  try {
    socket_.sendAll(command + "\n");
    return readLine();
  } catch (const RobotError&) {
    socket_.close();
    throw;
  }
}

std::string SimulatedDashboard::send(const std::string& command) {
  return answerDashboardCommand(arm_, command, unlockDelay_);
}

std::string answerDashboardCommand(SimulatedUr5& arm, const std::string& line, double unlockDelaySeconds) {
  const std::string command = lower(trimmed(line));
  const int safety = arm.safetyMode();
  const bool emergency = safety == static_cast<int>(SafetyMode::RobotEmergencyStop) ||
                         safety == static_cast<int>(SafetyMode::SystemEmergencyStop);
  if (command == "robotmode") return "Robotmode: " + robotModeName(arm.robotMode());
  if (command == "safetystatus") return "Safetystatus: " + safetyModeName(safety);
  if (command == "safetymode") return "Safetymode: " + safetyModeName(safety);
  if (command == "power on") {
    if (emergency) return "Failed to power on: emergency stop";
    arm.powerOn();
    return "Powering on";
  }
  if (command == "power off") {
    arm.powerOff();
    return "Powering off";
  }
  if (command == "brake release") {
    if (emergency) return "Brake release failed: emergency stop";
    arm.releaseBrakes();
    return "Brake releasing";
  }
  if (command == "close safety popup") {
    arm.closeSafetyPopup();
    return "closing safety popup";
  }
  if (command == "unlock protective stop") {
    if (safety != static_cast<int>(SafetyMode::ProtectiveStop))
      return "Cannot unlock protective stop: the robot is not in a protective stop";
    if (arm.secondsSinceSafetyEvent() < unlockDelaySeconds) {
      return "Cannot unlock protective stop until 5s after occurrence. Always inspect cause of protective stop before "
             "unlocking";
    }
    arm.closeSafetyPopup();
    arm.unlockProtectiveStop();
    return "Protective stop releasing";
  }
  if (command == "is in remote control") return "true";
  if (command == "quit") return "Disconnected";
  return "could not understand: '" + trimmed(line) + "'";
}

}  // namespace hyperservo
