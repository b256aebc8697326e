#pragma once
// A small sample project for first runs, demos and headless screenshots: an
// object, eight synthetic camera views of it drawn from sampled poses, three
// of them labelled with their exact projections, and the shipped controller.
//
// The views are line drawings made with QPainter (the object's outline and
// keypoints over a table texture), a stand-in until the OSMesa renderer of the
// observer issue draws real images.

#include "data/project.h"

#include <QString>

namespace hyperservo {

// Creates the project in `folder` (which must not hold one yet).
Project createSampleProject(const QString& folder, const std::string& objectName = "apriltag");
// ~/HyperServo/sample_apriltag, made the first time it is asked for; its folder.
QString ensureSampleProject();

}  // namespace hyperservo
