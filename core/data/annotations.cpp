#include "data/annotations.h"

#include "util/errors.h"
#include "util/hash.h"
#include "util/json_io.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace hyperservo {

const char* splitName(Split split) { return split == Split::Train ? "train" : "val"; }

int AnnotatedImage::labeledCount() const {
  return static_cast<int>(
      std::count_if(keypoints.begin(), keypoints.end(), [](const KeypointLabel& label) { return label.labeled(); }));
}

AnnotationSet::AnnotationSet(const ObjectModel& object)
    : objectName_(object.name), keypointCount_(static_cast<int>(object.size())) {
  for (const Keypoint& k : object.keypoints) names_.push_back(k.name);
}

Split AnnotationSet::splitFor(const std::string& file) {
  return fnv1a(file.data(), file.size()) % 5 == 0 ? Split::Validation : Split::Train;
}

int AnnotationSet::addImage(const std::string& file, int width, int height) {
  if (const int existing = indexOf(file); existing >= 0) return existing;
  AnnotatedImage image;
  image.id = nextId_++;
  image.file = file;
  image.width = width;
  image.height = height;
  image.split = splitFor(file);
  image.keypoints.assign(keypointCount_, KeypointLabel{});
  images_.push_back(std::move(image));
  indexByFile_[file] = size() - 1;
  return size() - 1;
}

int AnnotationSet::indexOf(const std::string& file) const {
  const auto it = indexByFile_.find(file);
  return it == indexByFile_.end() ? -1 : it->second;
}

void AnnotationSet::setLabel(int imageIndex, int keypoint, const KeypointLabel& label) {
  AnnotatedImage& image = images_.at(imageIndex);
  KeypointLabel& slot = image.keypoints.at(keypoint);
  const bool wasLabeled = image.labeledCount() > 0;
  slot = label;
  if (!slot.labeled()) slot.u = slot.v = 0.0;
  const bool isLabeled = image.labeledCount() > 0;
  labeledImages_ += static_cast<int>(isLabeled) - static_cast<int>(wasLabeled);
}

void AnnotationSet::setImageSize(int imageIndex, int width, int height) {
  images_.at(imageIndex).width = width;
  images_.at(imageIndex).height = height;
}

int AnnotationSet::nextUnlabeled(int from) const {
  for (int step = 1; step <= size(); ++step) {
    const int index = ((from + step) % size() + size()) % size();
    if (images_[index].labeledCount() == 0) return index;
  }
  return -1;
}

int AnnotationSet::merge(const AnnotationSet& other) {
  if (other.names_ != names_) {
    throw InputError("the imported keypoints do not match the project's object");
  }
  int changed = 0;
  for (const AnnotatedImage& theirs : other.images_) {
    const int index = addImage(theirs.file, theirs.width, theirs.height);
    bool differs = false;
    for (int k = 0; k < keypointCount_; ++k) {
      if (images_[index].keypoints[k] != theirs.keypoints[k]) {
        setLabel(index, k, theirs.keypoints[k]);
        differs = true;
      }
    }
    changed += differs;
  }
  return changed;
}

nlohmann::json AnnotationSet::toCoco() const {
  nlohmann::json images = nlohmann::json::array();
  nlohmann::json annotations = nlohmann::json::array();
  int annotationId = 1;
  for (const AnnotatedImage& image : images_) {
    images.push_back({{"id", image.id},
                      {"file_name", image.file},
                      {"width", image.width},
                      {"height", image.height},
                      {"split", splitName(image.split)}});
    const int labeled = image.labeledCount();
    if (labeled == 0) continue;
    nlohmann::json triplets = nlohmann::json::array();
    double minU = std::numeric_limits<double>::infinity(), minV = minU, maxU = -minU, maxV = -minU;
    for (const KeypointLabel& k : image.keypoints) {
      triplets.push_back(k.u);
      triplets.push_back(k.v);
      triplets.push_back(static_cast<int>(k.visibility));
      if (!k.labeled()) continue;
      minU = std::min(minU, k.u), maxU = std::max(maxU, k.u);
      minV = std::min(minV, k.v), maxV = std::max(maxV, k.v);
    }
    const double boxWidth = maxU - minU, boxHeight = maxV - minV;
    annotations.push_back({{"id", annotationId++},
                           {"image_id", image.id},
                           {"category_id", 1},
                           {"keypoints", triplets},
                           {"num_keypoints", labeled},
                           {"bbox", {minU, minV, boxWidth, boxHeight}},
                           {"area", boxWidth * boxHeight},
                           {"iscrowd", 0}});
  }
  return {{"info", {{"description", "HyperServo keypoint annotations"}, {"version", "1.0"}}},
          {"images", images},
          {"annotations", annotations},
          {"categories",
           {{{"id", 1},
             {"name", objectName_},
             {"supercategory", "object"},
             {"keypoints", names_},
             {"skeleton", nlohmann::json::array()}}}}};
}

