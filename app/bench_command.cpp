#include "commands.h"
#include "progress.h"

#include "eval/evaluation.h"
#include "nn/neural_controller.h"
#include "util/errors.h"
#include "util/json_io.h"
#include "util/resources.h"

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <sstream>

namespace hyperservo::cli {

namespace {
namespace fs = std::filesystem;

struct BenchEntry {
  std::string label;       // row name
  std::string controller;  // controller name
  std::string model;       // model path for neural controllers
  std::string parameters;  // "#Parameters" cell
};

// Neural models in `dir` for `object`, ordered FCN, DenseNet, AE, HPN as in the
// paper, then the any-object models (trained on procedural objects).
std::vector<BenchEntry> neuralEntries(const std::string& dir, const ObjectModel& object) {
  std::vector<BenchEntry> entries;
  if (dir.empty()) return entries;
  if (!fs::is_directory(dir)) throw InputError("--models: " + dir + " is not a folder");
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".hsm") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  // The paper's row order: FCN, DenseNet, AE, HPN.
  auto rank = [](Architecture a) {
    switch (a) {
      case Architecture::Fcn:
        return 0;
      case Architecture::DenseNet:
        return 1;
      case Architecture::Ae:
        return 2;
      case Architecture::Hpn:
        return 3;
      case Architecture::ObjectHpn:
        return 4;
    }
    return 5;
  };
  std::vector<std::pair<int, BenchEntry>> ranked;
  for (const fs::path& p : files) {
    const ModelFile file = ModelFile::load(p.string());
    // Observers share the folder (resources/models holds both kinds).
    const std::string format = file.metadata.is_object() ? file.metadata.value("format", "") : "";
    if (format == "hyperservo-observer" || format == "hyperservo-unsupervised-observer") continue;
    // A controller of an unsupervised observer's keypoints is no row beside the object's keypoints.
    if (file.metadata.contains("keypoint_observer")) continue;
    const nlohmann::json modelObject = file.metadata.value("object", nlohmann::json::object());
    // A model trained on procedural objects servoes any object of up to its slots.
    const bool anyObject = modelObject.is_object() && modelObject.contains("procedural");
    if (anyObject ? object.size() > static_cast<std::size_t>(kObjectKeypointSlots)
                  : modelObject.value("name", "") != object.name) {
      continue;  // models of other objects
    }
    const ArchitectureSpec spec = NeuralNetwork::fromModel(file, &object).spec();
    const Architecture a = spec.architecture;
    const ParameterCounts c = countParameters(spec);
    std::string params = std::to_string(c.inLoop);
    if (c.trainable != c.inLoop) params += " (" + std::to_string(c.trainable) + ")";
    ranked.push_back(
        {rank(a),
         {architectureLongName(a) + " (" + p.filename().string() + ")", architectureName(a), p.string(), params}});
  }
  std::stable_sort(ranked.begin(), ranked.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
  for (auto& [r, entry] : ranked) entries.push_back(entry);
  return entries;
}
}  // namespace

std::string benchTableHeader(const std::string& object, int episodes, std::uint64_t seed, double noisePx,
                             const std::string& observer, const std::string& scene, const Shard& shard) {
  std::ostringstream table;
  table << "# " << object << ": " << episodes << " episodes, seed " << seed;
  if (!shard.whole()) table << ", shard " << shard.text();
  if (noisePx > 0) table << ", pixel noise σ = " << noisePx << " px";
  if (observer != "gt") {
    // PBVS and PBVS-centroid keep the true pose (the paper's "PBVS with ground truth").
    table << ", keypoints from the " << observer << " observer on rendered " << scene
          << " scenes (pbvs and pbvs-centroid, scaled or not, use the true pose)";
  }
  table << "\n\n| Controller | SR (%) | TS (0.1 s) | RE (rad) | TE (cm) | #Parameters | Inference (µs) |\n"
        << "| --- | --- | --- | --- | --- | --- | --- |\n";
  return table.str();
}

std::string benchTableLine(const EvalSummary& summary, const std::string& label, const std::string& parameters) {
  // The summary's row, with the parameter column inserted before the time.
  std::string line = summary.tableRow();
  line.replace(2, summary.controller.size(), label);
  const auto lastBar = line.rfind('|', line.size() - 2);
  line.insert(lastBar, "| " + parameters + " ");
  return line;
}

extern const char* const kBenchTableFooter;
const char* const kBenchTableFooter =
    "\nTS, RE and TE: mean ± std over successful episodes. #Parameters: in the servo loop "
    "(trainable in brackets). Inference: mean time of one controller call.\n";

namespace {

struct BenchOptions {
  EpisodeFlags episodes;
  double lambda = 0.4;
  std::string models;
  std::string out;
  std::string progress = "bar";
};

int runBench(const BenchOptions& o, const CLI::App& command) {
  const EvalRequest base = toEvalRequest(o.episodes, command);
  if (base.observer == "unsupervised") {
    throw InputError::ofField("observer",
                              " unsupervised: bench compares controllers on the object's keypoints; "
                              "eval a controller trained on unsupervised keypoints on its own");
  }
  const double lambda = o.lambda;
  const std::string& modelsDir = o.models;
  const std::string& out = o.out;
  const ProgressMode mode = parseProgressMode(o.progress);
  drawOnEachJobsThread(base);

  std::vector<BenchEntry> entries;
  for (const std::string& name : classicalControllerNames()) entries.push_back({name, name, "", "\\"});
  // The stage-1 teachers with the whole twist scaled into the limit (the shipped models' teacher).
  for (const char* law : {"pbvs", "pbvs-centroid"}) {
    const std::string name = std::string(law) + kScaledSuffix;
    entries.push_back({name, name, "", "\\"});
  }
  for (BenchEntry& e : neuralEntries(modelsDir, base.object)) entries.push_back(e);

  const ControllerContext context{base.camera, base.object, lambda, base.protocol.velocityLimit};
  nlohmann::json rows = nlohmann::json::array();
  std::ostringstream table;
  table << benchTableHeader(base.object.name, base.episodeCount(), base.seed, base.noisePx, base.observer,
                            sceneKindName(base.scene), base.shard);
  for (const BenchEntry& entry : entries) {
    EvalRequest request = base;
    request.controllerName = entry.controller;
    ProgressReporter reporter(mode, entry.label);
    const EvalOutcome outcome = evaluate(
        request, [&] { return makeAnyController(entry.controller, context, entry.model); },
        [&](const EvalProgress& p) {
          reporter.update(p.done, p.total, p.frames);
          return true;
        });
    reporter.finish();
    const std::string run =
        "runs/" + entry.controller + (entry.model.empty() ? "" : "-" + fs::path(entry.model).stem().string());
    writeEvalOutputs(outcome, request, (fs::path(out) / run).string());
    nlohmann::json row = outcome.summary.toJson();
    row["label"] = entry.label;
    row["model"] = entry.model;
    row["parameters"] = entry.parameters;
    row["run"] = run;
    rows.push_back(row);
    const std::string line = benchTableLine(outcome.summary, entry.label, entry.parameters);
    table << line << "\n";
    if (reporter.jsonLines())
      reporter.event({{"event", "row"}, {"row", row}});
    else if (mode != ProgressMode::None)
      std::cerr << line << "\n";
  }
  table << kBenchTableFooter;
  fs::create_directories(out);
  writeFileAtomically((fs::path(out) / "table.json").string(), rows.dump(2) + "\n");
  writeFileAtomically((fs::path(out) / "table.md").string(), table.str());
  std::cout << table.str();
  return 0;
}

}  // namespace

void declareBench(CommandLine& cli) {
  auto o = std::make_shared<BenchOptions>();
  CLI::App* command = cli.root().add_subcommand(
      "bench", "every controller on the same episodes, as the paper's Table II: OUT/table.md and table.json");
  declareEpisodeFlags(command, o->episodes);
  command->add_option("--models", o->models,
                      "a folder of neural controller models (.hsm) of this object, or of any object, to add as rows");
  command->add_option("--lambda", o->lambda, "the classical controllers' gain")->check(CLI::Range(1e-6, 100.0));
  command->add_option("--out", o->out, "the bench folder: table.md, table.json, runs/CONTROLLER/")->required();
  addProgressOption(command, o->progress);
  cli.onRun(command, [o, command] { return runBench(*o, *command); });
}

}  // namespace hyperservo::cli
