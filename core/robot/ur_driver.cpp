#include "robot/ur_driver.h"

#include "robot/rtde_protocol.h"
#include "robot/tcp_socket.h"
#include "robot/ur_script.h"
#include "util/errors.h"
#include "util/warnings.h"

#include <chrono>

namespace hyperservo {

using Clock = std::chrono::steady_clock;

namespace {

// The variables the driver reads, then the caller's extras.
const std::vector<std::string> kStateOutputs = {"timestamp",  "actual_TCP_pose", "actual_q",     "actual_TCP_speed",
                                                "robot_mode", "safety_mode",     "runtime_state"};

}  // namespace

struct UrDriver::Session {
  TcpSocket socket;
  rtde::PacketReader reader;
  std::vector<std::string> outputNames;
  std::vector<rtde::ValueType> outputTypes, inputTypes;
  std::uint8_t outputRecipe = 0, inputRecipe = 0;
  std::string where;

  // Sends a request and waits for its reply, skipping text messages and
  // data packages that may arrive in between.
  rtde::Packet request(std::uint8_t type, const rtde::Writer& payload, double timeout) {
    socket.sendAll(rtde::encodePacket(type, payload.bytes()));
    const auto deadline =
        Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(timeout));
    std::uint8_t buffer[4096];
    while (true) {
      while (auto packet = reader.next()) {
        if (packet->type == type) return *packet;
      }
      const double left = std::chrono::duration<double>(deadline - Clock::now()).count();
      if (left <= 0)
        throw RobotError(where + ": no reply to " + rtde::packetTypeName(type) + " within " + std::to_string(timeout) +
                         " s");
      const std::size_t received = socket.receiveSome(buffer, sizeof buffer, left);
      reader.feed(buffer, received);
    }
  }
};

void parseUrAddress(const std::string& address, UrDriverOptions& options) {
  if (address.rfind("ur://", 0) != 0)
    throw InputError::ofField("robot", " " + address + ": expected ur://HOST or ur://HOST:RTDE_PORT");
  std::string host = address.substr(5);
  if (const std::size_t colon = host.find(':'); colon != std::string::npos) {
    try {
      std::size_t used = 0;
      options.rtdePort = std::stoi(host.substr(colon + 1), &used);
      if (used != host.size() - colon - 1 || options.rtdePort < 1 || options.rtdePort > 65535)
        throw std::invalid_argument(host);
    } catch (const std::exception&) {
      throw InputError::ofField("robot", " " + address + ": expected ur://HOST or ur://HOST:RTDE_PORT");
    }
    host = host.substr(0, colon);
  }
  if (host.empty()) throw InputError::ofField("robot", " " + address + ": no host");
  options.host = host;
}

UrDriver::UrDriver(const UrDriverOptions& options) : Robot(options.limits, options.eMc), options_(options) {}

UrDriver::~UrDriver() { disconnect(); }

