#pragma once
// The shards of one `eval` run (`--shard I/N`, each in its own folder) joined
// into the files the unsharded run writes: episodes.jsonl in episode order,
// trajectories, protocol.json, and summary.json computed again from the
// episodes, so every figure is the one run's. Wall time is the shards' sum,
// and the inference time their call-weighted mean.
//
//   mergeEvalShards({"runs/s0", "runs/s1", "runs/s2"}, "runs/all");

#include "eval/evaluation.h"

#include <string>
#include <vector>

namespace hyperservo {

// Throws InputError naming the folder and field when the folders are not the
// shards of one run: another run's (controller, object, seed, observer,
// scene, protocol), a shard missing or given twice, or an unfinished shard
// (no summary.json). Nothing is written then.
EvalSummary mergeEvalShards(const std::vector<std::string>& shardDirs, const std::string& outDir);

// Whether `dir` holds an eval run's files (its summary.json).
bool isEvalRunFolder(const std::string& dir);

}  // namespace hyperservo
