#include "scene_view_3d.h"

#include <QGuiApplication>
#include <QMouseEvent>
#include <QOpenGLWidget>
#include <QPainter>
#include <QVBoxLayout>
#include <QWheelEvent>

#include <algorithm>
#include <cmath>

namespace hyperservo {

namespace {

// Both surfaces only forward painting to the view; mouse input goes to the view.
class GlSurface : public QOpenGLWidget {
 public:
  explicit GlSurface(SceneView3D* view) : QOpenGLWidget(view), view_(view) {
    setAttribute(Qt::WA_TransparentForMouseEvents);
  }

 protected:
  void paintGL() override {
    QPainter painter(this);
    view_->paintScene(painter, size());
  }

 private:
  SceneView3D* view_;
};

class SoftwareSurface : public QWidget {
 public:
  explicit SoftwareSurface(SceneView3D* view) : QWidget(view), view_(view) {
    setAttribute(Qt::WA_TransparentForMouseEvents);
    setAttribute(Qt::WA_OpaquePaintEvent);
  }

 protected:
  void paintEvent(QPaintEvent*) override {
    QPainter painter(this);
    view_->paintScene(painter, size());
  }

 private:
  SceneView3D* view_;
};

bool openGlAvailable() {
  const QString platform = QGuiApplication::platformName();
  return platform != "offscreen" && platform != "minimal" && qEnvironmentVariableIsEmpty("HYPERSERVO_SOFTWARE_3D");
}

}  // namespace

SceneView3D::SceneView3D(QWidget* parent) : QWidget(parent) {
  openGl_ = openGlAvailable();
  surface_ = openGl_ ? static_cast<QWidget*>(new GlSurface(this)) : new SoftwareSurface(this);
  auto* layout = new QVBoxLayout(this);
  layout->setContentsMargins(0, 0, 0, 0);
  layout->addWidget(surface_);
  setMinimumSize(240, 180);
  setFocusPolicy(Qt::StrongFocus);
}

void SceneView3D::setScene(const ObjectModel& object, const CameraModel& camera) {
  object_ = object;
  camera_ = camera;
  // Look at the middle of the servoing volume, above the object.
  target_ = object.centroid() + Eigen::Vector3d(0, 0, 0.12);
  refresh();
}

void SceneView3D::setDesiredPose(const Pose& oMd) {
  oMd_ = oMd;
  refresh();
}

void SceneView3D::setCurrentPose(const std::optional<Pose>& oMc) {
  oMc_ = oMc;
  refresh();
}

void SceneView3D::setTrajectories(const std::vector<SceneTrajectory>& trajectories) {
  trajectories_ = trajectories;
  refresh();
}

void SceneView3D::refresh() { surface_->update(); }

SceneView3D::View SceneView3D::view(const QSize& size) const {
  View v;
  const Eigen::Vector3d direction(std::cos(elevation_) * std::cos(azimuth_), std::cos(elevation_) * std::sin(azimuth_),
                                  std::sin(elevation_));
  v.eye = target_ + distance_ * direction;
  v.forward = (target_ - v.eye).normalized();
  v.right = v.forward.cross(Eigen::Vector3d::UnitZ()).normalized();
  v.up = v.right.cross(v.forward);
  v.size = QSizeF(size);
  v.focal = size.height() / (2.0 * std::tan(0.5 * 45.0 * M_PI / 180.0));
  return v;
}

std::optional<QPointF> SceneView3D::project(const View& v, const Eigen::Vector3d& p) const {
  const Eigen::Vector3d d = p - v.eye;
  const double depth = d.dot(v.forward);
  if (depth < 1e-3) return std::nullopt;
  return QPointF(v.size.width() / 2.0 + v.focal * d.dot(v.right) / depth,
                 v.size.height() / 2.0 - v.focal * d.dot(v.up) / depth);
}

QImage SceneView3D::renderImage(const QSize& size) const {
  QImage image(size, QImage::Format_RGB32);
  QPainter painter(&image);
  paintScene(painter, size);
  return image;
}

void SceneView3D::paintScene(QPainter& painter, const QSize& size) const {
  const View v = view(size);
  painter.setRenderHint(QPainter::Antialiasing);
  QLinearGradient sky(0, 0, 0, size.height());
  sky.setColorAt(0, QColor(58, 62, 70));
  sky.setColorAt(1, QColor(28, 30, 34));
  painter.fillRect(QRect(QPoint(0, 0), size), sky);

  auto line = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    const auto pa = project(v, a), pb = project(v, b);
    if (pa && pb) painter.drawLine(*pa, *pb);
  };

  // Table: a 10 cm grid over the workspace at z = 0.
  painter.setPen(QPen(QColor(95, 100, 110), 1.0));
  for (int i = -4; i <= 4; ++i) {
    const double c = 0.1 * i;
    const Eigen::Vector3d o(target_.x(), target_.y(), 0.0);
    line(o + Eigen::Vector3d(c, -0.4, 0), o + Eigen::Vector3d(c, 0.4, 0));
    line(o + Eigen::Vector3d(-0.4, c, 0), o + Eigen::Vector3d(0.4, c, 0));
  }
  // Object frame axes (5 cm).
  const std::pair<Eigen::Vector3d, QColor> axes[] = {{Eigen::Vector3d::UnitX(), QColor(220, 70, 70)},
                                                     {Eigen::Vector3d::UnitY(), QColor(70, 200, 70)},
                                                     {Eigen::Vector3d::UnitZ(), QColor(80, 120, 240)}};
  for (const auto& [axis, color] : axes) {
    painter.setPen(QPen(color, 2.0));
    line(Eigen::Vector3d::Zero(), 0.05 * axis);
  }
  // The object's collision box.
  painter.setPen(QPen(QColor(200, 200, 200), 1.5));
  const Eigen::Vector3d lo = object_.collisionMin, hi = object_.collisionMax;
  for (int e = 0; e < 12; ++e) {
    // The 12 box edges: for each axis, the 4 edges along it.
    const int axis = e / 4, a = (e % 4) & 1, b = ((e % 4) >> 1) & 1;
    Eigen::Vector3d p = lo, q = lo;
    const int o1 = (axis + 1) % 3, o2 = (axis + 2) % 3;
    p(o1) = q(o1) = a ? hi(o1) : lo(o1);
    p(o2) = q(o2) = b ? hi(o2) : lo(o2);
    p(axis) = lo(axis);
    q(axis) = hi(axis);
    line(p, q);
  }