std::unique_ptr<UrDriver::Session> UrDriver::handshake() {
  auto session = std::make_unique<Session>();
  session->where = "RTDE " + options_.host + ":" + std::to_string(options_.rtdePort);
  session->socket = TcpSocket::connectTo(options_.host, options_.rtdePort, options_.connectTimeout);
  const double timeout = options_.connectTimeout;
  try {
    {
      rtde::Writer writer;
      rtde::Reader reader(
          session->request(rtde::kRequestProtocolVersion, writer.u16(rtde::kProtocolVersion), timeout).payload,
          session->where + " REQUEST_PROTOCOL_VERSION reply");
      if (reader.u8() != 1)
        throw RobotError(session->where +
                         ": the controller refused RTDE protocol version 2 (needs PolyScope 3.5 or newer)");
    }
    {
      rtde::Writer writer;
      const rtde::Packet reply = session->request(rtde::kGetUrControlVersion, writer, timeout);
      rtde::Reader reader(reply.payload, session->where + " GET_URCONTROL_VERSION reply");
      ControllerVersion version;
      version.major = reader.u32();
      version.minor = reader.u32();
      version.bugfix = reader.u32();
      version.build = reader.u32();
      std::lock_guard<std::mutex> lock(stateMutex_);
      version_ = version;
    }
    session->outputNames = kStateOutputs;
    session->outputNames.insert(session->outputNames.end(), options_.extraOutputs.begin(), options_.extraOutputs.end());
    {
      rtde::Writer writer;
      writer.f64(options_.frequency).text(rtde::joinList(session->outputNames));
      rtde::Reader reader(session->request(rtde::kSetupOutputs, writer, timeout).payload,
                          session->where + " SETUP_OUTPUTS reply");
      session->outputRecipe = reader.u8();
      const std::vector<std::string> types = rtde::splitList(reader.rest());
      if (types.size() != session->outputNames.size()) {
        throw RobotError(session->where + ": output recipe: " + std::to_string(types.size()) + " types for " +
                         std::to_string(session->outputNames.size()) + " variables");
      }
      for (std::size_t i = 0; i < types.size(); ++i) {
        if (types[i] == "NOT_FOUND") {
          throw RobotError(
              session->where + ": output variable \"" + session->outputNames[i] +
              "\" is NOT_FOUND on this controller (check the name against the RTDE guide for its version)");
        }
        const auto parsedType = rtde::parseValueType(types[i]);
        if (!parsedType)
          throw RobotError(session->where + ": output variable \"" + session->outputNames[i] + "\" has unknown type " +
                           types[i]);
        if (i < kStateOutputs.size() && *parsedType != *rtde::outputVariableType(session->outputNames[i])) {
          throw RobotError(session->where + ": output variable \"" + session->outputNames[i] + "\" has type " +
                           types[i] + ", expected " +
                           rtde::valueTypeName(*rtde::outputVariableType(session->outputNames[i])));
        }
        session->outputTypes.push_back(*parsedType);
      }
      if (session->outputRecipe == 0) {
        throw RobotError(session->where + ": the controller refused the output recipe at " +
                         std::to_string(options_.frequency) + " Hz");
      }
    }
    if (!options_.inputs.empty()) {
      rtde::Writer writer;
      writer.text(rtde::joinList(options_.inputs));
      rtde::Reader reader(session->request(rtde::kSetupInputs, writer, timeout).payload,
                          session->where + " SETUP_INPUTS reply");
      session->inputRecipe = reader.u8();
      const std::vector<std::string> types = rtde::splitList(reader.rest());
      for (std::size_t i = 0; i < types.size() && i < options_.inputs.size(); ++i) {
        if (types[i] == "IN_USE") {
          throw RobotError(session->where + ": input \"" + options_.inputs[i] +
                           "\" is IN_USE by another RTDE client or a fieldbus (EtherNet/IP, PROFINET); free it or pick "
                           "another register");
        }
        if (types[i] == "NOT_FOUND")
          throw RobotError(session->where + ": input variable \"" + options_.inputs[i] + "\" is NOT_FOUND");
        session->inputTypes.push_back(*rtde::parseValueType(types[i]));
      }
      if (session->inputRecipe == 0 || session->inputTypes.size() != options_.inputs.size()) {
        throw RobotError(session->where + ": the controller refused the input recipe");
      }
    }
    {
      rtde::Writer writer;
      rtde::Reader reader(session->request(rtde::kStart, writer, timeout).payload, session->where + " START reply");
      if (reader.u8() != 1) throw RobotError(session->where + ": the controller refused to start the data stream");
    }
  } catch (const rtde::ProtocolError& e) {
    throw RobotError(session->where + ": " + e.what());
  }
  return session;
}

void UrDriver::openConnections() {
  std::unique_ptr<Session> session = handshake();
  auto script =
      std::make_unique<TcpSocket>(TcpSocket::connectTo(options_.host, options_.scriptPort, options_.connectTimeout));
  {
    std::lock_guard<std::mutex> lock(scriptMutex_);
    script_ = std::move(script);
  }
  std::lock_guard<std::mutex> lock(sessionMutex_);
  session_ = std::move(session);
}

void UrDriver::connect() {
  disconnect();
  openConnections();
  {
    std::lock_guard<std::mutex> lock(stateMutex_);
    error_.clear();
    lastChange_ = Clock::now();
  }
  running_ = true;
  reader_ = std::thread([this] { readLoop(); });
  // The first state, so that the caller reads real values.
  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                           std::chrono::duration<double>(options_.connectTimeout));
  while (!connected_ && Clock::now() < deadline && running_) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  if (!connected_) {
    const std::string why = connectionError();
    disconnect();
    throw RobotError("RTDE " + options_.host + ": no data package after START" + (why.empty() ? "" : ": " + why));
  }
}

void UrDriver::disconnect() {
  running_ = false;
  {
    std::lock_guard<std::mutex> lock(sessionMutex_);
    if (session_) session_->socket.shutdown();
  }
  if (reader_.joinable()) reader_.join();
  connected_ = false;
  std::lock_guard<std::mutex> lock(sessionMutex_);
  session_.reset();
  std::lock_guard<std::mutex> scriptLock(scriptMutex_);
  script_.reset();
}

