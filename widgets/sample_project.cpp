#include "sample_project.h"

#include "data/annotations.h"
#include "qt_image.h"
#include "render/renderer.h"
#include "scene/episode_sampler.h"
#include "util/errors.h"
#include "util/resources.h"

#include <QDir>
#include <QFile>
#include <QImage>

#include <filesystem>

namespace hyperservo {

Project createSampleProject(const QString& folder, const std::string& objectName) {
  Project project =
      Project::create(folder.toStdString(), ObjectModel::loadByNameOrPath(objectName), CameraModel::defaultCamera());
  const EpisodeSampler sampler(project.object, project.camera, ProtocolConfig::simulation(), 2024);
  AnnotationSet annotations(project.object);
  Renderer renderer(project.camera);
  for (int i = 0; i < 8; ++i) {
    const EpisodeSpec spec = sampler.episode(i);
    const Projection projection = projectPoints(project.camera, spec.oMc0, project.object.points());
    const QString name = QString("view_%1.png").arg(i, 4, 10, QChar('0'));
    renderer.setScene(buildScene(project.object, {SceneKind::Lab, static_cast<std::uint64_t>(1000 + i), {}}));
    const QString file = QDir(QString::fromStdString(project.imagesDir())).filePath(name);
    if (!toQImage(renderer.render(spec.oMc0)).save(file)) {
      throw InputError(file.toStdString() + ": cannot write the sample view");
    }
    const int index = annotations.addImage(name.toStdString(), project.camera.width, project.camera.height);
    if (i < 3) {
      for (std::size_t k = 0; k < project.object.size(); ++k) {
        annotations.setLabel(index, static_cast<int>(k),
                             {projection.pixels(2 * k), projection.pixels(2 * k + 1), Visibility::Visible});
      }
    }
  }
  annotations.saveCoco(project.annotationsFile());
  // The shipped HPN-NC and stage-2 observer of the object, where there are.
  const std::string model = resourcePath("models/" + objectName + "_hpn.hsm");
  if (std::filesystem::exists(model)) {
    project.controller = "hpn";
    project.controllerModel = model;
  }
  const std::string observer = resourcePath("models/" + objectName + "_observer.hsm");
  if (std::filesystem::exists(observer)) project.observerModel = observer;
  project.save();
  return project;
}

QString ensureSampleProject() {
  const QString folder = QDir::home().filePath("HyperServo/sample_apriltag");
  if (!QFile::exists(QDir(folder).filePath("project.json"))) createSampleProject(folder);
  return folder;
}

}  // namespace hyperservo
