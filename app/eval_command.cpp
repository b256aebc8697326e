#include "cli_args.h"
#include "commands.h"
#include "progress.h"

#include "control/controller.h"
#include "eval/evaluation.h"
#include "nn/neural_controller.h"
#include "util/errors.h"
#include "util/resources.h"

#include <atomic>
#include <csignal>
#include <filesystem>
#include <iostream>

namespace hyperservo::cli {

namespace {
std::atomic<bool> stopRequested{false};
void onInterrupt(int) { stopRequested = true; }
}  // namespace

int runEval(int argc, char** argv) {
  CliArgs args(argc, argv);
  EvalRequest request;
  request.object = ObjectModel::loadByNameOrPath(args.value("--object", "apriltag"));
  request.camera = CameraModel::load(args.value("--camera", resourcePath("cameras/default.json")));
  request.protocol = ProtocolConfig::loadByNameOrPath(args.value("--protocol", "sim"));
  request.controllerName = args.value("--controller", "pbvs");
  request.trials = static_cast<int>(args.integer("--trials", 500, 1, 1000000));
  request.seed = static_cast<std::uint64_t>(args.integer("--seed", 1, 0, 1LL << 62));
  request.noisePx = args.number("--noise-px", 0.0, 0.0, 1000.0);
  request.recordTrajectories = args.flag("--trajectories");
  const double lambda = args.number("--lambda", 0.4, 1e-6, 100.0);
  const std::string modelPath = args.value("--model", "");
  if (args.has("--desired-poses")) request.heldDesiredPoses = loadDesiredPoses(args.value("--desired-poses", ""));
  const std::string out = args.required("--out");
  const ProgressMode mode = parseProgressMode(args.value("--progress", "bar"));
  args.finish();

  const ControllerContext context{request.camera, request.object, lambda};
  // Fail on an unknown controller or a bad model before any episode runs.
  makeAnyController(request.controllerName, context, modelPath);

  ProgressReporter reporter(mode, request.controllerName);
  std::signal(SIGINT, onInterrupt);
  std::signal(SIGTERM, onInterrupt);
  const EvalOutcome outcome = evaluate(
      request, [&] { return makeAnyController(request.controllerName, context, modelPath); },
      [&](int done, int total) {
        reporter.update(done, total);
        return !stopRequested.load();
      });
  reporter.finish();
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);

  writeEvalOutputs(outcome, request, out);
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
    std::cerr << "stopped after " << outcome.episodes.size() << " of " << request.trials
              << " episodes; the files hold those\n";
    return 130;
  }
  return 0;
}

}  // namespace hyperservo::cli
