#include "progress.h"

#include "util/errors.h"
#include "util/json_io.h"
#include "util/stage_clock.h"

#include <algorithm>
#include <cstdarg>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>

#include <unistd.h>

namespace hyperservo::cli {

ProgressMode parseProgressMode(const std::string& text) {
  if (text == "jsonl") return ProgressMode::JsonLines;
  if (text == "bar") return ProgressMode::Auto;
  if (text == "none") return ProgressMode::None;
  throw InputError("--progress: expected jsonl, bar or none, got \"" + text + "\"");
}

namespace {

constexpr auto kLinePeriod = std::chrono::seconds(10);

// 75 s -> "1m15s", 3725 s -> "1h02m".
std::string clockText(double seconds) {
  const long s = static_cast<long>(seconds + 0.5);
  char text[32];
  if (s >= 3600)
    std::snprintf(text, sizeof text, "%ldh%02ldm", s / 3600, s / 60 % 60);
  else if (s >= 60)
    std::snprintf(text, sizeof text, "%ldm%02lds", s / 60, s % 60);
  else
    std::snprintf(text, sizeof text, "%lds", s);
  return text;
}

double secondsBetween(std::chrono::steady_clock::time_point from, std::chrono::steady_clock::time_point to) {
  return std::chrono::duration<double>(to - from).count();
}

// "[#####.....] 12/40" for a terminal, "12/40 (30 %)" for a log.
std::string countText(long done, long total, bool bar) {
  char text[96];
  if (bar) {
    const int width = 30;
    const int filled = total > 0 ? static_cast<int>(width * std::min(done, total) / total) : width;
    return "[" + std::string(filled, '#') + std::string(width - filled, '.') + "] " + std::to_string(done) + "/" +
           std::to_string(total);
  }
  std::snprintf(text, sizeof text, "%ld/%ld (%.0f %%)", done, total, total > 0 ? 100.0 * done / total : 100.0);
  return text;
}

}  // namespace

ProgressReporter::ProgressReporter(ProgressMode mode, std::string label)
    : mode_(mode),
      label_(std::move(label)),
      terminal_(::isatty(STDERR_FILENO) != 0),
      start_(Clock::now()),
      lastDraw_(start_) {
  if (mode_ == ProgressMode::Auto && !terminal_) heartbeat_ = std::thread([this] { heartbeat(); });
}

ProgressReporter::~ProgressReporter() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  if (heartbeat_.joinable()) heartbeat_.join();
}

void ProgressReporter::event(const nlohmann::json& j) const {
  if (mode_ != ProgressMode::JsonLines) return;
  std::cout << j.dump() << std::endl;
}

std::string ProgressReporter::statusText(Clock::time_point now) const {
  const double elapsed = secondsBetween(start_, now);
  std::string text = label_;
  if (total_ > 0) {
    text += " " + countText(done_, total_, terminal_);
    if (frames_ >= 0 && elapsed > 0) {
      char rate[32];
      std::snprintf(rate, sizeof rate, ", %.1f fps", frames_ / elapsed);
      text += rate;
    }
    text += ", " + clockText(elapsed);
    if (!phase_)
      text += ", " + (done_ > 0 ? clockText(elapsed * (total_ - done_) / done_) : std::string("?")) + " left";
  } else {
    // An open-ended run (a video): the count so far.
    if (done_ > 0) text += " " + std::to_string(done_) + " done,";
    if (done_ > 0 && frames_ >= 0 && elapsed > 0) text += printfText(" %.1f fps,", frames_ / elapsed);
    text += " " + clockText(elapsed);
  }
  if (phase_) {
    // Time left in this phase, from its own rate.
    const double inPhase = secondsBetween(phaseStart_, now);
    const PhaseProgress& p = *phase_;
    text += " | epoch " + std::to_string(p.epoch) + "/" + std::to_string(p.epochs) + " " + p.phase + " " +
            countText(p.done, p.total, false) + " " + p.unit;
    if (p.done > 0 && inPhase > 0.5) text += printfText(", %.0f/s", p.done / inPhase);
    if (p.done > 0 && p.total > p.done) text += ", " + clockText(inPhase * (p.total - p.done) / p.done) + " left";
  }
  return text;
}

