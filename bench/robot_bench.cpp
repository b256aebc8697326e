// The robot figures of the README: the emulator's RTDE output rate, the time
// from command silence to a stopped arm, and the servo loop's latency (image
// in -> command out) at 10 Hz through the emulator.
//   build/bench/robot_bench [STEPS]   -> one JSON object on stdout
#include "control/controller.h"
#include "observe/observer.h"
#include "robot/camera_source.h"
#include "robot/servo_loop.h"
#include "robot/ur_driver.h"
#include "robot/ur_emulator.h"
#include "robot/workcell.h"
#include "scene/episode_sampler.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <iostream>
#include <thread>

using namespace hyperservo;
using Clock = std::chrono::steady_clock;

namespace {

UrDriverOptions driverFor(const UrEmulator& emulator, double frequency) {
  UrDriverOptions o;
  o.rtdePort = emulator.rtdePort();
  o.scriptPort = emulator.scriptPort();
  o.frequency = frequency;
  o.eMc = Workcell::standard().eMc;
  return o;
}

nlohmann::json outputRate(double frequency) {
  UrEmulatorOptions e;
  e.rtdePort = e.scriptPort = e.dashboardPort = 0;
  UrEmulator emulator(e);
  UrDriver robot(driverFor(emulator, frequency));
  robot.connect();
  int changes = 0;
  double last = robot.state().timestamp;
  const auto start = Clock::now();
  while (Clock::now() - start < std::chrono::seconds(3)) {
    const double t = robot.state().timestamp;
    if (t != last) ++changes;
    last = t;
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  return {{"requested_hz", frequency},
          {"emulator_sent_hz", emulator.stats().outputRateHz},
          {"driver_saw_hz", changes / 3.0}};
}

nlohmann::json silenceToStop(int trials) {
  UrEmulatorOptions e;
  e.rtdePort = e.scriptPort = e.dashboardPort = 0;
  UrEmulator emulator(e);
  UrDriver robot(driverFor(emulator, 125));
  robot.connect();
  std::vector<double> decelerating, stopped;
  for (int trial = 0; trial < trials; ++trial) {
    Twist v = Twist::Zero();
    v(trial % 2 ? 0 : 1) = trial % 4 < 2 ? 0.1 : -0.1;
    for (int i = 0; i < 10; ++i) {
      robot.sendFlangeTwist(v);
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    robot.sendFlangeTwist(v);
    const auto silence = Clock::now();
    double peak = 0;
    bool slowing = false;
    while (true) {
      const double speed = emulator.arm().state().tcpSpeed.head<3>().norm();
      const double t = std::chrono::duration<double>(Clock::now() - silence).count();
      if (!slowing && peak > 0 && speed < peak - 1e-4) {
        slowing = true;
        decelerating.push_back(t);
      }
      peak = std::max(peak, speed);
      if (speed < 1e-6) {
        stopped.push_back(t);
        break;
      }
      std::this_thread::sleep_for(std::chrono::microseconds(500));
    }
  }
  auto mean = [](const std::vector<double>& x) {
    double s = 0;
    for (double y : x) s += y;
    return x.empty() ? 0.0 : s / x.size();
  };
  return {{"trials", trials},
          {"speed_m_s", 0.1},
          {"deceleration_starts_s_mean", mean(decelerating)},
          {"standstill_s_mean", mean(stopped)},
          {"standstill_s_max", *std::max_element(stopped.begin(), stopped.end())}};
}

nlohmann::json loopLatency(int steps) {
  const ObjectModel object = ObjectModel::loadByNameOrPath("apriltag");
  const CameraModel camera = CameraModel::defaultCamera();
  const Workcell cell = Workcell::standard();
  const EpisodeSpec episode = EpisodeSampler(object, camera, ProtocolConfig::simulation(), 1).episode(3);
  UrEmulatorOptions e;
  e.rtdePort = e.scriptPort = e.dashboardPort = 0;
  e.arm = SimulatedUr5Options::inWorkcell(cell, object);
  UrEmulator emulator(e);
  emulator.arm().moveFlangeTo(cell.flangeFor(episode.oMc0));
  UrDriver robot(driverFor(emulator, 125));
  robot.connect();
  auto source =
      makeCameraSource("sim", camera, SimulatedCameraSetup{&robot, object, cell, SceneStyle{SceneKind::Lab, 1, {}}});
  auto observer = makeObserver("apriltag", object, camera);
  auto controller = makeController("pbvs", {camera, object, 0.4});
  ServoLoop loop(robot, *source, *observer, *controller, object, camera);
  ServoLoopOptions options;
  options.maxSteps = steps;
  const ServoLoopResult r = loop.run(desiredFromPose(object, camera, episode.oMd), options);
  return {{"steps", r.steps},
          {"rate_hz", options.rateHz},
          {"observer", "apriltag"},
          {"controller", "pbvs"},
          {"latency_ms_mean", r.latencyMeanMs},
          {"latency_ms_max", r.latencyMaxMs},
          {"period_ms_mean", r.periodMeanMs},
          {"end_reason", r.endReason}};
}

}  // namespace

int main(int argc, char** argv) {
  const int steps = argc > 1 ? std::max(1, std::atoi(argv[1])) : 100;
  nlohmann::json out;
  out["rtde_output_rate"] = {outputRate(125), outputRate(500)};
  out["silence_to_stop"] = silenceToStop(8);
  out["servo_loop_latency"] = loopLatency(steps);
  std::cout << out.dump(2) << std::endl;
  return 0;
}
