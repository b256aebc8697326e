#include "keypoint_image_view.h"

#include <QPainter>
#include <QPainterPath>

#include <cmath>

namespace hyperservo {

namespace {
QVector<QPointF> toPoints(const Eigen::VectorXd& pixels) {
  QVector<QPointF> points;
  for (Eigen::Index i = 0; i + 1 < pixels.size(); i += 2) points.append({pixels(i), pixels(i + 1)});
  return points;
}
}  // namespace

KeypointImageView::KeypointImageView(QWidget* parent) : QWidget(parent) { setMinimumSize(160, 120); }

void KeypointImageView::setCamera(const CameraModel& camera) {
  imageWidth_ = camera.width;
  imageHeight_ = camera.height;
  update();
}

void KeypointImageView::setObject(const ObjectModel& object) {
  colors_.clear();
  for (const Keypoint& k : object.keypoints) colors_.append(QColor(QString::fromStdString(k.color)));
  clearTrajectories();
}

void KeypointImageView::showStep(const StepRecord& step) {
  current_ = toPoints(step.s);
  desired_ = toPoints(step.sStar);
  if (paths_.size() != current_.size()) paths_ = QVector<QVector<QPointF>>(current_.size());
  for (int i = 0; i < current_.size(); ++i) {
    if (std::isfinite(current_[i].x()) && std::isfinite(current_[i].y())) paths_[i].append(current_[i]);
  }
  update();
}

void KeypointImageView::setBackground(const QImage& image) {
  background_ = image;
  update();
}

void KeypointImageView::clearTrajectories() {
  paths_.clear();
  current_.clear();
  desired_.clear();
  update();
}

QRectF KeypointImageView::imageRect() const {
  const double scale = std::min(width() / double(imageWidth_), height() / double(imageHeight_));
  const double w = imageWidth_ * scale, h = imageHeight_ * scale;
  return {(width() - w) / 2.0, (height() - h) / 2.0, w, h};
}

QPointF KeypointImageView::imageToWidget(const QPointF& pixel) const {
  const QRectF r = imageRect();
  return {r.left() + pixel.x() * r.width() / imageWidth_, r.top() + pixel.y() * r.height() / imageHeight_};
}

void KeypointImageView::paintEvent(QPaintEvent*) {
  QPainter painter(this);
  painter.setRenderHint(QPainter::Antialiasing);
  painter.fillRect(rect(), QColor(40, 40, 40));
  const QRectF image = imageRect();
  if (background_.isNull())
    painter.fillRect(image, Qt::white);
  else
    painter.drawImage(image, background_);
  painter.setClipRect(image);
  auto colorOf = [&](int i) { return i < colors_.size() ? colors_[i] : QColor(Qt::black); };

  for (int i = 0; i < paths_.size(); ++i) {
    if (paths_[i].size() < 2) continue;
    QPainterPath path(imageToWidget(paths_[i].front()));
    for (const QPointF& p : paths_[i]) path.lineTo(imageToWidget(p));
    painter.setPen(QPen(colorOf(i).lighter(130), 1.5));
    painter.drawPath(path);
  }
  const double radius = std::max(3.0, image.width() / 100.0);
  for (int i = 0; i < desired_.size(); ++i) {
    painter.setPen(QPen(colorOf(i), 2.0));
    painter.setBrush(Qt::NoBrush);
    painter.drawEllipse(imageToWidget(desired_[i]), radius * 1.8, radius * 1.8);
  }
  for (int i = 0; i < current_.size(); ++i) {
    if (!std::isfinite(current_[i].x()) || !std::isfinite(current_[i].y())) continue;
    painter.setPen(Qt::NoPen);
    painter.setBrush(colorOf(i));
    painter.drawEllipse(imageToWidget(current_[i]), radius, radius);
  }
}

}  // namespace hyperservo
