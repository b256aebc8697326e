// annotation_canvas.cpp: the wheel zoom keeps the pixel under the cursor, and
// clicks, right clicks and drags become place, cycle, pick and move requests
// in image pixels, at any zoom.
#include "annotation_canvas.h"

#include <QSignalSpy>
#include <QtTest>

#include "strict_qt_test.h"

using namespace hyperservo;

class AnnotationCanvasTest : public QObject {
  Q_OBJECT
 private Q_SLOTS:
  void init() { test_support::failOnWarnings(); }
  void zoomKeepsThePixelUnderTheAnchor();
  void aClickOnFreeSpacePlacesTheCurrentKeypointAtThatPixel();
  void clicksOnAKeypointPickOrCycleIt();
  void aDraggedKeypointIsMovedToWhereItIsDropped();
};

namespace {

// A 640 x 480 image in a 800 x 600 canvas, one visible keypoint at (100, 80).
struct Canvas {
  AnnotationCanvas widget;
  Canvas() {
    widget.resize(800, 600);
    QImage image(640, 480, QImage::Format_RGB32);
    image.fill(Qt::gray);
    widget.setImage(image);
    widget.setKeypoints({{"corner", Qt::red, QPointF(100, 80), 2, false}, {"other", Qt::blue, QPointF(), 0, false}});
    widget.setCurrentKeypoint(1);
    widget.fitToWindow();
  }
  QPoint at(const QPointF& pixel) const { return widget.imageToWidget(pixel).toPoint(); }
};

void expectNear(const QPointF& actual, const QPointF& expected, double tolerance) {
  QVERIFY2(std::hypot(actual.x() - expected.x(), actual.y() - expected.y()) <= tolerance,
           qPrintable(QString("(%1, %2) is not within %3 of (%4, %5)")
                          .arg(actual.x())
                          .arg(actual.y())
                          .arg(tolerance)
                          .arg(expected.x())
                          .arg(expected.y())));
}

}  // namespace

void AnnotationCanvasTest::zoomKeepsThePixelUnderTheAnchor() {
  Canvas canvas;
  const QPointF anchor(300, 250);
  const QPointF before = canvas.widget.widgetToImage(anchor);
  const double zoom = canvas.widget.zoom();
  canvas.widget.zoomBy(2.0, anchor);
  QCOMPARE(canvas.widget.zoom(), 2.0 * zoom);
  expectNear(canvas.widget.widgetToImage(anchor), before, 1e-9);
  expectNear(canvas.widget.imageToWidget(canvas.widget.widgetToImage(QPointF(17, 33))), QPointF(17, 33), 1e-9);
}

void AnnotationCanvasTest::aClickOnFreeSpacePlacesTheCurrentKeypointAtThatPixel() {
  Canvas canvas;
  canvas.widget.zoomBy(1.7, QPointF(400, 300));
  QSignalSpy placed(&canvas.widget, &AnnotationCanvas::placeRequested);
  const QPointF pixel(320, 240);
  QTest::mouseClick(&canvas.widget, Qt::LeftButton, {}, canvas.at(pixel));
  QCOMPARE(placed.count(), 1);
  QCOMPARE(placed[0][0].toInt(), 1);
  expectNear(placed[0][1].toPointF(), pixel, 1.0 / canvas.widget.zoom());
}

void AnnotationCanvasTest::clicksOnAKeypointPickOrCycleIt() {
  Canvas canvas;
  QSignalSpy picked(&canvas.widget, &AnnotationCanvas::keypointPicked);
  QSignalSpy cycled(&canvas.widget, &AnnotationCanvas::cycleRequested);
  QSignalSpy placed(&canvas.widget, &AnnotationCanvas::placeRequested);
  QTest::mouseClick(&canvas.widget, Qt::LeftButton, {}, canvas.at(QPointF(100, 80)));
  QTest::mouseClick(&canvas.widget, Qt::RightButton, {}, canvas.at(QPointF(100, 80)));
  QCOMPARE(picked.count(), 1);
  QCOMPARE(picked[0][0].toInt(), 0);
  QCOMPARE(cycled.count(), 1);
  QCOMPARE(cycled[0][0].toInt(), 0);
  QCOMPARE(placed.count(), 0);
}

void AnnotationCanvasTest::aDraggedKeypointIsMovedToWhereItIsDropped() {
  Canvas canvas;
  QSignalSpy moved(&canvas.widget, &AnnotationCanvas::moveRequested);
  const QPointF target(180, 150);
  QTest::mousePress(&canvas.widget, Qt::LeftButton, {}, canvas.at(QPointF(100, 80)));
  QTest::mouseMove(&canvas.widget, canvas.at(QPointF(140, 110)));
  QTest::mouseMove(&canvas.widget, canvas.at(target));
  QTest::mouseRelease(&canvas.widget, Qt::LeftButton, {}, canvas.at(target));
  QCOMPARE(moved.count(), 1);
  QCOMPARE(moved[0][0].toInt(), 0);
  expectNear(moved[0][1].toPointF(), target, 1.0 / canvas.widget.zoom());
}

QTEST_MAIN(AnnotationCanvasTest)
#include "annotation_canvas_test.moc"
