#pragma once
// The headless subcommands of `hyperservo`. Each returns the process exit
// code: 0 done, 1 runtime failure, 2 bad input, 130 stopped by Ctrl-C.

#include "eval/evaluation.h"

#include <atomic>
#include <cstdint>
#include <string>

namespace hyperservo::cli {

class CliArgs;

// The flags that pick the episodes, shared by eval and bench: --object,
// --camera, --protocol, --trials, --seed, --noise-px, --desired-poses.
EvalRequest readEpisodeFlags(CliArgs& args);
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

int runEval(int argc, char** argv);
int runTrain(int argc, char** argv);
int runInfo(int argc, char** argv);
int runBench(int argc, char** argv);
int runGui(int argc, char** argv);
int runRender(int argc, char** argv);
int runDetect(int argc, char** argv);
int runEmulateUr(int argc, char** argv);
int runServo(int argc, char** argv);
int runCalibrate(int argc, char** argv);
int runMerge(int argc, char** argv);

// bench's table.md, written by bench and again by merge from merged shards.
std::string benchTableHeader(const std::string& object, int episodes, std::uint64_t seed, double noisePx,
                             const std::string& observer, const std::string& scene, const Shard& shard);
std::string benchTableLine(const EvalSummary& summary, const std::string& label, const std::string& parameters);
extern const char* const kBenchTableFooter;
void printUsage();

}  // namespace hyperservo::cli
