#include "commands.h"

#include "nn/neural_controller.h"
#include "nn/observer_spec.h"
#include "util/errors.h"

#include <iostream>

namespace hyperservo::cli {

namespace {

// What every model file says about the object, its keypoint order and the camera.
void printObjectAndCamera(const nlohmann::json& m) {
  if (m.contains("object")) std::cout << "object         " << m["object"].value("name", "?") << "\n";
  if (m.contains("keypoint_names")) {
    std::cout << "keypoint order";
    for (const auto& k : m["keypoint_names"]) std::cout << " " << k.get<std::string>();
    std::cout << "\n";
  }
  if (m.contains("camera")) std::cout << "camera         " << m["camera"].dump() << "\n";
}

// A stage-3 file: its own metrics, then the command and the figures of what
// it was fine-tuned from. False for a file stage 3 never wrote.
bool printStageThreeMetrics(const nlohmann::json& m) {
  if (!m.contains("metrics") || m["metrics"].value("stage", "") != "e2e") return false;
  const nlohmann::json& e = m["metrics"];
  std::cout << "end to end     epoch " << e.value("epoch", 0) << ", E2E validation loss "
            << e.value("validation_e2e", 0.0) << " on " << e.value("validation_pairs", 0)
            << " held-out pairs, collection SR " << 100.0 * e.value("collect_success_rate", 0.0) << "%, scene "
            << e.value("scene", "?") << ", " << e.value("wall_seconds", 0.0) << " s\n";
  if (m.contains("e2e_training")) std::cout << "e2e command    " << m["e2e_training"].value("command", "") << "\n";
  if (m.contains("initial_metrics")) std::cout << "before E2E     " << m["initial_metrics"].dump() << "\n";
  return true;
}

// Which build of hyperservo trained the file, by stage.
void printBuiltBy(const nlohmann::json& m) {
  std::string line;
  for (const char* stage : {"training", "e2e_training"}) {
    if (!m.contains(stage) || !m[stage].is_object() || !m[stage].contains("hyperservo")) continue;
    const nlohmann::json& b = m[stage]["hyperservo"];
    if (!line.empty()) line += "; ";
    line += std::string(stage) == "training" ? "trained by " : "fine-tuned end to end by ";
    line += "hyperservo " + b.value("version", "?") + " (commit " + b.value("commit", "?") + ")";
  }
  std::cout << "built by       " << (line.empty() ? "not recorded (written before models recorded it)" : line) << "\n";
}

int runInfo(const std::string& path, bool json) {
  const ModelFile file = ModelFile::load(path);
  if (file.metadata.value("format", "") == "hyperservo-observer") {
    // A stage-2 observer: its backbone, input, keypoints, training and metrics.
    const nlohmann::json& m = file.metadata;
    if (json) {
      std::cout << m.dump(2) << "\n";
      return 0;
    }
    std::size_t parameters = 0;
    for (const NamedTensor& t : file.tensors) parameters += t.values.size();
    std::cout << "model          " << path << "\n"
              << "observer       " << m.value("backbone", "?") << " backbone, heatmaps at stride "
              << m.value("stride", 0) << " of a " << m.value("input_width", 0) << "x" << m.value("input_height", 0)
              << " input, " << m.value("keypoints", 0) << " keypoints, " << parameters
              << " numbers (weights and batch-norm statistics)\n";
    printObjectAndCamera(m);
    if (m.contains("training")) std::cout << "training       " << m["training"].value("command", "") << "\n";
    if (const std::optional<double> steepest = recordedTrainingViewAngleDeg(m)) {
      std::cout << "views          trained up to " << *steepest << " degrees off the object's normal or z axis\n";
    }
    if (const double occludedPeak = learntOccludedPeak(m); occludedPeak < 1.0) {
      std::cout << "visibility     hidden keypoints learnt at peak " << occludedPeak
                << ": reported occluded below visible_peak\n";
    } else {
      std::cout << "visibility     not learnt: every keypoint found is reported visible\n";
    }
    printBuiltBy(m);
    if (!printStageThreeMetrics(m) && m.contains("metrics"))
      std::cout << "metrics        " << m["metrics"].dump() << "\n";
    return 0;
  }
  const NeuralNetwork network = NeuralNetwork::fromModel(file);
  const ArchitectureSpec& spec = network.spec();
  const ParameterCounts counts = countParameters(spec);
  const nlohmann::json& m = file.metadata;
  if (json) {
    std::cout << m.dump(2) << "\n";
    return 0;
  }
  std::cout << "model          " << path << "\n"
            << "architecture   " << architectureLongName(spec.architecture) << " ("
            << architectureName(spec.architecture) << "), " << spec.keypoints << " keypoints, hidden " << spec.hidden
            << "\n"
            << "parameters     " << counts.trainable << " trainable, " << counts.inLoop << " in the servo loop";
  if (counts.frozen) std::cout << ", " << counts.frozen << " frozen (auto-encoder)";
  std::cout << "\nlayers        ";
  for (const auto& [name, shape] : parameterLayout(spec)) {
    if (name.size() < 7 || name.compare(name.size() - 7, 7, ".weight") != 0) continue;
    std::cout << " " << name.substr(0, name.size() - 7) << " " << shape[1] << "->" << shape[0];
  }
  std::cout << "\n";
  printObjectAndCamera(m);
  if (m.contains("normalization")) std::cout << "normalization  " << m["normalization"].get<std::string>() << "\n";
  if (m.contains("output")) std::cout << "output         " << m["output"].get<std::string>() << "\n";
  if (m.contains("training")) {
    std::cout << "training       " << m["training"].value("command", "") << "\n"
              << "teacher        " << m["training"].value("teacher", "") << "\n";
  }
  if (m.contains("e2e_training")) std::cout << "end to end     " << m["e2e_training"].dump() << "\n";
  printBuiltBy(m);
  printStageThreeMetrics(m);
  if (m.contains("metrics") && m["metrics"].contains("validation")) {
    const auto& v = m["metrics"]["validation"];
    const bool anySuccess = v.contains("ts_mean") && v["ts_mean"].is_number();
    std::cout << "validation     SR " << 100.0 * v.value("success_rate", 0.0) << "% TS "
              << (anySuccess ? std::to_string(v["ts_mean"].get<double>()) : std::string("-")) << " on "
              << v.value("trials", 0) << " episodes (seed " << v.value("seed", 0) << "), epoch "
              << m["metrics"].value("epoch", 0) << ", " << m["metrics"].value("wall_seconds", 0.0) << " s\n";
  }
  return 0;
}

}  // namespace

void declareInfo(CommandLine& cli) {
  auto path = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  CLI::App* command = cli.root().add_subcommand(
      "info", "what a model file holds: architecture, parameters, object, camera, training command, metrics");
  command->add_option("model", *path, "the model file (.hsm)")->required();
  command->add_flag("--json", *json, "print the whole metadata as JSON");
  cli.onRun(command, [path, json] { return runInfo(*path, *json); });
}

}  // namespace hyperservo::cli
