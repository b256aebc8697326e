#include "commands.h"
#include "progress.h"

#include "control/controller.h"
#include "eval/evaluation.h"
#include "eval/procedural_evaluation.h"
#include "nn/neural_controller.h"
#include "util/errors.h"
#include "util/json_io.h"
#include "util/resources.h"
#include "util/stage_clock.h"

#include <atomic>
#include <csignal>
#include <filesystem>
#include <iostream>
#include <sstream>

namespace hyperservo::cli {

namespace {

struct EvalOptions {
  EpisodeFlags episodes;
  std::string controller = "pbvs";
  bool trajectories = false;
  double lambda = 0.4;
  std::string model;
  std::string out;
  std::string failureFrames;
  std::string progress = "bar";
  bool profile = false;
  // --object procedural: a family of objects nobody defined.
  int objects = 200;
  std::uint64_t firstObjectSeed = 1003000;
};

constexpr const char* kProceduralObjects = "procedural";

// `eval --object procedural`: --trials episodes on each of --objects procedural
// objects, each servoed by the controller made for it (ohpn reads the object).
int runProceduralEval(const EvalOptions& o, const CLI::App& command) {
  for (const char* flag :
       {"--episodes", "--desired-poses", "--observer-model", "--observer-rules", "--scene", "--backgrounds", "--shard",
        "--register-desired", "--failure-frames", "--trajectories", "--profile"}) {
    if (given(command, flag))
      throw InputError(std::string(flag) + ": not with --object procedural, which runs --trials episodes per object");
  }
  if (o.episodes.observer != "gt")
    throw InputError("--observer: procedural objects have no appearance to render; only gt with --object procedural");
  ProceduralEvalRequest request;
  request.firstObjectSeed = o.firstObjectSeed;
  request.objects = o.objects;
  request.episodesPerObject = o.episodes.trials;
  request.camera = CameraModel::load(o.episodes.camera);
  request.protocol = ProtocolConfig::loadByNameOrPath(o.episodes.protocol);
  request.controllerName = o.controller;
  request.seed = o.episodes.seed;
  request.noisePx = o.episodes.noisePx;
  request.jobs = o.episodes.jobs;
  auto controllerFor = [&](const ObjectModel& object) {
    return makeAnyController(o.controller, {request.camera, object, o.lambda, request.protocol.velocityLimit}, o.model);
  };
  controllerFor(proceduralObject(request.firstObjectSeed));  // a bad controller or model fails before any episode

  const ProgressMode mode = parseProgressMode(o.progress);
  ProgressReporter reporter(mode, o.controller);
  ProceduralEvalOutcome outcome;
  {
    InterruptGuard interrupts;
    outcome = evaluateProceduralObjects(request, controllerFor, [&](const EvalProgress& p) {
      reporter.update(p.done, p.total, p.frames);
      return !InterruptGuard::requested();
    });
  }
  reporter.finish();
  writeProceduralEvalOutputs(outcome, request, o.out);
  std::ostringstream table;
  table << "# " << request.objects << " procedural objects from seed " << request.firstObjectSeed << ", "
        << request.episodesPerObject << " episodes each (episode seed " << request.seed << ")\n\n"
        << "| Objects | Episodes | SR (%) | TS (0.1 s) | RE (rad) | TE (cm) |\n| --- | --- | --- | --- | --- | --- |\n";
  for (const EvalSummary* summary : {&outcome.all, &outcome.onTable, &outcome.raised}) {
    const bool any = summary->successes > 0;
    table << "| " << summary->object << " | " << summary->trials << " | "
          << printfText("%.1f", 100.0 * summary->successRate) << " | "
          << (any ? printfText("%.1f ± %.1f", summary->tsMean, summary->tsStd) : "—") << " | "
          << (any ? printfText("%.4f ± %.4f", summary->reMeanRad, summary->reStdRad) : "—") << " | "
          << (any ? printfText("%.3f ± %.3f", summary->teMeanCm, summary->teStdCm) : "—") << " |\n";
  }
  writeFileAtomically((std::filesystem::path(o.out) / "table.md").string(), table.str());
  if (reporter.jsonLines()) {
    nlohmann::json done = outcome.all.toJson();
    done["event"] = outcome.cancelled ? "stopped" : "done";
    done["out"] = o.out;
    reporter.event(done);
  } else {
    std::cout << table.str() << outcome.all.wallSeconds << " s; results in " << o.out << "\n";
  }
  return outcome.cancelled ? 130 : 0;
}

int runEval(const EvalOptions& o, const CLI::App& command) {
  if (o.episodes.object == kProceduralObjects) return runProceduralEval(o, command);
  if (given(command, "--objects") || given(command, "--object-seed"))
    throw InputError("--objects: only with --object procedural");
  EvalRequest request = toEvalRequest(o.episodes, command);
  request.controllerName = o.controller;
  request.recordTrajectories = o.trajectories;
  const double lambda = o.lambda;
  const std::string& modelPath = o.model;
  const std::string& out = o.out;
  if (given(command, "--failure-frames")) {
    request.failureFramesDir = o.failureFrames;
    if (request.observer == "gt") {
      throw InputError("--failure-frames: the frames come from images in the loop; give --observer apriltag|neural");
    }
  }
  const ProgressMode mode = parseProgressMode(o.progress);
  const bool profile = o.profile;
  StageClock::enable(profile);
  drawOnEachJobsThread(request);

  const ControllerContext context{request.camera, request.object, lambda, request.protocol.velocityLimit};
  // Fail on an unknown controller or a bad model before any episode runs.
  makeAnyController(request.controllerName, context, modelPath);
  checkControllerReadsObserver(modelPath, request.observer, request.observerModel);

  ProgressReporter reporter(mode, request.controllerName);
  EvalOutcome outcome;
  {
    InterruptGuard interrupts;
    outcome = evaluate(
        request, [&] { return makeAnyController(request.controllerName, context, modelPath); },
        [&](const EvalProgress& p) {
          reporter.update(p.done, p.total, p.frames);
          return !InterruptGuard::requested();
        });
  }
  reporter.finish();

  writeEvalOutputs(outcome, request, out);
  if (profile) writeStageProfile(outcome.summary.wallSeconds, out);
  if (reporter.jsonLines()) {
    nlohmann::json done = outcome.summary.toJson();
    done["event"] = outcome.cancelled ? "stopped" : "done";
    done["out"] = out;
    reporter.event(done);
  } else {
    std::cout << EvalSummary::tableHeader() << "\n" << outcome.summary.tableRow() << "\n";
    std::cout << outcome.summary.trials << " episodes of " << request.object.name << ", seed " << request.seed << ", "
              << outcome.summary.wallSeconds << " s; results in " << out << "\n";
  }
  if (outcome.cancelled) {
    std::cerr << "stopped after " << outcome.episodes.size() << " of " << request.shardEpisodes().size()
              << " episodes; the files hold those\n";
    return 130;
  }
  return 0;
}

}  // namespace

void declareEval(CommandLine& cli) {
  auto o = std::make_shared<EvalOptions>();
  CLI::App* command =
      cli.root().add_subcommand("eval", "servo a simulated camera on seeded episodes and report SR, TS, RE and TE");
  declareEpisodeFlags(command, o->episodes);
  command->get_option("--object")
      ->description(
          "apriltag, charging_port, toy_horse, water_cup, an object JSON file, or procedural: --trials episodes on "
          "each "
          "of --objects procedural objects");
  command->add_option("--objects", o->objects, "with --object procedural: how many objects")
      ->check(CLI::Range(1, 1000000));
  command
      ->add_option("--object-seed", o->firstObjectSeed,
                   "with --object procedural: object i is proceduralObject(this + i); test objects: 1003000")
      ->check(CLI::Range(std::uint64_t{0}, std::uint64_t{1} << 62));
  command->add_option("--controller", o->controller,
                      "pbvs, pbvs-centroid, ibvs-current, ibvs-desired, ibvs-mean, pbvs-pnp, "
                      "or a neural controller (hpn, fcn, densenet, ae, ohpn) with --model");
  command->add_option("--model", o->model, "the neural controller's model file");
  command->add_option("--lambda", o->lambda, "the classical controllers' gain")->check(CLI::Range(1e-6, 100.0));
  command->add_option("--out", o->out, "the run folder: summary.json, episodes.jsonl, table.md")->required();
  command->add_flag("--trajectories", o->trajectories, "also write OUT/trajectories/NNNN.jsonl, one line per step");
  command->add_option("--failure-frames", o->failureFrames,
                      "a folder for each failed episode's desired, first and last frames (image observers)");
  addProgressOption(command, o->progress);
  command->add_flag("--profile", o->profile, "where the time went, per stage, to stderr and OUT/profile.json");
  cli.onRun(command, [o, command] { return runEval(*o, *command); });
}

}  // namespace hyperservo::cli
