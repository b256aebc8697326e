// The labeler driven like a user: simulated mouse clicks and keys on the
// canvas, then the COCO file on disk is checked.

#include "annotate_page.h"
#include "annotation_canvas.h"
#include "sample_project.h"

#include "data/synthetic_dataset.h"

#include "strict_qt_test.h"

#include <QTemporaryDir>

#include <QSignalSpy>
#include <QUndoStack>
#include <filesystem>

#include <QtTest>
#include <cmath>
#include <fstream>

#include <fstream>

using namespace hyperservo;

class AnnotatePageTest : public QObject {
  Q_OBJECT
 private Q_SLOTS:
  void init();
  void clicksPlaceKeypointsInOrderAndAutosaveCoco();
  void undoAndRedoEveryEdit();
  void keysNavigateCycleStatesAndDelete();
  void dragMovesAPoint();
  void exportAndImportCoco();
  void importDeepLabCutLabels();
  void tenThousandImagesStayFast();
  void predictThenCorrectWithTheShippedObserver();

 private:
  QPoint widgetPoint(double u, double v) const { return page_->canvas()->imageToWidget(QPointF(u, v)).toPoint(); }
  AnnotationSet onDisk() const { return AnnotationSet::loadCoco(project_.annotationsFile(), project_.object); }

  std::unique_ptr<QTemporaryDir> dir_;
  Project project_;
  std::unique_ptr<AnnotatePage> page_;
};

void AnnotatePageTest::init() {
  test_support::failOnWarnings();
  dir_ = std::make_unique<QTemporaryDir>();
  project_ = createSampleProject(dir_->filePath("p"));
  page_ = std::make_unique<AnnotatePage>();
  page_->resize(1200, 800);
  page_->setProject(project_);
  page_->show();
  QVERIFY(QTest::qWaitForWindowExposed(page_.get()));
  // Keys reach the window that has the keyboard: on a real X server (no window
  // manager under Xvfb) the test gives it, as a user's click would.
  page_->activateWindow();
  QVERIFY(QTest::qWaitForWindowActive(page_.get()));
  page_->showImage(5);  // an unlabelled view
}

void AnnotatePageTest::clicksPlaceKeypointsInOrderAndAutosaveCoco() {
  QCOMPARE(page_->annotations().labeledImages(), 3);
  const QList<QPointF> clicks = {{100, 120}, {300, 110}, {320, 330}, {90, 310}};
  for (const QPointF& c : clicks) {
    QTest::mouseClick(page_->canvas(), Qt::LeftButton, Qt::NoModifier, widgetPoint(c.x(), c.y()));
  }
  const AnnotationSet saved = onDisk();
  QCOMPARE(saved.labeledImages(), 4);
  const AnnotatedImage& image = saved.image(5);
  // Sequential mode: click i placed keypoint i, within a widget pixel's worth of image pixels.
  const double tolerance = 1.0 / page_->canvas()->zoom();
  for (int k = 0; k < 4; ++k) {
    QCOMPARE(image.keypoints[k].visibility, Visibility::Visible);
    QVERIFY2(std::abs(image.keypoints[k].u - clicks[k].x()) <= tolerance,
             qPrintable(QString::number(image.keypoints[k].u)));
    QVERIFY(std::abs(image.keypoints[k].v - clicks[k].y()) <= tolerance);
  }
  QCOMPARE(page_->progressText(), QString("4 of 8 images labelled"));
}

void AnnotatePageTest::undoAndRedoEveryEdit() {
  QTest::mouseClick(page_->canvas(), Qt::LeftButton, Qt::NoModifier, widgetPoint(200, 200));
  QTest::mouseClick(page_->canvas(), Qt::LeftButton, Qt::NoModifier, widgetPoint(250, 200));
  QCOMPARE(onDisk().image(5).labeledCount(), 2);
  page_->undoStack()->undo();
  QCOMPARE(onDisk().image(5).labeledCount(), 1);
  page_->undoStack()->undo();
  QCOMPARE(onDisk().image(5).labeledCount(), 0);
  QCOMPARE(onDisk().labeledImages(), 3);
  page_->undoStack()->redo();
  page_->undoStack()->redo();
  const AnnotatedImage image = onDisk().image(5);
  QCOMPARE(image.labeledCount(), 2);
  QVERIFY(std::abs(image.keypoints[1].u - 250) < 2);
  // Ctrl+Z reaches the undo stack through the page's shortcut.
  page_->canvas()->setFocus();
  QTest::keyClick(page_->canvas(), Qt::Key_Z, Qt::ControlModifier);
  QCOMPARE(onDisk().image(5).labeledCount(), 1);
}

