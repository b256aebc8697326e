#pragma once
// Progress of long commands: a bar on a terminal, or JSON lines on stdout
// (`--progress jsonl`) for the workbench and scripts.

#include <nlohmann/json.hpp>

#include <chrono>
#include <string>

namespace hyperservo::cli {

enum class ProgressMode { Auto, JsonLines, None };
// "jsonl", "bar", "none"; throws InputError otherwise.
ProgressMode parseProgressMode(const std::string& text);

class ProgressReporter {
 public:
  ProgressReporter(ProgressMode mode, std::string label);
  // `frames` (when known: rendered frames, images) gives frames per second.
  void update(int done, int total, long frames = -1);
  void finish();
  // One JSON object per line on stdout, in JSON-lines mode only.
  void event(const nlohmann::json& j) const;
  bool jsonLines() const { return mode_ == ProgressMode::JsonLines; }
  // The command's last word: `result` with "event" set to "done" or
  // "stopped", as a JSON line or printed for people; returns the exit code
  // (0, or 130 when stopped).
  int conclude(nlohmann::json result, bool stopped) const;

 private:
  ProgressMode mode_;
  std::string label_;
  bool terminal_;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point lastDraw_;
};

// `--profile`: each stage of StageClock's wall time (summed over threads;
// nested stages inside their callers') to stderr and to OUT/profile.json.
void writeStageProfile(double wallSeconds, const std::string& out);

}  // namespace hyperservo::cli
