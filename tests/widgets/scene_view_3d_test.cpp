// scene_view_3d.cpp: the arm posed where the kinematics put it, the collision
// world's bodies, trajectories drawn in their colours, and Shift + wheel moving
// the desired camera along its optical axis only when it may be edited.
#include "scene_view_3d.h"

#include <QSignalSpy>
#include <QWheelEvent>
#include <QtTest>

#include "robot/workcell.h"
#include "strict_qt_test.h"

using namespace hyperservo;

class SceneView3DTest : public QObject {
  Q_OBJECT
 private Q_SLOTS:
  void init() { test_support::failOnWarnings(); }
  void theArmsCameraIsWhereTheKinematicsPutIt();
  void drawsTheCollisionWorldAndTrajectoriesInTheirColours();
  void shiftWheelMovesTheDesiredCameraOnlyWhenEditable();
};

namespace {

void shiftWheel(QWidget& widget, int notches) {
  const QPointF centre(widget.width() / 2.0, widget.height() / 2.0);
  QWheelEvent wheel(centre, widget.mapToGlobal(centre), QPoint(), QPoint(0, 120 * notches), Qt::NoButton,
                    Qt::ShiftModifier, Qt::NoScrollPhase, false);
  QCoreApplication::sendEvent(&widget, &wheel);
}

int pixelsOfColour(const QImage& image, const QColor& colour) {
  int count = 0;
  for (int y = 0; y < image.height(); ++y)
    for (int x = 0; x < image.width(); ++x) {
      const QColor pixel = image.pixelColor(x, y);
      if (std::abs(pixel.red() - colour.red()) + std::abs(pixel.green() - colour.green()) +
              std::abs(pixel.blue() - colour.blue()) <
          30)
        ++count;
    }
  return count;
}

}  // namespace

void SceneView3DTest::theArmsCameraIsWhereTheKinematicsPutIt() {
  const Workcell cell = Workcell::standard();
  Joints joints = Ur5Kinematics::lookingDown();
  joints(1) += 0.2;
  const SceneArm arm = armInObject(joints, cell);
  QVERIFY(arm.oMc.isApprox(cell.cameraInObject(Ur5Kinematics().forward(joints)), 1e-9));
  QVERIFY(arm.oMjoints[0].isApprox(cell.bMo.inverse(), 1e-12));
}

void SceneView3DTest::drawsTheCollisionWorldAndTrajectoriesInTheirColours() {
  SceneView3D view;
  view.setScene(ObjectModel::loadByNameOrPath("charging_port"), CameraModel::defaultCamera());
  QVERIFY(!view.collisionBodies().empty());
  const QColor magenta(255, 0, 255);
  const QImage before = view.renderImage(QSize(640, 420));
  std::vector<Eigen::Vector3d> path;
  for (int i = 0; i <= 20; ++i) path.emplace_back(0.1 - 0.004 * i, 0.05, 0.3 - 0.005 * i);
  view.setTrajectories({{path, magenta, "hpn"}});
  const QImage after = view.renderImage(QSize(640, 420));
  QCOMPARE(pixelsOfColour(before, magenta), 0);
  QVERIFY2(pixelsOfColour(after, magenta) > 50, qPrintable(QString::number(pixelsOfColour(after, magenta))));
}

void SceneView3DTest::shiftWheelMovesTheDesiredCameraOnlyWhenEditable() {
  SceneView3D view;
  view.resize(640, 420);
  view.setScene(ObjectModel::loadByNameOrPath("apriltag"), CameraModel::defaultCamera());
  const Pose oMd = lookAt({0.02, 0.0, 0.25}, {0, 0, 0}, 0.0);
  view.setDesiredPose(oMd);
  QSignalSpy edited(&view, &SceneView3D::desiredPoseEdited);
  shiftWheel(view, 2);
  QCOMPARE(edited.count(), 1);
  const Eigen::Vector3d moved = view.desiredPose().translation() - oMd.translation();
  QVERIFY((moved - 0.02 * oMd.linear().col(2)).norm() < 1e-12);
  view.setDesiredEditable(false);
  shiftWheel(view, 2);
  QCOMPARE(edited.count(), 1);
  QVERIFY((view.desiredPose().translation() - oMd.translation() - moved).norm() < 1e-12);
}

QTEST_MAIN(SceneView3DTest)
#include "scene_view_3d_test.moc"
