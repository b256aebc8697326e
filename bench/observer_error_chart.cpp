// The paper's Fig. 15 from our own runs: the observer's recognition error per
// keypoint, one bar per observer, from `detect --dataset ... --json` files.
//
//   observer_error_chart OUT.png "before E2E=before.json" "after E2E=after.json" ...
//
// Each bar is the keypoint's mean error (px) over the images where the
// observer found the object; the legend gives each observer's found count.
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace {

struct Series {
  std::string label;
  std::vector<std::string> names;
  std::vector<double> errors;
  int found = 0, images = 0;
};

Series load(const std::string& argument) {
  const std::size_t equals = argument.find('=');
  if (equals == std::string::npos) throw std::runtime_error("expected LABEL=FILE, got \"" + argument + "\"");
  Series s;
  s.label = argument.substr(0, equals);
  const std::string file = argument.substr(equals + 1);
  std::ifstream in(file);
  if (!in) throw std::runtime_error(file + ": cannot open");
  const nlohmann::json j = nlohmann::json::parse(in);
  for (const auto& k : j.at("keypoints")) {
    s.names.push_back(k.at("name").get<std::string>());
    const nlohmann::json& error = k.at("mean_error_px");  // null: never visible, drawn as no bar
    s.errors.push_back(error.is_number() ? error.get<double>() : 0.0);
  }
  s.found = j.at("found").get<int>();
  s.images = j.at("images").get<int>();
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s OUT.png LABEL=DETECT_JSON...\n", argv[0]);
    return 2;
  }
  std::vector<Series> series;
  try {
    for (int i = 2; i < argc; ++i) series.push_back(load(argv[i]));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "observer_error_chart: %s\n", e.what());
    return 2;
  }
  const std::size_t keypoints = series.front().names.size();
  for (const Series& s : series) {
    if (s.names != series.front().names) {
      std::fprintf(stderr, "observer_error_chart: %s has other keypoints than %s\n", s.label.c_str(),
                   series.front().label.c_str());
      return 2;
    }
  }
  double highest = 0.0;
  for (const Series& s : series) highest = std::max(highest, *std::max_element(s.errors.begin(), s.errors.end()));
  const double top = std::max(1.0, std::ceil(highest));

  const int width = 900, height = 520, left = 70, right = 20, plotTop = 40, bottom = 90;
  cv::Mat canvas(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  const int plotHeight = height - plotTop - bottom, plotWidth = width - left - right;
  auto yOf = [&](double px) { return plotTop + static_cast<int>(plotHeight * (1.0 - px / top)); };
  const cv::Scalar ink(40, 40, 40), grid(220, 220, 220);
  for (int tick = 0; tick <= static_cast<int>(top); ++tick) {
    if (top > 10 && tick % 2) continue;
    cv::line(canvas, {left, yOf(tick)}, {width - right, yOf(tick)}, grid, 1);
    cv::putText(canvas, std::to_string(tick), {left - 30, yOf(tick) + 5}, cv::FONT_HERSHEY_SIMPLEX, 0.45, ink, 1,
                cv::LINE_AA);
  }
  cv::putText(canvas, "mean error (px)", {8, plotTop - 15}, cv::FONT_HERSHEY_SIMPLEX, 0.5, ink, 1, cv::LINE_AA);
  // Colours of the bars, one per observer (BGR).
  const std::vector<cv::Scalar> colours{{200, 120, 40}, {60, 160, 60}, {40, 90, 220}, {160, 60, 160}, {30, 160, 200}};
  const double group = static_cast<double>(plotWidth) / static_cast<double>(keypoints);
  const double bar = 0.8 * group / static_cast<double>(series.size());
  for (std::size_t k = 0; k < keypoints; ++k) {
    const int x0 = left + static_cast<int>(group * static_cast<double>(k) + 0.1 * group);
    for (std::size_t s = 0; s < series.size(); ++s) {
      const int x = x0 + static_cast<int>(bar * static_cast<double>(s));
      cv::rectangle(canvas, {x, yOf(series[s].errors[k])}, {x + static_cast<int>(bar) - 2, yOf(0)},
                    colours[s % colours.size()], cv::FILLED);
      char value[16];
      std::snprintf(value, sizeof value, "%.2f", series[s].errors[k]);
      cv::putText(canvas, value, {x, yOf(series[s].errors[k]) - 4}, cv::FONT_HERSHEY_SIMPLEX, 0.35, ink, 1,
                  cv::LINE_AA);
    }
    cv::putText(canvas, series.front().names[k], {x0, yOf(0) + 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5, ink, 1, cv::LINE_AA);
  }
  cv::line(canvas, {left, yOf(0)}, {width - right, yOf(0)}, ink, 1);
  for (std::size_t s = 0; s < series.size(); ++s) {
    const int y = height - bottom + 45 + static_cast<int>(s % 2) * 20, x = left + static_cast<int>(s / 2) * 420;
    cv::rectangle(canvas, {x, y - 10}, {x + 14, y + 2}, colours[s % colours.size()], cv::FILLED);
    const std::string text =
        series[s].label + " (found " + std::to_string(series[s].found) + "/" + std::to_string(series[s].images) + ")";
    cv::putText(canvas, text, {x + 20, y}, cv::FONT_HERSHEY_SIMPLEX, 0.45, ink, 1, cv::LINE_AA);
  }
  // Written beside the target, then renamed: no half-written chart.
  const std::string out = argv[1], partial = out + ".partial.png";
  std::error_code renamed;
  if (!cv::imwrite(partial, canvas) || (std::filesystem::rename(partial, out, renamed), renamed)) {
    std::fprintf(stderr, "observer_error_chart: %s: cannot write\n", out.c_str());
    std::filesystem::remove(partial, renamed);
    return 1;
  }
  return 0;
}
