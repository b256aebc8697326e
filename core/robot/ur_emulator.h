#pragma once
// A UR controller emulator on loopback: RTDE (protocol v2) on one port,
// URScript (speedl/stopl lines) on another and the Dashboard server (power,
// brakes, protective-stop recovery) on a third, backed by SimulatedUr5 stepped in
// real time. One reply per request, as the real controller; data packages
// at the client's requested frequency (up to 500 Hz). Faults by options:
// dropped connections, a protective stop, reply delays, stale data, input
// registers already in use.
//
//   UrEmulator emulator(options);            // listens at once (port 0: any)
//   UrDriver robot({"127.0.0.1", emulator.rtdePort(), emulator.scriptPort()});

#include "robot/simulated_ur5.h"

#include <atomic>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

namespace hyperservo {

class TcpListener;
class TcpSocket;

struct UrEmulatorOptions {
  std::string host = "127.0.0.1";
  int rtdePort = 30004, scriptPort = 30002, dashboardPort = 29999;
  double protectiveStopUnlockDelaySeconds = 5.0;  // the Dashboard's "unlock protective stop" waits this long
  SimulatedUr5Options arm;
  double maxFrequency = 500.0;
  // Faults; a negative time means never. Times count from the emulator's start.
  double dropAfterSeconds = -1;  // close every connection once, then accept again
  double protectiveStopAfterSeconds = -1;
  double replyDelaySeconds = 0.0;               // before each reply and each data package
  double staleAfterSeconds = -1;                // data keeps coming, its content frozen
  std::vector<std::string> inputsInUse;         // input variables held by "another client"
  std::function<void(const std::string&)> log;  // one line per event, when set
};

struct UrEmulatorStats {
  int rtdeConnections = 0, scriptConnections = 0, dashboardConnections = 0;
  int dashboardCommands = 0;
  int requests = 0, replies = 0;
  long dataPackagesSent = 0;
  int scriptCommands = 0;
  double outputRateHz = 0.0;  // data packages per second over the last started stream
};

class UrEmulator {
 public:
  explicit UrEmulator(const UrEmulatorOptions& options);
  ~UrEmulator();
  int rtdePort() const;
  int scriptPort() const;
  int dashboardPort() const;
  SimulatedUr5& arm() { return *arm_; }
  UrEmulatorStats stats() const;
  // Drops every open connection now (as --drop-after does at its time).
  void dropConnections();
  void shutdown();

 private:
  struct Connection;
  class RtdeSession;  // one RTDE client's recipes and output stream
  enum class Service { Rtde, Script, Dashboard };
  void acceptLoop(TcpListener& listener, Service service);
  void serveRtde(std::shared_ptr<Connection> connection);
  void serveScript(std::shared_ptr<Connection> connection);
  void serveDashboard(std::shared_ptr<Connection> connection);
  // Reads lines until the connection or the emulator ends; closes the connection.
  void serveLines(Connection& connection, const std::string& service,
                  const std::function<void(const std::string&)>& onLine);
  void faultLoop();
  void say(const std::string& line);

  UrEmulatorOptions options_;
  std::unique_ptr<SimulatedUr5> arm_;
  std::unique_ptr<RealTimeStepper> stepper_;
  std::unique_ptr<TcpListener> rtdeListener_, scriptListener_, dashboardListener_;
  std::atomic<bool> running_{true};
  mutable std::mutex mutex_;
  std::vector<std::shared_ptr<Connection>> connections_;
  std::set<std::string> inputsHeld_;
  std::map<std::string, double> inputValues_;
  UrEmulatorStats stats_;
  std::vector<std::thread> serviceThreads_;     // accept and fault loops
  std::vector<std::thread> connectionThreads_;  // guarded by mutex_
  std::chrono::steady_clock::time_point start_;
};

}  // namespace hyperservo
