#pragma once
// The training runs in a folder (a project's runs/<stage>/), summarised from
// each run's config.json, metrics.json and state.json, for run lists.
//
//   for (const RunInfo& r : listRuns("proj/runs/controller")) std::cout << r.name << r.bestSuccessRate;

#include <optional>
#include <string>
#include <vector>

namespace hyperservo {

struct RunInfo {
  std::string name;          // folder name (a timestamp for workbench runs)
  std::string folder;        // full path
  std::string architecture;  // controller architecture, or observer backbone
  std::string teacher;
  int epochsPlanned = 0;
  int epochsDone = 0;
  std::optional<double> bestSuccessRate, bestTsMean, wallSeconds;
  // Observer runs; an unsupervised observer's: its keypoints' consistency over views.
  std::optional<double> bestValidationErrorPx;
  std::optional<double> bestValidationE2e;  // end-to-end runs
  std::optional<int> bestEpoch;
  std::string bestModel;  // path of best.hsm (best_controller.hsm for e2e runs), empty when none yet
  std::string problem;    // why the run could not be read, if it could not
};

// Newest first (by folder name). Folders that are not runs are skipped;
// runs with unreadable files are listed with `problem` set.
std::vector<RunInfo> listRuns(const std::string& folder);

}  // namespace hyperservo
