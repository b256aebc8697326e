// `hyperservo emulate-ur` and `hyperservo servo`: the robot side.

#include "cli_args.h"
#include "commands.h"

#include "eval/episode_sampler.h"
#include "eval/evaluation.h"
#include "nn/neural_controller.h"
#include "observe/desired_registration.h"
#include "observe/observer.h"
#include "robot/camera_source.h"
#include "robot/servo_loop.h"
#include "robot/sim_robot.h"
#include "robot/ur_driver.h"
#include "robot/ur_emulator.h"
#include "robot/workcell.h"
#include "util/errors.h"
#include "util/json_io.h"
#include "util/resources.h"

#include <filesystem>
#include <iostream>
#include <thread>

#include <unistd.h>

namespace hyperservo::cli {

namespace {

// {"eMc": [16 numbers]} as written by `hyperservo calibrate hand-eye`.
Pose loadHandEye(const std::string& file) {
  const JsonDocument doc = JsonDocument::load(file);
  const std::vector<double> v = doc.root().numbers("eMc", 16);
  std::array<double, 16> values{};
  std::copy(v.begin(), v.end(), values.begin());
  try {
    return poseFromRowMajor(values);
  } catch (const std::invalid_argument& e) {
    throw InputError(file + ": eMc: " + e.what());
  }
}

// The initial camera pose of a seeded episode, for the simulated arms.
EpisodeSpec episodeFlags(CliArgs& args, const ObjectModel& object, const CameraModel& camera) {
  const auto seed = static_cast<std::uint64_t>(args.integer("--seed", 1, 0, 1LL << 62));
  const int index = static_cast<int>(args.integer("--episode", 0, 0, 100000000));
  return EpisodeSampler(object, camera, ProtocolConfig::simulation(), seed).episode(index);
}

}  // namespace

int runEmulateUr(int argc, char** argv) {
  CliArgs args(argc, argv);
  UrEmulatorOptions options;
  options.host = args.value("--host", "127.0.0.1");
  options.rtdePort = static_cast<int>(args.integer("--rtde-port", 30004, 0, 65535));
  options.scriptPort = static_cast<int>(args.integer("--script-port", 30002, 0, 65535));
  options.dashboardPort = static_cast<int>(args.integer("--dashboard-port", 29999, 0, 65535));
  const ObjectModel object = ObjectModel::loadByNameOrPath(args.value("--object", "apriltag"));
  const CameraModel camera = CameraModel::load(args.value("--intrinsics", resourcePath("cameras/default.json")));
  const EpisodeSpec episode = episodeFlags(args, object, camera);
  options.dropAfterSeconds = args.number("--drop-after", -1, -1, 1e9);
  options.protectiveStopAfterSeconds = args.number("--protective-stop-after", -1, -1, 1e9);
  options.replyDelaySeconds = args.number("--delay-ms", 0, 0, 10000) / 1000.0;
  options.staleAfterSeconds = args.number("--stale-after", -1, -1, 1e9);
  const std::string inUse = args.value("--inputs-in-use", "");
  const double duration = args.number("--duration", 0, 0, 1e9);
  const bool quiet = args.flag("--quiet");
  args.finish();
  for (std::size_t start = 0; start < inUse.size();) {
    const std::size_t comma = std::min(inUse.find(',', start), inUse.size());
    options.inputsInUse.push_back(inUse.substr(start, comma - start));
    start = comma + 1;
  }
  const Workcell cell = Workcell::standard();
  options.arm = SimulatedUr5Options::inWorkcell(cell, object);
  if (!quiet) options.log = [](const std::string& line) { std::cerr << "emulate-ur: " << line << "\n"; };

  UrEmulator emulator(options);
  if (!emulator.arm().moveFlangeTo(cell.flangeFor(episode.oMc0))) {
    throw InputError("--episode: the UR5 cannot reach the episode's initial camera pose");
  }
  std::cout << nlohmann::json{{"event", "listening"}, {"host", options.host}, {"rtde_port", emulator.rtdePort()},
                              {"script_port", emulator.scriptPort()},
                              {"dashboard_port", emulator.dashboardPort()}, {"pid", static_cast<long>(::getpid())}}.dump()
            << std::endl;
  InterruptGuard interrupts;
  const auto start = std::chrono::steady_clock::now();
  while (!InterruptGuard::requested()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (duration > 0 && std::chrono::steady_clock::now() - start > std::chrono::duration<double>(duration)) break;
  }
  const UrEmulatorStats s = emulator.stats();
  emulator.shutdown();
  std::cout << nlohmann::json{{"event", "done"}, {"rtde_connections", s.rtdeConnections},
                              {"script_connections", s.scriptConnections}, {"requests", s.requests},
                              {"replies", s.replies}, {"data_packages", s.dataPackagesSent},
                              {"output_rate_hz", s.outputRateHz}, {"script_commands", s.scriptCommands},
                              {"dashboard_connections", s.dashboardConnections},
                              {"dashboard_commands", s.dashboardCommands}}.dump()
            << std::endl;
  return 0;
}

int runServo(int argc, char** argv) {
  // From the start: a Ctrl-C during set-up must not kill the process mid-connection.
  InterruptGuard interrupts;
  CliArgs args(argc, argv);
  const std::string robotSpec = args.required("--robot");
  const std::string cameraSpec = args.value("--camera", "sim");
  const ObjectModel object = ObjectModel::loadByNameOrPath(args.value("--object", "apriltag"));
  const CameraModel camera = CameraModel::load(args.value("--intrinsics", resourcePath("cameras/default.json")));
  const std::string controllerName = args.value("--controller", "pbvs");
  const std::string modelFile = args.value("--model", "");
  const std::string observerName = args.value("--observer", cameraSpec == "sim" ? "gt" : "apriltag");
  const std::string observerModel = args.value("--observer-model", "");
  const std::string desiredPoseFile = args.value("--desired-pose", "");
  const std::string desiredImageFile = args.value("--desired-image", "");
  const EpisodeSpec episode = episodeFlags(args, object, camera);
  ServoLoopOptions loopOptions;
  loopOptions.maxSteps = static_cast<int>(args.integer("--steps", 600, 1, 1000000));
  loopOptions.rateHz = args.number("--rate", 10.0, 0.1, 500.0);
  const double lambda = args.number("--lambda", 0.4, 1e-6, 100.0);
  const std::string handEyeFile = args.value("--hand-eye", "");
  const std::string sceneKind = args.value("--scene", "lab");
  const int scriptPort = static_cast<int>(args.integer("--script-port", 30002, 1, 65535));
  const std::string out = args.value("--out", "");
  const bool registerToDesired = args.flag("--register-desired");
  args.finish();
  if (!desiredPoseFile.empty() && !desiredImageFile.empty()) throw InputError("--desired-pose, --desired-image: give one");
  if (registerToDesired && desiredImageFile.empty()) {
    throw InputError("--register-desired: registers the frames against the desired image; give --desired-image FILE");
  }
  if (sceneKind != "lab" && sceneKind != "unseen" && sceneKind != "plain") {
    throw InputError("--scene: expected lab, unseen or plain, got \"" + sceneKind + "\"");
  }

  Workcell cell = Workcell::standard();
  if (!handEyeFile.empty()) cell.eMc = loadHandEye(handEyeFile);
  std::unique_ptr<Robot> robot;
  if (robotSpec == "sim") {
    SimRobotOptions o;
    o.arm = SimulatedUr5Options::inWorkcell(cell, object);
    auto sim = std::make_unique<SimRobot>(o);
    if (!sim->arm().moveFlangeTo(cell.flangeFor(episode.oMc0))) {
      throw InputError("--episode: the UR5 cannot reach the episode's initial camera pose");
    }
    robot = std::move(sim);
  } else if (robotSpec.rfind("ur://", 0) == 0) {
    UrDriverOptions o;
    parseUrAddress(robotSpec, o);
    o.scriptPort = scriptPort;
    o.eMc = cell.eMc;
    robot = std::make_unique<UrDriver>(o);
  } else {
    throw InputError("--robot: expected sim or ur://HOST, got \"" + robotSpec + "\"");
  }

  const ControllerContext context{camera, object, lambda};
  std::unique_ptr<Controller> controller = makeAnyController(controllerName, context, modelFile);
  std::unique_ptr<Observer> observer = makeObserver(observerName, object, camera, observerModel);
  if (observerName == "gt" && cameraSpec != "sim") throw InputError("--observer gt: needs --camera sim (the truth is only known in simulation)");

  DesiredImageRegistration registration(camera, object);
  DesiredObservation desired = desiredFromPose(object, camera, episode.oMd);
  if (!desiredPoseFile.empty()) {
    desired = desiredFromPose(object, camera, loadDesiredPoses(desiredPoseFile).front());
  } else if (!desiredImageFile.empty()) {
    const RgbImage image = loadCameraImage(desiredImageFile, camera);
    std::unique_ptr<Observer> desiredObserver = makeObserver(observerName == "gt" ? "apriltag" : observerName, object, camera, observerModel);
    desired = desiredFromImage(object, camera, *desiredObserver, image, desiredImageFile);
    if (registerToDesired) registration.setDesired(image, desired.sStar);
  }

  robot->connect();
  SceneStyle style{sceneKind, streamSeed(1, static_cast<std::uint64_t>(episode.index), 41), {}};
  std::unique_ptr<CameraSource> source = makeCameraSource(cameraSpec, camera, SimulatedCameraSetup{robot.get(), object, cell, style});
  ServoLoop loop(*robot, *source, *observer, *controller, object, camera);
  if (registerToDesired) loop.setDesiredRegistration(&registration);

  std::string lines;
  ServoLoopResult result;
  if (InterruptGuard::requested()) {
    robot->stop();
    result.endReason = "interrupted";
    result.message = "stopped by the user before the first step";
  } else {
    result = loop.run(desired, loopOptions, [&](const StepRecord& r) {
      lines += stepToJson(r, true).dump() + "\n";
      return true;
    }, &InterruptGuard::flag());
  }
  nlohmann::json summary = {{"robot", robot->name()}, {"camera", source->name()}, {"controller", controllerName},
                            {"observer", observerName}, {"object", object.name}, {"converged", result.converged},
                            {"end_reason", result.endReason}, {"message", result.message}, {"steps", result.steps},
                            {"latency_ms_mean", result.latencyMeanMs}, {"latency_ms_max", result.latencyMaxMs},
                            {"period_ms_mean", result.periodMeanMs}, {"wall_s", result.wallSeconds},
                            {"oMd", poseToRowMajor(desired.oMd)}};
  if (cameraSpec == "sim") {
    const PoseError e = poseError(desired.oMd, cell.cameraInObject(robot->state().bMe));
    summary["final_te_cm"] = e.teCm;
    summary["final_re_rad"] = e.reRad;
  }
  robot->disconnect();
  if (!out.empty()) {
    std::filesystem::create_directories(out);
    writeFileAtomically((std::filesystem::path(out) / "trajectory.jsonl").string(), lines);
    writeFileAtomically((std::filesystem::path(out) / "summary.json").string(), summary.dump(2) + "\n");
  }
  std::cout << summary.dump() << std::endl;
  if (result.endReason == "interrupted") return 130;
  if (!result.converged) std::cerr << "hyperservo servo: " << result.endReason << ": " << result.message << "\n";
  return result.converged ? 0 : 1;
}

}  // namespace hyperservo::cli