void AnnotatePageTest::keysNavigateCycleStatesAndDelete() {
  page_->canvas()->setFocus();
  QTest::mouseClick(page_->canvas(), Qt::LeftButton, Qt::NoModifier, widgetPoint(200, 200));
  QCOMPARE(page_->currentKeypoint(), 1);
  QTest::keyClick(page_->canvas(), Qt::Key_Backtab);  // back to keypoint 0
  QCOMPARE(page_->currentKeypoint(), 0);
  QTest::keyClick(page_->canvas(), Qt::Key_V);  // visible -> occluded
  QCOMPARE(onDisk().image(5).keypoints[0].visibility, Visibility::Occluded);
  // A right click on the point cycles too: occluded -> unlabelled.
  QTest::mouseClick(page_->canvas(), Qt::RightButton, Qt::NoModifier, widgetPoint(200, 200));
  QCOMPARE(onDisk().image(5).keypoints[0].visibility, Visibility::Unlabeled);
  QTest::mouseClick(page_->canvas(), Qt::LeftButton, Qt::NoModifier, widgetPoint(210, 210));
  QTest::keyClick(page_->canvas(), Qt::Key_Backtab);
  QTest::keyClick(page_->canvas(), Qt::Key_Delete);
  QCOMPARE(onDisk().image(5).labeledCount(), 0);

  QTest::keyClick(page_->canvas(), Qt::Key_Right);
  QCOMPARE(page_->currentImage(), 6);
  QTest::keyClick(page_->canvas(), Qt::Key_Left);
  QTest::keyClick(page_->canvas(), Qt::Key_Left);
  QCOMPARE(page_->currentImage(), 4);
  page_->showImage(0);
  QTest::keyClick(page_->canvas(), Qt::Key_U);  // views 0-2 are labelled
  QCOMPARE(page_->currentImage(), 3);
  QTest::keyClick(page_->canvas(), Qt::Key_H);
  QTest::keyClick(page_->canvas(), Qt::Key_H);
}

void AnnotatePageTest::dragMovesAPoint() {
  page_->showImage(0);  // labelled with the exact projections
  const KeypointLabel before = page_->annotations().image(0).keypoints[2];
  const QPoint from = widgetPoint(before.u, before.v);
  const QPoint to = from + QPoint(40, 25);
  QTest::mousePress(page_->canvas(), Qt::LeftButton, Qt::NoModifier, from);
  QMouseEvent move(QEvent::MouseMove, QPointF(to), page_->canvas()->mapToGlobal(QPointF(to)), Qt::NoButton,
                   Qt::LeftButton, Qt::NoModifier);
  QApplication::sendEvent(page_->canvas(), &move);
  QTest::mouseRelease(page_->canvas(), Qt::LeftButton, Qt::NoModifier, to);
  const KeypointLabel after = onDisk().image(0).keypoints[2];
  const double zoom = page_->canvas()->zoom();
  QVERIFY2(std::abs(after.u - (before.u + 40 / zoom)) < 1.5 / zoom, qPrintable(QString::number(after.u)));
  QVERIFY(std::abs(after.v - (before.v + 25 / zoom)) < 1.5 / zoom);
  page_->undoStack()->undo();
  QCOMPARE(onDisk().image(0).keypoints[2].u, before.u);
}

void AnnotatePageTest::exportAndImportCoco() {
  QTest::mouseClick(page_->canvas(), Qt::LeftButton, Qt::NoModifier, widgetPoint(200, 200));
  const QString exported = dir_->filePath("export.json");
  page_->exportCoco(exported);
  const AnnotationSet copy = AnnotationSet::loadCoco(exported.toStdString(), project_.object);
  QCOMPARE(copy.labeledImages(), 4);
  page_->undoStack()->undo();
  QCOMPARE(page_->annotations().labeledImages(), 3);
  page_->importLabels(exported);
  QCOMPARE(page_->annotations().labeledImages(), 4);
  QCOMPARE(onDisk().labeledImages(), 4);
  // A file for another object is refused with a message, and nothing changes.
  QSignalSpy errors(page_.get(), &AnnotatePage::errorOccurred);
  AnnotationSet other(ObjectModel::loadByNameOrPath("charging_port"));
  other.addImage("view_0000.png", 640, 480);
  const QString wrong = dir_->filePath("wrong.json");
  other.saveCoco(wrong.toStdString());
  page_->importLabels(wrong);
  QCOMPARE(errors.count(), 1);
  QVERIFY(errors.first().first().toString().contains("wrong.json"));
  QCOMPARE(onDisk().labeledImages(), 4);
}

void AnnotatePageTest::importDeepLabCutLabels() {
  // A DeepLabCut project's CollectedData CSV for two of the project's images.
  const QString csv = dir_->filePath("CollectedData_alice.csv");
  {
    std::ofstream out(csv.toStdString());
    out << "scorer,,,alice,alice\nbodyparts,,,corner_2,corner_2\ncoords,,,x,y\n"
           "labeled-data,video1,view_0001.png,101.5,202.25\nlabeled-data,video1,view_0003.png,,\n";
  }
  page_->importLabels(csv);
  const AnnotationSet saved = onDisk();
  const int image = saved.indexOf("view_0001.png");
  QVERIFY(image >= 0);
  QCOMPARE(saved.image(image).keypoints[1].u, 101.5);
  QCOMPARE(saved.image(image).keypoints[1].v, 202.25);
  QCOMPARE(saved.image(image).keypoints[1].visibility, Visibility::Visible);
  // A body part the object lacks: refused with the file named, nothing written.
  {
    std::ofstream out(dir_->filePath("bad.csv").toStdString());
    out << "scorer,a,a\nbodyparts,nose,nose\ncoords,x,y\nview_0001.png,1,2\n";
  }
  QSignalSpy errors(page_.get(), &AnnotatePage::errorOccurred);
  page_->importLabels(dir_->filePath("bad.csv"));
  QCOMPARE(errors.count(), 1);
  QVERIFY(errors.first().first().toString().contains("bad.csv: row 2: body part \"nose\""));
  QCOMPARE(onDisk().image(image).keypoints[1].u, 101.5);
}

