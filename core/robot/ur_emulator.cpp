#include "robot/ur_emulator.h"

#include "robot/rtde_protocol.h"
#include "robot/tcp_socket.h"
#include "robot/ur_dashboard.h"
#include "robot/ur_script.h"

#include <algorithm>
#include <chrono>

namespace hyperservo {

using Clock = std::chrono::steady_clock;

struct UrEmulator::Connection {
  TcpSocket socket;
  std::atomic<bool> open{true};
};

UrEmulator::UrEmulator(const UrEmulatorOptions& options) : options_(options) {
  arm_ = std::make_unique<SimulatedUr5>(options_.arm);
  rtdeListener_ = std::make_unique<TcpListener>(options_.host, options_.rtdePort);
  scriptListener_ = std::make_unique<TcpListener>(options_.host, options_.scriptPort);
  dashboardListener_ = std::make_unique<TcpListener>(options_.host, options_.dashboardPort);
  for (const std::string& name : options_.inputsInUse) inputsHeld_.insert(name);
  start_ = Clock::now();
  stepper_ = std::make_unique<RealTimeStepper>(*arm_);
  serviceThreads_.emplace_back([this] { acceptLoop(*rtdeListener_, Service::Rtde); });
  serviceThreads_.emplace_back([this] { acceptLoop(*scriptListener_, Service::Script); });
  serviceThreads_.emplace_back([this] { acceptLoop(*dashboardListener_, Service::Dashboard); });
  serviceThreads_.emplace_back([this] { faultLoop(); });
}

UrEmulator::~UrEmulator() { shutdown(); }

int UrEmulator::rtdePort() const { return rtdeListener_->port(); }
int UrEmulator::scriptPort() const { return scriptListener_->port(); }
int UrEmulator::dashboardPort() const { return dashboardListener_->port(); }

UrEmulatorStats UrEmulator::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

void UrEmulator::say(const std::string& line) {
  if (options_.log) options_.log(line);
}

void UrEmulator::shutdown() {
  if (!running_.exchange(false)) return;
  for (std::thread& t : serviceThreads_)
    if (t.joinable()) t.join();
  dropConnections();
  std::vector<std::thread> connections;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    connections.swap(connectionThreads_);
  }
  for (std::thread& t : connections)
    if (t.joinable()) t.join();
  stepper_.reset();
}

void UrEmulator::dropConnections() {
  std::lock_guard<std::mutex> lock(mutex_);
  for (auto& c : connections_) {
    c->open = false;
    c->socket.shutdown();
  }
}

void UrEmulator::faultLoop() {
  bool dropped = false, stopped = false;
  while (running_) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    const double elapsed = std::chrono::duration<double>(Clock::now() - start_).count();
    if (!dropped && options_.dropAfterSeconds >= 0 && elapsed >= options_.dropAfterSeconds) {
      dropped = true;
      say("fault: dropping every connection");
      dropConnections();
    }
    if (!stopped && options_.protectiveStopAfterSeconds >= 0 && elapsed >= options_.protectiveStopAfterSeconds) {
      stopped = true;
      say("fault: protective stop");
      arm_->protectiveStop("injected by the emulator");
    }
  }
}

void UrEmulator::acceptLoop(TcpListener& listener, Service service) {
  static const char* const kNames[] = {"RTDE", "URScript", "Dashboard"};
  while (running_) {
    TcpSocket socket = listener.accept(0.05);
    if (!socket.valid()) continue;
    auto connection = std::make_shared<Connection>();
    connection->socket = std::move(socket);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      connections_.push_back(connection);
      ++(service == Service::Rtde     ? stats_.rtdeConnections
         : service == Service::Script ? stats_.scriptConnections
                                      : stats_.dashboardConnections);
      // Forget connections that have ended.
      connections_.erase(
          std::remove_if(connections_.begin(), connections_.end(), [](const auto& entry) { return !entry->open; }),
          connections_.end());
    }
    say(std::string(kNames[static_cast<int>(service)]) + " client connected: " + connection->socket.peer());
    std::lock_guard<std::mutex> lock(mutex_);
    connectionThreads_.emplace_back([this, connection, service] {
      if (service == Service::Rtde)
        serveRtde(connection);
      else if (service == Service::Script)
        serveScript(connection);
      else
        serveDashboard(connection);
    });
  }
  listener.close();
}

