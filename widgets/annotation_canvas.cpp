#include "annotation_canvas.h"

#include <QKeyEvent>
#include <QMouseEvent>
#include <QPainter>
#include <QWheelEvent>

#include <algorithm>
#include <cmath>

namespace hyperservo {

namespace {
constexpr double kPickRadius = 9.0;  // widget pixels
constexpr double kDragThreshold = 3.0;
}  // namespace

AnnotationCanvas::AnnotationCanvas(QWidget* parent) : QWidget(parent) {
  setFocusPolicy(Qt::StrongFocus);
  setMouseTracking(true);
  setMinimumSize(200, 150);
}

void AnnotationCanvas::setImage(const QImage& image) {
  image_ = image;
  fitted_ = true;
  fitToWindow();
}

void AnnotationCanvas::setKeypoints(const QVector<CanvasKeypoint>& keypoints) {
  keypoints_ = keypoints;
  if (drag_ == Drag::Point) drag_ = Drag::None;  // the label changed under the drag
  update();
}

void AnnotationCanvas::setCurrentKeypoint(int index) {
  current_ = index;
  update();
}

void AnnotationCanvas::setOverlayText(const QString& text) {
  overlay_ = text;
  update();
}

void AnnotationCanvas::fitToWindow() {
  fitted_ = true;
  const QSizeF size = image_.isNull() ? QSizeF(640, 480) : QSizeF(image_.size());
  scale_ = std::min(width() / size.width(), height() / size.height());
  if (!(scale_ > 0)) scale_ = 1.0;
  offset_ = QPointF((width() - size.width() * scale_) / 2.0, (height() - size.height() * scale_) / 2.0);
  update();
}

void AnnotationCanvas::zoomBy(double factor, const QPointF& anchor) {
  const QPointF pixel = widgetToImage(anchor);
  scale_ = std::clamp(scale_ * factor, 0.05, 64.0);
  offset_ = anchor - pixel * scale_;
  fitted_ = false;
  update();
}

QPointF AnnotationCanvas::imageToWidget(const QPointF& pixel) const { return offset_ + pixel * scale_; }
QPointF AnnotationCanvas::widgetToImage(const QPointF& point) const { return (point - offset_) / scale_; }

int AnnotationCanvas::keypointAt(const QPointF& point) const {
  int best = -1;
  double bestDistance = kPickRadius;
  for (int i = 0; i < keypoints_.size(); ++i) {
    if (keypoints_[i].visibility == 0 && !keypoints_[i].predicted) continue;
    const QPointF d = imageToWidget(keypoints_[i].pixel) - point;
    const double distance = std::hypot(d.x(), d.y());
    if (distance <= bestDistance) best = i, bestDistance = distance;
  }
  return best;
}

void AnnotationCanvas::paintEvent(QPaintEvent*) {
  QPainter painter(this);
  painter.fillRect(rect(), QColor(45, 45, 48));
  if (!image_.isNull()) {
    painter.setRenderHint(QPainter::SmoothPixmapTransform, scale_ < 2.0);
    painter.drawImage(QRectF(offset_, QSizeF(image_.size()) * scale_), image_);
  }
  painter.setRenderHint(QPainter::Antialiasing);
  for (int i = 0; i < keypoints_.size(); ++i) {
    const CanvasKeypoint& k = keypoints_[i];
    if (k.visibility == 0 && !k.predicted) continue;
    const QPointF p = (drag_ == Drag::Point && dragIndex_ == i) ? imageToWidget(dragPixel_) : imageToWidget(k.pixel);
    const double r = 6.0;
    QPen outline(i == current_ ? Qt::white : Qt::black, i == current_ ? 2.5 : 1.0);
    if (k.predicted) outline.setStyle(Qt::DashLine);
    painter.setPen(outline);
    // Visible: filled disc; occluded: hollow ring; predicted: dashed outline.
    painter.setBrush(k.visibility == 2 ? QBrush(k.color) : QBrush(Qt::NoBrush));
    if (k.visibility != 2) {
      painter.setPen(QPen(k.color, 2.5, k.predicted ? Qt::DashLine : Qt::SolidLine));
    }
    painter.drawEllipse(p, r, r);
    painter.setPen(Qt::black);
    painter.drawText(p + QPointF(r + 3, -r + 1), k.name);
    painter.setPen(Qt::white);
    painter.drawText(p + QPointF(r + 2, -r), k.name);
  }
  if (!overlay_.isEmpty()) {
    const QRectF box(20, 20, std::min(width() - 40, 460), std::min(height() - 40, 380));
    painter.setPen(Qt::NoPen);
    painter.setBrush(QColor(0, 0, 0, 200));
    painter.drawRoundedRect(box, 8, 8);
    painter.setPen(Qt::white);
    painter.drawText(box.adjusted(14, 12, -14, -12), Qt::AlignLeft | Qt::AlignTop | Qt::TextWordWrap, overlay_);
  }
}

void AnnotationCanvas::mousePressEvent(QMouseEvent* event) {
  setFocus();
  pressPoint_ = lastPoint_ = event->position();
  dragMoved_ = false;
  if (event->button() == Qt::MiddleButton || (event->button() == Qt::LeftButton && spaceHeld_)) {
    drag_ = Drag::Pan;
    setCursor(Qt::ClosedHandCursor);
    return;
  }
  const int hit = keypointAt(event->position());
  if (event->button() == Qt::RightButton) {
    if (hit >= 0) Q_EMIT cycleRequested(hit);
    return;
  }
  if (event->button() != Qt::LeftButton) return;
  if (hit >= 0) {
    drag_ = Drag::Point;
    dragIndex_ = hit;
    dragPixel_ = keypoints_[hit].pixel;
  } else if (!image_.isNull()) {
    const QPointF pixel = widgetToImage(event->position());
    if (pixel.x() >= 0 && pixel.y() >= 0 && pixel.x() < image_.width() && pixel.y() < image_.height()) {
      Q_EMIT placeRequested(current_, pixel);
    }
  }
}

void AnnotationCanvas::mouseMoveEvent(QMouseEvent* event) {
  const QPointF delta = event->position() - lastPoint_;
  lastPoint_ = event->position();
  const QPointF fromPress = event->position() - pressPoint_;
  if (std::hypot(fromPress.x(), fromPress.y()) > kDragThreshold) dragMoved_ = true;
  if (drag_ == Drag::Pan) {
    offset_ += delta;
    fitted_ = false;
    update();
  } else if (drag_ == Drag::Point && dragMoved_) {
    dragPixel_ = widgetToImage(event->position());
    update();
  }
}

void AnnotationCanvas::mouseReleaseEvent(QMouseEvent* event) {
  if (drag_ == Drag::Pan) {
    unsetCursor();
  } else if (drag_ == Drag::Point && event->button() == Qt::LeftButton) {
    const int index = dragIndex_;
    drag_ = Drag::None;
    if (dragMoved_) {
      const QPointF pixel(std::clamp(dragPixel_.x(), 0.0, std::max(0.0, image_.width() - 1e-6)),
                          std::clamp(dragPixel_.y(), 0.0, std::max(0.0, image_.height() - 1e-6)));
      Q_EMIT moveRequested(index, pixel);
    } else {
      Q_EMIT keypointPicked(index);
    }
    update();
  }
  drag_ = Drag::None;
}

void AnnotationCanvas::wheelEvent(QWheelEvent* event) {
  const double steps = event->angleDelta().y() / 120.0;
  if (steps != 0) zoomBy(std::pow(1.2, steps), event->position());
  event->accept();
}

void AnnotationCanvas::resizeEvent(QResizeEvent*) {
  if (fitted_) fitToWindow();
}

void AnnotationCanvas::keyPressEvent(QKeyEvent* event) {
  if (event->key() == Qt::Key_Space && !event->isAutoRepeat()) {
    spaceHeld_ = true;
    setCursor(Qt::OpenHandCursor);
    return;
  }
  QWidget::keyPressEvent(event);  // the page handles the labelling keys
}

void AnnotationCanvas::keyReleaseEvent(QKeyEvent* event) {
  if (event->key() == Qt::Key_Space && !event->isAutoRepeat()) {
    spaceHeld_ = false;
    unsetCursor();
    return;
  }
  QWidget::keyReleaseEvent(event);
}

}  // namespace hyperservo
