// time_series_chart.cpp: curves by name, appended or replaced, and axes that
// cover every finite point (a NaN in a curve is skipped, not drawn to infinity).
#include "time_series_chart.h"

#include <QValueAxis>
#include <QtTest>
#include <limits>

#include "strict_qt_test.h"

using namespace hyperservo;

class TimeSeriesChartTest : public QObject {
  Q_OBJECT
 private Q_SLOTS:
  void init() { test_support::failOnWarnings(); }
  void curvesAreKeptByNameAndCleared();
  void theAxesCoverEveryFinitePoint();
};

namespace {

QValueAxis* axis(TimeSeriesChart& chart, Qt::Orientation orientation) {
  const QList<QAbstractAxis*> axes = chart.chart()->axes(orientation);
  return axes.isEmpty() ? nullptr : qobject_cast<QValueAxis*>(axes.first());
}

}  // namespace

void TimeSeriesChartTest::curvesAreKeptByNameAndCleared() {
  TimeSeriesChart chart("error", "step");
  chart.setPoints("pbvs", {{0, 3}, {1, 2}, {2, 1}});
  chart.append("pbvs", {3, 0.5});
  chart.append("hpn", {0, 4});
  QCOMPARE(chart.pointCount("pbvs"), 4);
  QCOMPARE(chart.pointCount("hpn"), 1);
  QCOMPARE(chart.pointCount("ibvs"), 0);
  QCOMPARE(chart.chart()->series().size(), 2);
  chart.setPoints("pbvs", {{0, 1}});
  QCOMPARE(chart.pointCount("pbvs"), 1);
  chart.clearCurves();
  QCOMPARE(chart.pointCount("pbvs"), 0);
  QCOMPARE(chart.chart()->series().size(), 0);
}

void TimeSeriesChartTest::theAxesCoverEveryFinitePoint() {
  TimeSeriesChart chart("error", "step");
  chart.setPoints("te", {{0, 12.0}, {50, std::numeric_limits<double>::quiet_NaN()}, {120, 0.4}});
  chart.append("re", {200, -0.5});
  QValueAxis* x = axis(chart, Qt::Horizontal);
  QValueAxis* y = axis(chart, Qt::Vertical);
  QVERIFY(x && y);
  QVERIFY(x->min() <= 0 && x->max() >= 200);
  QVERIFY(y->min() <= -0.5 && y->max() >= 12.0);
  QVERIFY(std::isfinite(y->max()));
}

QTEST_MAIN(TimeSeriesChartTest)
#include "time_series_chart_test.moc"
