// The Robot page driving the simulated UR5 and the UR emulator over TCP, with
// simulated clicks: connect, state, jog, STOP and resume, a lost connection,
// and a servo episode to convergence.
#include "robot_page.h"

#include "robot/robot.h"
#include "robot/ur_emulator.h"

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
};

QTEST_MAIN(RobotPageTest)
#include "robot_page_test.moc"
