#include "time_series_chart.h"

#include <QChart>
#include <QLineSeries>
#include <QValueAxis>

#include <algorithm>
#include <cmath>
#include <limits>

namespace hyperservo {

TimeSeriesChart::TimeSeriesChart(const QString& title, const QString& xLabel, QWidget* parent)
    : QChartView(new QChart, parent) {
  chart()->setTitle(title);
  chart()->legend()->setAlignment(Qt::AlignBottom);
  chart()->setMargins(QMargins(4, 4, 4, 4));
  QFont small = font();
  small.setPointSizeF(std::max(6.0, small.pointSizeF() * 0.8));
  chart()->setTitleFont(small);
  chart()->legend()->setFont(small);
  x_ = new QValueAxis(this);
  x_->setTitleText(xLabel);
  x_->setTitleFont(small);
  x_->setLabelFormat("%g");
  x_->setLabelsFont(small);
  x_->setTickCount(4);
  y_ = new QValueAxis(this);
  y_->setLabelFormat("%.2g");
  y_->setLabelsFont(small);
  y_->setTickCount(4);
  chart()->addAxis(x_, Qt::AlignBottom);
  chart()->addAxis(y_, Qt::AlignLeft);
  setRenderHint(QPainter::Antialiasing);
  setMinimumHeight(180);
}

QLineSeries* TimeSeriesChart::series(const QString& curve, const QColor& color) {
  if (QLineSeries* s = curves_.value(curve)) return s;
  auto* s = new QLineSeries(this);
  s->setName(curve);
  if (color.isValid()) s->setColor(color);
  chart()->addSeries(s);
  s->attachAxis(x_);
  s->attachAxis(y_);
  curves_.insert(curve, s);
  return s;
}

void TimeSeriesChart::setPoints(const QString& curve, const QList<QPointF>& points, const QColor& color) {
  series(curve, color)->replace(points);
  rescale();
}

void TimeSeriesChart::append(const QString& curve, const QPointF& point, const QColor& color) {
  series(curve, color)->append(point);
  rescale();
}

void TimeSeriesChart::clearCurves() {
  for (QLineSeries* s : curves_) {
    chart()->removeSeries(s);
    delete s;
  }
  curves_.clear();
  rescale();
}

int TimeSeriesChart::pointCount(const QString& curve) const {
  const QLineSeries* s = curves_.value(curve);
  return s ? static_cast<int>(s->count()) : 0;
}

void TimeSeriesChart::rescale() {
  double xMin = std::numeric_limits<double>::infinity(), xMax = -xMin, yMin = xMin, yMax = -xMin;
  for (const QLineSeries* s : curves_) {
    for (const QPointF& p : s->points()) {
      if (!std::isfinite(p.y())) continue;
      xMin = std::min(xMin, p.x()), xMax = std::max(xMax, p.x());
      yMin = std::min(yMin, p.y()), yMax = std::max(yMax, p.y());
    }
  }
  if (!std::isfinite(xMin)) {
    x_->setRange(0, 1);
    y_->setRange(0, 1);
    return;
  }
  if (xMax <= xMin) xMax = xMin + 1;
  if (yMax <= yMin) yMax = yMin + (yMin == 0 ? 1 : std::abs(yMin) * 0.1);
  x_->setRange(xMin, xMax);
  y_->setRange(std::min(0.0, yMin), yMax * 1.05);
  x_->applyNiceNumbers();
  y_->applyNiceNumbers();
}

}  // namespace hyperservo
