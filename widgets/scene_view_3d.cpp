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
    view_->countFrame();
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
    view_->countFrame();
  }

 private:
  SceneView3D* view_;
};

bool openGlAvailable() {
  const QString platform = QGuiApplication::platformName();
  return platform != "offscreen" && platform != "minimal" && qEnvironmentVariableIsEmpty("HYPERSERVO_SOFTWARE_3D");
}

}  // namespace

SceneArm armInObject(const Joints& q, const Workcell& cell) {
  SceneArm arm;
  const std::array<Pose, 7> bMj = Ur5Kinematics().jointFrames(q);
  const Pose oMb = cell.bMo.inverse();
  for (std::size_t i = 0; i < bMj.size(); ++i) arm.oMjoints[i] = oMb * bMj[i];
  arm.oMc = arm.oMjoints[6] * cell.eMc;
  return arm;
}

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
  bodies_ = CollisionScene(object).staticBodies();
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

void SceneView3D::setArm(const std::optional<SceneArm>& arm) {
  if (arm && !armFramed_) {
    // Show the whole arm the first time: look between its base and the object, from further away.
    target_ = 0.5 * (arm->oMjoints[0].translation() + object_.centroid()) + Eigen::Vector3d(0, 0, 0.2);
    distance_ = std::max(distance_, 1.9);
    armFramed_ = true;
  }
  arm_ = arm;
  refresh();
}

void SceneView3D::countFrame() const {
  ++framesDrawn_;
  const auto now = std::chrono::steady_clock::now();
  recentFrames_.push_back(now);
  while (!recentFrames_.empty() && now - recentFrames_.front() > std::chrono::seconds(1))
    recentFrames_.erase(recentFrames_.begin());
}

