// robot_page.cpp: the Robot page driving the simulated UR5 and the UR
// emulator over TCP, with simulated clicks: connect, state, jog, STOP and
// resume, a lost connection, the Dashboard, the project's object, controller
// and observers, a captured desired view, and servo runs to convergence.
#include "robot_page.h"

#include "sample_project.h"
#include "scene_view_3d.h"

#include "robot/robot.h"
#include "robot/ur_emulator.h"

#include <QCheckBox>
#include <QDir>
#include <QFile>
#include <QTemporaryDir>

#include <QComboBox>
#include <QDoubleSpinBox>
#include <QLabel>
#include <QLineEdit>
#include <QPushButton>
#include <QSignalSpy>
#include <QSpinBox>
#include <QtTest>

using namespace hyperservo;

class RobotPageTest : public QObject {
  Q_OBJECT
 private Q_SLOTS:
  void connectsToTheSimulatedRobotAndShowsItsState() {
    RobotPage page;
    QVERIFY(page.connectRobot());
    QTest::qWait(250);
    QVERIFY2(page.stateLabel()->text().contains("RUNNING"), qPrintable(page.stateLabel()->text()));
    QVERIFY(page.stateLabel()->text().contains("NORMAL"));
    QVERIFY(page.poseLabel()->text().contains("TCP"));
  }

  void holdingAJogButtonMovesTheTcpAndStopLatches() {
    RobotPage page;
    page.show();
    QVERIFY(page.connectRobot());
    const double x0 = page.robot()->state().bMe.translation().x();
    auto* plusX = page.findChild<QPushButton*>("jog_X_plus");
    QVERIFY(plusX);
    QTest::mousePress(plusX, Qt::LeftButton);
    QTest::qWait(500);
    QTest::mouseRelease(plusX, Qt::LeftButton);
    QTest::qWait(400);
    const double moved = page.robot()->state().bMe.translation().x() - x0;
    QVERIFY2(moved > 0.004 && moved < 0.02, qPrintable(QString::number(moved)));  // 0.02 m/s for ~0.5 s

    QTest::mouseClick(page.findChild<QPushButton*>("robotStop"), Qt::LeftButton);
    QVERIFY(page.robot()->stopLatched());
    QVERIFY(!page.jog(0, 1));
    QVERIFY2(page.lastMessage().contains("latched"), qPrintable(page.lastMessage()));
    page.resume();
    QVERIFY(page.jog(0, 1));
  }

  void connectsToAUrByAddressAndReportsALostConnection() {
    UrEmulatorOptions o;
    o.rtdePort = o.scriptPort = o.dashboardPort = 0;
    UrEmulator emulator(o);
    RobotPage page;
    page.robotKind()->setCurrentIndex(1);
    page.hostField()->setText("127.0.0.1");
    page.rtdePortField()->setValue(emulator.rtdePort());
    page.scriptPortField()->setValue(emulator.scriptPort());
    QVERIFY2(page.connectRobot(), qPrintable(page.lastMessage()));
    QTest::qWait(250);
    QVERIFY2(page.stateLabel()->text().contains("RUNNING"), qPrintable(page.stateLabel()->text()));
    emulator.dropConnections();
    QTRY_VERIFY_WITH_TIMEOUT(page.stateLabel()->text().contains("connection lost"), 3000);
  }

  void aBadAddressSaysWhy() {
    RobotPage page;
    page.robotKind()->setCurrentIndex(1);
    page.hostField()->setText("127.0.0.1");
    page.rtdePortField()->setValue(1);
    QVERIFY(!page.connectRobot());
    QVERIFY2(page.lastMessage().contains("127.0.0.1:1"), qPrintable(page.lastMessage()));
  }

  void servoesAnEpisodeToConvergence() {
    RobotPage page;
    page.gainField()->setValue(1.5);
    QVERIFY(page.connectRobot());
    QSignalSpy finished(&page, &RobotPage::servoFinished);
    QVERIFY(page.startServo());
    QVERIFY(finished.wait(60000));
    QVERIFY2(finished.at(0).at(0).toBool(), qPrintable(finished.at(0).at(1).toString()));
  }

