// `hyperservo merge DIR... --out DIR`: the shards of one eval, bench or
// render run (`--shard I/N`) joined into the files the unsharded run writes.

#include "commands.h"

#include "data/synthetic_dataset.h"
#include "eval/eval_merge.h"
#include "util/errors.h"
#include "util/json_io.h"

#include <filesystem>
#include <iostream>
#include <sstream>

namespace hyperservo::cli {

namespace {

namespace fs = std::filesystem;

bool isBenchFolder(const std::string& dir) { return fs::exists(fs::path(dir) / "table.json"); }

// Each of bench's runs merged from the shards, then its table again.
void mergeBenchShards(const std::vector<std::string>& dirs, const std::string& out) {
  const JsonDocument first = JsonDocument::load((fs::path(dirs.front()) / "table.json").string());
  const JsonField rows = first.root();
  nlohmann::json merged = nlohmann::json::array();
  std::ostringstream lines;
  EvalSummary any;
  for (std::size_t r = 0; r < rows.arraySize(); ++r) {
    const JsonField row = rows.element(r);
    const std::string run = row.string("run");
    std::vector<std::string> runDirs;
    for (const std::string& dir : dirs) runDirs.push_back((fs::path(dir) / run).string());
    const EvalSummary summary = mergeEvalShards(runDirs, (fs::path(out) / run).string());
    nlohmann::json j = summary.toJson();
    for (const char* key : {"label", "model", "parameters", "run"}) j[key] = row.raw().at(key);
    merged.push_back(j);
    lines << benchTableLine(summary, row.string("label"), row.string("parameters")) << "\n";
    any = summary;
  }
  const std::string table =
      benchTableHeader(any.object, any.runEpisodes, any.seed, any.noisePx, any.observer, any.scene, Shard{}) +
      lines.str() + kBenchTableFooter;
  writeFileAtomically((fs::path(out) / "table.json").string(), merged.dump(2) + "\n");
  writeFileAtomically((fs::path(out) / "table.md").string(), table);
  std::cout << table;
}

int runMerge(const std::vector<std::string>& dirs, const std::string& out) {
  if (dirs.empty()) throw InputError("merge: give the shards' folders, then --out DIR");
  for (const std::string& dir : dirs) {
    if (!fs::is_directory(dir)) throw InputError(dir + ": not a folder");
    if (fs::exists(out) && fs::equivalent(dir, out)) throw InputError("--out: " + out + " is one of the shards");
  }
  if (isBenchFolder(dirs.front())) {
    mergeBenchShards(dirs, out);
  } else if (isEvalRunFolder(dirs.front())) {
    const EvalSummary summary = mergeEvalShards(dirs, out);
    std::cout << EvalSummary::tableHeader() << "\n"
              << summary.tableRow() << "\n"
              << summary.trials << " episodes of " << summary.object << ", seed " << summary.seed << " from "
              << dirs.size() << " shards; results in " << out << "\n";
  } else if (isDatasetShardFolder(dirs.front())) {
    const int images = mergeDatasetShards(dirs, out);
    std::cout << images << " images from " << dirs.size() << " shards in " << out << "\n";
  } else {
    throw InputError(dirs.front() +
                     ": neither an eval or bench run (summary.json, table.json) nor a render shard (shard.json)");
  }
  return 0;
}

}  // namespace

void declareMerge(CommandLine& cli) {
  auto dirs = std::make_shared<std::vector<std::string>>();
  auto out = std::make_shared<std::string>();
  CLI::App* command = cli.root().add_subcommand(
      "merge", "the shards of one eval, bench or render run (--shard I/N) into the files one run writes");
  command->add_option("shards", *dirs, "the shards' folders")->required();
  command->add_option("--out", *out, "the merged run's folder")->required();
  cli.onRun(command, [dirs, out] { return runMerge(*dirs, *out); });
}

}  // namespace hyperservo::cli
