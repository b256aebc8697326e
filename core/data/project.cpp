#include "data/project.h"

#include "render/image.h"
#include "util/errors.h"
#include "util/json_io.h"

#include <algorithm>
#include <filesystem>

namespace hyperservo {

namespace fs = std::filesystem;

namespace {
constexpr char kFormat[] = "hyperservo-project";
}  // namespace

std::string Project::projectFile() const { return (fs::path(folder) / "project.json").string(); }
std::string Project::imagesDir() const { return (fs::path(folder) / "images").string(); }
std::string Project::annotationsFile() const { return (fs::path(folder) / "annotations.json").string(); }
std::string Project::runsDir(const std::string& stage) const { return (fs::path(folder) / "runs" / stage).string(); }

std::string Project::controllerModelPath() const {
  if (controllerModel.empty()) return "";
  const fs::path modelPath(controllerModel);
  return modelPath.is_absolute() ? modelPath.string() : (fs::path(folder) / modelPath).string();
}

std::string Project::observerModelPath() const {
  if (observerModel.empty()) return "";
  const fs::path modelPath(observerModel);
  return modelPath.is_absolute() ? modelPath.string() : (fs::path(folder) / modelPath).string();
}

Project Project::create(const std::string& folder, const ObjectModel& object, const CameraModel& camera) {
  Project project;
  project.folder = folder;
  project.object = object;
  project.camera = camera;
  if (fs::exists(project.projectFile())) {
    throw InputError(project.projectFile() + ": a project already exists here; open it instead");
  }
  std::error_code error;
  for (const std::string& dir : {project.imagesDir(), (fs::path(folder) / "runs").string()}) {
    fs::create_directories(dir, error);
    if (error) throw InputError(dir + ": cannot create folder: " + error.message());
  }
  project.save();
  return project;
}

void Project::save() const {
  nlohmann::json document = {{"format", kFormat},
                             {"version", 1},
                             {"object", object.toJson()},
                             {"camera", camera.toJsonObject()},
                             {"controller", {{"name", controller}, {"model", controllerModel}}}};
  if (!observerModel.empty()) document["observer"] = {{"model", observerModel}};
  writeFileAtomically(projectFile(), document.dump(2) + "\n");
}

Project Project::open(const std::string& folder) {
  Project project;
  project.folder = folder;
  const std::string file = project.projectFile();
  if (!fs::exists(file)) throw InputError(folder + ": not a HyperServo project (no project.json)");
  const JsonDocument doc = JsonDocument::load(file);
  const JsonField root = doc.root();
  root.requireObject();
  if (root.string("format") != kFormat) root.member("format").fail(std::string("expected \"") + kFormat + "\"");
  project.object = ObjectModel::parse(root.member("object").raw(), file);
  project.camera = CameraModel::parse(root.member("camera"));
  if (root.has("controller")) {
    const JsonField controller = root.member("controller");
    project.controller = controller.string("name");
    if (controller.has("model")) project.controllerModel = controller.string("model");
  }
  if (root.has("observer")) project.observerModel = root.member("observer").string("model");
  return project;
}

std::vector<std::string> Project::listImages() const {
  std::vector<std::string> files;
  std::error_code error;
  for (fs::recursive_directory_iterator it(imagesDir(), error), end; !error && it != end; it.increment(error)) {
    if (it->is_regular_file() && isImageFileName(it->path().string())) {
      files.push_back(fs::relative(it->path(), imagesDir()).generic_string());
    }
  }
  std::sort(files.begin(), files.end());
  return files;
}

}  // namespace hyperservo
