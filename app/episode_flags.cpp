#include "commands.h"

#include "observe/observer.h"
#include "render/image.h"
#include "util/errors.h"
#include "util/resources.h"

#include <csignal>

#include <cmath>
#include <cstdlib>
#include <set>
#include <sstream>

namespace hyperservo::cli {

namespace {

// "38,64,70-72" -> {38, 64, 70, 71, 72}; duplicates are refused, since a
// summary over a repeated episode would count it twice.
std::vector<int> parseEpisodeIndices(const std::string& list) {
  auto fail = [&](const std::string& why) -> std::vector<int> {
    throw InputError("--episodes: " + why + " in \"" + list + "\" (expected indices like 3,17,40-45)");
  };
  auto parseIndex = [&](const std::string& text) {
    if (text.empty() || text.size() > 7 || text.find_first_not_of("0123456789") != std::string::npos) {
      fail("\"" + text + "\" is not an episode index");
    }
    return std::stoi(text);
  };
  std::vector<int> indices;
  std::set<int> seen;
  std::stringstream items(list);
  std::string item;
  while (std::getline(items, item, ',')) {
    const std::size_t dash = item.find('-');
    const int first = parseIndex(item.substr(0, dash));
    const int last = dash == std::string::npos ? first : parseIndex(item.substr(dash + 1));
    if (last < first) fail("range " + item + " runs backwards");
    if (last - first >= 1000000) fail("range " + item + " holds more than 1,000,000 episodes");
    for (int i = first; i <= last; ++i) {
      if (!seen.insert(i).second) fail("episode " + std::to_string(i) + " given twice");
      indices.push_back(i);
    }
  }
  if (indices.empty() || list.back() == ',') fail("an empty item");
  return indices;
}

}  // namespace

EpisodeFlags::EpisodeFlags() : camera(resourcePath("cameras/default.json")) {}

void declareEpisodeFlags(CLI::App* command, EpisodeFlags& f) {
  command->add_option("--object", f.object, "apriltag, charging_port, toy_horse, water_cup, or an object JSON file");
  command->add_option("--camera", f.camera, "camera intrinsics JSON");
  command->add_option("--protocol", f.protocol,
                      "thresholds and pose ranges: sim, real (the paper's real robot), or a JSON file");
  command->add_option("--trials", f.trials, "episodes to run")->check(CLI::Range(1, 1000000));
  addSeedOption(command, f.seed, "the seed that draws the episodes (bench/SEEDS.md names the test seeds)");
  command->add_option("--episodes", f.episodes,
                      "only these episodes of the seed, e.g. 38,64,70-72 (instead of --trials)");
  command->add_option("--noise-px", f.noisePx, "Gaussian pixel noise on the observed keypoints")
      ->check(CLI::Range(0.0, 1000.0));
  command->add_option("--desired-poses", f.desiredPoses,
                      "held desired poses (JSON lines of oMd) instead of drawn ones");
  command->add_option(
      "--observer", f.observer,
      "where the keypoints come from: gt (projected truth), apriltag, neural or unsupervised (rendered images in "
      "the loop)");
  command->add_option("--observer-model", f.observerModel,
                      "the neural or unsupervised observer's model file (--observer neural|unsupervised)");
  command->add_option("--observer-rules", f.observerRules,
                      "the neural observer's acceptance rules, JSON (docs/formats.md)");
  addSceneOption(command, f.scene, "scene style of the rendered images (image observers only)");
  command->add_option("--backgrounds", f.backgrounds, "a folder of your own table images for unseen scenes");
  command->add_option("--jobs", f.jobs, "episodes on this many threads at once; the results are the same")
      ->check(CLI::Range(1, 256));
  command->add_option("--shard", f.shard,
                      "only the I-th of N blocks of the episodes, I/N with 0 <= I < N; `merge` joins them");
  command->add_flag("--register-desired", f.registerDesired,
                    "near the goal, register each frame against the desired image (Lucas-Kanade) rather than trust the "
                    "observer alone");
}

EvalRequest toEvalRequest(const EpisodeFlags& f, const CLI::App& command) {
  EvalRequest request;
  request.object = ObjectModel::loadByNameOrPath(f.object);
  request.camera = CameraModel::load(f.camera);
  request.protocol = ProtocolConfig::loadByNameOrPath(f.protocol);
  request.trials = f.trials;
  request.seed = f.seed;
  if (given(command, "--episodes")) {
    if (given(command, "--trials")) throw InputError("--episodes: give either --episodes or --trials, not both");
    request.episodeIndices = parseEpisodeIndices(f.episodes);
  }
  request.noisePx = f.noisePx;
  if (given(command, "--desired-poses")) request.heldDesiredPoses = loadDesiredPoses(f.desiredPoses);
  request.observer = f.observer;
  request.observerModel = f.observerModel;
  if (given(command, "--observer-rules")) {
    if (request.observer != "neural")
      throw InputError("--observer-rules: only the neural observer has rules (--observer neural)");
    request.observerRules = ObserverRules::load(f.observerRules);
  }
  request.scene = f.scene;
  if (given(command, "--backgrounds")) request.backgroundImages = listBackgroundImages(f.backgrounds);
  // Refuse a bad observer before any episode runs.
  makeObserver(request.observer, request.object, request.camera, request.observerModel, request.observerRules);
  if ((given(command, "--scene") || given(command, "--backgrounds")) && request.observer == "gt") {
    throw InputError("--scene: only with an image observer (--observer apriltag); gt uses no images");
  }
  request.jobs = f.jobs;
  if (given(command, "--shard")) request.shard = Shard::parse(f.shard, "--shard");
  request.registerToDesired = f.registerDesired;
  if (request.registerToDesired && request.observer == "gt") {
    throw InputError("--register-desired: registers images against the desired image; give --observer apriltag|neural");
  }
  return request;
}

void drawOnEachJobsThread(const EvalRequest& request) {
  if (request.jobs > 1) setenv("LP_NUM_THREADS", "0", /*overwrite=*/0);
}

namespace {
std::atomic<bool> interruptRequested{false};
void onInterrupt(int) { interruptRequested = true; }
}  // namespace

InterruptGuard::InterruptGuard() {
  interruptRequested = false;
  std::signal(SIGINT, onInterrupt);
  std::signal(SIGTERM, onInterrupt);
}

InterruptGuard::~InterruptGuard() {
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
}

const std::atomic<bool>& InterruptGuard::flag() { return interruptRequested; }

}  // namespace hyperservo::cli
