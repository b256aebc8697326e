// The Train page runs our real `hyperservo train controller` as a child
// process with a tiny schedule and follows its JSON lines.

#include "train_page.h"
#include "sample_project.h"
#include "time_series_chart.h"

#include "strict_qt_test.h"

#include <QFile>
#include <QLabel>
#include <QProgressBar>
#include <QTemporaryDir>
#include <QtTest>

using namespace hyperservo;

class TrainPageTest : public QObject {
  Q_OBJECT
 private Q_SLOTS:
  void init() { test_support::failOnWarnings(); }
  void tinyTrainingUpdatesCurvesAndBecomesTheProjectModel();
  void observerStageTrainsOnTheLabelledImages();
  void unsupervisedObserverLearnsKeypointsAndShowsThem();
  void endToEndStageFineTunesBothModels();
  void stopEndsTheChildCleanly();
  void crashingTrainerLeavesTheGuiRunning();
  void missingTrainerIsReported();
};

namespace {
void tinySchedule(TrainPage& page) {
  page.setEpochs(3);
  page.setStepsPerEpoch(300);
  page.setBatches(5);
  page.setEvalEvery(1);
  page.setEvalTrials(5);
}
}  // namespace

void TrainPageTest::tinyTrainingUpdatesCurvesAndBecomesTheProjectModel() {
  QTemporaryDir dir;
  const Project project = createSampleProject(dir.filePath("p"));
  TrainPage page;
  page.setTrainerExecutable(HYPERSERVO_BINARY);
  page.setProject(project);
  tinySchedule(page);
  QSignalSpy finished(&page, &TrainPage::trainingFinished);
  page.start();
  QVERIFY(page.isTraining());
  QVERIFY(finished.wait(120000));
  QCOMPARE(finished.first().at(0).toInt(), 0);
  QCOMPARE(finished.first().at(1).toBool(), false);
  QCOMPARE(page.lossChart()->pointCount("loss"), 3);
  QCOMPARE(page.validationChart()->pointCount("SR %"), 3);
  QCOMPARE(page.progressBar()->value(), 100);
  QVERIFY2(page.log().contains("done: 3 epochs"), qPrintable(page.log()));
  QVERIFY(QFile::exists(page.runDir() + "/best.hsm"));
  QVERIFY(QFile::exists(page.runDir() + "/log.jsonl"));

  QCOMPARE(page.runCount(), 1);
  // A later session shows the finished run's curves from its log.
  TrainPage later;
  later.setProject(Project::open(project.folder));
  QCOMPARE(later.lossChart()->pointCount("loss"), 3);
  QSignalSpy changed(&page, &TrainPage::projectChanged);
  page.useRun(0);
  QCOMPARE(changed.count(), 1);
  const Project reopened = Project::open(project.folder);
  QCOMPARE(QString::fromStdString(reopened.controller), QString("hpn"));
  QVERIFY(QFile::exists(QString::fromStdString(reopened.controllerModelPath())));
  QVERIFY(QString::fromStdString(reopened.controllerModel).startsWith("runs/controller/"));
}

