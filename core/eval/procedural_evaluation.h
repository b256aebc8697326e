#pragma once
// Evaluation over a family of procedural objects (issue 31): one controller
// per object, built by the factory from that object, on the same seeded
// episodes of every object; SR, TS, RE and TE over all of them and per family
// (flat on the table, or not).
//
//   ProceduralEvalRequest request;  // objects 1003000..1003199, 5 episodes each, episode seed 1003
//   ProceduralEvalOutcome out = evaluateProceduralObjects(
//       request, [&](const ObjectModel& object) { return makeAnyController("ohpn", {camera, object}, model); }, {});
//   writeProceduralEvalOutputs(out, request, "runs/any_object/unseen");
#include "eval/evaluation.h"
#include "scene/procedural_object.h"

#include <functional>
#include <memory>
#include <vector>

namespace hyperservo {

struct ProceduralEvalRequest {
  std::uint64_t firstObjectSeed = 1003000;  // object i is proceduralObject(firstObjectSeed + i)
  int objects = 200;
  // Object i runs episodes i * episodesPerObject + j, j = 0..episodesPerObject-1,
  // of an EpisodeSampler seeded `seed` on that object.
  int episodesPerObject = 5;
  ProceduralObjectOptions objectOptions;
  CameraModel camera;
  ProtocolConfig protocol;
  std::string controllerName;
  std::uint64_t seed = 1003;
  double noisePx = 0.0;
  int jobs = 1;  // objects run on this many threads at once
};

struct ProceduralEpisode {
  std::uint64_t objectSeed = 0;
  int keypoints = 0;
  bool onTable = false;  // every keypoint on the table (a planar part lying flat)
  EpisodeResult result;
};

struct ProceduralEvalOutcome {
  EvalSummary all, onTable, raised;         // every episode; flat objects; objects with height
  std::vector<ProceduralEpisode> episodes;  // object by object, in seed order
  bool cancelled = false;
};

using ObjectControllerFactory = std::function<std::unique_ptr<Controller>(const ObjectModel& object)>;

// Whether every keypoint of `object` lies on the table (z = 0).
bool liesFlatOnTable(const ObjectModel& object);

// Progress counts episodes. Throws InputError for objects < 1, episodes < 1 or jobs < 1.
ProceduralEvalOutcome evaluateProceduralObjects(const ProceduralEvalRequest& request,
                                                const ObjectControllerFactory& makeController,
                                                const ProgressCallback& progress);

// summary.json (all, on_table, raised), episodes.jsonl (each with its object
// seed) and protocol.json, each written atomically; the summary last.
void writeProceduralEvalOutputs(const ProceduralEvalOutcome& outcome, const ProceduralEvalRequest& request,
                                const std::string& dir);

}  // namespace hyperservo
