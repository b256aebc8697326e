#include "eval/eval_merge.h"

#include "util/errors.h"
#include "util/json_io.h"

#include <filesystem>
#include <map>
#include <sstream>

namespace hyperservo {

namespace fs = std::filesystem;

namespace {

// One shard's files, as read.
struct ShardFiles {
  std::string dir;
  nlohmann::json summary;
  Shard shard;
  std::string protocol;  // protocol.json, as written
  std::vector<std::string> episodeLines;
  std::vector<EpisodeResult> episodes;
  std::map<std::string, std::string> trajectories;  // file name -> contents
};

EpisodeReason reasonFromName(const std::string& name, const std::string& where) {
  for (EpisodeReason r : allReasons()) {
    if (name == reasonName(r)) return r;
  }
  throw InputError(where + ": unknown reason \"" + name + "\"");
}

ShardFiles readShard(const std::string& dir) {
  ShardFiles files;
  files.dir = dir;
  const std::string summaryFile = (fs::path(dir) / "summary.json").string();
  if (!fs::exists(summaryFile))
    throw InputError(dir + ": no summary.json (not an eval run, or one that did not finish)");
  const JsonDocument summary = JsonDocument::load(summaryFile);
  files.summary = summary.root().raw();
  files.shard =
      summary.root().has("shard") ? Shard::parse(summary.root().string("shard"), summaryFile + ": shard") : Shard{};
  files.protocol = readFileBytes((fs::path(dir) / "protocol.json").string(), "protocol.json");
  const std::string episodesFile = (fs::path(dir) / "episodes.jsonl").string();
  std::istringstream lines(readFileBytes(episodesFile, "episodes.jsonl"));
  std::string line;
  int number = 0;
  while (std::getline(lines, line)) {
    ++number;
    if (line.empty()) continue;
    const std::string where = episodesFile + ": line " + std::to_string(number);
    nlohmann::json document;
    try {
      document = nlohmann::json::parse(line);
    } catch (const nlohmann::json::exception&) {
      throw InputError(where + ": not valid JSON");
    }
    const JsonField entry(document, episodesFile, "line " + std::to_string(number));
    EpisodeResult result;
    result.index = static_cast<int>(entry.member("index").asNumber());
    result.success = entry.member("success").raw().is_boolean() && entry.member("success").raw().get<bool>();
    result.reason = reasonFromName(entry.string("reason"), where);
    result.steps = static_cast<int>(entry.number("steps"));
    result.reRad = entry.number("re_rad");
    result.teCm = entry.number("te_cm");
    files.episodes.push_back(result);
    files.episodeLines.push_back(line);
  }
  const fs::path trajectories = fs::path(dir) / "trajectories";
  if (fs::is_directory(trajectories)) {
    for (const auto& entry : fs::directory_iterator(trajectories))
      files.trajectories[entry.path().filename().string()] = readFileBytes(entry.path().string(), "trajectory");
  }
  return files;
}

// The fields every shard of one run shares.
const char* const kRunFields[] = {"controller", "object", "seed",         "noise_px",
                                  "observer",   "scene",  "run_episodes", "register_to_desired"};

}  // namespace

bool isEvalRunFolder(const std::string& dir) { return fs::exists(fs::path(dir) / "summary.json"); }

EvalSummary mergeEvalShards(const std::vector<std::string>& shardDirs, const std::string& outDir) {
  std::vector<ShardFiles> read;
  std::vector<std::pair<Shard, std::string>> which;
  for (const std::string& dir : shardDirs) {
    read.push_back(readShard(dir));
    which.emplace_back(read.back().shard, dir);
  }
  std::vector<ShardFiles> shards;
  for (std::size_t i : completeShardOrder(which)) shards.push_back(std::move(read[i]));
  const ShardFiles& first = shards.front();
  for (const ShardFiles& s : shards) {
    for (const char* field : kRunFields) {
      if (s.summary.value(field, nlohmann::json()) != first.summary.value(field, nlohmann::json())) {
        throw InputError(s.dir + ": summary.json: " + field + " " + s.summary.value(field, nlohmann::json()).dump() +
                         " is not " + first.dir + "'s " + first.summary.value(field, nlohmann::json()).dump() +
                         ": not a shard of the same run");
      }
    }
    if (s.protocol != first.protocol) throw InputError(s.dir + ": protocol.json differs from " + first.dir + "'s");
  }

  // The one run's request, as far as its summary reads it.
  EvalRequest request;
  request.controllerName = first.summary.value("controller", "");
  request.object.name = first.summary.value("object", "");
  request.seed = first.summary.value("seed", std::uint64_t{0});
  request.noisePx = first.summary.value("noise_px", 0.0);
  request.observer = first.summary.value("observer", "gt");
  request.scene = sceneKindNamed(first.summary.value("scene", "lab"));
  std::vector<EpisodeResult> episodes;
  std::string episodeLines;
  std::map<std::string, std::string> trajectories;
  double inferenceMicroseconds = 0.0, wallSeconds = 0.0;
  long calls = 0;
  RegistrationCounts counts;
  for (const ShardFiles& s : shards) {
    episodes.insert(episodes.end(), s.episodes.begin(), s.episodes.end());
    for (const std::string& line : s.episodeLines) episodeLines += line + "\n";
    trajectories.insert(s.trajectories.begin(), s.trajectories.end());
    const long shardCalls = s.summary.value("controller_calls", 0L);
    calls += shardCalls;
    inferenceMicroseconds += s.summary.value("inference_us_mean", 0.0) * static_cast<double>(shardCalls);
    wallSeconds += s.summary.value("wall_seconds", 0.0);
    counts.observedFrames += s.summary.value("observed_frames", 0L);
    counts.registeredFrames += s.summary.value("registered_frames", 0L);
    counts.bridgedFrames += s.summary.value("bridged_frames", 0L);
  }
  request.trials = static_cast<int>(episodes.size());
  const int runEpisodes = first.summary.value("run_episodes", static_cast<int>(episodes.size()));
  if (static_cast<int>(episodes.size()) != runEpisodes) {
    throw InputError("merge: the shards hold " + std::to_string(episodes.size()) + " episodes, the run " +
                     std::to_string(runEpisodes) + " (a shard stopped early?)");
  }
  EvalSummary summary = summarize(episodes, request);
  summary.shard = Shard{};
  summary.runEpisodes = runEpisodes;
  summary.controllerCalls = calls;
  summary.inferenceUsMean = calls > 0 ? inferenceMicroseconds / static_cast<double>(calls) : 0.0;
  summary.registerToDesired = first.summary.value("register_to_desired", false);
  summary.registration = counts;
  summary.wallSeconds = wallSeconds;

  std::error_code error;
  fs::create_directories(outDir, error);
  if (error) throw InputError(outDir + ": cannot create folder: " + error.message());
  writeFileAtomically((fs::path(outDir) / "episodes.jsonl").string(), episodeLines);
  if (!trajectories.empty()) {
    fs::create_directories(fs::path(outDir) / "trajectories", error);
    if (error) throw InputError(outDir + "/trajectories: cannot create folder: " + error.message());
    for (const auto& [name, contents] : trajectories)
      writeFileAtomically((fs::path(outDir) / "trajectories" / name).string(), contents);
  }
  writeFileAtomically((fs::path(outDir) / "protocol.json").string(), first.protocol);
  writeFileAtomically((fs::path(outDir) / "summary.json").string(), summary.toJson().dump(2) + "\n");  // last: complete
  return summary;
}

}  // namespace hyperservo