void TrainPageTest::observerStageTrainsOnTheLabelledImages() {
  QTemporaryDir dir;
  const Project project = createSampleProject(dir.filePath("p"));  // 3 labelled views
  TrainPage page;
  page.setTrainerExecutable(HYPERSERVO_BINARY);
  page.setProject(project);
  page.setStage(TrainPage::ObserverStage);
  page.setObserverEpochs(2);
  QVERIFY(page.observerArguments("r").contains("observer"));
  // The light backbone's stride 4 by default; resnet18 has stride 8 only.
  const QStringList light = page.observerArguments("r");
  QCOMPARE(light.at(light.indexOf("--stride") + 1), QString("4"));
  page.setObserverBackbone("resnet18");
  const QStringList resnet = page.observerArguments("r");
  QCOMPARE(resnet.at(resnet.indexOf("--stride") + 1), QString("8"));
  page.setObserverBackbone("light");
  QVERIFY(!page.observerArguments("r").contains("--background-photos"));
  // No turns unless asked for; the run below trains with half the augmented images turned.
  QVERIFY(!page.observerArguments("r").contains("--augment-turns"));
  page.setObserverTurnShare(0.5);
  const QStringList turned = page.observerArguments("r");
  QCOMPARE(turned.at(turned.indexOf("--augment-turns") + 1), QString("0.5"));
  // The project's own images serve as background photographs, for both stages.
  const QString photos = QString::fromStdString(project.imagesDir());
  page.setBackgroundPhotos(photos);
  const QStringList withPhotos = page.observerArguments("r");
  QCOMPARE(withPhotos.at(withPhotos.indexOf("--background-photos") + 1), photos);
  const QStringList e2e = page.e2eArguments("r");
  QCOMPARE(e2e.at(e2e.indexOf("--background-photos") + 1), photos);
  QSignalSpy finished(&page, &TrainPage::trainingFinished);
  page.start();
  QVERIFY(finished.wait(120000));
  QCOMPARE(finished.first().at(0).toInt(), 0);
  QCOMPARE(page.lossChart()->pointCount("loss"), 2);
  QCOMPARE(page.validationChart()->pointCount("keypoint error px"), 2);
  QVERIFY2(page.log().contains("best validation error"), qPrintable(page.log()));
  QFile config(page.runDir() + "/config.json");
  QVERIFY(config.open(QIODevice::ReadOnly));
  QVERIFY(config.readAll().contains("\"augment_turns\": 0.5"));
  QVERIFY(page.runDir().contains("runs/observer/"));
  QCOMPARE(page.runCount(), 1);
  page.useRun(0);
  const Project reopened = Project::open(project.folder);
  QVERIFY(QString::fromStdString(reopened.observerModel).startsWith("runs/observer/"));
  QVERIFY(QFile::exists(QString::fromStdString(reopened.observerModelPath())));
  QCOMPARE(QString::fromStdString(reopened.controller), QString::fromStdString(project.controller));  // untouched
}

void TrainPageTest::unsupervisedObserverLearnsKeypointsAndShowsThem() {
  QTemporaryDir dir;
  const Project project = createSampleProject(dir.filePath("p"));
  TrainPage page;
  page.setTrainerExecutable(HYPERSERVO_BINARY);
  page.setProject(project);
  page.setStage(TrainPage::ObserverStage);
  page.setObserverEpochs(1);
  page.setObserverUnsupervised(true, 4, 32);
  const QStringList args = page.observerArguments("r");
  QVERIFY(args.contains("--unsupervised"));
  QCOMPARE(args.at(args.indexOf("--keypoints") + 1), QString("4"));
  QVERIFY(!args.contains("--dataset"));                                // no labels read
  QCOMPARE(args.at(args.indexOf("--batch-size") + 1), QString("32"));  // its own default, the epochs the user's
  QCOMPARE(args.at(args.indexOf("--epochs") + 1), QString("1"));
  QSignalSpy finished(&page, &TrainPage::trainingFinished);
  page.start();
  QVERIFY(finished.wait(120000));
  QVERIFY2(finished.first().at(0).toInt() == 0, qPrintable(page.log()));
  QCOMPARE(page.validationChart()->pointCount("keypoint consistency px"), 1);
  QVERIFY(!page.keypointPreview()->pixmap().isNull());  // the keypoints it found, on six views
  QCOMPARE(page.runCount(), 1);
  // Its keypoints are not the object's: it does not become the project's observer.
  QSignalSpy status(&page, &TrainPage::statusChanged);
  page.useRun(0);
  QVERIFY(status.count() == 1 && status.first().at(0).toString().contains("--keypoint-observer"));
  QCOMPARE(Project::open(project.folder).observerModel, project.observerModel);
  page.setObserverUnsupervised(false);
  const QStringList labelled = page.observerArguments("r");
  QVERIFY(labelled.contains("--dataset"));
  QCOMPARE(labelled.at(labelled.indexOf("--batch-size") + 1), QString("8"));
}

