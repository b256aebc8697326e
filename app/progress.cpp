#include "progress.h"

#include "util/errors.h"
#include "util/json_io.h"
#include "util/stage_clock.h"

#include <cstdio>
#include <filesystem>
#include <map>
#include <iostream>

#include <unistd.h>

namespace hyperservo::cli {

ProgressMode parseProgressMode(const std::string& text) {
  if (text == "jsonl") return ProgressMode::JsonLines;
  if (text == "bar") return ProgressMode::Auto;
  if (text == "none") return ProgressMode::None;
  throw InputError("--progress: expected jsonl, bar or none, got \"" + text + "\"");
}

ProgressReporter::ProgressReporter(ProgressMode mode, std::string label)
    : mode_(mode),
      label_(std::move(label)),
      terminal_(::isatty(STDERR_FILENO) != 0),
      start_(std::chrono::steady_clock::now()),
      lastDraw_(start_) {}

void ProgressReporter::event(const nlohmann::json& j) const {
  if (mode_ != ProgressMode::JsonLines) return;
  std::cout << j.dump() << std::endl;
}

namespace {

// 75 s -> "1m15s", 3725 s -> "1h02m".
std::string clockText(double seconds) {
  const long s = static_cast<long>(seconds + 0.5);
  char text[32];
  if (s >= 3600) std::snprintf(text, sizeof text, "%ldh%02ldm", s / 3600, s / 60 % 60);
  else if (s >= 60) std::snprintf(text, sizeof text, "%ldm%02lds", s / 60, s % 60);
  else std::snprintf(text, sizeof text, "%lds", s);
  return text;
}

}  // namespace

void ProgressReporter::update(int done, int total, long frames) {
  const auto now = std::chrono::steady_clock::now();
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const double eta = done > 0 ? elapsed * (total - done) / done : 0.0;
  const double fps = frames >= 0 && elapsed > 0 ? frames / elapsed : -1.0;
  const bool last = done >= total;
  if (!last && now - lastDraw_ < std::chrono::milliseconds(100)) return;
  lastDraw_ = now;
  if (mode_ == ProgressMode::JsonLines) {
    nlohmann::json j = {{"event", "progress"}, {"done", done}, {"total", total}, {"elapsed_s", elapsed}, {"eta_s", eta}};
    if (frames >= 0) j["frames"] = frames, j["fps"] = fps;
    event(j);
    return;
  }
  if (mode_ == ProgressMode::None || !terminal_) return;
  const int width = 30;
  const int filled = total > 0 ? width * done / total : width;
  char rate[32] = "";
  if (fps >= 0) std::snprintf(rate, sizeof rate, "  %.1f fps", fps);
  std::fprintf(stderr, "\r%s [%s%s] %d/%d%s  %s, %s left ", label_.c_str(), std::string(filled, '#').c_str(),
               std::string(width - filled, '.').c_str(), done, total, rate, clockText(elapsed).c_str(),
               done > 0 ? clockText(eta).c_str() : "?");
  std::fflush(stderr);
}

void ProgressReporter::finish() {
  if (mode_ == ProgressMode::Auto && terminal_) std::fprintf(stderr, "\n");
}

// `--profile`: each stage's wall time (summed over threads; nested stages
// inside their callers': network and decode inside observe_*, pnp inside
// decode and registration) to stderr and to profile.json.
void writeStageProfile(double wallSeconds, const std::string& out) {
  namespace fs = std::filesystem;
  static const std::map<std::string, std::string> meaning = {
      {"render", "rendering the camera image"},
      {"observe_tracked", "observer on a frame with the last keypoints (one pass)"},
      {"observe_views", "observer without a prior: desired image, first frame (all views)"},
      {"network", "network passes (resize, forward)"},
      {"decode", "heatmap decoding (peaks, search, rigid check)"},
      {"pnp", "PnP (rigid checks, PBVS-PnP)"},
      {"registration", "registration against the desired image (Lucas-Kanade, checks)"},
      {"controller", "controller"},
      {"e2e_collect_step_after_render", "stage 3: a collected step after its render"},
      {"e2e_learner_pass", "stage 3: the learner's pass (observer and controller) when it acts"},
      {"e2e_observe_for_motion_labels", "stage 3: the observer on a frame for labels from motion"},
      {"e2e_motion_labels", "stage 3: labels from motion for an episode"},
      {"e2e_rehearsal", "stage 3: D_NC rehearsal episodes"},
      {"e2e_train_iteration", "stage 3: one training iteration (L_NC, L_NO, L_E2E)"},
      {"e2e_validation", "stage 3: one validation pass"}};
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
  writeFileAtomically((fs::path(out) / "profile.json").string(), j.dump(2) + "\n");
}

int ProgressReporter::conclude(nlohmann::json result, bool stopped) const {
  result["event"] = stopped ? "stopped" : "done";
  if (jsonLines()) event(result);
  else std::cout << result.dump(2) << "\n";
  return stopped ? 130 : 0;
}

}  // namespace hyperservo::cli
