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
    const double t = std::chrono::duration<double>(Clock::now() - start_).count();
    if (!dropped && options_.dropAfterSeconds >= 0 && t >= options_.dropAfterSeconds) {
      dropped = true;
      say("fault: dropping every connection");
      dropConnections();
    }
    if (!stopped && options_.protectiveStopAfterSeconds >= 0 && t >= options_.protectiveStopAfterSeconds) {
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
      ++(service == Service::Rtde ? stats_.rtdeConnections
         : service == Service::Script ? stats_.scriptConnections : stats_.dashboardConnections);
      // Forget connections that have ended.
      connections_.erase(std::remove_if(connections_.begin(), connections_.end(), [](const auto& c) { return !c->open; }),
                         connections_.end());
    }
    say(std::string(kNames[static_cast<int>(service)]) + " client connected: " + connection->socket.peer());
    std::lock_guard<std::mutex> lock(mutex_);
    connectionThreads_.emplace_back([this, connection, service] {
      if (service == Service::Rtde) serveRtde(connection);
      else if (service == Service::Script) serveScript(connection);
      else serveDashboard(connection);
    });
  }
  listener.close();
}

namespace {

rtde::Value stateValue(const std::string& name, const RobotState& s, const std::map<std::string, double>& inputs) {
  rtde::Value v;
  v.type = *rtde::outputVariableType(name);
  auto six = [&](const std::array<double, 6>& a) { std::copy(a.begin(), a.end(), v.numbers.begin()); };
  auto joints = [&](const Joints6& q) {
    for (int i = 0; i < 6; ++i) v.numbers[static_cast<std::size_t>(i)] = q(i);
  };
  if (name == "timestamp") v.numbers[0] = s.timestamp;
  else if (name == "actual_q" || name == "target_q") joints(s.q);
  else if (name == "actual_qd") v.numbers.fill(0.0);
  else if (name == "actual_TCP_pose" || name == "target_TCP_pose") six(urscript::urVectorFromPose(s.bMe));
  else if (name == "actual_TCP_speed") joints(s.tcpSpeed);
  else if (name == "robot_mode") v.numbers[0] = s.robotMode;
  else if (name == "safety_mode") v.numbers[0] = s.safetyMode;
  else if (name == "runtime_state") v.numbers[0] = s.runtimeState;
  else if (name == "speed_scaling") v.numbers[0] = 1.0;
  else if (inputs.count(name)) v.numbers[0] = inputs.at(name);  // input registers read back
  return v;  // other registers and status bits: 0
}

}  // namespace

