#include "cli_args.h"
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


int runEval(int argc, char** argv) {
  CliArgs args(argc, argv);
  EvalRequest request = readEpisodeFlags(args);
  request.controllerName = args.value("--controller", "pbvs");
  request.recordTrajectories = args.flag("--trajectories");
  const double lambda = args.number("--lambda", 0.4, 1e-6, 100.0);
  const std::string modelPath = args.value("--model", "");
  const std::string out = args.required("--out");
  if (args.has("--failure-frames")) {
    request.failureFramesDir = args.value("--failure-frames", "");
    if (request.observer == "gt") {
      throw InputError("--failure-frames: the frames come from images in the loop; give --observer apriltag|neural");
    }
  }
  const ProgressMode mode = parseProgressMode(args.value("--progress", "bar"));
  const bool profile = args.flag("--profile");
  args.finish();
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
    std::cout << outcome.summary.trials << " episodes of " << request.object.name << ", seed "
              << request.seed << ", " << outcome.summary.wallSeconds << " s; results in " << out
              << "\n";
  }
  if (outcome.cancelled) {
    std::cerr << "stopped after " << outcome.episodes.size() << " of " << request.shardEpisodes().size()
              << " episodes; the files hold those\n";
    return 130;
  }
  return 0;
}

}  // namespace hyperservo::cli
