// robot_page.cpp: the Robot page driving the simulated UR5 and the UR
// emulator over TCP, with simulated clicks: connect, state, jog, STOP and
// resume, a lost connection, the Dashboard, the project's object, controller
// and observers, a captured desired view, and servo runs to convergence.
#include "robot_page.h"

#include "sample_project.h"
#include "scene_view_3d.h"

#include "robot/camera_source.h"
#include "robot/robot.h"
#include "robot/robot_factory.h"
#include "robot/ur_emulator.h"

#include "strict_qt_test.h"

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

namespace {

// A page's field by its object name (the page keeps no getters for them).
template <typename Widget>
Widget* child(QWidget& page, const char* name) {
  Widget* widget = page.findChild<Widget*>(name);
  if (!widget) qFatal("no %s named %s", Widget::staticMetaObject.className(), name);
  return widget;
}

// The real parts, keeping the robot the page built so that a test can watch it.
struct RecordingParts {
  PageParts parts = PageParts::standard();
  std::shared_ptr<Robot> built;
  RecordingParts() {
    parts.makeRobot = [this](const RobotRequest& request) {
      RobotConnection connection = makeRobot(request);
      built = connection.robot;
      return connection;
    };
  }
  Robot* robot() const { return built.get(); }
};

// A robot that only records what it is told: the page must work through the Robot interface alone.
class FakeRobot : public Robot {
 public:
  FakeRobot() : Robot(SafetyLimits{}, Pose::Identity()) {}
  std::string name() const override { return "fake"; }
  void connect() override { connected_ = true; }
  void disconnect() override { connected_ = false; }
  bool connected() const override { return connected_; }
  RobotState state() const override {
    RobotState s;
    s.robotMode = static_cast<int>(RobotMode::Running);
    s.bMe.translation() = Eigen::Vector3d(0.1, -0.3, 0.4);
    return s;
  }
  double stateAgeSeconds() const override { return 0.0; }
  int twists = 0;

 protected:
  void commandFlangeTwist(const Twist&, double, double, double) override { ++twists; }
  void commandStop(double) noexcept override {}

 private:
  bool connected_ = false;
};

// A camera that always shows one grey frame.
class FakeCamera : public CameraSource {
 public:
  explicit FakeCamera(const CameraModel& camera) : camera_(camera) {}
  std::string name() const override { return "fake camera"; }
  std::optional<RgbImage> grab() override {
    ++grabs;
    RgbImage image;
    image.width = camera_.width;
    image.height = camera_.height;
    image.data.assign(static_cast<std::size_t>(3 * image.width * image.height), 128);
    return image;
  }
  static inline int grabs = 0;

 private:
  CameraModel camera_;
};

}  // namespace

class RobotPageTest : public QObject {
  Q_OBJECT
 private Q_SLOTS:
  void init() { test_support::failOnWarnings(); }
  void worksWithTheRobotAndCameraItIsHanded() {
    auto fake = std::make_shared<FakeRobot>();
    RobotRequest asked;
    PageParts parts = PageParts::standard();
    parts.makeRobot = [&](const RobotRequest& request) {
      asked = request;
      RobotConnection connection;
      connection.robot = fake;
      return connection;
    };
    parts.makeCamera = [](const std::string&, const CameraModel& camera, const std::optional<SimulatedCameraSetup>&) {
      return std::unique_ptr<CameraSource>(std::make_unique<FakeCamera>(camera));
    };
    RobotPage page(parts);
    child<QComboBox>(page, "robotKind")->setCurrentIndex(1);
    child<QLineEdit>(page, "robotHost")->setText("10.0.0.7");
    child<QSpinBox>(page, "rtdePort")->setValue(30014);
    FakeCamera::grabs = 0;
    QVERIFY2(page.connectRobot(), qPrintable(page.lastMessage()));
    QCOMPARE(asked.spec, std::string("ur://10.0.0.7:30014"));
    QVERIFY(fake->connected());
    QVERIFY(page.lastMessage().contains("fake"));
    QVERIFY(FakeCamera::grabs >= 1);  // the preview came from the camera it was handed
    QTRY_VERIFY_WITH_TIMEOUT(child<QLabel>(page, "robotState")->text().contains("RUNNING"), 2000);
    QVERIFY(page.jog(0, +1));
    QVERIFY(fake->twists >= 1);
    QVERIFY(!page.dashboardCommand("power on"));  // this robot came without a Dashboard
    page.disconnectRobot();
    QVERIFY(!fake->connected());
  }