double SceneView3D::frameRate() const {
  if (recentFrames_.size() < 2) return 0.0;
  const double span = std::chrono::duration<double>(recentFrames_.back() - recentFrames_.front()).count();
  return span > 0 ? (recentFrames_.size() - 1) / span : 0.0;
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

  paintBodies(painter, v);
  // Object frame axes (5 cm).
  const std::pair<Eigen::Vector3d, QColor> axes[] = {{Eigen::Vector3d::UnitX(), QColor(220, 70, 70)},
                                                     {Eigen::Vector3d::UnitY(), QColor(70, 200, 70)},
                                                     {Eigen::Vector3d::UnitZ(), QColor(80, 120, 240)}};
  for (const auto& [axis, color] : axes) {
    painter.setPen(QPen(color, 2.0));
    line(Eigen::Vector3d::Zero(), 0.05 * axis);
  }
  if (arm_) paintArm(painter, v);

  // Trajectories of the camera origin.
  for (const SceneTrajectory& t : trajectories_) {
    painter.setPen(QPen(t.color, 2.0));
    for (std::size_t i = 1; i < t.positions.size(); ++i) line(t.positions[i - 1], t.positions[i]);
  }

  // Camera frusta: the image rectangle at 4 cm depth.
  auto frustum = [&](const Pose& oMc, const QPen& pen) {
    painter.setPen(pen);
    const double depth = 0.04;
    const Eigen::Vector2d corners[4] = {{0, 0},
                                        {double(camera_.width), 0},
                                        {double(camera_.width), double(camera_.height)},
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

void SceneView3D::paintBodies(QPainter& painter, const View& v) const {
  auto line = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    const auto pa = project(v, a), pb = project(v, b);
    if (pa && pb) painter.drawLine(*pa, *pb);
  };
  for (const CollisionBody& body : bodies_) {
    if (body.shape != CollisionBody::Shape::Plane) continue;
    // The table: a 10 cm grid in the plane, around the view's target (and the arm's base).
    const Pose& M = body.oMbody;
    const Eigen::Vector3d local = M.inverse() * target_;
    const double half = arm_ ? 0.8 : 0.4;
    const double cx = std::round(local.x() * 10) / 10, cy = std::round(local.y() * 10) / 10;
    QPolygonF top;
    for (const auto& [x, y] : {std::pair{-1, -1}, {1, -1}, {1, 1}, {-1, 1}}) {
      if (const auto p = project(v, M * Eigen::Vector3d(cx + x * half, cy + y * half, 0))) top << *p;
    }
    if (top.size() == 4) {
      painter.setPen(Qt::NoPen);
      painter.setBrush(QColor(74, 70, 64));
      painter.drawPolygon(top);
    }
    painter.setPen(QPen(QColor(110, 108, 104), 1.0));
    const int cells = static_cast<int>(std::lround(half * 10));
    for (int i = -cells; i <= cells; ++i) {
      const double c = 0.1 * i;
      line(M * Eigen::Vector3d(cx + c, cy - half, 0), M * Eigen::Vector3d(cx + c, cy + half, 0));
      line(M * Eigen::Vector3d(cx - half, cy + c, 0), M * Eigen::Vector3d(cx + half, cy + c, 0));
    }
  }
  for (const CollisionBody& body : bodies_) {
    if (body.shape != CollisionBody::Shape::Box) continue;
    // The object's box: faces towards the viewer, shaded by their slant.
    const Eigen::Vector3d h = body.halfExtents;
    for (int axis = 0; axis < 3; ++axis) {
      for (int sign : {-1, 1}) {
        const Eigen::Vector3d normal = body.oMbody.linear().col(axis) * sign;
        const Eigen::Vector3d centre = body.oMbody * (Eigen::Vector3d::Unit(axis) * sign * h(axis));
        if (normal.dot(v.eye - centre) <= 0) continue;
        const int a = (axis + 1) % 3, b = (axis + 2) % 3;
        QPolygonF face;
        for (const auto& [sa, sb] : {std::pair{-1, -1}, {1, -1}, {1, 1}, {-1, 1}}) {
          Eigen::Vector3d corner = Eigen::Vector3d::Unit(axis) * sign * h(axis);
          corner(a) = sa * h(a);
          corner(b) = sb * h(b);
          if (const auto p = project(v, body.oMbody * corner)) face << *p;
        }
        if (face.size() != 4) continue;
        const double light = 0.55 + 0.45 * std::abs(normal.dot(Eigen::Vector3d(0.3, -0.4, 0.87).normalized()));
        painter.setPen(QPen(QColor(40, 40, 40), 1.0));
        painter.setBrush(QColor::fromRgbF(0.78 * light, 0.78 * light, 0.8 * light));
        painter.drawPolygon(face);
      }
    }
  }
  painter.setBrush(Qt::NoBrush);
}

void SceneView3D::paintArm(QPainter& painter, const View& v) const {
  // Capsules along the links (radii of the UR5's housings), farthest first.
  struct Capsule {
    Eigen::Vector3d a, b;
    double radius;
    QColor color;
  };
  const auto& J = arm_->oMjoints;
  const QColor link(205, 208, 212), joint(70, 110, 160), camera(40, 40, 44);
  const Eigen::Vector3d baseFloor = J[0] * Eigen::Vector3d(0, 0, 0);
  std::vector<Capsule> parts = {
      {baseFloor, J[1].translation(), 0.05, joint},
      {J[1].translation(), J[2].translation(), 0.042, link},
      {J[2].translation(), J[3].translation(), 0.035, link},
      {J[3].translation(), J[4].translation(), 0.032, joint},
      {J[4].translation(), J[5].translation(), 0.032, joint},
      {J[5].translation(), J[6].translation(), 0.03, link},
      {J[6].translation(), arm_->oMc.translation(), 0.018, camera},
  };
  // Joint housings: short cylinders about each joint's axis.
  for (int i = 1; i <= 5; ++i) {
    const Eigen::Vector3d axis = J[i].linear().col(2);
    parts.push_back({J[i].translation() - 0.04 * axis, J[i].translation() + 0.04 * axis, 0.045, joint});
  }
  std::sort(parts.begin(), parts.end(), [&](const Capsule& x, const Capsule& y) {
    return (0.5 * (x.a + x.b) - v.eye).dot(v.forward) > (0.5 * (y.a + y.b) - v.eye).dot(v.forward);
  });
  for (const Capsule& c : parts) {
    const auto pa = project(v, c.a), pb = project(v, c.b);
    if (!pa || !pb) continue;
    const double depth = std::max(1e-3, (0.5 * (c.a + c.b) - v.eye).dot(v.forward));
    const double width = std::max(2.0, 2.0 * v.focal * c.radius / depth);
    painter.setPen(QPen(c.color.darker(160), width + 2.0, Qt::SolidLine, Qt::RoundCap));
    painter.drawLine(*pa, *pb);
    painter.setPen(QPen(c.color, width, Qt::SolidLine, Qt::RoundCap));
    painter.drawLine(*pa, *pb);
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
