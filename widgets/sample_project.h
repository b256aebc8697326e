#pragma once
// A small sample project for first runs, demos and headless screenshots: an
// object, eight views of it rendered (lab scenes) from sampled camera poses,
// three of them labelled with their exact projections, and the shipped
// controller and observer.

#include "data/project.h"

#include <QString>

namespace hyperservo {

// Creates the project in `folder` (which must not hold one yet).
Project createSampleProject(const QString& folder, const std::string& objectName = "apriltag");
// ~/HyperServo/sample_apriltag, made the first time it is asked for; its folder.
QString ensureSampleProject();

}  // namespace hyperservo