void AnnotationSet::saveCoco(const std::string& file) const { writeFileAtomically(file, toCoco().dump(1) + "\n"); }

AnnotationSet AnnotationSet::loadCoco(const std::string& file, const ObjectModel& object) {
  const JsonDocument doc = JsonDocument::load(file);
  return fromCoco(doc.root().raw(), object, file);
}

AnnotationSet AnnotationSet::fromCoco(const nlohmann::json& coco, const ObjectModel& object, const std::string& file) {
  const JsonField root(coco, file, "");
  root.requireObject();
  AnnotationSet set(object);

  // The category's keypoint names decide the order; they must name the object's keypoints.
  const JsonField categories = root.member("categories");
  if (categories.arraySize() != 1) categories.fail("expected exactly one category (the object)");
  const JsonField category = categories.element(0);
  const JsonField names = category.member("keypoints");
  const std::size_t count = names.arraySize();
  std::vector<int> toModel(count, -1);
  for (std::size_t i = 0; i < count; ++i) {
    const std::string name = names.element(i).asString();
    const auto it = std::find(set.names_.begin(), set.names_.end(), name);
    if (it == set.names_.end()) names.element(i).fail("keypoint \"" + name + "\" is not in object " + object.name);
    toModel[i] = static_cast<int>(it - set.names_.begin());
    if (std::count(toModel.begin(), toModel.begin() + i, toModel[i]))
      names.element(i).fail("duplicate keypoint \"" + name + "\"");
  }
  if (count != object.size()) {
    names.fail("has " + std::to_string(count) + " keypoints, object " + object.name + " has " +
               std::to_string(object.size()));
  }
  const int categoryId = category.has("id") ? static_cast<int>(category.number("id")) : 1;

  const JsonField images = root.member("images");
  std::unordered_map<long, int> indexById;
  for (std::size_t i = 0; i < images.arraySize(); ++i) {
    const JsonField image = images.element(i);
    const long id = static_cast<long>(image.number("id"));
    const std::string name = image.string("file_name");
    if (name.empty()) image.member("file_name").fail("must not be empty");
    if (indexById.count(id)) image.member("id").fail("duplicate image id " + std::to_string(id));
    if (set.indexOf(name) >= 0) image.member("file_name").fail("duplicate file name \"" + name + "\"");
    const int index = set.addImage(name, image.positiveInteger("width"), image.positiveInteger("height"));
    set.images_[index].id = static_cast<int>(id);
    set.nextId_ = std::max(set.nextId_, static_cast<int>(id) + 1);
    if (image.has("split")) {
      const std::string split = image.string("split");
      if (split != "train" && split != "val") image.member("split").fail("expected \"train\" or \"val\"");
      set.images_[index].split = split == "val" ? Split::Validation : Split::Train;
    }
    indexById[id] = index;
  }

  if (root.has("annotations")) {
    const JsonField annotations = root.member("annotations");
    for (std::size_t a = 0; a < annotations.arraySize(); ++a) {
      const JsonField annotation = annotations.element(a);
      if (annotation.has("category_id") && static_cast<int>(annotation.number("category_id")) != categoryId) continue;
      const long imageId = static_cast<long>(annotation.number("image_id"));
      const auto it = indexById.find(imageId);
      if (it == indexById.end()) annotation.member("image_id").fail("no image has id " + std::to_string(imageId));
      if (set.images_[it->second].labeledCount() > 0) {
        annotation.member("image_id")
            .fail("image " + std::to_string(imageId) +
                  " has a second annotation; "
                  "one object instance per image is supported");
      }
      const std::vector<double> triplets = annotation.numbers("keypoints", 3 * count);
      for (std::size_t i = 0; i < count; ++i) {
        const double vis = triplets[3 * i + 2];
        if (vis != 0 && vis != 1 && vis != 2) {
          annotation.member("keypoints").element(3 * i + 2).fail("visibility must be 0, 1 or 2");
        }
        KeypointLabel label{triplets[3 * i], triplets[3 * i + 1], static_cast<Visibility>(static_cast<int>(vis))};
        set.setLabel(it->second, toModel[i], label);
      }
    }
  }
  return set;
}

}  // namespace hyperservo
