#pragma once
// The Servo page's 3D view of the simulated scene: the table (z = 0), the
// object's collision box and keypoints, the current and desired camera
// frusta and the camera trajectories, seen by an orbiting viewer.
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
// Left drag orbits, the wheel zooms; Shift + left drag moves the desired
// camera parallel to the screen and Shift + wheel along its optical axis.

#include "geometry/camera.h"
#include "geometry/se3.h"
#include "scene/object_model.h"

#include <QColor>
#include <QImage>
#include <QString>
#include <QVector>
#include <QWidget>

#include <optional>
#include <vector>

class QPainter;

namespace hyperservo {

struct SceneTrajectory {
  std::vector<Eigen::Vector3d> positions;  // camera origins, object frame
  QColor color;
  QString label;
};

class SceneView3D : public QWidget {
  Q_OBJECT
 public:
  explicit SceneView3D(QWidget* parent = nullptr);

  void setScene(const ObjectModel& object, const CameraModel& camera);
  void setDesiredPose(const Pose& oMd);
  const Pose& desiredPose() const { return oMd_; }
  void setCurrentPose(const std::optional<Pose>& oMc);
  void setTrajectories(const std::vector<SceneTrajectory>& trajectories);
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

  QWidget* surface_ = nullptr;
  bool openGl_ = false;
  ObjectModel object_;
  CameraModel camera_;
  Pose oMd_ = Pose::Identity();
  std::optional<Pose> oMc_;
  std::vector<SceneTrajectory> trajectories_;
  Eigen::Vector3d target_ = Eigen::Vector3d::Zero();
  double azimuth_ = -0.9, elevation_ = 0.45, distance_ = 1.0;  // radians, metres
  bool desiredEditable_ = true;
  enum class Drag { None, Orbit, Desired } drag_ = Drag::None;
  QPointF lastMouse_;
};

}  // namespace hyperservo
