#pragma once
// Where a run's time goes: wall time summed per named stage over every thread,
// kept only while enabled (`eval --profile`), so a timer costs one atomic load
// otherwise.
//
//   StageClock::enable(true);
//   { StageTimer t("render"); renderer.render(oMc); }
//   for (const auto& [stage, total] : StageClock::totals()) ...

#include <chrono>
#include <map>
#include <string>

namespace hyperservo {

class StageClock {
 public:
  struct Total {
    double seconds = 0.0;
    long calls = 0;
  };
  static void enable(bool on);
  static bool enabled();
  static void reset();
  static void add(const char* stage, double seconds);
  static std::map<std::string, Total> totals();
};

// Adds its lifetime to `stage` (a string literal) when the clock is enabled.
class StageTimer {
 public:
  explicit StageTimer(const char* stage);
  ~StageTimer();
  StageTimer(const StageTimer&) = delete;
  StageTimer& operator=(const StageTimer&) = delete;

 private:
  const char* stage_;
  long long startNs_ = -1;
};

// Wall seconds since construction or the last restart: a run's or a phase's time.
class Stopwatch {
 public:
  Stopwatch() : start_(std::chrono::steady_clock::now()) {}
  double seconds() const { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count(); }
  void restart() { start_ = std::chrono::steady_clock::now(); }

 private:
  std::chrono::steady_clock::time_point start_;
};

}  // namespace hyperservo
