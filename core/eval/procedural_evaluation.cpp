#include "eval/procedural_evaluation.h"

#include "nn/tensor_threads.h"
#include "util/errors.h"
#include "util/json_io.h"
#include "util/stage_clock.h"
#include "util/worker_pool.h"

#include <atomic>
#include <cmath>
#include <filesystem>
#include <mutex>
#include <optional>
#include <thread>

namespace hyperservo {

namespace {

// The EvalRequest that summarize() reads: the family's name, controller, seed and protocol.
EvalRequest summaryRequest(const ProceduralEvalRequest& request, const std::string& family, int episodes) {
  EvalRequest shim;
  shim.object.name = family;
  shim.camera = request.camera;
  shim.protocol = request.protocol;
  shim.controllerName = request.controllerName;
  shim.trials = episodes;
  shim.seed = request.seed;
  shim.noisePx = request.noisePx;
  return shim;
}

EvalSummary summarizeWhere(const ProceduralEvalOutcome& outcome, const ProceduralEvalRequest& request,
                           const std::string& family, const std::function<bool(const ProceduralEpisode&)>& keep) {
  std::vector<EpisodeResult> results;
  for (const ProceduralEpisode& episode : outcome.episodes)
    if (keep(episode)) results.push_back(episode.result);
  return summarize(results, summaryRequest(request, family, static_cast<int>(results.size())));
}

}  // namespace

bool liesFlatOnTable(const ObjectModel& object) {
  for (const Keypoint& keypoint : object.keypoints)
    if (std::abs(keypoint.position.z()) > 1e-9) return false;
  return true;
}

ProceduralEvalOutcome evaluateProceduralObjects(const ProceduralEvalRequest& request,
                                                const ObjectControllerFactory& makeController,
                                                const ProgressCallback& progress) {
  const Stopwatch wall;
  if (request.objects < 1) throw InputError("objects: expected 1 or more, got " + std::to_string(request.objects));
  if (request.episodesPerObject < 1)
    throw InputError("episodes per object: expected 1 or more, got " + std::to_string(request.episodesPerObject));
  if (request.jobs < 1) throw InputError("jobs: expected 1 or more, got " + std::to_string(request.jobs));
  const int jobs = std::min(request.jobs, request.objects);
  const int total = request.objects * request.episodesPerObject;
  std::vector<std::vector<ProceduralEpisode>> perObject(static_cast<std::size_t>(request.objects));
  std::mutex mutex;
  std::atomic<int> next{0};
  std::atomic<bool> stop{false};
  int done = 0;
  long frames = 0;
  bool cancelled = false;
  const TensorThreadsDuringRun threads(jobs > 1 ? 1 : 0);  // the workers share the cores
  runOnWorkers(jobs, stop, [&](int) {
    for (int objectIndex = next++; objectIndex < request.objects && !stop; objectIndex = next++) {
      const std::uint64_t objectSeed = request.firstObjectSeed + static_cast<std::uint64_t>(objectIndex);
      const ObjectModel object = proceduralObject(objectSeed, request.objectOptions);
      const EpisodeSampler sampler(object, request.camera, request.protocol, request.seed);
      const EpisodeRunner runner(object, request.camera, request.protocol);
      const std::unique_ptr<Controller> controller = makeController(object);
      EpisodeOptions options;
      options.noisePx = request.noisePx;
      for (int j = 0; j < request.episodesPerObject && !stop; ++j) {
        // Each object its own episode indices: index k of every object would start from much the same view.
        const int episodeIndex = objectIndex * request.episodesPerObject + j;
        ProceduralEpisode episode{objectSeed, static_cast<int>(object.size()), liesFlatOnTable(object),
                                  runner.run(sampler.episode(episodeIndex), *controller, options)};
        std::lock_guard<std::mutex> lock(mutex);
        frames += episode.result.steps + 1;
        perObject[static_cast<std::size_t>(objectIndex)].push_back(std::move(episode));
        ++done;
        if (progress && !stop && !progress({done, total, frames})) {
          cancelled = true;
          stop = true;
        }
      }
    }
  });

  ProceduralEvalOutcome outcome;
  outcome.cancelled = cancelled;
  for (std::vector<ProceduralEpisode>& episodes : perObject)
    for (ProceduralEpisode& episode : episodes) outcome.episodes.push_back(std::move(episode));
  outcome.all = summarizeWhere(outcome, request, "procedural", [](const ProceduralEpisode&) { return true; });
  outcome.onTable = summarizeWhere(outcome, request, "procedural on the table",
                                   [](const ProceduralEpisode& episode) { return episode.onTable; });
  outcome.raised = summarizeWhere(outcome, request, "procedural with height",
                                  [](const ProceduralEpisode& episode) { return !episode.onTable; });
  outcome.all.wallSeconds = wall.seconds();
  return outcome;
}

void writeProceduralEvalOutputs(const ProceduralEvalOutcome& outcome, const ProceduralEvalRequest& request,
                                const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code error;
  fs::create_directories(dir, error);
  if (error) throw std::runtime_error(dir + ": cannot create folder: " + error.message());
  std::string lines;
  for (const ProceduralEpisode& episode : outcome.episodes) {
    nlohmann::json line = episodeToJson(episode.result);
    line["object_seed"] = episode.objectSeed;
    line["keypoints"] = episode.keypoints;
    line["on_table"] = episode.onTable;
    lines += line.dump() + "\n";
  }
  writeFileAtomically((fs::path(dir) / "episodes.jsonl").string(), lines);
  writeFileAtomically((fs::path(dir) / "protocol.json").string(), request.protocol.toJson());
  const nlohmann::json summary = {{"objects",
                                   {{"first_seed", request.firstObjectSeed},
                                    {"count", request.objects},
                                    {"episodes_per_object", request.episodesPerObject}}},
                                  {"all", outcome.all.toJson()},
                                  {"on_table", outcome.onTable.toJson()},
                                  {"raised", outcome.raised.toJson()}};
  writeFileAtomically((fs::path(dir) / "summary.json").string(), summary.dump(2) + "\n");
}

}  // namespace hyperservo