void AnnotatePageTest::tenThousandImagesStayFast() {
  // 10,000 images in images/ (hard links to one view: no disk space needed).
  const std::filesystem::path images = project_.imagesDir();
  for (int i = 0; i < 10000; ++i) {
    std::filesystem::create_hard_link(images / "view_0004.png",
                                      images / QString("big_%1.png").arg(i, 5, 10, QChar('0')).toStdString());
  }
  QElapsedTimer timer;
  timer.start();
  page_->setProject(project_);
  const qint64 openMs = timer.restart();
  QCOMPARE(page_->annotations().size(), 10008);
  const int labelledBefore = page_->annotations().labeledImages();
  page_->showImage(9000);
  page_->canvas()->setFocus();
  for (int i = 0; i < 20; ++i) {
    QTest::mouseClick(page_->canvas(), Qt::LeftButton, Qt::NoModifier, widgetPoint(100 + 10 * i, 100));
    QTest::keyClick(page_->canvas(), Qt::Key_Right);
  }
  const qint64 editMs = timer.elapsed();
  qInfo() << "10,008 images: open" << openMs << "ms; 20 clicks, each autosaved, and 20 image changes:" << editMs
          << "ms";
  QCOMPARE(page_->annotations().labeledImages(), labelledBefore + 20);
  QCOMPARE(onDisk().labeledImages(), labelledBefore + 20);
  // Not a timing test: only a sanity bound far above the figures printed above.
  QVERIFY2(editMs < 120000, qPrintable(QString::number(editMs)));
}

void AnnotatePageTest::predictThenCorrectWithTheShippedObserver() {
  // An unlabelled render of the tag; the shipped stage-2 observer predicts, one undo step.
  const QString renders = dir_->filePath("renders");
  DatasetConfig d;
  d.object = project_.object;
  d.camera = project_.camera;
  d.count = 1;
  d.seed = 77;
  d.outDir = renders.toStdString();
  renderDataset(d, {});
  const AnnotationSet truth = AnnotationSet::loadCoco((renders + "/annotations.json").toStdString(), project_.object);
  const std::filesystem::path image = std::filesystem::path(project_.imagesDir()) / "render.png";
  std::filesystem::copy_file(std::filesystem::path(renders.toStdString()) / "images" / truth.image(0).file, image);
  Project withObserver = project_;
  withObserver.observerModel = std::string(HYPERSERVO_RESOURCES) + "/models/apriltag_observer.hsm";
  page_->setProject(withObserver);
  int row = -1;
  for (int i = 0; i < page_->annotations().size(); ++i)
    if (page_->annotations().image(i).file == "render.png") row = i;
  QVERIFY(row >= 0);
  page_->showImage(row);
  page_->canvas()->setFocus();
  const int undoBefore = page_->undoStack()->count();
  QTest::keyClick(page_->canvas(), Qt::Key_P);
  const AnnotatedImage& predicted = page_->annotations().image(row);
  QCOMPARE(predicted.labeledCount(), 4);
  for (int k = 0; k < 4; ++k) {
    const double error = std::hypot(predicted.keypoints[k].u - truth.image(0).keypoints[k].u,
                                    predicted.keypoints[k].v - truth.image(0).keypoints[k].v);
    QVERIFY2(error < 6.0, qPrintable(QString("keypoint %1 off by %2 px").arg(k).arg(error)));
    // The observer's state: every corner of this render is in sight, and the label says so.
    QCOMPARE(predicted.keypoints[k].visibility, truth.image(0).keypoints[k].visibility);
  }
  QCOMPARE(page_->undoStack()->count(), undoBefore + 1);  // one step for the whole prediction
  QCOMPARE(onDisk().image(row).labeledCount(), 4);        // autosaved
  page_->undoStack()->undo();
  QCOMPARE(page_->annotations().image(row).labeledCount(), 0);
  // Without an observer the key says so and changes nothing.
  QSignalSpy errors(page_.get(), &AnnotatePage::errorOccurred);
  Project withoutObserver = project_;
  withoutObserver.observerModel.clear();
  page_->setProject(withoutObserver);
  page_->showImage(row);
  QCOMPARE(page_->predictCurrent(), 0);
  QVERIFY(errors.count() >= 1);
}

QTEST_MAIN(AnnotatePageTest)
#include "annotate_page_test.moc"
