#include "sample_project.h"

#include "data/annotations.h"
#include "scene/episode_sampler.h"
#include "util/resources.h"

#include <QDir>
#include <QFile>
#include <QImage>
#include <QPainter>
#include <QPainterPath>

#include <filesystem>

namespace hyperservo {

namespace {

QImage drawView(const ObjectModel& object, const CameraModel& camera, const Projection& p, std::uint64_t seed) {
  QImage image(camera.width, camera.height, QImage::Format_RGB32);
  SeededRandom random(seed);
  QPainter painter(&image);
  painter.setRenderHint(QPainter::Antialiasing);
  // A wood-like table: a warm gradient with streaks.
  QLinearGradient table(0, 0, camera.width, camera.height);
  const int tone = static_cast<int>(random.uniform(150, 200));
  table.setColorAt(0, QColor(tone, tone * 0.8, tone * 0.6));
  table.setColorAt(1, QColor(tone * 0.8, tone * 0.62, tone * 0.45));
  painter.fillRect(image.rect(), table);
  painter.setPen(QPen(QColor(0, 0, 0, 25), 2));
  for (int i = 0; i < 30; ++i) {
    const double y = random.uniform(0, camera.height);
    painter.drawLine(QPointF(0, y), QPointF(camera.width, y + random.uniform(-40, 40)));
  }
  QPolygonF outline;
  for (Eigen::Index i = 0; i + 1 < p.pixels.size(); i += 2) outline << QPointF(p.pixels(i), p.pixels(i + 1));
  if (object.name == "apriltag") {
    // The tag's outer corners are its keypoints: a black square in a white margin.
    const QPointF centre = [&] {
      QPointF c;
      for (const QPointF& q : outline) c += q;
      return c / outline.size();
    }();
    QPolygonF margin;
    for (const QPointF& q : outline) margin << centre + 1.25 * (q - centre);
    painter.setPen(Qt::NoPen);
    painter.setBrush(Qt::white);
    painter.drawPolygon(margin);
    painter.setBrush(Qt::black);
    painter.drawPolygon(outline);
  } else {
    painter.setPen(QPen(QColor(40, 40, 40), 3));
    painter.setBrush(QColor(90, 90, 95));
    painter.drawPolygon(outline);
    for (std::size_t k = 0; k < object.size(); ++k) {
      painter.setBrush(QColor(20, 20, 20));
      painter.drawEllipse(outline[static_cast<int>(k)], 6, 6);
    }
  }
  return image;
}

}  // namespace

Project createSampleProject(const QString& folder, const std::string& objectName) {
  Project project =
      Project::create(folder.toStdString(), ObjectModel::loadByNameOrPath(objectName), CameraModel::defaultCamera());
  const EpisodeSampler sampler(project.object, project.camera, ProtocolConfig::simulation(), 2024);
  AnnotationSet annotations(project.object);
  for (int i = 0; i < 8; ++i) {
    const EpisodeSpec spec = sampler.episode(i);
    const Projection p = projectPoints(project.camera, spec.oMc0, project.object.points());
    const QString name = QString("view_%1.png").arg(i, 4, 10, QChar('0'));
    drawView(project.object, project.camera, p, 1000 + i)
        .save(QDir(QString::fromStdString(project.imagesDir())).filePath(name));
    const int index = annotations.addImage(name.toStdString(), project.camera.width, project.camera.height);
    if (i < 3) {
      for (std::size_t k = 0; k < project.object.size(); ++k) {
        annotations.setLabel(index, static_cast<int>(k), {p.pixels(2 * k), p.pixels(2 * k + 1), Visibility::Visible});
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
