#pragma once
// The camera's image plane with current and desired keypoints and their 2D
// trajectories (the paper's Fig. 16, left): desired keypoints as rings,
// current ones as discs, in each keypoint's model colour.
//
//   KeypointImageView view;
//   view.setCamera(camera);
//   view.setObject(object);
//   view.showStep(episode.trajectory[k]);   // appends to the 2D trajectories

#include "eval/episode_runner.h"

#include <QColor>
#include <QImage>
#include <QPointF>
#include <QVector>
#include <QWidget>

namespace hyperservo {

class KeypointImageView : public QWidget {
  Q_OBJECT
 public:
  explicit KeypointImageView(QWidget* parent = nullptr);

  void setCamera(const CameraModel& camera);
  void setObject(const ObjectModel& object);
  // Shows one recorded step; consecutive calls draw the keypoints' paths.
  void showStep(const StepRecord& step);
  void clearTrajectories();
  // The camera's image under the keypoints (none: a white image plane).
  void setBackground(const QImage& image);

  // Widget coordinates of an image pixel (the image is fitted, aspect kept).
  QPointF imageToWidget(const QPointF& pixel) const;
  QSize sizeHint() const override { return {640, 480}; }

 protected:
  void paintEvent(QPaintEvent* event) override;

 private:
  QRectF imageRect() const;

  int imageWidth_ = 640;
  int imageHeight_ = 480;
  QVector<QColor> colors_;
  QVector<QPointF> current_;
  QVector<QPointF> desired_;
  QVector<QVector<QPointF>> paths_;  // one per keypoint
  QImage background_;
};

}  // namespace hyperservo
