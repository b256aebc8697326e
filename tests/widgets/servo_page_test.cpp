// The Servo page runs real episodes through core and replays them.

#include "servo_page.h"
#include "sample_project.h"
#include "scene_view_3d.h"
#include "time_series_chart.h"
#include "util/resources.h"

#include "strict_qt_test.h"

#include <QCheckBox>
#include <QTemporaryDir>
#include <QtTest>

#include <fstream>

using namespace hyperservo;

class ServoPageTest : public QObject {
  Q_OBJECT
 private Q_SLOTS:
  void init() { test_support::failOnWarnings(); }
  void runsOneEpisodeAndPlaysItBack();
  void runsSeveralControllersOnTheSameEpisode();
  void movingTheDesiredCameraRerunsTheEpisode();
  void badModelFileIsReportedNotFatal();
  void detectedCornersOnRenderedImagesDriveTheController();
  void registrationIsOfferedWithImageObserversOnly();
  void theSimulatedUr5CarriesTheCameraThroughTheEpisode();
  void playsLiveWhileTheNeuralObserverEpisodeRuns();
};

// Every action that changes the episode clears the runs first, so runs that
// are there again come from the new episode.
#define WAIT_FOR_RUN(page) QTRY_VERIFY_WITH_TIMEOUT(!(page).runs().empty(), 30000)

void ServoPageTest::runsOneEpisodeAndPlaysItBack() {
  QTemporaryDir dir;
  ServoPage page;
  page.resize(1400, 900);
  page.show();
  page.setProject(createSampleProject(dir.filePath("p")));
  WAIT_FOR_RUN(page);
  QCOMPARE(page.runs().size(), std::size_t(1));
  const ComparedRun& run = page.runs()[0];
  QCOMPARE(QString::fromStdString(run.controller.name), QString("hpn"));
  QVERIFY2(run.error.empty(), run.error.c_str());
  QVERIFY(run.result.success);
  QCOMPARE(page.frameCount(), run.result.steps + 1);  // every state, the last one included
  QCOMPARE(page.findChild<TimeSeriesChart*>("servoErrorChart")->pointCount("hpn"), page.frameCount());
  QCOMPARE(page.frame(), 0);
  page.stepOnce();
  page.stepOnce();
  QCOMPARE(page.frame(), 2);
  page.setSpeed(32.0);
  page.play();
  QTRY_COMPARE_WITH_TIMEOUT(page.frame(), page.frameCount() - 1, 20000);
  page.reset();
  QCOMPARE(page.frame(), 0);

  const QString file = dir.filePath("trajectory.jsonl");
  QVERIFY(page.exportTrajectory(file));
  std::ifstream in(file.toStdString());
  int lines = 0;
  for (std::string line; std::getline(in, line);) {
    const auto j = nlohmann::json::parse(line);
    QVERIFY(j.contains("s") && j.contains("oMc"));
    ++lines;
  }
  QCOMPARE(lines, page.frameCount());
  QVERIFY(page.exportPng(dir.filePath("view.png")));
  QVERIFY(QImage(dir.filePath("view.png")).width() > 100);
}

void ServoPageTest::runsSeveralControllersOnTheSameEpisode() {
  QTemporaryDir dir;
  ServoPage page;
  page.setProject(createSampleProject(dir.filePath("p")));
  WAIT_FOR_RUN(page);
  page.setComparedControllers({"pbvs", "ibvs-mean"});
  WAIT_FOR_RUN(page);
  QCOMPARE(page.runs().size(), std::size_t(3));
  for (const ComparedRun& r : page.runs()) {
    QVERIFY(r.error.empty());
    QVERIFY(r.result.oMd.isApprox(page.runs()[0].result.oMd));
    QVERIFY(r.result.oMc0.isApprox(page.runs()[0].result.oMc0));
  }
  QCOMPARE(QString::fromStdString(page.runs()[1].controller.name), QString("pbvs"));
  QVERIFY(page.findChild<TimeSeriesChart*>("servoErrorChart")->pointCount("ibvs-mean") > 0);
}

void ServoPageTest::movingTheDesiredCameraRerunsTheEpisode() {
  QTemporaryDir dir;
  ServoPage page;
  page.resize(1400, 900);
  page.show();
  page.setProject(createSampleProject(dir.filePath("p")));
  WAIT_FOR_RUN(page);
  const Pose before = page.runs()[0].result.oMd;
  SceneView3D* view = page.sceneView();
  // Shift + wheel: 2 cm along the desired camera's optical axis.
  QWheelEvent wheel(QPointF(50, 50), view->mapToGlobal(QPointF(50, 50)), QPoint(), QPoint(0, 240), Qt::NoButton,
                    Qt::ShiftModifier, Qt::NoScrollPhase, false);
  QApplication::sendEvent(view, &wheel);
  WAIT_FOR_RUN(page);
  const Pose after = page.runs()[0].result.oMd;
  QVERIFY(std::abs((after.translation() - before.translation()).norm() - 0.02) < 1e-9);
  QVERIFY((after.translation() - before.translation()).normalized().isApprox(before.linear().col(2), 1e-9));
}

void ServoPageTest::badModelFileIsReportedNotFatal() {
  QTemporaryDir dir;
  const QString bad = dir.filePath("bad.hsm");
  std::ofstream(bad.toStdString()) << "not a model";
  ServoPage page;
  page.setProject(createSampleProject(dir.filePath("p")));
  WAIT_FOR_RUN(page);
  QSignalSpy errors(&page, &ServoPage::errorOccurred);
  page.setController("hpn", bad);
  WAIT_FOR_RUN(page);
  QCOMPARE(page.runs().size(), std::size_t(1));
  QVERIFY(!page.runs()[0].error.empty());
  QVERIFY(errors.count() >= 1);
  QVERIFY(errors.last().first().toString().contains("bad.hsm"));
  QVERIFY(!page.exportTrajectory(dir.filePath("t.jsonl")));
}

