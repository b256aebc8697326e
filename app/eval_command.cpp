#include "commands.h"
#include "progress.h"

#include "control/controller.h"
#include "eval/evaluation.h"
#include "nn/neural_controller.h"
#include "util/errors.h"
#include "util/resources.h"
#include "util/stage_clock.h"

#include <atomic>
#include <csignal>
#include <filesystem>
#include <iostream>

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
};

int runEval(const EvalOptions& o, const CLI::App& command) {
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
  command->add_option("--controller", o->controller,
                      "pbvs, pbvs-centroid, ibvs-current, ibvs-desired, ibvs-mean, pbvs-pnp, "
                      "or a neural controller (hpn, fcn, densenet, ae) with --model");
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
