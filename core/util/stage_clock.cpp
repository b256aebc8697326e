#include "util/stage_clock.h"

#include <atomic>
#include <chrono>
#include <mutex>

namespace hyperservo {

namespace {

std::atomic<bool> clockEnabled{false};
std::mutex totalsMutex;
std::map<std::string, StageClock::Total>& totalsByStage() {
  static std::map<std::string, StageClock::Total> totals;
  return totals;
}

long long nowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

void StageClock::enable(bool on) { clockEnabled.store(on, std::memory_order_relaxed); }
bool StageClock::enabled() { return clockEnabled.load(std::memory_order_relaxed); }

void StageClock::reset() {
  std::lock_guard<std::mutex> lock(totalsMutex);
  totalsByStage().clear();
}

void StageClock::add(const char* stage, double seconds) {
  std::lock_guard<std::mutex> lock(totalsMutex);
  Total& total = totalsByStage()[stage];
  total.seconds += seconds;
  ++total.calls;
}

std::map<std::string, StageClock::Total> StageClock::totals() {
  std::lock_guard<std::mutex> lock(totalsMutex);
  return totalsByStage();
}

StageTimer::StageTimer(const char* stage) : stage_(stage) {
  if (StageClock::enabled()) startNs_ = nowNs();
}

StageTimer::~StageTimer() {
  if (startNs_ >= 0) StageClock::add(stage_, 1e-9 * static_cast<double>(nowNs() - startNs_));
}

}  // namespace hyperservo
