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
      while (auto p = reader.next()) {
        if (p->type == type) return *p;
      }
      const double left = std::chrono::duration<double>(deadline - Clock::now()).count();
      if (left <= 0)
        throw RobotError(where + ": no reply to " + rtde::packetTypeName(type) + " within " + std::to_string(timeout) +
                         " s");
      const std::size_t n = socket.receiveSome(buffer, sizeof buffer, left);
      reader.feed(buffer, n);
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
  auto s = std::make_unique<Session>();
  s->where = "RTDE " + options_.host + ":" + std::to_string(options_.rtdePort);
  s->socket = TcpSocket::connectTo(options_.host, options_.rtdePort, options_.connectTimeout);
  const double timeout = options_.connectTimeout;
  try {
    {
      rtde::Writer w;
      rtde::Reader r(s->request(rtde::kRequestProtocolVersion, w.u16(rtde::kProtocolVersion), timeout).payload,
                     s->where + " REQUEST_PROTOCOL_VERSION reply");
      if (r.u8() != 1)
        throw RobotError(s->where + ": the controller refused RTDE protocol version 2 (needs PolyScope 3.5 or newer)");
    }
    {
      rtde::Writer w;
      const rtde::Packet reply = s->request(rtde::kGetUrControlVersion, w, timeout);
      rtde::Reader r(reply.payload, s->where + " GET_URCONTROL_VERSION reply");
      ControllerVersion v;
      v.major = r.u32();
      v.minor = r.u32();
      v.bugfix = r.u32();
      v.build = r.u32();
      std::lock_guard<std::mutex> lock(stateMutex_);
      version_ = v;
    }
    s->outputNames = kStateOutputs;
    s->outputNames.insert(s->outputNames.end(), options_.extraOutputs.begin(), options_.extraOutputs.end());
    {
      rtde::Writer w;
      w.f64(options_.frequency).text(rtde::joinList(s->outputNames));
      rtde::Reader r(s->request(rtde::kSetupOutputs, w, timeout).payload, s->where + " SETUP_OUTPUTS reply");
      s->outputRecipe = r.u8();
      const std::vector<std::string> types = rtde::splitList(r.rest());
      if (types.size() != s->outputNames.size()) {
        throw RobotError(s->where + ": output recipe: " + std::to_string(types.size()) + " types for " +
                         std::to_string(s->outputNames.size()) + " variables");
      }
      for (std::size_t i = 0; i < types.size(); ++i) {
        if (types[i] == "NOT_FOUND") {
          throw RobotError(
              s->where + ": output variable \"" + s->outputNames[i] +
              "\" is NOT_FOUND on this controller (check the name against the RTDE guide for its version)");
        }
        const auto t = rtde::parseValueType(types[i]);
        if (!t)
          throw RobotError(s->where + ": output variable \"" + s->outputNames[i] + "\" has unknown type " + types[i]);
        if (i < kStateOutputs.size() && *t != *rtde::outputVariableType(s->outputNames[i])) {
          throw RobotError(s->where + ": output variable \"" + s->outputNames[i] + "\" has type " + types[i] +
                           ", expected " + rtde::valueTypeName(*rtde::outputVariableType(s->outputNames[i])));
        }
        s->outputTypes.push_back(*t);
      }
      if (s->outputRecipe == 0) {
        throw RobotError(s->where + ": the controller refused the output recipe at " +
                         std::to_string(options_.frequency) + " Hz");
      }
    }
    if (!options_.inputs.empty()) {
      rtde::Writer w;
      w.text(rtde::joinList(options_.inputs));
      rtde::Reader r(s->request(rtde::kSetupInputs, w, timeout).payload, s->where + " SETUP_INPUTS reply");
      s->inputRecipe = r.u8();
      const std::vector<std::string> types = rtde::splitList(r.rest());
      for (std::size_t i = 0; i < types.size() && i < options_.inputs.size(); ++i) {
        if (types[i] == "IN_USE") {
          throw RobotError(s->where + ": input \"" + options_.inputs[i] +
                           "\" is IN_USE by another RTDE client or a fieldbus (EtherNet/IP, PROFINET); free it or pick "
                           "another register");
        }
        if (types[i] == "NOT_FOUND")
          throw RobotError(s->where + ": input variable \"" + options_.inputs[i] + "\" is NOT_FOUND");
        s->inputTypes.push_back(*rtde::parseValueType(types[i]));
      }
      if (s->inputRecipe == 0 || s->inputTypes.size() != options_.inputs.size()) {
        throw RobotError(s->where + ": the controller refused the input recipe");
      }
    }
    {
      rtde::Writer w;
      rtde::Reader r(s->request(rtde::kStart, w, timeout).payload, s->where + " START reply");
      if (r.u8() != 1) throw RobotError(s->where + ": the controller refused to start the data stream");
    }
  } catch (const rtde::ProtocolError& e) {
    throw RobotError(s->where + ": " + e.what());
  }
  return s;
}