  // Trajectories of the camera origin.
  for (const SceneTrajectory& t : trajectories_) {
    painter.setPen(QPen(t.color, 2.0));
    for (std::size_t i = 1; i < t.positions.size(); ++i) line(t.positions[i - 1], t.positions[i]);
  }

  // Camera frusta: the image rectangle at 4 cm depth.
  auto frustum = [&](const Pose& oMc, const QPen& pen) {
    painter.setPen(pen);
    const double depth = 0.04;
    const Eigen::Vector2d corners[4] = {{0, 0}, {double(camera_.width), 0}, {double(camera_.width), double(camera_.height)},
                                        {0, double(camera_.height)}};
    Eigen::Vector3d world[4];
    for (int i = 0; i < 4; ++i) {
      const Eigen::Vector2d xy = camera_.pixelToNormalized(corners[i]);
      world[i] = oMc * Eigen::Vector3d(xy.x() * depth, xy.y() * depth, depth);
    }
    const Eigen::Vector3d origin = oMc.translation();
    for (int i = 0; i < 4; ++i) {
      line(origin, world[i]);
      line(world[i], world[(i + 1) % 4]);
    }
    // A tick on the image's top edge shows the camera's roll.
    line(0.5 * (world[0] + world[1]), 0.5 * (world[0] + world[1]) - 0.01 * oMc.linear().col(1));
  };
  QPen desiredPen(QColor(90, 220, 120), 2.0, Qt::DashLine);
  frustum(oMd_, desiredPen);
  if (oMc_) frustum(*oMc_, QPen(QColor(255, 170, 60), 2.0));

  // Keypoints in their model colours.
  painter.setPen(QPen(Qt::black, 1.0));
  for (const Keypoint& k : object_.keypoints) {
    if (const auto p = project(v, k.position)) {
      painter.setBrush(QColor(QString::fromStdString(k.color)));
      painter.drawEllipse(*p, 4.5, 4.5);
    }
  }
  painter.setBrush(Qt::NoBrush);

  // Legend.
  int y = 18;
  painter.setPen(QColor(90, 220, 120));
  painter.drawText(10, y, "desired camera (dashed)");
  if (oMc_) {
    y += 16;
    painter.setPen(QColor(255, 170, 60));
    painter.drawText(10, y, "current camera");
  }
  for (const SceneTrajectory& t : trajectories_) {
    y += 16;
    painter.setPen(t.color);
    painter.drawText(10, y, "— " + t.label);
  }
}

void SceneView3D::mousePressEvent(QMouseEvent* event) {
  lastMouse_ = event->position();
  if (event->button() != Qt::LeftButton) return;
  drag_ = (event->modifiers() & Qt::ShiftModifier) && desiredEditable_ ? Drag::Desired : Drag::Orbit;
}

void SceneView3D::mouseMoveEvent(QMouseEvent* event) {
  const QPointF delta = event->position() - lastMouse_;
  lastMouse_ = event->position();
  if (drag_ == Drag::Orbit) {
    azimuth_ -= 0.01 * delta.x();
    elevation_ = std::clamp(elevation_ + 0.01 * delta.y(), -0.2, 1.5);
    refresh();
  } else if (drag_ == Drag::Desired) {
    // Screen-parallel motion at the desired camera's distance from the viewer.
    const View v = view(surface_->size());
    const double depth = std::max(0.05, (oMd_.translation() - v.eye).dot(v.forward));
    const Eigen::Vector3d move = (delta.x() * v.right - delta.y() * v.up) * depth / v.focal;
    oMd_.translation() += move;
    refresh();
  }
}

void SceneView3D::mouseReleaseEvent(QMouseEvent*) {
  if (drag_ == Drag::Desired) Q_EMIT desiredPoseEdited();
  drag_ = Drag::None;
}

void SceneView3D::wheelEvent(QWheelEvent* event) {
  // Some platforms turn Shift + wheel into a horizontal scroll.
  const QPoint angle = event->angleDelta();
  const double steps = (angle.y() != 0 ? angle.y() : angle.x()) / 120.0;
  if ((event->modifiers() & Qt::ShiftModifier) && desiredEditable_) {
    oMd_.translation() += 0.01 * steps * oMd_.linear().col(2);  // 1 cm per notch along the optical axis
    refresh();
    Q_EMIT desiredPoseEdited();
  } else {
    distance_ = std::clamp(distance_ * std::pow(0.9, steps), 0.15, 3.0);
    refresh();
  }
  event->accept();
}

void SceneView3D::resizeEvent(QResizeEvent* event) {
  QWidget::resizeEvent(event);
  refresh();
}

}  // namespace hyperservo