namespace {

rtde::Value stateValue(const std::string& name, const RobotState& state, const std::map<std::string, double>& inputs) {
  rtde::Value value;
  value.type = *rtde::outputVariableType(name);
  auto six = [&](const std::array<double, 6>& values) {
    std::copy(values.begin(), values.end(), value.numbers.begin());
  };
  auto joints = [&](const Joints6& jointValues) {
    for (int i = 0; i < 6; ++i) value.numbers[static_cast<std::size_t>(i)] = jointValues(i);
  };
  if (name == "timestamp")
    value.numbers[0] = state.timestamp;
  else if (name == "actual_q" || name == "target_q")
    joints(state.q);
  else if (name == "actual_qd")
    value.numbers.fill(0.0);
  else if (name == "actual_TCP_pose" || name == "target_TCP_pose")
    six(urscript::urVectorFromPose(state.bMe));
  else if (name == "actual_TCP_speed")
    joints(state.tcpSpeed);
  else if (name == "robot_mode")
    value.numbers[0] = state.robotMode;
  else if (name == "safety_mode")
    value.numbers[0] = state.safetyMode;
  else if (name == "runtime_state")
    value.numbers[0] = state.runtimeState;
  else if (name == "speed_scaling")
    value.numbers[0] = 1.0;
  else if (inputs.count(name))
    value.numbers[0] = inputs.at(name);  // input registers read back
  return value;                          // other registers and status bits: 0
}

}  // namespace

class UrEmulator::RtdeSession {
 public:
  RtdeSession(UrEmulator& emulator, Connection& connection) : emulator_(emulator), c_(connection) {}
  ~RtdeSession() {
    std::lock_guard<std::mutex> lock(emulator_.mutex_);
    for (const std::string& n : inputsTaken_) emulator_.inputsHeld_.erase(n);
  }

  // Serves requests and streams outputs until the emulator stops or the client goes.
  void serve() {
    std::uint8_t buffer[4096];
    while (emulator_.running_ && c_.open) {
      double wait = 0.05;
      if (started_) wait = std::max(0.0, std::chrono::duration<double>(nextSend_ - Clock::now()).count());
      const std::size_t received = c_.socket.receiveSome(buffer, sizeof buffer, wait);
      if (received > 0) {
        reader_.feed(buffer, received);
        while (auto packet = reader_.next()) handle(*packet);
      }
      if (started_ && Clock::now() >= nextSend_) sendOutputs();
    }
  }

 private:
  void delay() const {
    if (emulator_.options_.replyDelaySeconds > 0)
      std::this_thread::sleep_for(std::chrono::duration<double>(emulator_.options_.replyDelaySeconds));
  }
  void reply(std::uint8_t type, const rtde::Writer& writer) {
    delay();
    c_.socket.sendAll(rtde::encodePacket(type, writer.bytes()));
    std::lock_guard<std::mutex> lock(emulator_.mutex_);
    ++emulator_.stats_.replies;
  }
  void complain(const std::string& message) { c_.socket.sendAll(rtde::encodeTextMessage({message, "RTDE", 1})); }

  void handle(const rtde::Packet& packet) {
    if (packet.type != rtde::kDataPackage && packet.type != rtde::kTextMessage) {
      std::lock_guard<std::mutex> lock(emulator_.mutex_);
      ++emulator_.stats_.requests;
    }
    rtde::Reader reader(packet.payload, "RTDE " + rtde::packetTypeName(packet.type));
    rtde::Writer writer;
    switch (packet.type) {
      case rtde::kRequestProtocolVersion: {
        const std::uint16_t asked = reader.u16();
        const bool accepted = asked == 1 || asked == 2;
        if (accepted) version_ = asked;
        reply(packet.type, writer.u8(accepted ? 1 : 0));
        break;
      }
      case rtde::kGetUrControlVersion:
        reply(packet.type, writer.u32(5).u32(11).u32(0).u32(0));
        break;
      case rtde::kSetupOutputs:
        setupOutputs(reader, writer);
        break;
      case rtde::kSetupInputs:
        setupInputs(reader, writer);
        break;
      case rtde::kStart: {
        const bool ok = !outputNames_.empty();
        if (ok && !started_) {
          started_ = true;
          startedAt_ = nextSend_ = Clock::now();
          sentSinceStart_ = 0;
        }
        reply(packet.type, writer.u8(ok ? 1 : 0));
        break;
      }
      case rtde::kPause:
        started_ = false;
        reply(packet.type, writer.u8(1));
        break;
      case rtde::kDataPackage:
        takeInputs(reader);
        break;
      case rtde::kTextMessage:
        emulator_.say("client message: " + rtde::parseTextMessage(packet).message);
        break;
      default:
        complain("unknown RTDE package " + rtde::packetTypeName(packet.type));
    }
  }