void UrDriver::openConnections() {
  std::unique_ptr<Session> s = handshake();
  auto script =
      std::make_unique<TcpSocket>(TcpSocket::connectTo(options_.host, options_.scriptPort, options_.connectTimeout));
  {
    std::lock_guard<std::mutex> lock(scriptMutex_);
    script_ = std::move(script);
  }
  std::lock_guard<std::mutex> lock(sessionMutex_);
  session_ = std::move(s);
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
      Session* s = nullptr;
      {
        std::lock_guard<std::mutex> lock(sessionMutex_);
        s = session_.get();
      }
      if (!s) throw RobotError("no RTDE session");
      const std::size_t n = s->socket.receiveSome(buffer, sizeof buffer, 0.05);
      s->reader.feed(buffer, n);
      while (auto p = s->reader.next()) {
        if (p->type == rtde::kDataPackage) {
          const rtde::DataPackage d = rtde::parseDataPackage(*p, s->outputTypes);
          if (d.recipeId != s->outputRecipe) continue;
          lastData = Clock::now();
          RobotState next;
          auto six = [&](std::size_t i) {
            std::array<double, 6> a;
            std::copy(d.values[i].numbers.begin(), d.values[i].numbers.end(), a.begin());
            return a;
          };
          next.timestamp = d.values[0].scalar();
          next.bMe = urscript::poseFromUrVector(six(1));
          for (int j = 0; j < 6; ++j) {
            next.q(j) = d.values[2].numbers[static_cast<std::size_t>(j)];
            next.tcpSpeed(j) = d.values[3].numbers[static_cast<std::size_t>(j)];
          }
          next.robotMode = static_cast<int>(d.values[4].scalar());
          next.safetyMode = static_cast<int>(d.values[5].scalar());
          next.runtimeState = static_cast<int>(d.values[6].scalar());
          std::lock_guard<std::mutex> lock(stateMutex_);
          if (next.timestamp != state_.timestamp || !connected_) lastChange_ = lastData;
          state_ = next;
          outputValues_.clear();
          for (std::size_t i = kStateOutputs.size(); i < d.values.size(); ++i)
            outputValues_.push_back(d.values[i].scalar());
          connected_ = true;
        } else if (p->type == rtde::kTextMessage) {
          const rtde::TextMessage m = rtde::parseTextMessage(*p);
          if (m.level <= 1) {
            std::lock_guard<std::mutex> lock(stateMutex_);
            error_ = "controller: " + m.message;
          } else if (m.level == 2) {
            warn(s->where + ": the controller warns: " + m.message);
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
  rtde::DataPackage d;
  d.recipeId = session_->inputRecipe;
  for (std::size_t i = 0; i < values.size(); ++i) {
    rtde::Value v;
    v.type = session_->inputTypes[i];
    v.numbers[0] = values[i];
    d.values.push_back(v);
  }
  session_->socket.sendAll(rtde::encodeDataPackage(d));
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

void UrDriver::commandFlangeTwist(const Twist& v, double linearAcceleration, double angularAcceleration,
                                  double duration) {
  sendScript(urscript::speedl(v, linearAcceleration, angularAcceleration, duration));
}

void UrDriver::commandStop(double deceleration) noexcept {
  try {
    sendScript(urscript::stopl(deceleration));
  } catch (...) {
    // Unreachable controller: the last speedl runs out within the command timeout.
  }
}

}  // namespace hyperservo
