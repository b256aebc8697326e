// sample_project.cpp: the first-run project holds eight rendered views, three
// labelled where the keypoints project, and the AprilTag detector finds the tag
// in a labelled view where its labels say.
#include "sample_project.h"

#include <QTemporaryDir>
#include <QtTest>

#include "data/annotations.h"
#include "observe/apriltag_observer.h"
#include "render/image.h"
#include "strict_qt_test.h"

using namespace hyperservo;

class SampleProjectTest : public QObject {
  Q_OBJECT
 private Q_SLOTS:
  void init() { test_support::failOnWarnings(); }
  void holdsRenderedViewsWhoseLabelsAreWhereTheTagIs();
  void refusesAFolderThatHoldsAProject();
};

void SampleProjectTest::holdsRenderedViewsWhoseLabelsAreWhereTheTagIs() {
  QTemporaryDir scratch;
  const QString folder = scratch.filePath("sample");
  const Project project = createSampleProject(folder);
  const AnnotationSet annotations = AnnotationSet::loadCoco(project.annotationsFile(), project.object);
  QCOMPARE(annotations.size(), 8);
  int labelled = 0;
  AprilTagObserver detector(project.object, project.camera);
  for (int i = 0; i < annotations.size(); ++i) {
    const AnnotatedImage& labels = annotations.image(i);
    const RgbImage view = loadCameraImage(project.imagesDir() + "/" + labels.file, project.camera);
    QCOMPARE(view.width, project.camera.width);
    if (labels.labeledCount() == 0) continue;
    ++labelled;
    const Observation seen = detector.observe({&view, std::nullopt, std::nullopt});
    QVERIFY2(seen.found, labels.file.c_str());
    for (std::size_t k = 0; k < labels.keypoints.size(); ++k) {
      const double error =
          std::hypot(seen.pixels(2 * k) - labels.keypoints[k].u, seen.pixels(2 * k + 1) - labels.keypoints[k].v);
      QVERIFY2(error < 1.5, qPrintable(QString("%1 keypoint %2: %3 px").arg(labels.file.c_str()).arg(k).arg(error)));
    }
  }
  QCOMPARE(labelled, 3);
  QCOMPARE(QString::fromStdString(project.controller), QString("hpn"));
}

void SampleProjectTest::refusesAFolderThatHoldsAProject() {
  QTemporaryDir scratch;
  const QString folder = scratch.filePath("sample");
  createSampleProject(folder);
  QVERIFY_THROWS_EXCEPTION(InputError, createSampleProject(folder));
}

QTEST_MAIN(SampleProjectTest)
#include "sample_project_test.moc"
