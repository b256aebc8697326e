#pragma once
// A small line chart (Qt Charts) of one or more named curves over a shared x
// axis, rescaled as points arrive. The Servo page plots keypoint error, TE and
// RE per step with it; the Train page its loss and validation curves.
//
//   TimeSeriesChart chart("loss", "epoch");
//   chart.setPoints("loss", {{1, 0.2}, {2, 0.1}});
//   chart.append("loss", {3, 0.05});

#include <QChartView>
#include <QColor>
#include <QList>
#include <QMap>
#include <QPointF>
#include <QString>

class QLineSeries;
class QValueAxis;

namespace hyperservo {

class TimeSeriesChart : public QChartView {
  Q_OBJECT
 public:
  TimeSeriesChart(const QString& title, const QString& xLabel, QWidget* parent = nullptr);

  void setPoints(const QString& curve, const QList<QPointF>& points, const QColor& color = QColor());
  void append(const QString& curve, const QPointF& point, const QColor& color = QColor());
  void clearCurves();
  int pointCount(const QString& curve) const;

  QSize sizeHint() const override { return {360, 200}; }

 private:
  QLineSeries* series(const QString& curve, const QColor& color);
  void rescale();

  QValueAxis* x_ = nullptr;
  QValueAxis* y_ = nullptr;
  QMap<QString, QLineSeries*> curves_;
};

}  // namespace hyperservo