  void setupOutputs(rtde::Reader& reader, rtde::Writer& writer) {
    if (version_ >= 2) frequency_ = reader.f64();
    const std::vector<std::string> names = rtde::splitList(reader.rest());
    std::vector<std::string> types;
    bool ok = !names.empty() && !started_;
    for (const std::string& n : names) {
      const auto variableType = rtde::outputVariableType(n);
      types.push_back(variableType ? rtde::valueTypeName(*variableType) : "NOT_FOUND");
      ok = ok && variableType.has_value();
    }
    ok = ok && frequency_ > 0 && frequency_ <= emulator_.options_.maxFrequency;
    if (ok) {
      outputNames_ = names;
      outputRecipeId_ = nextRecipeId_++;
    }
    reply(rtde::kSetupOutputs, writer.u8(ok ? outputRecipeId_ : 0).text(rtde::joinList(types)));
  }

  // An input register belongs to one client at a time.
  void setupInputs(rtde::Reader& reader, rtde::Writer& writer) {
    const std::vector<std::string> names = rtde::splitList(reader.rest());
    std::vector<std::string> types;
    bool ok = !names.empty() && !started_;
    std::uint8_t id = 0;
    {
      std::lock_guard<std::mutex> lock(emulator_.mutex_);
      const std::set<std::string>& held = emulator_.inputsHeld_;
      for (const std::string& n : names) {
        const auto variableType = rtde::inputVariableType(n);
        if (!variableType)
          types.push_back("NOT_FOUND");
        else if (held.count(n))
          types.push_back("IN_USE");
        else
          types.push_back(rtde::valueTypeName(*variableType));
        ok = ok && variableType && !held.count(n);
      }
      if (ok) {
        id = nextRecipeId_++;
        inputRecipes_[id] = names;
        for (const std::string& n : names) {
          emulator_.inputsHeld_.insert(n);
          inputsTaken_.push_back(n);
        }
      }
    }
    reply(rtde::kSetupInputs, writer.u8(id).text(rtde::joinList(types)));
  }

  void takeInputs(rtde::Reader& reader) {
    if (reader.remaining() < 1) throw rtde::ProtocolError("RTDE DATA_PACKAGE: empty");
    const std::uint8_t id = reader.u8();
    const auto recipe = inputRecipes_.find(id);
    if (recipe == inputRecipes_.end()) {
      complain("unknown input recipe id " + std::to_string(id));
      return;
    }
    std::map<std::string, double> values;
    for (const std::string& n : recipe->second)
      values[n] = rtde::readValue(reader, *rtde::inputVariableType(n)).scalar();
    reader.expectEnd();
    std::lock_guard<std::mutex> lock(emulator_.mutex_);
    for (const auto& [n, v] : values) emulator_.inputValues_[n] = v;
  }