  void offersTheProjectsControllerAndObservers() {
    QTemporaryDir dir;
    Project project = createSampleProject(dir.filePath("tag"));
    project.observerModel = std::string(HYPERSERVO_RESOURCES) + "/models/apriltag_observer.hsm";
    RobotPage page;
    page.setProject(project);
    QCOMPARE(page.controllerField()->currentData().toString(), QString("project"));
    QVERIFY(page.controllerField()->currentText().contains("hpn"));
    QCOMPARE(page.observerField()->currentData().toString(), QString("neural"));
    QVERIFY(page.observerField()->findData("apriltag") >= 0);

    // The AprilTag detector only for tag objects; no neural observer without a model.
    const Project port = Project::create(dir.filePath("port").toStdString(), ObjectModel::loadByNameOrPath("charging_port"),
                                         CameraModel::defaultCamera());
    page.setProject(port);
    QCOMPARE(page.observerField()->findData("apriltag"), -1);
    QCOMPARE(page.observerField()->findData("neural"), -1);
    QCOMPARE(page.controllerField()->currentData().toString(), QString("pbvs"));
    QVERIFY(page.connectRobot());
    // The simulated arm's collision world and the 3D view hold the project's object.
    QCOMPARE(page.sceneView()->collisionBodies().size(), std::size_t(2));
    QVERIFY(page.sceneView()->showsArm());
  }

  void capturesADesiredViewThenServoesBackToIt() {
    QTemporaryDir dir;
    const Project project = createSampleProject(dir.filePath("p"));
    RobotPage page;
    page.setProject(project);
    // The project's HPN-NC on the keypoints the AprilTag detector finds, as on a real arm.
    page.observerField()->setCurrentIndex(page.observerField()->findData("apriltag"));
    QCOMPARE(page.controllerField()->currentData().toString(), QString("project"));
    QVERIFY(page.connectRobot());
    QVERIFY2(page.captureDesiredView(), qPrintable(page.lastMessage()));
    QVERIFY(QFile::exists(QDir(dir.filePath("p")).filePath("desired_view.png")));
    QCOMPARE(page.targetField()->currentData().toString(), QString("captured"));
    QVERIFY(page.registerField()->isEnabled());  // an image observer and a desired image
    const Eigen::Vector3d there = page.robot()->state().bMe.translation();

    // Away from it: 3 cm along base x, then back by servoing, registered against the image.
    for (int i = 0; i < 20; ++i) {
      QVERIFY(page.jog(0, +1));
      QTest::qWait(50);
    }
    page.robot()->halt();
    QTest::qWait(300);
    QVERIFY((page.robot()->state().bMe.translation() - there).norm() > 0.01);
    page.registerField()->setChecked(true);
    QSignalSpy finished(&page, &RobotPage::servoFinished);
    QVERIFY2(page.startServo(), qPrintable(page.lastMessage()));
    QVERIFY(page.lastMessage().contains("registered"));
    QVERIFY(finished.wait(60000));
    QVERIFY2(finished.at(0).at(0).toBool(), qPrintable(page.lastMessage()));
    QVERIFY2((page.robot()->state().bMe.translation() - there).norm() < 0.01,
             qPrintable(QString::number((page.robot()->state().bMe.translation() - there).norm())));

    // The view stays with the project: a new page finds it and servoes to it again.
    RobotPage again;
    again.setProject(project);
    QCOMPARE(again.targetField()->currentData().toString(), QString("captured"));
    QVERIFY(again.hasDesiredView());
  }

  void dashboardGatesMotionOnTheSimulatedArmAndTheEmulator() {
    RobotPage page;
    QVERIFY(page.connectRobot());
    QVERIFY(page.dashboardCommand("power off"));
    QTest::qWait(150);
    QVERIFY(!page.jog(0, 1));
    QVERIFY2(page.lastMessage().contains("POWER_OFF"), qPrintable(page.lastMessage()));
    QVERIFY(page.dashboardCommand("brake release"));
    QVERIFY(page.jog(0, 1));
    QVERIFY(!page.dashboardCommand("unlock protective stop"));  // nothing to unlock
    page.disconnectRobot();

    UrEmulatorOptions o;
    o.rtdePort = o.scriptPort = o.dashboardPort = 0;
    UrEmulator emulator(o);
    page.robotKind()->setCurrentIndex(1);
    page.hostField()->setText("127.0.0.1");
    page.rtdePortField()->setValue(emulator.rtdePort());
    page.scriptPortField()->setValue(emulator.scriptPort());
    page.dashboardPortField()->setValue(emulator.dashboardPort());
    QVERIFY2(page.connectRobot(), qPrintable(page.lastMessage()));
    QVERIFY(page.dashboardCommand("power off"));
    QTRY_VERIFY_WITH_TIMEOUT(page.stateLabel()->text().contains("POWER_OFF"), 3000);
    QVERIFY(page.dashboardCommand("power on"));
    QTRY_VERIFY_WITH_TIMEOUT(page.stateLabel()->text().contains("IDLE"), 3000);
    QVERIFY(page.dashboardCommand("brake release"));
    QTRY_VERIFY_WITH_TIMEOUT(page.stateLabel()->text().contains("RUNNING"), 3000);
    QVERIFY(emulator.stats().dashboardCommands >= 3);
  }
};

QTEST_MAIN(RobotPageTest)
#include "robot_page_test.moc"