void TrainPageTest::endToEndStageFineTunesBothModels() {
  QTemporaryDir dir;
  Project project = createSampleProject(dir.filePath("p"));
  TrainPage page;
  page.setTrainerExecutable(HYPERSERVO_BINARY);
  page.setProject(project);
  page.setStage(TrainPage::EndToEndStage);
  QSignalSpy finished(&page, &TrainPage::trainingFinished);
  project.observerModel.clear();
  page.setProject(project);
  page.start();  // no observer yet: refused with a reason, nothing started
  QVERIFY(!page.isTraining());
  QVERIFY2(page.log().contains("stage 2"), qPrintable(page.log()));
  project.observerModel = std::string(HYPERSERVO_RESOURCES) + "/models/apriltag_observer.hsm";
  project.controllerModel = std::string(HYPERSERVO_RESOURCES) + "/models/apriltag_hpn.hsm";
  project.controller = "hpn";
  project.save();
  page.setProject(project);
  page.setEndToEndSchedule(1, 20, 3);
  page.start();
  QVERIFY(finished.wait(120000));
  QCOMPARE(finished.first().at(0).toInt(), 0);
  QCOMPARE(page.lossChart()->pointCount("L_E2E"), 1);
  QCOMPARE(page.lossChart()->pointCount("L_NO"), 1);
  QCOMPARE(page.validationChart()->pointCount("E2E validation"), 1);
  QVERIFY(page.runDir().contains("runs/e2e/"));
  QCOMPARE(page.runCount(), 1);
  page.useRun(0);
  const Project reopened = Project::open(project.folder);
  QVERIFY(QString::fromStdString(reopened.controllerModel).endsWith("best_controller.hsm"));
  QVERIFY(QString::fromStdString(reopened.observerModel).endsWith("best_observer.hsm"));
  QVERIFY(QFile::exists(QString::fromStdString(reopened.observerModelPath())));
}

void TrainPageTest::stopEndsTheChildCleanly() {
  QTemporaryDir dir;
  TrainPage page;
  page.setTrainerExecutable(HYPERSERVO_BINARY);
  page.setProject(createSampleProject(dir.filePath("p")));
  tinySchedule(page);
  page.setEpochs(1000);
  QSignalSpy finished(&page, &TrainPage::trainingFinished);
  page.start();
  QTRY_VERIFY_WITH_TIMEOUT(page.lossChart()->pointCount("loss") >= 1, 60000);
  page.stop();
  QVERIFY(finished.wait(60000));
  QCOMPARE(finished.first().at(0).toInt(), 130);  // stopped, not killed
  QVERIFY(page.log().contains("--resume"));
  QVERIFY(QFile::exists(page.runDir() + "/state.json"));
}

void TrainPageTest::crashingTrainerLeavesTheGuiRunning() {
  QTemporaryDir dir;
  const QString script = dir.filePath("crash.sh");
  QFile f(script);
  QVERIFY(f.open(QIODevice::WriteOnly));
  f.write(
      "#!/bin/sh\necho '{\"event\":\"epoch\",\"epoch\":1,\"epochs\":4,\"loss\":0.5,\"wall_s\":1}'\n"
      "echo 'about to fail' >&2\nkill -SEGV $$\n");
  f.close();
  f.setPermissions(QFile::ReadOwner | QFile::WriteOwner | QFile::ExeOwner);
  TrainPage page;
  page.setTrainerExecutable(script);
  page.setProject(createSampleProject(dir.filePath("p")));
  QSignalSpy finished(&page, &TrainPage::trainingFinished);
  page.start();
  QVERIFY(finished.wait(30000));
  QCOMPARE(finished.first().at(1).toBool(), true);
  QVERIFY2(page.log().contains("crashed"), qPrintable(page.log()));
  QVERIFY(page.log().contains("about to fail"));
  QCOMPARE(page.lossChart()->pointCount("loss"), 1);
  QVERIFY(!page.isTraining());
}

void TrainPageTest::missingTrainerIsReported() {
  QTemporaryDir dir;
  TrainPage page;
  page.setTrainerExecutable(dir.filePath("no-such-binary"));
  page.setProject(createSampleProject(dir.filePath("p")));
  QSignalSpy finished(&page, &TrainPage::trainingFinished);
  page.start();
  QVERIFY(finished.count() > 0 || finished.wait(10000));
  QVERIFY2(page.log().contains("could not start"), qPrintable(page.log()));
}

QTEST_MAIN(TrainPageTest)
#include "train_page_test.moc"
