// `hyperservo emulate-ur` and `hyperservo servo`: the robot side.

#include "commands.h"

#include "eval/evaluation.h"
#include "nn/neural_controller.h"
#include "observe/desired_registration.h"
#include "observe/observer.h"
#include "robot/camera_source.h"
#include "robot/robot_factory.h"
#include "robot/servo_loop.h"
#include "robot/sim_robot.h"
#include "robot/ur_driver.h"
#include "robot/ur_emulator.h"
#include "robot/workcell.h"
#include "scene/episode_sampler.h"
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

// Where the simulated arms start: the initial camera pose of a seeded episode.
struct StartFlags {
  std::uint64_t seed = 1;
  int episode = 0;
};

void declareStartFlags(CLI::App* command, StartFlags& f) {
  addSeedOption(command, f.seed, "with --episode: the simulated arm starts at this episode's initial camera pose");
  command->add_option("--episode", f.episode, "the episode of --seed")->check(CLI::Range(0, 100000000));
}

EpisodeSpec startEpisode(const StartFlags& f, const ObjectModel& object, const CameraModel& camera) {
  return EpisodeSampler(object, camera, ProtocolConfig::simulation(), f.seed).episode(f.episode);
}

struct EmulatorFlags {
  EmulatorFlags() : intrinsics(resourcePath("cameras/default.json")) {}
  UrEmulatorOptions options;
  std::string object = "apriltag";
  std::string intrinsics;
  StartFlags start;
  double delayMs = 0;
  std::string inputsInUse;
  double duration = 0;
  bool quiet = false;
};

int runEmulateUr(EmulatorFlags& f) {
  UrEmulatorOptions& options = f.options;
  const ObjectModel object = ObjectModel::loadByNameOrPath(f.object);
  const CameraModel camera = CameraModel::load(f.intrinsics);
  const EpisodeSpec episode = startEpisode(f.start, object, camera);
  options.replyDelaySeconds = f.delayMs / 1000.0;
  const std::string& inUse = f.inputsInUse;
  const double duration = f.duration;
  const bool quiet = f.quiet;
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
  std::cout << nlohmann::json{{"event", "listening"},
                              {"host", options.host},
                              {"rtde_port", emulator.rtdePort()},
                              {"script_port", emulator.scriptPort()},
                              {"dashboard_port", emulator.dashboardPort()},
                              {"pid", static_cast<long>(::getpid())}}
                   .dump()
            << std::endl;
  InterruptGuard interrupts;
  const auto start = std::chrono::steady_clock::now();
  while (!InterruptGuard::requested()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (duration > 0 && std::chrono::steady_clock::now() - start > std::chrono::duration<double>(duration)) break;
  }
  const UrEmulatorStats s = emulator.stats();
  emulator.shutdown();
  std::cout << nlohmann::json{{"event", "done"},
                              {"rtde_connections", s.rtdeConnections},
                              {"script_connections", s.scriptConnections},
                              {"requests", s.requests},
                              {"replies", s.replies},
                              {"data_packages", s.dataPackagesSent},
                              {"output_rate_hz", s.outputRateHz},
                              {"script_commands", s.scriptCommands},
                              {"dashboard_connections", s.dashboardConnections},
                              {"dashboard_commands", s.dashboardCommands}}
                   .dump()
            << std::endl;
  return 0;
}

struct ServoFlags {
  ServoFlags() : intrinsics(resourcePath("cameras/default.json")) {}
  std::string robot;
  std::string camera = "sim";
  std::string object = "apriltag";
  std::string intrinsics;
  std::string controller = "pbvs";
  std::string model;
  std::string observer;
  std::string observerModel;
  std::string desiredPose;
  std::string desiredImage;
  StartFlags start;
  ServoLoopOptions loop;
  double lambda = 0.4;
  std::string handEye;
  SceneKind scene = SceneKind::Lab;
  int scriptPort = 30002;
  std::string out;
  bool registerDesired = false;
};

