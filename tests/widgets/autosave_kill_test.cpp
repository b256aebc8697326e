// A kill at any moment during the labeler's autosave leaves a valid
// annotations.json: the writer is SIGKILLed at random times mid-stream.

#include "data/annotations.h"
#include "sample_project.h"

#include "strict_qt_test.h"

#include <QProcess>
#include <QRandomGenerator>
#include <QTemporaryDir>
#include <QtTest>

using namespace hyperservo;

class AutosaveKillTest : public QObject {
  Q_OBJECT
 private Q_SLOTS:
  void init() { test_support::failOnWarnings(); }
  void killDuringAutosaveNeverCorruptsTheFile();
};

void AutosaveKillTest::killDuringAutosaveNeverCorruptsTheFile() {
  QTemporaryDir dir;
  const Project project = createSampleProject(dir.filePath("p"));
  QRandomGenerator random(7);
  int lastLabelled = 0;
  for (int round = 0; round < 12; ++round) {
    QProcess writer;
    writer.start(AUTOSAVE_WRITER, {QString::fromStdString(project.folder)});
    QVERIFY(writer.waitForReadyRead(20000));
    QTest::qWait(static_cast<int>(random.bounded(50, 400)));
    writer.kill();  // SIGKILL: no chance to finish a write
    QVERIFY(writer.waitForFinished(10000));
    // The file parses and every label in it is complete.
    const AnnotationSet saved = AnnotationSet::loadCoco(project.annotationsFile(), project.object);
    QCOMPARE(saved.size(), 8);
    QVERIFY(saved.labeledImages() >= lastLabelled);
    lastLabelled = saved.labeledImages();
  }
  QCOMPARE(lastLabelled, 8);  // the writer did get edits through
}

QTEST_MAIN(AutosaveKillTest)
#include "autosave_kill_test.moc"
