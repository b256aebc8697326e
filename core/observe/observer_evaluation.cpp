#include "observe/observer_evaluation.h"

#include "render/image.h"
#include "util/errors.h"
#include "util/stage_clock.h"

#include <algorithm>
#include <chrono>
#include <filesystem>

namespace hyperservo {

nlohmann::json ObserverScore::toJson() const {
  nlohmann::json perKeypoint = nlohmann::json::array();
  for (std::size_t k = 0; k < keypointNames.size(); ++k) {
    // A keypoint with no visible label has no error to report: null, not 0.
    const bool scored = k < scoredPx.size() && scoredPx[k] > 0;
    perKeypoint.push_back({{"name", keypointNames[k]},
                           {"mean_error_px", scored ? nlohmann::json(meanErrorPx[k]) : nlohmann::json(nullptr)},
                           {"median_error_px", scored ? nlohmann::json(medianErrorPx[k]) : nlohmann::json(nullptr)},
                           {"scored", k < scoredPx.size() ? scoredPx[k] : 0}});
  }
  nlohmann::json imageResults = nlohmann::json::array();
  for (const ImageResult& r : perImage) {
    nlohmann::json entry = {{"file", r.file}, {"found", r.found}};
    if (r.found)
      entry["mean_error_px"] = r.meanErrorPx;
    else
      entry["message"] = r.message;
    imageResults.push_back(std::move(entry));
  }
  return {{"images", images},
          {"found", found},
          {"found_rate", images ? double(found) / images : 0.0},
          {"mean_error_px", meanErrorAllPx},
          {"keypoints", perKeypoint},
          {"ms_per_frame", msPerFrame},
          {"occluded_labels", occludedLabels},
          {"occluded_agreed", occludedAgreed},
          {"occluded_mean_error_px", occludedLabels ? nlohmann::json(occludedMeanErrorPx) : nlohmann::json()},
          {"visible_labels", visibleLabels},
          {"visible_called_occluded", visibleCalledOccluded},
          {"per_image", imageResults}};
}

ObserverScore scoreObserver(Observer& observer, const AnnotationSet& set, const std::string& imagesDir,
                            const CameraModel& camera) {
  ObserverScore score;
  score.keypointNames = set.keypointNames();
  const std::size_t keypointCount = score.keypointNames.size();
  std::vector<std::vector<double>> errors(keypointCount);
  double seconds = 0.0, occludedErrorSum = 0.0;
  for (int i = 0; i < set.size(); ++i) {
    const AnnotatedImage& labels = set.image(i);
    if (labels.labeledCount() == 0) continue;
    const std::string file = (std::filesystem::path(imagesDir) / labels.file).string();
    const RgbImage image = loadCameraImage(file, camera);
    const Stopwatch observeTime;
    const Observation seen = observer.observe({&image, std::nullopt});
    seconds += observeTime.seconds();
    ++score.images;
    ObserverScore::ImageResult result{labels.file, seen.found, 0.0, seen.message};
    if (seen.found) {
      ++score.found;
      int visible = 0;
      for (std::size_t k = 0; k < keypointCount; ++k) {
        const bool calledOccluded = k < seen.states.size() && seen.states[k] == Visibility::Occluded;
        const double error =
            std::hypot(seen.pixels(2 * k) - labels.keypoints[k].u, seen.pixels(2 * k + 1) - labels.keypoints[k].v);
        if (labels.keypoints[k].visibility == Visibility::Occluded) {
          ++score.occludedLabels;
          score.occludedAgreed += calledOccluded;
          occludedErrorSum += error;
        }
        if (labels.keypoints[k].visibility != Visibility::Visible) continue;
        ++score.visibleLabels;
        score.visibleCalledOccluded += calledOccluded;
        errors[k].push_back(error);
        result.meanErrorPx += error;
        ++visible;
      }
      if (visible) result.meanErrorPx /= visible;
    }
    score.perImage.push_back(std::move(result));
  }
  double total = 0.0;
  std::size_t count = 0;
  for (std::size_t k = 0; k < keypointCount; ++k) {
    std::vector<double>& keypointErrors = errors[k];
    double sum = 0.0;
    for (double v : keypointErrors) sum += v;
    total += sum;
    count += keypointErrors.size();
    score.scoredPx.push_back(static_cast<int>(keypointErrors.size()));
    score.meanErrorPx.push_back(keypointErrors.empty() ? 0.0 : sum / keypointErrors.size());
    std::sort(keypointErrors.begin(), keypointErrors.end());
    score.medianErrorPx.push_back(keypointErrors.empty() ? 0.0 : keypointErrors[keypointErrors.size() / 2]);
  }
  score.meanErrorAllPx = count ? total / count : 0.0;
  score.occludedMeanErrorPx = score.occludedLabels ? occludedErrorSum / score.occludedLabels : 0.0;
  score.msPerFrame = score.images ? 1000.0 * seconds / score.images : 0.0;
  return score;
}

}  // namespace hyperservo