void ServoPageTest::detectedCornersOnRenderedImagesDriveTheController() {
  QTemporaryDir dir;
  ServoPage page;
  page.setProject(createSampleProject(dir.filePath("p")));
  WAIT_FOR_RUN(page);
  page.setCameraImage("lab");
  page.setObserver("apriltag");
  WAIT_FOR_RUN(page);
  QCOMPARE(page.runs().size(), std::size_t(1));
  const EpisodeResult& r = page.runs()[0].result;
  QVERIFY2(page.runs()[0].error.empty(), page.runs()[0].error.c_str());
  QVERIFY(r.success);
  // The controller saw detections: close to, but not exactly, the projections.
  const StepRecord& first = r.trajectory.front();
  const double difference = (first.s - first.sObserved).cwiseAbs().maxCoeff();
  QVERIFY(difference > 0.0);
  QVERIFY(difference < 2.0);
}

void ServoPageTest::registrationIsOfferedWithImageObserversOnly() {
  QTemporaryDir dir;
  ServoPage page;
  page.setProject(createSampleProject(dir.filePath("p")));
  WAIT_FOR_RUN(page);
  auto* registration = page.findChild<QCheckBox*>();
  QVERIFY(registration);
  QVERIFY(!registration->isEnabled());  // ground truth has no images to register
  page.setCameraImage("lab");
  page.setObserver("apriltag");
  WAIT_FOR_RUN(page);
  QVERIFY(registration->isEnabled());
  registration->setChecked(true);  // reruns the episode with registered frames
  WAIT_FOR_RUN(page);
  QVERIFY2(page.runs()[0].error.empty(), page.runs()[0].error.c_str());
  QVERIFY(page.runs()[0].result.success);
}

void ServoPageTest::theSimulatedUr5CarriesTheCameraThroughTheEpisode() {
  QTemporaryDir dir;
  ServoPage page;
  page.setProject(createSampleProject(dir.filePath("p")));
  WAIT_FOR_RUN(page);
  QVERIFY(!page.sceneView()->showsArm());
  const EpisodeResult free = page.runs()[0].result;
  page.setCameraCarrier("ur5");
  WAIT_FOR_RUN(page);
  const EpisodeResult& onArm = page.runs()[0].result;
  QVERIFY2(onArm.success, reasonName(onArm.reason));
  // The same first command; the arm ramps up to it (0.5 m/s²) where the free camera jumps to it,
  // so it covers v dt - v² / 2a instead of v dt.
  auto firstMove = [](const EpisodeResult& r) {
    return (r.trajectory[1].oMc.translation() - r.trajectory[0].oMc.translation()).norm();
  };
  QVERIFY(onArm.trajectory[0].v.isApprox(free.trajectory[0].v, 1e-4));
  QVERIFY2(firstMove(onArm) < firstMove(free) - 1e-4,
           qPrintable(QString("%1 vs %2").arg(firstMove(onArm)).arg(firstMove(free))));
  const int mid = page.frameCount() / 2;
  page.seek(mid);
  QVERIFY(page.sceneView()->showsArm());
  // The joints the arm reached put its camera where the episode's camera is at that step.
  QCOMPARE(onArm.trajectory[mid].robotJoints.size(), Eigen::Index(6));
  QVERIFY(page.sceneView()->arm()->oMc.isApprox(onArm.trajectory[mid].oMc, 1e-9));
  page.setCameraCarrier("free");
  WAIT_FOR_RUN(page);
  page.seek(mid);
  QVERIFY(!page.sceneView()->showsArm());
}

void ServoPageTest::playsLiveWhileTheNeuralObserverEpisodeRuns() {
  // The sample project's stage-2 observer in the loop on unseen scenes.
  QTemporaryDir dir;
  ServoPage page;
  page.setProject(createSampleProject(dir.filePath("p")));
  WAIT_FOR_RUN(page);
  page.setCameraImage("unseen");
  page.setObserver("neural");
  // At 32x the playback outruns the episode, so it shows steps while the
  // episode still runs and waits for the next ones.
  page.setSpeed(32.0);
  page.play();
  QTRY_VERIFY_WITH_TIMEOUT(page.frame() >= 3, 30000);
  const bool stepsShownBeforeTheEnd = page.runs().empty();
  WAIT_FOR_RUN(page);
  QVERIFY(stepsShownBeforeTheEnd || page.stalledTicks() > 0);
  QVERIFY2(page.stalledTicks() > 0, "the playback never caught up with the running episode");
  const ComparedRun& run = page.runs()[0];
  QVERIFY2(run.error.empty(), run.error.c_str());
  QCOMPARE(run.controller.name, std::string("hpn"));
  // The controller saw the network's keypoints, not the projections.
  const StepRecord& first = run.result.trajectory.front();
  QVERIFY((first.s - first.sObserved).cwiseAbs().maxCoeff() > 0.0);
  // Playback goes on to the last step after the episode has ended.
  QTRY_COMPARE_WITH_TIMEOUT(page.frame(), page.frameCount() - 1, 30000);
}

QTEST_MAIN(ServoPageTest)
#include "servo_page_test.moc"
