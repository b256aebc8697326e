#pragma once
// The labeler's image canvas: shows one image with its keypoints, zooms with
// the wheel around the cursor, pans with the middle button (or Space + drag),
// and turns clicks into edit requests. It changes no labels itself: the page
// applies each request as an undoable command.
//
//   AnnotationCanvas canvas;
//   canvas.setImage(QImage("images/0001.png"));
//   canvas.setKeypoints(points);          // positions, states, colours
//   connect(&canvas, &AnnotationCanvas::placeRequested, ...);

#include <QColor>
#include <QImage>
#include <QPointF>
#include <QString>
#include <QVector>
#include <QWidget>

namespace hyperservo {

struct CanvasKeypoint {
  QString name;
  QColor color;
  QPointF pixel;
  int visibility = 0;      // COCO v: 0 unlabelled (not drawn), 1 occluded, 2 visible
  bool predicted = false;  // proposed by an observer, not yet confirmed
};

class AnnotationCanvas : public QWidget {
  Q_OBJECT
 public:
  explicit AnnotationCanvas(QWidget* parent = nullptr);

  void setImage(const QImage& image);
  void setKeypoints(const QVector<CanvasKeypoint>& keypoints);
  void setCurrentKeypoint(int index);
  int currentKeypoint() const { return current_; }
  void setOverlayText(const QString& text);  // the key help; empty hides it

  void fitToWindow();
  void zoomBy(double factor, const QPointF& anchor);
  double zoom() const { return scale_; }
  QPointF imageToWidget(const QPointF& pixel) const;
  QPointF widgetToImage(const QPointF& point) const;
  // The keypoint drawn under a widget point, or -1.
  int keypointAt(const QPointF& point) const;

  QSize sizeHint() const override { return {800, 600}; }

 Q_SIGNALS:
  void placeRequested(int keypoint, QPointF pixel);  // a click on free space
  void moveRequested(int keypoint, QPointF pixel);   // a finished drag
  void cycleRequested(int keypoint);                 // right click on a point
  void keypointPicked(int keypoint);                 // a click on a point

 protected:
  void paintEvent(QPaintEvent* event) override;
  void mousePressEvent(QMouseEvent* event) override;
  void mouseMoveEvent(QMouseEvent* event) override;
  void mouseReleaseEvent(QMouseEvent* event) override;
  void wheelEvent(QWheelEvent* event) override;
  void resizeEvent(QResizeEvent* event) override;
  void keyPressEvent(QKeyEvent* event) override;
  void keyReleaseEvent(QKeyEvent* event) override;

 private:
  QImage image_;
  QVector<CanvasKeypoint> keypoints_;
  int current_ = 0;
  QString overlay_;
  double scale_ = 1.0;
  QPointF offset_;  // widget position of the image's (0, 0)
  bool fitted_ = true;
  bool spaceHeld_ = false;
  enum class Drag { None, Pan, Point } drag_ = Drag::None;
  int dragIndex_ = -1;
  QPointF pressPoint_, lastPoint_, dragPixel_;
  bool dragMoved_ = false;
};

}  // namespace hyperservo
