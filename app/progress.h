#pragma once
// Progress of long commands: on a terminal a bar with rate and time left; off
// a terminal (nohup, CI logs, a scheduler) a plain line every 10 s; JSON lines
// on stdout (`--progress jsonl`) for the workbench and scripts.

#include "train/phase_progress.h"

#include <nlohmann/json.hpp>

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

namespace hyperservo::cli {

enum class ProgressMode { Auto, JsonLines, None };
// "jsonl", "bar", "none"; throws InputError otherwise.
ProgressMode parseProgressMode(const std::string& text);

class ProgressReporter {
 public:
  ProgressReporter(ProgressMode mode, std::string label);
  ~ProgressReporter();
  ProgressReporter(const ProgressReporter&) = delete;
  ProgressReporter& operator=(const ProgressReporter&) = delete;
  // The whole run: episodes, images or epochs. `frames` (when known:
  // rendered frames, images) gives frames per second.
  void update(int done, int total, long frames = -1);
  // Within a training epoch: collection steps, batches, validation.
  void phase(const PhaseProgress& progress);
  // A line of its own for people (an epoch's losses): ends the bar first.
  void line(const std::string& text);
  void finish();
  // One JSON object per line on stdout, in JSON-lines mode only.
  void event(const nlohmann::json& j) const;
  bool jsonLines() const { return mode_ == ProgressMode::JsonLines; }
  // The command's last word: `result` with "event" set to "done" or
  // "stopped", as a JSON line or printed for people; returns the exit code
  // (0, or 130 when stopped).
  int conclude(nlohmann::json result, bool stopped) const;

 private:
  using Clock = std::chrono::steady_clock;
  // The status line: the run's count, then the phase within an epoch.
  std::string statusText(Clock::time_point now) const;
  void drawBar(Clock::time_point now);    // on a terminal
  void printLine(Clock::time_point now);  // off a terminal
  void heartbeat();

  ProgressMode mode_;
  std::string label_;
  bool terminal_;
  Clock::time_point start_;
  Clock::time_point lastDraw_;
  std::mutex mutex_;
  int done_ = 0, total_ = 0;
  long frames_ = -1;
  std::optional<PhaseProgress> phase_;
  Clock::time_point phaseStart_;
  std::optional<Clock::time_point> lastLine_;  // off a terminal
  bool barShown_ = false;
  bool stopping_ = false;
  std::condition_variable wake_;
  std::thread heartbeat_;  // off a terminal: a line at least every 10 s
};

// printf into a std::string.
std::string printfText(const char* format, ...) __attribute__((format(printf, 1, 2)));

// `--profile`: each stage of StageClock's wall time (summed over threads;
// nested stages inside their callers') to stderr and to OUT/profile.json.
void writeStageProfile(double wallSeconds, const std::string& out);

}  // namespace hyperservo::cli
