#pragma once
// What the headless commands of `hyperservo` share: the episode flags of eval
// and bench, Ctrl-C handling, bench's table. Each command declares itself in
// command_line.h.

#include "command_line.h"

#include "eval/evaluation.h"

#include <atomic>
#include <cstdint>
#include <string>

namespace hyperservo::cli {

// The flags that pick the episodes and how they are seen, shared by eval and bench.
struct EpisodeFlags {
  EpisodeFlags();
  std::string object = "apriltag";
  std::string camera;  // the default camera file
  std::string protocol = "sim";
  int trials = 500;
  std::uint64_t seed = 1;
  std::string episodes;
  double noisePx = 0.0;
  std::string desiredPoses;
  std::string observer = "gt";
  std::string observerModel;
  std::string observerRules;
  SceneKind scene = SceneKind::Lab;
  std::string backgrounds;
  int jobs = 1;
  std::string shard;
  bool registerDesired = false;
};
void declareEpisodeFlags(CLI::App* command, EpisodeFlags& flags);
// Loads and checks what the flags name; throws InputError naming the flag.
EvalRequest toEvalRequest(const EpisodeFlags& flags, const CLI::App& command);
// With --jobs N > 1, before any renderer exists: each job's renderer draws on
// its own thread (LP_NUM_THREADS=0 unless set), since llvmpipe's rasterizer
// team per renderer (a thread per core each) would only fight the other jobs.
void drawOnEachJobsThread(const EvalRequest& request);

// While alive, Ctrl-C and SIGTERM set requested() instead of killing the
// process, so long commands can stop cleanly and keep their results.
class InterruptGuard {
 public:
  InterruptGuard();
  ~InterruptGuard();
  InterruptGuard(const InterruptGuard&) = delete;
  InterruptGuard& operator=(const InterruptGuard&) = delete;
  static const std::atomic<bool>& flag();
  static bool requested() { return flag().load(); }
};

// bench's table.md, written by bench and again by merge from merged shards.
std::string benchTableHeader(const std::string& object, int episodes, std::uint64_t seed, double noisePx,
                             const std::string& observer, const std::string& scene, const Shard& shard);
std::string benchTableLine(const EvalSummary& summary, const std::string& label, const std::string& parameters);
extern const char* const kBenchTableFooter;

}  // namespace hyperservo::cli
