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

int ProgressReporter::conclude(nlohmann::json result, bool stopped) const {
  result["event"] = stopped ? "stopped" : "done";
  if (jsonLines()) event(result);
  else std::cout << result.dump(2) << "\n";
  return stopped ? 130 : 0;
}

}  // namespace hyperservo::cli