  void connectsToTheSimulatedRobotAndShowsItsState() {
    RobotPage page;
    QVERIFY(page.connectRobot());
    QTest::qWait(250);
    QVERIFY2(child<QLabel>(page, "robotState")->text().contains("RUNNING"),
             qPrintable(child<QLabel>(page, "robotState")->text()));
    QVERIFY(child<QLabel>(page, "robotState")->text().contains("NORMAL"));
    QVERIFY(child<QLabel>(page, "robotPose")->text().contains("TCP"));
  }

  void holdingAJogButtonMovesTheTcpAndStopLatches() {
    RecordingParts parts;
    RobotPage page(parts.parts);
    page.show();
    QVERIFY(page.connectRobot());
    const double x0 = parts.robot()->state().bMe.translation().x();
    auto* plusX = page.findChild<QPushButton*>("jog_X_plus");
    QVERIFY(plusX);
    QTest::mousePress(plusX, Qt::LeftButton);
    QTest::qWait(500);
    QTest::mouseRelease(plusX, Qt::LeftButton);
    QTest::qWait(400);
    const double moved = parts.robot()->state().bMe.translation().x() - x0;
    QVERIFY2(moved > 0.004 && moved < 0.02, qPrintable(QString::number(moved)));  // 0.02 m/s for ~0.5 s

    QTest::mouseClick(page.findChild<QPushButton*>("robotStop"), Qt::LeftButton);
    QVERIFY(parts.robot()->stopLatched());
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
    child<QComboBox>(page, "robotKind")->setCurrentIndex(1);
    child<QLineEdit>(page, "robotHost")->setText("127.0.0.1");
    child<QSpinBox>(page, "rtdePort")->setValue(emulator.rtdePort());
    child<QSpinBox>(page, "scriptPort")->setValue(emulator.scriptPort());
    QVERIFY2(page.connectRobot(), qPrintable(page.lastMessage()));
    QTest::qWait(250);
    QVERIFY2(child<QLabel>(page, "robotState")->text().contains("RUNNING"),
             qPrintable(child<QLabel>(page, "robotState")->text()));
    emulator.dropConnections();
    QTRY_VERIFY_WITH_TIMEOUT(child<QLabel>(page, "robotState")->text().contains("connection lost"), 3000);
  }

  void aBadAddressSaysWhy() {
    RobotPage page;
    child<QComboBox>(page, "robotKind")->setCurrentIndex(1);
    child<QLineEdit>(page, "robotHost")->setText("127.0.0.1");
    child<QSpinBox>(page, "rtdePort")->setValue(1);
    QVERIFY(!page.connectRobot());
    QVERIFY2(page.lastMessage().contains("127.0.0.1:1"), qPrintable(page.lastMessage()));
  }

  void servoesAnEpisodeToConvergence() {
    RobotPage page;
    child<QDoubleSpinBox>(page, "servoGain")->setValue(1.5);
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
    QCOMPARE(child<QComboBox>(page, "servoController")->currentData().toString(), QString("project"));
    QVERIFY(child<QComboBox>(page, "servoController")->currentText().contains("hpn"));
    QCOMPARE(child<QComboBox>(page, "servoObserver")->currentData().toString(), QString("neural"));
    QVERIFY(child<QComboBox>(page, "servoObserver")->findData("apriltag") >= 0);

    // The AprilTag detector only for tag objects; no neural observer without a model.
    const Project port = Project::create(dir.filePath("port").toStdString(),
                                         ObjectModel::loadByNameOrPath("charging_port"), CameraModel::defaultCamera());
    page.setProject(port);
    QCOMPARE(child<QComboBox>(page, "servoObserver")->findData("apriltag"), -1);
    QCOMPARE(child<QComboBox>(page, "servoObserver")->findData("neural"), -1);
    QCOMPARE(child<QComboBox>(page, "servoController")->currentData().toString(), QString("pbvs"));
    QVERIFY(page.connectRobot());
    // The simulated arm's collision world and the 3D view hold the project's object.
    QCOMPARE(page.sceneView()->collisionBodies().size(), std::size_t(2));
    QVERIFY(page.sceneView()->showsArm());
  }

