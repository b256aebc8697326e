#include "cli_args.h"

#include "observe/observer.h"
#include "render/image.h"

#include "commands.h"

#include "util/errors.h"
#include "util/resources.h"

#include <csignal>

#include <cmath>
#include <cstdlib>
#include <set>
#include <sstream>

namespace hyperservo::cli {

CliArgs::CliArgs(int argc, char** argv) {
  for (int i = 0; i < argc; ++i) {
    std::string arg = argv[i];
    if (arg.rfind("--", 0) != 0) throw InputError("unexpected argument \"" + arg + "\"");
    std::string value;
    const auto eq = arg.find('=');
    if (eq != std::string::npos) {
      value = arg.substr(eq + 1);
      arg = arg.substr(0, eq);
    } else if (i + 1 < argc && std::string(argv[i + 1]).rfind("--", 0) != 0) {
      value = argv[++i];
    } else {
      bare_.insert(arg);
    }
    if (values_.count(arg)) throw InputError(arg + ": given twice");
    values_[arg] = value;
  }
}

bool CliArgs::flag(const std::string& name) {
  asked_.insert(name);
  auto it = values_.find(name);
  if (it == values_.end()) return false;
  if (!bare_.count(name)) throw InputError(name + ": takes no value, got \"" + it->second + "\"");
  return true;
}

std::string CliArgs::value(const std::string& name, const std::string& fallback) {
  asked_.insert(name);
  auto it = values_.find(name);
  if (it == values_.end()) return fallback;
  if (bare_.count(name)) throw InputError(name + ": needs a value");
  return it->second;
}

std::string CliArgs::required(const std::string& name) {
  if (!has(name)) {
    asked_.insert(name);
    throw InputError(name + ": required");
  }
  return value(name, "");
}

double CliArgs::number(const std::string& name, double fallback, double min, double max) {
  if (!has(name)) {
    asked_.insert(name);
    return fallback;
  }
  const std::string text = value(name, "");
  char* end = nullptr;
  const double x = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0' || !std::isfinite(x)) {
    throw InputError(name + ": expected a number, got \"" + text + "\"");
  }
  if (x < min || x > max) {
    throw InputError(name + ": " + text + " is outside [" + std::to_string(min) + ", " +
                     std::to_string(max) + "]");
  }
  return x;
}

long long CliArgs::integer(const std::string& name, long long fallback, long long min,
                           long long max) {
  if (!has(name)) {
    asked_.insert(name);
    return fallback;
  }
  const std::string text = value(name, "");
  char* end = nullptr;
  const long long x = std::strtoll(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0') {
    throw InputError(name + ": expected a whole number, got \"" + text + "\"");
  }
  if (x < min || x > max) {
    throw InputError(name + ": " + text + " is outside [" + std::to_string(min) + ", " +
                     std::to_string(max) + "]");
  }
  return x;
}

void CliArgs::finish() const {
  for (const auto& [name, value] : values_) {
    if (!asked_.count(name)) throw InputError(name + ": unknown option for this command");
  }
}

}  // namespace hyperservo::cli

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

EvalRequest readEpisodeFlags(CliArgs& args) {
  EvalRequest request;
  request.object = ObjectModel::loadByNameOrPath(args.value("--object", "apriltag"));
  request.camera = CameraModel::load(args.value("--camera", resourcePath("cameras/default.json")));
  request.protocol = ProtocolConfig::loadByNameOrPath(args.value("--protocol", "sim"));
  request.trials = static_cast<int>(args.integer("--trials", 500, 1, 1000000));
  request.seed = static_cast<std::uint64_t>(args.integer("--seed", 1, 0, 1LL << 62));
  if (args.has("--episodes")) {
    if (args.has("--trials")) throw InputError("--episodes: give either --episodes or --trials, not both");
    request.episodeIndices = parseEpisodeIndices(args.value("--episodes", ""));
  }
  request.noisePx = args.number("--noise-px", 0.0, 0.0, 1000.0);
  if (args.has("--desired-poses")) request.heldDesiredPoses = loadDesiredPoses(args.value("--desired-poses", ""));
  request.observer = args.value("--observer", "gt");
  request.observerModel = args.value("--observer-model", "");
  if (args.has("--observer-rules")) {
    if (request.observer != "neural") throw InputError("--observer-rules: only the neural observer has rules (--observer neural)");
    request.observerRules = ObserverRules::load(args.value("--observer-rules", ""));
  }
  request.scene = args.value("--scene", "lab");
  if (args.has("--backgrounds")) request.backgroundImages = listBackgroundImages(args.value("--backgrounds", ""));
  // Refuse a bad observer or scene before any episode runs.
  makeObserver(request.observer, request.object, request.camera, request.observerModel, request.observerRules);
  if (request.scene != "lab" && request.scene != "unseen" && request.scene != "plain") {
    throw InputError("--scene: expected lab, unseen or plain, got \"" + request.scene + "\"");
  }
  if ((args.has("--scene") || args.has("--backgrounds")) && request.observer == "gt") {
    throw InputError("--scene: only with an image observer (--observer apriltag); gt uses no images");
  }
  request.jobs = static_cast<int>(args.integer("--jobs", 1, 1, 256));
  if (args.has("--shard")) request.shard = Shard::parse(args.value("--shard", ""), "--shard");
  request.registerToDesired = args.flag("--register-desired");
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
