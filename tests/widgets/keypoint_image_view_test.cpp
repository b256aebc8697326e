// keypoint_image_view.cpp: desired rings and current discs in model colours,
// and an episode's 2D trajectories.
#include "keypoint_image_view.h"

#include "control/pbvs.h"

#include "strict_qt_test.h"

#include <QImage>
#include <QtTest>

using namespace hyperservo;

class KeypointImageViewTest : public QObject {
  Q_OBJECT
 private Q_SLOTS:
  void init() { test_support::failOnWarnings(); }
  void drawsDesiredRingsAndCurrentDiscsInModelColours();
  void drawsTheTrajectoryOfAnEpisode();
};

namespace {
StepRecord stepWith(const Eigen::VectorXd& s, const Eigen::VectorXd& sStar) {
  StepRecord r;
  r.s = s;
  r.sStar = sStar;
  return r;
}
}  // namespace

void KeypointImageViewTest::drawsDesiredRingsAndCurrentDiscsInModelColours() {
  const ObjectModel tag = ObjectModel::loadByNameOrPath("apriltag");
  KeypointImageView view;
  view.resize(640, 480);
  view.setCamera(CameraModel::defaultCamera());
  view.setObject(tag);
  Eigen::VectorXd s(8), sStar(8);
  s << 100, 100, 500, 100, 500, 400, 100, 400;
  sStar << 250, 200, 390, 200, 390, 300, 250, 300;
  view.showStep(stepWith(s, sStar));
  const QImage image = view.grab().toImage();
  QCOMPARE(view.imageToWidget({100, 100}), QPointF(100, 100));
  // A disc of the first keypoint's colour at its current position...
  QCOMPARE(image.pixelColor(100, 100), QColor(QString::fromStdString(tag.keypoints[0].color)));
  QCOMPARE(image.pixelColor(500, 400), QColor(QString::fromStdString(tag.keypoints[2].color)));
  // ...and rings at the desired ones: the centre stays white, the rim is coloured.
  QCOMPARE(image.pixelColor(250, 200), QColor(Qt::white));
  const QColor first(QString::fromStdString(tag.keypoints[0].color));
  bool rimFound = false;
  for (int x = 251; x < 270; ++x) {
    const QColor c = image.pixelColor(x, 200);
    if (std::abs(c.red() - first.red()) < 30 && std::abs(c.green() - first.green()) < 30 &&
        std::abs(c.blue() - first.blue()) < 30) {
      rimFound = true;
    }
  }
  QVERIFY(rimFound);
  // Far from every keypoint the image is blank.
  QCOMPARE(image.pixelColor(320, 50), QColor(Qt::white));
}

void KeypointImageViewTest::drawsTheTrajectoryOfAnEpisode() {
  const ObjectModel tag = ObjectModel::loadByNameOrPath("apriltag");
  const CameraModel camera = CameraModel::defaultCamera();
  EpisodeRunner runner(tag, camera, ProtocolConfig::simulation());
  EpisodeSpec spec;
  spec.oMd = lookAt({0.0, 0.0, 0.15}, {0, 0, 0}, 0.0);
  spec.oMc0 = lookAt({0.03, 0.02, 0.3}, {0, 0, 0}, 0.5);
  PbvsController pbvs(0.4);
  const EpisodeResult result = runner.run(spec, pbvs, {0.0, true});
  QVERIFY(result.success);

  KeypointImageView view;
  view.resize(640, 480);
  view.setCamera(camera);
  view.setObject(tag);
  const QImage blank = view.grab().toImage();
  for (const StepRecord& step : result.trajectory) view.showStep(step);
  const QImage drawn = view.grab().toImage();
  // Midway along the first keypoint's path there is ink that was not there before.
  const StepRecord& mid = result.trajectory[result.trajectory.size() / 3];
  const QPoint p = view.imageToWidget({mid.s(0), mid.s(1)}).toPoint();
  bool inked = false;
  for (int dx = -2; dx <= 2; ++dx)
    for (int dy = -2; dy <= 2; ++dy)
      if (drawn.pixelColor(p + QPoint(dx, dy)) != blank.pixelColor(p + QPoint(dx, dy))) inked = true;
  QVERIFY(inked);
}

QTEST_MAIN(KeypointImageViewTest)
#include "keypoint_image_view_test.moc"
