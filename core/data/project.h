#pragma once
// A workbench project folder (DESIGN §6):
//
//   project.json       object model, camera, the project's controller model
//   images/            the images to label
//   annotations.json   COCO keypoints
//   runs/<stage>/<timestamp>/   training runs
//
//   Project p = Project::create("my_tag", ObjectModel::loadByNameOrPath("apriltag"),
//                               CameraModel::defaultCamera());
//   Project q = Project::open("my_tag");

#include "geometry/camera.h"
#include "scene/object_model.h"

#include <string>
#include <vector>

namespace hyperservo {

struct Project {
  std::string folder;
  ObjectModel object;
  CameraModel camera = CameraModel::defaultCamera();
  // The controller the Servo page and `servo` use: a classical name, or a
  // neural one with a model file (relative paths are relative to the folder).
  std::string controller = "pbvs";
  std::string controllerModel;
  // The project's trained observer (stage 2), for predict-then-correct
  // labelling and `servo --observer neural`; empty when none.
  std::string observerModel;

  // Creates the folder layout and writes project.json; refuses a folder that
  // already holds a project.json.
  static Project create(const std::string& folder, const ObjectModel& object, const CameraModel& camera);
  // Throws InputError naming project.json and the field.
  static Project open(const std::string& folder);
  // Atomic: temporary file, then rename.
  void save() const;

  std::string projectFile() const;
  std::string imagesDir() const;
  std::string annotationsFile() const;
  std::string runsDir(const std::string& stage) const;
  // controllerModel as a path usable from the current directory ("" if none).
  std::string controllerModelPath() const;
  std::string observerModelPath() const;
  // Image files in images/ (png, jpg, jpeg, bmp), sorted by name, relative to images/.
  std::vector<std::string> listImages() const;
};

}  // namespace hyperservo