void UrEmulator::serveRtde(std::shared_ptr<Connection> c) {
  rtde::PacketReader reader;
  std::uint16_t version = 0;
  std::vector<std::string> outputNames;
  std::uint8_t outputRecipeId = 0;
  double frequency = 125.0;
  std::map<std::uint8_t, std::vector<std::string>> inputRecipes;
  std::vector<std::string> inputsTaken;
  std::uint8_t nextRecipeId = 1;
  bool started = false;
  long sentSinceStart = 0;
  Clock::time_point startedAt{}, nextSend{};
  std::optional<RobotState> frozen;
  auto delay = [&] {
    if (options_.replyDelaySeconds > 0) std::this_thread::sleep_for(std::chrono::duration<double>(options_.replyDelaySeconds));
  };
  auto reply = [&](std::uint8_t type, const rtde::Writer& w) {
    delay();
    c->socket.sendAll(rtde::encodePacket(type, w.bytes()));
    std::lock_guard<std::mutex> lock(mutex_);
    ++stats_.replies;
  };
  auto handle = [&](const rtde::Packet& p) {
    if (p.type != rtde::kDataPackage && p.type != rtde::kTextMessage) {
      std::lock_guard<std::mutex> lock(mutex_);
      ++stats_.requests;
    }
    rtde::Reader r(p.payload, "RTDE " + rtde::packetTypeName(p.type));
    rtde::Writer w;
    switch (p.type) {
      case rtde::kRequestProtocolVersion: {
        const std::uint16_t asked = r.u16();
        const bool accepted = asked == 1 || asked == 2;
        if (accepted) version = asked;
        reply(p.type, w.u8(accepted ? 1 : 0));
        break;
      }
      case rtde::kGetUrControlVersion:
        reply(p.type, w.u32(5).u32(11).u32(0).u32(0));
        break;
      case rtde::kSetupOutputs: {
        if (version >= 2) frequency = r.f64();
        const std::vector<std::string> names = rtde::splitList(r.rest());
        std::vector<std::string> types;
        bool ok = !names.empty() && !started;
        for (const std::string& n : names) {
          const auto t = rtde::outputVariableType(n);
          types.push_back(t ? rtde::valueTypeName(*t) : "NOT_FOUND");
          ok = ok && t.has_value();
        }
        ok = ok && frequency > 0 && frequency <= options_.maxFrequency;
        if (ok) {
          outputNames = names;
          outputRecipeId = nextRecipeId++;
        }
        reply(p.type, w.u8(ok ? outputRecipeId : 0).text(rtde::joinList(types)));
        break;
      }
      case rtde::kSetupInputs: {
        const std::vector<std::string> names = rtde::splitList(r.rest());
        std::vector<std::string> types;
        bool ok = !names.empty() && !started;
        std::uint8_t id = 0;
        {
          std::lock_guard<std::mutex> lock(mutex_);
          for (const std::string& n : names) {
            const auto t = rtde::inputVariableType(n);
            if (!t) types.push_back("NOT_FOUND");
            else if (inputsHeld_.count(n)) types.push_back("IN_USE");
            else types.push_back(rtde::valueTypeName(*t));
            ok = ok && t && !inputsHeld_.count(n);
          }
          if (ok) {
            id = nextRecipeId++;
            inputRecipes[id] = names;
            for (const std::string& n : names) {
              inputsHeld_.insert(n);
              inputsTaken.push_back(n);
            }
          }
        }
        reply(p.type, w.u8(id).text(rtde::joinList(types)));
        break;
      }
      case rtde::kStart: {
        const bool ok = !outputNames.empty();
        if (ok && !started) {
          started = true;
          startedAt = nextSend = Clock::now();
          sentSinceStart = 0;
        }
        reply(p.type, w.u8(ok ? 1 : 0));
        break;
      }
      case rtde::kPause:
        started = false;
        reply(p.type, w.u8(1));
        break;
      case rtde::kDataPackage: {
        if (r.remaining() < 1) throw rtde::ProtocolError("RTDE DATA_PACKAGE: empty");
        const std::uint8_t id = r.u8();
        const auto recipe = inputRecipes.find(id);
        if (recipe == inputRecipes.end()) {
          c->socket.sendAll(rtde::encodeTextMessage({"unknown input recipe id " + std::to_string(id), "RTDE", 1}));
          break;
        }
        std::map<std::string, double> values;
        for (const std::string& n : recipe->second) values[n] = rtde::readValue(r, *rtde::inputVariableType(n)).scalar();
        r.expectEnd();
        std::lock_guard<std::mutex> lock(mutex_);
        for (const auto& [n, v] : values) inputValues_[n] = v;
        break;
      }
      case rtde::kTextMessage:
        say("client message: " + rtde::parseTextMessage(p).message);
        break;
      default:
        c->socket.sendAll(rtde::encodeTextMessage({"unknown RTDE package " + rtde::packetTypeName(p.type), "RTDE", 1}));
    }
  };

  std::uint8_t buffer[4096];
  try {
    while (running_ && c->open) {
      double wait = 0.05;
      if (started) wait = std::max(0.0, std::chrono::duration<double>(nextSend - Clock::now()).count());
      const std::size_t n = c->socket.receiveSome(buffer, sizeof buffer, wait);
      if (n > 0) {
        reader.feed(buffer, n);
        while (auto p = reader.next()) handle(*p);
      }
      if (started && Clock::now() >= nextSend) {
        const double t = std::chrono::duration<double>(Clock::now() - start_).count();
        RobotState s = arm_->state();
        if (options_.staleAfterSeconds >= 0 && t >= options_.staleAfterSeconds) {
          if (!frozen) frozen = s;
          s = *frozen;
        }
        rtde::DataPackage d;
        d.recipeId = outputRecipeId;
        {
          std::lock_guard<std::mutex> lock(mutex_);
          for (const std::string& name : outputNames) d.values.push_back(stateValue(name, s, inputValues_));
        }
        delay();
        c->socket.sendAll(rtde::encodeDataPackage(d));
        ++sentSinceStart;
        nextSend += std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / frequency));
        if (Clock::now() - nextSend > std::chrono::milliseconds(100)) nextSend = Clock::now();  // fell behind: skip
        std::lock_guard<std::mutex> lock(mutex_);
        ++stats_.dataPackagesSent;
        const double elapsed = std::chrono::duration<double>(Clock::now() - startedAt).count();
        if (elapsed > 0.5) stats_.outputRateHz = sentSinceStart / elapsed;
      }
    }
  } catch (const std::exception& e) {
    say(std::string("RTDE connection ended: ") + e.what());
  }
  c->open = false;
  c->socket.close();
  std::lock_guard<std::mutex> lock(mutex_);
  for (const std::string& n : inputsTaken) inputsHeld_.erase(n);
}

void UrEmulator::serveLines(Connection& c, const std::string& service, const std::function<void(const std::string&)>& onLine) {
  std::string pending;
  std::uint8_t buffer[4096];
  try {
    while (running_ && c.open) {
      const std::size_t n = c.socket.receiveSome(buffer, sizeof buffer, 0.05);
      pending.append(reinterpret_cast<const char*>(buffer), n);
      for (std::size_t end; c.open && (end = pending.find('\n')) != std::string::npos;) {
        const std::string line = pending.substr(0, end);
        pending.erase(0, end + 1);
        onLine(line);
      }
      if (pending.size() > 65536) pending.clear();  // no line that long is a command
    }
  } catch (const std::exception& e) {
    say(service + " connection ended: " + e.what());
  }
  c.open = false;
  c.socket.close();
}

void UrEmulator::serveScript(std::shared_ptr<Connection> c) {
  serveLines(*c, "URScript", [this](const std::string& line) {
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

void UrEmulator::serveDashboard(std::shared_ptr<Connection> c) {
  try {
    c->socket.sendAll(std::string(kDashboardGreeting) + "\n");
  } catch (const std::exception& e) {
    say(std::string("Dashboard connection ended: ") + e.what());
    c->open = false;
    return;
  }
  serveLines(*c, "Dashboard", [this, c](const std::string& line) {
    const std::string reply = answerDashboardCommand(*arm_, line, options_.protectiveStopUnlockDelaySeconds);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ++stats_.dashboardCommands;
    }
    say("dashboard: '" + line + "' -> '" + reply + "'");
    c->socket.sendAll(reply + "\n");  // a failed send ends the connection in serveLines
    if (reply == "Disconnected") c->open = false;
  });
}

}  // namespace hyperservo
