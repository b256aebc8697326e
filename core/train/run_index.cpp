#include "train/run_index.h"

#include "util/json_io.h"

#include <algorithm>
#include <filesystem>

namespace hyperservo {

namespace fs = std::filesystem;

std::vector<RunInfo> listRuns(const std::string& folder) {
  std::vector<RunInfo> runs;
  std::error_code error;
  for (fs::directory_iterator it(folder, error), end; !error && it != end; it.increment(error)) {
    if (!it->is_directory() || !fs::exists(it->path() / "config.json")) continue;
    RunInfo run;
    run.name = it->path().filename().string();
    run.folder = it->path().string();
    try {
      const nlohmann::json config = JsonDocument::load((it->path() / "config.json").string()).root().raw();
      run.architecture = config.value(
          "architecture",
          config.value("backbone", config.contains("observer_model") ? "e2e" : config.value("observer", "")));
      run.teacher = config.value("teacher", "");
      run.epochsPlanned = config.value("epochs", 0);
      if (fs::exists(it->path() / "state.json")) {
        run.epochsDone = JsonDocument::load((it->path() / "state.json").string()).root().raw().value("epochs_done", 0);
      }
      if (fs::exists(it->path() / "metrics.json")) {
        const nlohmann::json metrics = JsonDocument::load((it->path() / "metrics.json").string()).root().raw();
        if (metrics.contains("validation")) {
          run.bestSuccessRate = metrics["validation"].value("success_rate", 0.0);
          const nlohmann::json& ts = metrics["validation"].value("ts_mean", nlohmann::json());
          run.bestTsMean = ts.is_number() ? ts.get<double>() : 0.0;  // null: no episode succeeded
        }
        if (metrics.contains("validation_e2e")) run.bestValidationE2e = metrics["validation_e2e"].get<double>();
        if (metrics.contains("validation_error_px"))
          run.bestValidationErrorPx = metrics["validation_error_px"].get<double>();
        if (metrics.contains("consistency_rms_px"))
          run.bestValidationErrorPx = metrics["consistency_rms_px"].get<double>();
        if (metrics.contains("epoch")) run.bestEpoch = metrics["epoch"].get<int>();
        if (metrics.contains("wall_seconds")) run.wallSeconds = metrics["wall_seconds"].get<double>();
      }
    } catch (const std::exception& e) {
      run.problem = e.what();
    }
    if (fs::exists(it->path() / "best.hsm"))
      run.bestModel = (it->path() / "best.hsm").string();
    else if (fs::exists(it->path() / "best_controller.hsm"))
      run.bestModel = (it->path() / "best_controller.hsm").string();
    runs.push_back(std::move(run));
  }
  std::sort(runs.begin(), runs.end(), [](const RunInfo& lhs, const RunInfo& rhs) { return lhs.name > rhs.name; });
  return runs;
}

}  // namespace hyperservo
