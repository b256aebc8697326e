#include "progress.h"

#include "util/errors.h"

#include <cstdio>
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

void ProgressReporter::update(int done, int total) {
  const auto now = std::chrono::steady_clock::now();
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const double eta = done > 0 ? elapsed * (total - done) / done : 0.0;
  const bool last = done >= total;
  if (!last && now - lastDraw_ < std::chrono::milliseconds(100)) return;
  lastDraw_ = now;
  if (mode_ == ProgressMode::JsonLines) {
    event({{"event", "progress"}, {"done", done}, {"total", total},
           {"elapsed_s", elapsed}, {"eta_s", eta}});
    return;
  }
  if (mode_ == ProgressMode::None || !terminal_) return;
  const int width = 30;
  const int filled = total > 0 ? width * done / total : width;
  std::fprintf(stderr, "\r%s [%s%s] %d/%d  %.1fs, eta %.1fs ", label_.c_str(),
               std::string(filled, '#').c_str(), std::string(width - filled, '.').c_str(), done,
               total, elapsed, eta);
  std::fflush(stderr);
}

void ProgressReporter::finish() {
  if (mode_ == ProgressMode::Auto && terminal_) std::fprintf(stderr, "\n");
}

int ProgressReporter::conclude(nlohmann::json result, bool stopped) const {
  result["event"] = stopped ? "stopped" : "done";
  if (jsonLines()) event(result);
  else std::cout << result.dump(2) << "\n";
  return stopped ? 130 : 0;
}

}  // namespace hyperservo::cli
