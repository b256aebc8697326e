#include "cli_args.h"
#include "commands.h"
#include "progress.h"

#include "control/controller.h"
#include "eval/evaluation.h"
#include "nn/neural_controller.h"
#include "util/errors.h"
#include "util/resources.h"
#include "util/json_io.h"
#include "util/stage_clock.h"

#include <atomic>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <cstdio>
#include <iostream>
#include <map>

namespace hyperservo::cli {

namespace {

// `--profile`: each stage's wall time (summed over threads; nested stages
// inside their callers': network and decode inside observe_*, pnp inside
// decode and registration) to stderr and to profile.json.
void writeStageProfile(double wallSeconds, const std::string& out) {
  static const std::map<std::string, std::string> meaning = {
      {"render", "rendering the camera image"},
      {"observe_tracked", "observer on a frame with the last keypoints (one pass)"},
      {"observe_views", "observer without a prior: desired image, first frame (all views)"},
      {"network", "network passes (resize, forward)"},
      {"decode", "heatmap decoding (peaks, search, rigid check)"},
      {"pnp", "PnP (rigid checks, PBVS-PnP)"},
      {"registration", "registration against the desired image (Lucas-Kanade, checks)"},
      {"controller", "controller"}};
  nlohmann::json stages = nlohmann::json::object();
  std::fprintf(stderr, "%-16s %10s %9s %10s %7s  %s\n", "stage", "seconds", "calls", "ms/call", "share", "what");
  for (const auto& [stage, total] : StageClock::totals()) {
    const double share = wallSeconds > 0 ? total.seconds / wallSeconds : 0.0;
    const auto it = meaning.find(stage);
    std::fprintf(stderr, "%-16s %10.2f %9ld %10.3f %6.1f%%  %s\n", stage.c_str(), total.seconds, total.calls,
                 total.calls ? 1e3 * total.seconds / total.calls : 0.0, 100.0 * share,
                 it == meaning.end() ? "" : it->second.c_str());
    stages[stage] = {{"seconds", total.seconds}, {"calls", total.calls}, {"share_of_wall", share}};
  }
  const nlohmann::json j = {{"wall_seconds", wallSeconds}, {"stages", stages}};
  writeFileAtomically((std::filesystem::path(out) / "profile.json").string(), j.dump(2) + "\n");
}

}  // namespace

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
  // Each job's renderer draws on its own thread: llvmpipe's rasterizer team
  // per renderer (one thread per core each) would only fight the other jobs.
  if (request.jobs > 1) setenv("LP_NUM_THREADS", "0", /*overwrite=*/0);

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
