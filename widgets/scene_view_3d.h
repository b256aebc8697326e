#pragma once
// A 3D view of the servo scene: the table and the object's box as the Bullet
// collision world holds them, the keypoints, the current and desired camera
// frusta, the camera trajectories and, when one is set, the UR5 arm with the
// camera on its flange, seen by an orbiting viewer.
//
// On a display it draws into a QOpenGLWidget; where no OpenGL context exists
// (QT_QPA_PLATFORM=offscreen, headless screenshots) the same drawing code
// paints a plain widget, so both show the same picture.
//
//   SceneView3D view;
//   view.setScene(object, camera);
//   view.setDesiredPose(oMd);
//   view.setTrajectories({{positions, QColor("orange"), "hpn"}});
//   view.setCurrentPose(oMc);
//   view.setArm(armInObject(state.q, Workcell::standard()));   // the UR5, posed by its joints
// Left drag orbits, the wheel zooms; Shift + left drag moves the desired
// camera parallel to the screen and Shift + wheel along its optical axis.

#include "geometry/camera.h"
#include "geometry/se3.h"
#include "robot/ur5_kinematics.h"
#include "robot/workcell.h"
#include "scene/collision_scene.h"
#include "scene/object_model.h"

#include <QColor>
#include <QImage>
#include <QString>
#include <QVector>
#include <QWidget>

#include <array>
#include <chrono>
#include <optional>
#include <vector>

class QPainter;

namespace hyperservo {

struct SceneTrajectory {
  std::vector<Eigen::Vector3d> positions;  // camera origins, object frame
  QColor color;
  QString label;
};

// The UR5 in the object frame: its base, the frame after each joint (the
// last is the flange) and the camera on the flange.
struct SceneArm {
  std::array<Pose, 7> oMjoints;
  Pose oMc = Pose::Identity();
};
SceneArm armInObject(const Joints& q, const Workcell& cell);

class SceneView3D : public QWidget {
  Q_OBJECT
 public:
  explicit SceneView3D(QWidget* parent = nullptr);

  void setScene(const ObjectModel& object, const CameraModel& camera);
  void setDesiredPose(const Pose& oMd);
  const Pose& desiredPose() const { return oMd_; }
  void setCurrentPose(const std::optional<Pose>& oMc);
  void setTrajectories(const std::vector<SceneTrajectory>& trajectories);
  // The arm to draw (nullopt: none). The view zooms out to show it whole the first time one is set.
  void setArm(const std::optional<SceneArm>& arm);
  bool showsArm() const { return arm_.has_value(); }
  const std::optional<SceneArm>& arm() const { return arm_; }
  const std::vector<CollisionBody>& collisionBodies() const { return bodies_; }
  // Frames drawn on screen, and their rate over the last second (frames per second).
  long framesDrawn() const { return framesDrawn_; }
  double frameRate() const;
  void countFrame() const;  // the on-screen surfaces call this once per drawn frame
  void setDesiredEditable(bool editable) { desiredEditable_ = editable; }
  // True when drawing through OpenGL, false for the software fallback.
  bool usesOpenGl() const { return openGl_; }

  // The picture at any size, independent of the screen (PNG export, tests).
  QImage renderImage(const QSize& size) const;
  // Draws the scene; both surfaces call this.
  void paintScene(QPainter& painter, const QSize& size) const;

  QSize sizeHint() const override { return {640, 420}; }

 Q_SIGNALS:
  // The user moved the desired camera (Shift + drag or Shift + wheel).
  void desiredPoseEdited();

 protected:
  void mousePressEvent(QMouseEvent* event) override;
  void mouseMoveEvent(QMouseEvent* event) override;
  void mouseReleaseEvent(QMouseEvent* event) override;
  void wheelEvent(QWheelEvent* event) override;
  void resizeEvent(QResizeEvent* event) override;

 private:
  struct View {
    Eigen::Vector3d eye, right, up, forward;
    double focal = 1.0;
    QSizeF size;
  };
  View view(const QSize& size) const;
  std::optional<QPointF> project(const View& v, const Eigen::Vector3d& p) const;
  void refresh();
  void paintArm(QPainter& painter, const View& v) const;
  void paintBodies(QPainter& painter, const View& v) const;

  QWidget* surface_ = nullptr;
  bool openGl_ = false;
  ObjectModel object_;
  CameraModel camera_;
  Pose oMd_ = Pose::Identity();
  std::optional<Pose> oMc_;
  std::vector<SceneTrajectory> trajectories_;
  std::vector<CollisionBody> bodies_;
  std::optional<SceneArm> arm_;
  bool armFramed_ = false;  // the view zoomed out once to show the arm
  mutable long framesDrawn_ = 0;
  mutable std::vector<std::chrono::steady_clock::time_point> recentFrames_;
  Eigen::Vector3d target_ = Eigen::Vector3d::Zero();
  double azimuth_ = -0.9, elevation_ = 0.45, distance_ = 1.0;  // radians, metres
  bool desiredEditable_ = true;
  enum class Drag { None, Orbit, Desired } drag_ = Drag::None;
  QPointF lastMouse_;
};

}  // namespace hyperservo