  // One output package at the recipe's frequency (frozen once the state goes stale, as a fault).
  void sendOutputs() {
    const double sinceStart = std::chrono::duration<double>(Clock::now() - emulator_.start_).count();
    RobotState state = emulator_.arm_->state();
    const double staleAfter = emulator_.options_.staleAfterSeconds;
    if (staleAfter >= 0 && sinceStart >= staleAfter) {
      if (!frozen_) frozen_ = state;
      state = *frozen_;
    }
    rtde::DataPackage package;
    package.recipeId = outputRecipeId_;
    {
      std::lock_guard<std::mutex> lock(emulator_.mutex_);
      for (const std::string& name : outputNames_)
        package.values.push_back(stateValue(name, state, emulator_.inputValues_));
    }
    delay();
    c_.socket.sendAll(rtde::encodeDataPackage(package));
    ++sentSinceStart_;
    nextSend_ += std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / frequency_));
    if (Clock::now() - nextSend_ > std::chrono::milliseconds(100)) nextSend_ = Clock::now();  // fell behind: skip
    std::lock_guard<std::mutex> lock(emulator_.mutex_);
    ++emulator_.stats_.dataPackagesSent;
    const double elapsed = std::chrono::duration<double>(Clock::now() - startedAt_).count();
    if (elapsed > 0.5) emulator_.stats_.outputRateHz = sentSinceStart_ / elapsed;
  }

  UrEmulator& emulator_;
  Connection& c_;
  rtde::PacketReader reader_;
  std::uint16_t version_ = 0;
  std::vector<std::string> outputNames_;
  std::uint8_t outputRecipeId_ = 0;
  double frequency_ = 125.0;
  std::map<std::uint8_t, std::vector<std::string>> inputRecipes_;
  std::vector<std::string> inputsTaken_;
  std::uint8_t nextRecipeId_ = 1;
  bool started_ = false;
  long sentSinceStart_ = 0;
  Clock::time_point startedAt_{}, nextSend_{};
  std::optional<RobotState> frozen_;
};

void UrEmulator::serveRtde(std::shared_ptr<Connection> connection) {
  {
    RtdeSession session(*this, *connection);
    try {
      session.serve();
    } catch (const std::exception& e) {
      say(std::string("RTDE connection ended: ") + e.what());
    }
    connection->open = false;
    connection->socket.close();
  }  // the session gives its input registers back
}

void UrEmulator::serveLines(Connection& connection, const std::string& service,
                            const std::function<void(const std::string&)>& onLine) {
  std::string pending;
  std::uint8_t buffer[4096];
  try {
    while (running_ && connection.open) {
      const std::size_t received = connection.socket.receiveSome(buffer, sizeof buffer, 0.05);
      pending.append(reinterpret_cast<const char*>(buffer), received);
      for (std::size_t end; connection.open && (end = pending.find('\n')) != std::string::npos;) {
        const std::string line = pending.substr(0, end);
        pending.erase(0, end + 1);
        onLine(line);
      }
      if (pending.size() > 65536) pending.clear();  // no line that long is a command
    }
  } catch (const std::exception& e) {
    say(service + " connection ended: " + e.what());
  }
  connection.open = false;
  connection.socket.close();
}

void UrEmulator::serveScript(std::shared_ptr<Connection> connection) {
  serveLines(*connection, "URScript", [this](const std::string& line) {
    try {
      const std::optional<urscript::Command> command = urscript::parseLine(line);
      if (!command) return;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        ++stats_.scriptCommands;
      }
      if (command->kind == urscript::Command::Kind::Speedl) {
        arm_->speedl(command->twist, command->acceleration, command->angularAcceleration, command->duration);
      } else {
        arm_->stopl(command->acceleration);
      }
    } catch (const std::invalid_argument& e) {
      say(std::string("URScript error: ") + e.what());
      arm_->stopl(2.0);  // the controller aborts a faulty program: the arm stops
    }
  });
}

void UrEmulator::serveDashboard(std::shared_ptr<Connection> connection) {
  try {
    connection->socket.sendAll(std::string(kDashboardGreeting) + "\n");
  } catch (const std::exception& e) {
    say(std::string("Dashboard connection ended: ") + e.what());
    connection->open = false;
    return;
  }
  serveLines(*connection, "Dashboard", [this, connection](const std::string& line) {
    const std::string reply = answerDashboardCommand(*arm_, line, options_.protectiveStopUnlockDelaySeconds);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ++stats_.dashboardCommands;
    }
    say("dashboard: '" + line + "' -> '" + reply + "'");
    connection->socket.sendAll(reply + "\n");  // a failed send ends the connection in serveLines
    if (reply == "Disconnected") connection->open = false;
  });
}

}  // namespace hyperservo