void UrDriver::readLoop() {
  std::uint8_t buffer[4096];
  auto lastData = Clock::now();
  while (running_) {
    try {
      Session* active = nullptr;
      {
        std::lock_guard<std::mutex> lock(sessionMutex_);
        active = session_.get();
      }
      if (!active) throw RobotError("no RTDE session");
      const std::size_t received = active->socket.receiveSome(buffer, sizeof buffer, 0.05);
      active->reader.feed(buffer, received);
      while (auto packet = active->reader.next()) {
        if (packet->type == rtde::kDataPackage) {
          const rtde::DataPackage package = rtde::parseDataPackage(*packet, active->outputTypes);
          if (package.recipeId != active->outputRecipe) continue;
          lastData = Clock::now();
          RobotState next;
          auto six = [&](std::size_t index) {
            std::array<double, 6> values;
            std::copy(package.values[index].numbers.begin(), package.values[index].numbers.end(), values.begin());
            return values;
          };
          next.timestamp = package.values[0].scalar();
          next.bMe = urscript::poseFromUrVector(six(1));
          for (int j = 0; j < 6; ++j) {
            next.q(j) = package.values[2].numbers[static_cast<std::size_t>(j)];
            next.tcpSpeed(j) = package.values[3].numbers[static_cast<std::size_t>(j)];
          }
          next.robotMode = static_cast<int>(package.values[4].scalar());
          next.safetyMode = static_cast<int>(package.values[5].scalar());
          next.runtimeState = static_cast<int>(package.values[6].scalar());
          std::lock_guard<std::mutex> lock(stateMutex_);
          if (next.timestamp != state_.timestamp || !connected_) lastChange_ = lastData;
          state_ = next;
          outputValues_.clear();
          for (std::size_t i = kStateOutputs.size(); i < package.values.size(); ++i)
            outputValues_.push_back(package.values[i].scalar());
          connected_ = true;
        } else if (packet->type == rtde::kTextMessage) {
          const rtde::TextMessage message = rtde::parseTextMessage(*packet);
          if (message.level <= 1) {
            std::lock_guard<std::mutex> lock(stateMutex_);
            error_ = "controller: " + message.message;
          } else if (message.level == 2) {
            warn(active->where + ": the controller warns: " + message.message);
          }
        }
      }
      if (std::chrono::duration<double>(Clock::now() - lastData).count() > options_.dataTimeout) {
        throw RobotError("no RTDE data package for " + std::to_string(options_.dataTimeout) + " s");
      }
    } catch (const std::exception& e) {
      if (!running_) break;
      const bool wasConnected = connected_.exchange(false);
      {
        std::lock_guard<std::mutex> lock(stateMutex_);
        error_ = std::string("connection lost: ") + e.what();
      }
      if (wasConnected) commandStop(2.0);  // best effort; speedl's timeout stops the arm anyway
      if (!options_.reconnect) break;
      // Re-initialise RTDE: a new connection, the handshake and recipes again.
      while (running_) {
        std::this_thread::sleep_for(std::chrono::duration<double>(options_.reconnectInterval));
        try {
          openConnections();
          lastData = Clock::now();
          ++reconnections_;
          break;
        } catch (const std::exception&) {
          // Still unreachable: keep trying while running.
        }
      }
    }
  }
}

RobotState UrDriver::state() const {
  std::lock_guard<std::mutex> lock(stateMutex_);
  return state_;
}

double UrDriver::stateAgeSeconds() const {
  std::lock_guard<std::mutex> lock(stateMutex_);
  return std::chrono::duration<double>(Clock::now() - lastChange_).count();
}

std::string UrDriver::connectionError() const {
  std::lock_guard<std::mutex> lock(stateMutex_);
  return error_;
}

UrDriver::ControllerVersion UrDriver::controllerVersion() const {
  std::lock_guard<std::mutex> lock(stateMutex_);
  return version_;
}

std::optional<double> UrDriver::output(const std::string& name) const {
  std::lock_guard<std::mutex> lock(stateMutex_);
  for (std::size_t i = 0; i < options_.extraOutputs.size() && i < outputValues_.size(); ++i)
    if (options_.extraOutputs[i] == name) return outputValues_[i];
  return std::nullopt;
}

void UrDriver::writeInputs(const std::vector<double>& values) {
  std::lock_guard<std::mutex> lock(sessionMutex_);
  if (!session_ || !connected_) throw RobotError(name() + ": not connected");
  if (values.size() != session_->inputTypes.size()) {
    throw RobotError(name() + ": " + std::to_string(values.size()) + " input values for " +
                     std::to_string(session_->inputTypes.size()) + " inputs");
  }
  rtde::DataPackage package;
  package.recipeId = session_->inputRecipe;
  for (std::size_t i = 0; i < values.size(); ++i) {
    rtde::Value value;
    value.type = session_->inputTypes[i];
    value.numbers[0] = values[i];
    package.values.push_back(value);
  }
  session_->socket.sendAll(rtde::encodeDataPackage(package));
}

void UrDriver::sendScript(const std::string& line) {
  std::lock_guard<std::mutex> lock(scriptMutex_);
  if (!script_ || !script_->valid()) {
    script_ = std::make_unique<TcpSocket>(TcpSocket::connectTo(options_.host, options_.scriptPort, 0.2));
  }
  try {
    script_->sendAll(line);
  } catch (const RobotError&) {
    script_.reset();
    throw;
  }
}

void UrDriver::commandFlangeTwist(const Twist& twist, double linearAcceleration, double angularAcceleration,
                                  double duration) {
  sendScript(urscript::speedl(twist, linearAcceleration, angularAcceleration, duration));
}

void UrDriver::commandStop(double deceleration) noexcept {
  try {
    sendScript(urscript::stopl(deceleration));
  } catch (...) {
    // Unreachable controller: the last speedl runs out within the command timeout.
  }
}

}  // namespace hyperservo