void ProgressReporter::drawBar(Clock::time_point now) {
  std::fprintf(stderr, "\r%s \033[K", statusText(now).c_str());
  std::fflush(stderr);
  barShown_ = true;
}

void ProgressReporter::printLine(Clock::time_point now) {
  std::fprintf(stderr, "%s\n", statusText(now).c_str());
  std::fflush(stderr);
  lastLine_ = now;
}

void ProgressReporter::heartbeat() {
  std::unique_lock<std::mutex> lock(mutex_);
  while (!stopping_) {
    wake_.wait_for(lock, std::chrono::seconds(1));
    if (stopping_) break;
    const auto now = Clock::now();
    if (!lastLine_ || now - *lastLine_ >= kLinePeriod) printLine(now);
  }
}

void ProgressReporter::update(int done, int total, long frames) {
  const auto now = Clock::now();
  if (mode_ == ProgressMode::JsonLines) {
    const bool last = done >= total;
    if (!last && now - lastDraw_ < std::chrono::milliseconds(100)) return;
    lastDraw_ = now;
    const double elapsed = secondsBetween(start_, now);
    const double eta = done > 0 ? elapsed * (total - done) / done : 0.0;
    nlohmann::json j = {
        {"event", "progress"}, {"done", done}, {"total", total}, {"elapsed_s", elapsed}, {"eta_s", eta}};
    if (frames >= 0) j["frames"] = frames, j["fps"] = elapsed > 0 ? frames / elapsed : -1.0;
    event(j);
    return;
  }
  if (mode_ == ProgressMode::None) return;
  std::lock_guard<std::mutex> lock(mutex_);
  done_ = done;
  total_ = total;
  frames_ = frames;
  if (total > 0 && done >= total) phase_.reset();  // the run's last unit ends any phase
  if (terminal_) {
    if ((total <= 0 || done < total) && now - lastDraw_ < std::chrono::milliseconds(100)) return;
    lastDraw_ = now;
    drawBar(now);
  } else if (!lastLine_) {
    printLine(now);  // at once, so a log shows the run has started
  }
}

void ProgressReporter::phase(const PhaseProgress& progress) {
  if (mode_ != ProgressMode::Auto) return;  // JSON lines stay as they were: epochs only
  const auto now = Clock::now();
  std::lock_guard<std::mutex> lock(mutex_);
  if (!phase_ || phase_->phase != progress.phase || phase_->epoch != progress.epoch) phaseStart_ = now;
  phase_ = progress;
  if (terminal_) {
    if (progress.done < progress.total && now - lastDraw_ < std::chrono::milliseconds(100)) return;
    lastDraw_ = now;
    drawBar(now);
  } else if (!lastLine_) {
    printLine(now);
  }
}

void ProgressReporter::line(const std::string& text) {
  if (mode_ != ProgressMode::Auto) return;
  std::lock_guard<std::mutex> lock(mutex_);
  if (terminal_ && barShown_) std::fprintf(stderr, "\r\033[K");
  std::fprintf(stderr, "%s\n", text.c_str());
  if (terminal_ && barShown_) drawBar(Clock::now());
  std::fflush(stderr);
}

void ProgressReporter::finish() {
  if (mode_ != ProgressMode::Auto) return;
  std::lock_guard<std::mutex> lock(mutex_);
  phase_.reset();
  if (terminal_) {
    if (barShown_) {
      drawBar(Clock::now());
      std::fprintf(stderr, "\n");
    }
  } else {
    printLine(Clock::now());
  }
  barShown_ = false;
}

std::string printfText(const char* format, ...) {
  va_list args;
  va_start(args, format);
  char buffer[512];
  std::vsnprintf(buffer, sizeof buffer, format, args);
  va_end(args);
  return buffer;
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
  if (jsonLines())
    event(result);
  else
    std::cout << result.dump(2) << "\n";
  return stopped ? 130 : 0;
}

}  // namespace hyperservo::cli
