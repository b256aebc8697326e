#pragma once
// Keypoint annotations of a project's images, read and written as COCO
// keypoints JSON (what CVAT, SLEAP, Label Studio and FiftyOne exchange).
//
//   AnnotationSet set = AnnotationSet::loadCoco("annotations.json", object);
//   set.setLabel(image, keypoint, {u, v, Visibility::Visible});
//   set.saveCoco("annotations.json");   // temporary file, then rename
//
// Counters are kept up to date on every edit, so a GUI never rescans the set.

#include "scene/keypoint_visibility.h"
#include "scene/object_model.h"

#include <nlohmann/json.hpp>

#include <string>
#include <unordered_map>
#include <vector>

namespace hyperservo {

struct KeypointLabel {
  double u = 0.0, v = 0.0;  // pixels
  Visibility visibility = Visibility::Unlabeled;
  bool labeled() const { return visibility != Visibility::Unlabeled; }
  bool operator==(const KeypointLabel& other) const {
    return visibility == other.visibility && (!labeled() || (u == other.u && v == other.v));
  }
  bool operator!=(const KeypointLabel& other) const { return !(*this == other); }
};

enum class Split { Train, Validation };
const char* splitName(Split split);

struct AnnotatedImage {
  int id = 0;
  std::string file;  // relative to the project's images/ folder
  int width = 0, height = 0;
  Split split = Split::Train;
  std::vector<KeypointLabel> keypoints;  // one per object keypoint, model order
  int labeledCount() const;
};

class AnnotationSet {
 public:
  AnnotationSet() = default;
  explicit AnnotationSet(const ObjectModel& object);

  // Throws InputError naming the file and field: not COCO, keypoint names
  // that do not match the object, triplet counts, unknown image ids.
  static AnnotationSet loadCoco(const std::string& file, const ObjectModel& object);
  static AnnotationSet fromCoco(const nlohmann::json& coco, const ObjectModel& object, const std::string& file);
  nlohmann::json toCoco() const;
  void saveCoco(const std::string& file) const;

  // Adds an image (no labels) unless one with that file name exists; returns its index.
  int addImage(const std::string& file, int width, int height);
  // Merges another set's labels into images with the same file name (import);
  // images it has and we lack are added. Returns how many images changed.
  int merge(const AnnotationSet& other);

  int size() const { return static_cast<int>(images_.size()); }
  int keypointCount() const { return keypointCount_; }
  const AnnotatedImage& image(int index) const { return images_.at(index); }
  int indexOf(const std::string& file) const;  // -1 when absent
  const std::vector<std::string>& keypointNames() const { return names_; }
  const std::string& objectName() const { return objectName_; }

  void setLabel(int image, int keypoint, const KeypointLabel& label);
  void setImageSize(int image, int width, int height);
  // Images with at least one labelled keypoint.
  int labeledImages() const { return labeledImages_; }
  // The first image after `from` (wrapping) with no label; -1 when all have labels.
  int nextUnlabeled(int from) const;

  // The validation split: a stable 20 % of file names (FNV-1a hash), so it
  // does not change when images are added.
  static Split splitFor(const std::string& file);

 private:
  std::string objectName_;
  std::vector<std::string> names_;
  int keypointCount_ = 0;
  std::vector<AnnotatedImage> images_;
  std::unordered_map<std::string, int> indexByFile_;
  int labeledImages_ = 0;
  int nextId_ = 1;
};

}  // namespace hyperservo