  void capturesADesiredViewThenServoesBackToIt() {
    QTemporaryDir dir;
    const Project project = createSampleProject(dir.filePath("p"));
    RecordingParts parts;
    RobotPage page(parts.parts);
    page.setProject(project);
    // The project's HPN-NC on the keypoints the AprilTag detector finds, as on a real arm.
    child<QComboBox>(page, "servoObserver")
        ->setCurrentIndex(child<QComboBox>(page, "servoObserver")->findData("apriltag"));
    QCOMPARE(child<QComboBox>(page, "servoController")->currentData().toString(), QString("project"));
    QVERIFY(page.connectRobot());
    QVERIFY2(page.captureDesiredView(), qPrintable(page.lastMessage()));
    QVERIFY(QFile::exists(QDir(dir.filePath("p")).filePath("desired_view.png")));
    QCOMPARE(child<QComboBox>(page, "servoTarget")->currentData().toString(), QString("captured"));
    QVERIFY(child<QCheckBox>(page, "registerToDesired")->isEnabled());  // an image observer and a desired image
    const Eigen::Vector3d there = parts.robot()->state().bMe.translation();

    // Away from it: 3 cm along base x, then back by servoing, registered against the image.
    for (int i = 0; i < 20; ++i) {
      QVERIFY(page.jog(0, +1));
      QTest::qWait(50);
    }
    parts.robot()->halt();
    QTest::qWait(300);
    QVERIFY((parts.robot()->state().bMe.translation() - there).norm() > 0.01);
    child<QCheckBox>(page, "registerToDesired")->setChecked(true);
    QSignalSpy finished(&page, &RobotPage::servoFinished);
    QVERIFY2(page.startServo(), qPrintable(page.lastMessage()));
    QVERIFY(page.lastMessage().contains("registered"));
    QVERIFY(finished.wait(60000));
    QVERIFY2(finished.at(0).at(0).toBool(), qPrintable(page.lastMessage()));
    QVERIFY2((parts.robot()->state().bMe.translation() - there).norm() < 0.01,
             qPrintable(QString::number((parts.robot()->state().bMe.translation() - there).norm())));

    // The view stays with the project: a new page finds it and servoes to it again.
    RobotPage again;
    again.setProject(project);
    QCOMPARE(child<QComboBox>(again, "servoTarget")->currentData().toString(), QString("captured"));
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
    child<QComboBox>(page, "robotKind")->setCurrentIndex(1);
    child<QLineEdit>(page, "robotHost")->setText("127.0.0.1");
    child<QSpinBox>(page, "rtdePort")->setValue(emulator.rtdePort());
    child<QSpinBox>(page, "scriptPort")->setValue(emulator.scriptPort());
    child<QSpinBox>(page, "dashboardPort")->setValue(emulator.dashboardPort());
    QVERIFY2(page.connectRobot(), qPrintable(page.lastMessage()));
    QVERIFY(page.dashboardCommand("power off"));
    QTRY_VERIFY_WITH_TIMEOUT(child<QLabel>(page, "robotState")->text().contains("POWER_OFF"), 3000);
    QVERIFY(page.dashboardCommand("power on"));
    QTRY_VERIFY_WITH_TIMEOUT(child<QLabel>(page, "robotState")->text().contains("IDLE"), 3000);
    QVERIFY(page.dashboardCommand("brake release"));
    QTRY_VERIFY_WITH_TIMEOUT(child<QLabel>(page, "robotState")->text().contains("RUNNING"), 3000);
    QVERIFY(emulator.stats().dashboardCommands >= 3);
  }
};

QTEST_MAIN(RobotPageTest)
#include "robot_page_test.moc"
