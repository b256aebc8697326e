#pragma once
// DeepLabCut's labelled data (labeled-data/VIDEO/CollectedData_SCORER.csv)
// read into an AnnotationSet, so a DeepLabCut project's labels join ours.
//
//   AnnotationSet labels = loadDeepLabCutCsv("CollectedData_alice.csv", object, project.imagesDir());
//   annotations.merge(labels);

#include "data/annotations.h"

#include <string>

namespace hyperservo {

// Header rows scorer, bodyparts, coords (x, y per body part); one index column
// ("labeled-data/VIDEO/img001.png", DeepLabCut before 2.2) or three
// ("labeled-data", VIDEO, img001.png). Body parts are matched to the object's
// keypoints by name; an empty or NaN x/y is unlabelled, a number visible
// (DeepLabCut has no occluded state). Images are named by their file name and
// must be in `imagesDir` (the project's images/), which gives their sizes.
// Throws InputError naming the file, row and column.
AnnotationSet loadDeepLabCutCsv(const std::string& file, const ObjectModel& object, const std::string& imagesDir);

}  // namespace hyperservo
