#include "data/deeplabcut_csv.h"

#include "util/errors.h"
#include "util/json_io.h"

#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <filesystem>
#include <map>
#include <sstream>

namespace hyperservo {

namespace {

// One CSV line, with quoted cells ("a,b") as DeepLabCut's pandas writes them.
std::vector<std::string> csvCells(const std::string& line) {
  std::vector<std::string> cells(1);
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char character = line[i];
    if (character == '"') {
      if (quoted && i + 1 < line.size() && line[i + 1] == '"') {
        cells.back() += '"';
        ++i;
      } else {
        quoted = !quoted;
      }
    } else if (character == ',' && !quoted) {
      cells.emplace_back();
    } else if (character != '\r') {
      cells.back() += character;
    }
  }
  return cells;
}

}  // namespace

AnnotationSet loadDeepLabCutCsv(const std::string& file, const ObjectModel& object, const std::string& imagesDir) {
  std::istringstream text(readFileBytes(file, "DeepLabCut CSV"));
  std::vector<std::vector<std::string>> rows;
  for (std::string line; std::getline(text, line);) {
    if (!line.empty() && line != "\r") rows.push_back(csvCells(line));
  }
  auto fail = [&](int row, const std::string& why) -> AnnotationSet {
    throw InputError(file + ": row " + std::to_string(row + 1) + ": " + why);
  };
  if (rows.size() < 3 || rows[0].empty() || rows[0][0] != "scorer") {
    throw InputError(file + ": not a DeepLabCut labelled-data CSV (expected header rows scorer, bodyparts, coords)");
  }
  if (rows[1][0] == "individuals") {
    throw InputError(file + ": a multi-animal DeepLabCut file (an individuals row); export one individual's labels");
  }
  if (rows[1][0] != "bodyparts") fail(1, "expected \"bodyparts\", got \"" + rows[1][0] + "\"");
  if (rows[2][0] != "coords") fail(2, "expected \"coords\", got \"" + rows[2][0] + "\"");
  // Index columns: those whose coords cell is empty (DeepLabCut 2.2 writes three).
  std::size_t indexColumns = 1;
  while (indexColumns < rows[2].size() && rows[2][indexColumns].empty()) ++indexColumns;
  const std::size_t width = rows[2].size();
  if ((width - indexColumns) % 2 != 0) fail(2, "expected x, y pairs after the index columns");
  std::map<std::string, int> keypointOf;
  for (std::size_t k = 0; k < object.size(); ++k) keypointOf[object.keypoints[k].name] = static_cast<int>(k);
  std::vector<int> columnKeypoint;  // per pair
  for (std::size_t c = indexColumns; c < width; c += 2) {
    if (rows[1].size() <= c + 1 || rows[1][c] != rows[1][c + 1])
      fail(1, "column " + std::to_string(c + 1) + ": x and y of different body parts");
    if (rows[2][c] != "x" || rows[2][c + 1] != "y") {
      fail(2, "column " + std::to_string(c + 1) + ": expected x then y, got \"" + rows[2][c] + "\", \"" +
                  rows[2][c + 1] + "\"");
    }
    const auto it = keypointOf.find(rows[1][c]);
    if (it == keypointOf.end()) {
      std::string names;
      for (const Keypoint& k : object.keypoints) names += (names.empty() ? "" : ", ") + k.name;
      fail(1, "body part \"" + rows[1][c] + "\" is not a keypoint of " + object.name + " (" + names + ")");
    }
    columnKeypoint.push_back(it->second);
  }
  AnnotationSet set(object);
  std::map<std::string, std::size_t> rowOfImage;
  for (std::size_t r = 3; r < rows.size(); ++r) {
    const std::vector<std::string>& row = rows[r];
    if (row.size() != width)
      fail(static_cast<int>(r), "expected " + std::to_string(width) + " cells, got " + std::to_string(row.size()));
    const std::string path = indexColumns == 1 ? row[0] : row[indexColumns - 1];
    const std::string name = std::filesystem::path(path).filename().string();
    if (name.empty()) fail(static_cast<int>(r), "no image file name in the index column");
    if (const auto seen = rowOfImage.find(name); seen != rowOfImage.end()) {
      fail(static_cast<int>(r), "image " + name + " is also on row " + std::to_string(seen->second + 1) +
                                    "; give each video's labels their own import");
    }
    rowOfImage[name] = r;
    const std::filesystem::path imagePath = std::filesystem::path(imagesDir) / name;
    const cv::Mat pixels = std::filesystem::is_regular_file(imagePath) ? cv::imread(imagePath.string()) : cv::Mat();
    if (pixels.empty()) {
      fail(static_cast<int>(r),
           "image " + name + " is not a readable image in " + imagesDir + " (copy labeled-data/VIDEO/ there first)");
    }
    const int image = set.addImage(name, pixels.cols, pixels.rows);
    for (std::size_t p = 0; p < columnKeypoint.size(); ++p) {
      const std::string& xs = row[indexColumns + 2 * p];
      const std::string& ys = row[indexColumns + 2 * p + 1];
      if (xs.empty() || ys.empty() || xs == "NaN" || ys == "NaN" || xs == "nan" || ys == "nan") continue;
      double pixelX = 0, pixelY = 0;
      try {
        std::size_t usedX = 0, usedY = 0;
        pixelX = std::stod(xs, &usedX);
        pixelY = std::stod(ys, &usedY);
        if (usedX != xs.size() || usedY != ys.size()) throw std::invalid_argument(xs);
      } catch (const std::exception&) {
        fail(static_cast<int>(r), "column " + std::to_string(indexColumns + 2 * p + 1) + ": expected numbers, got \"" +
                                      xs + "\", \"" + ys + "\"");
      }
      if (!std::isfinite(pixelX) || !std::isfinite(pixelY)) continue;
      set.setLabel(image, columnKeypoint[p], {pixelX, pixelY, Visibility::Visible});
    }
  }
  return set;
}

}  // namespace hyperservo