int runServo(const ServoFlags& f) {
  // From the start: a Ctrl-C during set-up must not kill the process mid-connection.
  InterruptGuard interrupts;
  const std::string& robotSpec = f.robot;
  const std::string& cameraSpec = f.camera;
  const ObjectModel object = ObjectModel::loadByNameOrPath(f.object);
  const CameraModel camera = CameraModel::load(f.intrinsics);
  const std::string& controllerName = f.controller;
  const std::string& modelFile = f.model;
  const std::string observerName = !f.observer.empty() ? f.observer : cameraSpec == "sim" ? "gt" : "apriltag";
  const std::string& observerModel = f.observerModel;
  const std::string& desiredPoseFile = f.desiredPose;
  const std::string& desiredImageFile = f.desiredImage;
  const EpisodeSpec episode = startEpisode(f.start, object, camera);
  const ServoLoopOptions& loopOptions = f.loop;
  const double lambda = f.lambda;
  const std::string& handEyeFile = f.handEye;
  const SceneKind sceneKind = f.scene;
  const int scriptPort = f.scriptPort;
  const std::string& out = f.out;
  const bool registerToDesired = f.registerDesired;
  if (!desiredPoseFile.empty() && !desiredImageFile.empty())
    throw InputError("--desired-pose, --desired-image: give one");
  if (registerToDesired && desiredImageFile.empty()) {
    throw InputError("--register-desired: registers the frames against the desired image; give --desired-image FILE");
  }

  Workcell cell = Workcell::standard();
  if (!handEyeFile.empty()) cell.eMc = loadHandEye(handEyeFile);
  RobotRequest request;
  request.spec = robotSpec;
  request.cell = cell;
  request.object = object;
  request.scriptPort = scriptPort;
  const RobotConnection connection = makeRobot(request);
  if (connection.simulated && !connection.simulated->arm().moveFlangeTo(cell.flangeFor(episode.oMc0))) {
    throw InputError("--episode: the UR5 cannot reach the episode's initial camera pose");
  }
  const std::shared_ptr<Robot> robot = connection.robot;

  const ControllerContext context{camera, object, lambda};
  std::unique_ptr<Controller> controller = makeAnyController(controllerName, context, modelFile);
  std::unique_ptr<Observer> observer = makeObserver(observerName, object, camera, observerModel);
  if (observerName == "gt" && cameraSpec != "sim")
    throw InputError("--observer gt: needs --camera sim (the truth is only known in simulation)");

  DesiredImageRegistration registration(camera, object);
  DesiredObservation desired = desiredFromPose(object, camera, episode.oMd);
  if (!desiredPoseFile.empty()) {
    desired = desiredFromPose(object, camera, loadDesiredPoses(desiredPoseFile).front());
  } else if (!desiredImageFile.empty()) {
    const RgbImage image = loadCameraImage(desiredImageFile, camera);
    std::unique_ptr<Observer> desiredObserver =
        makeObserver(observerName == "gt" ? "apriltag" : observerName, object, camera, observerModel);
    desired = desiredFromImage(object, camera, *desiredObserver, image, desiredImageFile);
    if (registerToDesired) registration.setDesired(image, desired.sStar);
  }

  robot->connect();
  SceneStyle style{sceneKind, streamSeed(1, static_cast<std::uint64_t>(episode.index), 41), {}};
  std::unique_ptr<CameraSource> source =
      makeCameraSource(cameraSpec, camera, SimulatedCameraSetup{robot.get(), object, cell, style});
  ServoLoop loop(*robot, *source, *observer, *controller, object, camera);
  if (registerToDesired) loop.setDesiredRegistration(&registration);

  std::string lines;
  ServoLoopResult result;
  if (InterruptGuard::requested()) {
    robot->stop();
    result.endReason = "interrupted";
    result.message = "stopped by the user before the first step";
  } else {
    result = loop.run(
        desired, loopOptions,
        [&](const StepRecord& r) {
          lines += stepToJson(r, true).dump() + "\n";
          return true;
        },
        &InterruptGuard::flag());
  }
  nlohmann::json summary = {{"robot", robot->name()},
                            {"camera", source->name()},
                            {"controller", controllerName},
                            {"observer", observerName},
                            {"object", object.name},
                            {"converged", result.converged},
                            {"end_reason", result.endReason},
                            {"message", result.message},
                            {"steps", result.steps},
                            {"latency_ms_mean", result.latencyMeanMs},
                            {"latency_ms_max", result.latencyMaxMs},
                            {"period_ms_mean", result.periodMeanMs},
                            {"wall_s", result.wallSeconds},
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

}  // namespace

void declareRobotCommands(CommandLine& cli) {
  auto s = std::make_shared<ServoFlags>();
  CLI::App* servo = cli.root().add_subcommand(
      "servo",
      "the live loop: image -> observer -> controller -> robot; exit 0 converged, 1 not, 130 Ctrl-C (robot stopped)");
  servo
      ->add_option("--robot", s->robot,
                   "sim (a simulated UR5) or ur://HOST[:RTDE_PORT] (a UR controller, or emulate-ur)")
      ->required();
  servo->add_option("--script-port", s->scriptPort, "the UR controller's URScript port")->check(CLI::Range(1, 65535));
  servo->add_option("--camera", s->camera, "sim (rendered), v4l2:N, file:VIDEO or folder:IMAGES");
  servo->add_option("--intrinsics", s->intrinsics, "the camera JSON");
  servo->add_option("--hand-eye", s->handEye, "eMc from `calibrate hand-eye`");
  servo->add_option("--object", s->object, "apriltag, charging_port, toy_horse, water_cup, or an object JSON file");
  servo->add_option("--controller", s->controller,
                    "pbvs, ibvs-mean, pbvs-pnp, ... or hpn, fcn, densenet, ae with --model");
  servo->add_option("--model", s->model, "the neural controller's model file");
  servo->add_option("--lambda", s->lambda, "the classical controllers' gain")->check(CLI::Range(1e-6, 100.0));
  servo->add_option("--observer", s->observer,
                    "gt, apriltag or neural (default: gt with --camera sim, apriltag otherwise)");
  servo->add_option("--observer-model", s->observerModel, "the neural observer's model file");
  servo->add_option("--desired-pose", s->desiredPose, "the desired pose oMd (JSON lines; the first is used)");
  servo->add_option("--desired-image", s->desiredImage, "an image taken at the desired pose: its keypoints are s*");
  servo->add_flag("--register-desired", s->registerDesired,
                  "near the goal, register each frame against --desired-image");
  declareStartFlags(servo, s->start);
  servo->add_option("--steps", s->loop.maxSteps, "the most steps before giving up")->check(CLI::Range(1, 1000000));
  servo->add_option("--rate", s->loop.rateHz, "control rate, Hz")->check(CLI::Range(0.1, 500.0));
  addSceneOption(servo, s->scene, "with --camera sim: the scene style");
  servo->add_option("--out", s->out, "a folder for trajectory.jsonl and summary.json");
  cli.onRun(servo, [s] { return runServo(*s); });

  auto e = std::make_shared<EmulatorFlags>();
  CLI::App* emulate = cli.root().add_subcommand(
      "emulate-ur",
      "a UR controller on loopback (RTDE, URScript, Dashboard) backed by the simulated UR5, with faults on demand");
  emulate->add_option("--host", e->options.host, "the address to listen on");
  emulate->add_option("--rtde-port", e->options.rtdePort, "0 picks a free port")->check(CLI::Range(0, 65535));
  emulate->add_option("--script-port", e->options.scriptPort, "0 picks a free port")->check(CLI::Range(0, 65535));
  emulate->add_option("--dashboard-port", e->options.dashboardPort, "0 picks a free port")->check(CLI::Range(0, 65535));
  emulate->add_option("--object", e->object, "the object on the table");
  emulate->add_option("--intrinsics", e->intrinsics, "the camera JSON");
  declareStartFlags(emulate, e->start);
  emulate
      ->add_option("--drop-after", e->options.dropAfterSeconds,
                   "fault: close every connection once, after S seconds (-1: never)")
      ->check(CLI::Range(-1.0, 1e9));
  emulate
      ->add_option("--protective-stop-after", e->options.protectiveStopAfterSeconds,
                   "fault: a protective stop after S seconds (-1: never)")
      ->check(CLI::Range(-1.0, 1e9));
  emulate->add_option("--delay-ms", e->delayMs, "fault: delay every reply by D ms")->check(CLI::Range(0.0, 10000.0));
  emulate
      ->add_option("--stale-after", e->options.staleAfterSeconds,
                   "fault: after S seconds the data keeps coming, its content frozen (-1: never)")
      ->check(CLI::Range(-1.0, 1e9));
  emulate->add_option("--inputs-in-use", e->inputsInUse,
                      "fault: RTDE input variables held by another client, comma-separated");
  emulate->add_option("--duration", e->duration, "stop after S seconds (0: run until Ctrl-C)")
      ->check(CLI::Range(0.0, 1e9));
  emulate->add_flag("--quiet", e->quiet, "no log on stderr");
  cli.onRun(emulate, [e] { return runEmulateUr(*e); });
}

}  // namespace hyperservo::cli
