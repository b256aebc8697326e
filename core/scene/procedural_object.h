#pragma once
// Objects nobody defined: random keypoint sets with the proportions of the
// small parts people servo on (issue 31's stage 1 draws one per episode), so a
// controller conditioned on the object's 3D keypoints meets a new one each time.
//
//   const ObjectModel part = proceduralObject(streamSeed(seed, episode, 7));
//   // 3 to 8 keypoints, planar or not, no two within 1 cm, no three on a line

#include <cstdint>

#include "scene/object_model.h"

namespace hyperservo {

struct ProceduralObjectOptions {
  int minKeypoints = 3, maxKeypoints = 8;
  double minExtent = 0.03, maxExtent = 0.15;  // m, the larger side of the keypoints' footprint
  double maxHeight = 0.05;                    // m, above the table, for non-planar objects
  double planarShare = 0.5;                   // the share of objects with every keypoint on the table
  double minSpacing = 0.01;                   // m, between any two keypoints
  // m: no keypoint closer than this to the line through two others, so no three
  // are (nearly) collinear, where a pose is hard to recover from their image.
  double minOffLine = 0.004;
};

// The same seed gives the same object. Throws std::invalid_argument for options
// no object can meet (a range upside down, or too many keypoints for the spacing).
ObjectModel proceduralObject(std::uint64_t seed, const ProceduralObjectOptions& options = {});

// The options as JSON, for a model's and a run's metadata.
nlohmann::json proceduralOptionsJson(const ProceduralObjectOptions& options);

// Whether `object` meets the options' rules: keypoint count, extent, height,
// spacing and collinearity (what proceduralObject guarantees).
bool meetsProceduralRules(const ObjectModel& object, const ProceduralObjectOptions& options = {},
                          std::string* why = nullptr);

}  // namespace hyperservo
