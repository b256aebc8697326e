#include "robot_page.h"

#include "keypoint_image_view.h"

#include "control/controller.h"
#include "eval/episode_sampler.h"
#include "nn/neural_controller.h"
#include "observe/observer.h"
#include "robot/camera_source.h"
#include "robot/servo_loop.h"
#include "robot/sim_robot.h"
#include "robot/ur_driver.h"
#include "robot/workcell.h"
#include "util/errors.h"
#include "util/resources.h"

#include <QComboBox>
#include <QDoubleSpinBox>
#include <QFormLayout>
#include <QGridLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QLabel>
#include <QLineEdit>
#include <QMetaObject>
#include <QPlainTextEdit>
#include <QPointer>
#include <QPushButton>
#include <QSpinBox>
#include <QTimer>
#include <QVBoxLayout>
#include <QtConcurrent/QtConcurrent>

namespace hyperservo {

namespace {

QDoubleSpinBox* spin(double value, double min, double max, double step, int decimals, const QString& suffix) {
  auto* s = new QDoubleSpinBox;
  s->setRange(min, max);
  s->setDecimals(decimals);
  s->setSingleStep(step);
  s->setValue(value);
  s->setSuffix(suffix);
  return s;
}

}  // namespace

RobotPage::RobotPage(QWidget* parent) : QWidget(parent) {
  auto* layout = new QHBoxLayout(this);
  auto* left = new QVBoxLayout;
  layout->addLayout(left, 0);

  auto* connection = new QGroupBox(tr("Connection"));
  auto* form = new QFormLayout(connection);
  robotKind_ = new QComboBox;
  robotKind_->addItem(tr("Simulated UR5"), "sim");
  robotKind_->addItem(tr("UR robot (RTDE + URScript)"), "ur");
  host_ = new QLineEdit("127.0.0.1");
  rtdePort_ = new QSpinBox;
  rtdePort_->setRange(1, 65535);
  rtdePort_->setValue(30004);
  scriptPort_ = new QSpinBox;
  scriptPort_->setRange(1, 65535);
  scriptPort_->setValue(30002);
  connect_ = new QPushButton(tr("Connect"));
  form->addRow(tr("Robot"), robotKind_);
  form->addRow(tr("Address"), host_);
  form->addRow(tr("RTDE port"), rtdePort_);
  form->addRow(tr("Script port"), scriptPort_);
  form->addRow(connect_);
  left->addWidget(connection);
  auto updateAddress = [this] {
    const bool ur = robotKind_->currentData().toString() == "ur";
    host_->setEnabled(ur);
    rtdePort_->setEnabled(ur);
    scriptPort_->setEnabled(ur);
  };
  connect(robotKind_, &QComboBox::currentIndexChanged, this, updateAddress);
  updateAddress();
  connect(connect_, &QPushButton::clicked, this, [this] { isConnected() ? disconnectRobot() : (void)connectRobot(); });

  auto* stateBox = new QGroupBox(tr("State"));
  auto* stateLayout = new QVBoxLayout(stateBox);
  state_ = new QLabel(tr("not connected"));
  pose_ = new QLabel("-");
  joints_ = new QLabel("-");
  for (QLabel* l : {state_, pose_, joints_}) {
    l->setTextInteractionFlags(Qt::TextSelectableByMouse);
    stateLayout->addWidget(l);
  }
  left->addWidget(stateBox);

  auto* limits = new QGroupBox(tr("Safety limits (applied at connect)"));
  auto* limitsForm = new QFormLayout(limits);
  maxLinear_ = spin(0.15, 0.001, 0.5, 0.01, 3, " m/s");
  maxAngular_ = spin(0.15, 0.001, 1.0, 0.01, 3, " rad/s");
  zMin_ = spin(0.02, -0.5, 1.0, 0.01, 3, " m");
  limitsForm->addRow(tr("Per-axis speed"), maxLinear_);
  limitsForm->addRow(tr("Per-axis turn rate"), maxAngular_);
  limitsForm->addRow(tr("Lowest flange/camera z"), zMin_);
  left->addWidget(limits);

  auto* jogBox = new QGroupBox(tr("Jog (hold; base frame)"));
  auto* jogGrid = new QGridLayout(jogBox);
  const char* axes[] = {"X", "Y", "Z", "Rx", "Ry", "Rz"};
  for (int axis = 0; axis < 6; ++axis) {
    for (int direction : {-1, 1}) {
      auto* b = new QPushButton(QString("%1%2").arg(direction > 0 ? "+" : "−").arg(axes[axis]));
      b->setAutoRepeat(false);
      b->setObjectName(QString("jog_%1_%2").arg(axes[axis]).arg(direction > 0 ? "plus" : "minus"));
      jogGrid->addWidget(b, axis, direction > 0 ? 1 : 0);
      connect(b, &QPushButton::pressed, this, [this, axis, direction] {
        jogAxis_ = axis;
        jogDirection_ = direction;
        if (jog(axis, direction)) jogTimer_->start();
      });
      connect(b, &QPushButton::released, this, [this] {
        jogTimer_->stop();
        jogAxis_ = -1;
        if (robot_) robot_->halt();
      });
    }
  }
  jogLinear_ = spin(0.02, 0.001, 0.15, 0.005, 3, " m/s");
  jogAngular_ = spin(0.1, 0.01, 0.15, 0.01, 2, " rad/s");
  jogGrid->addWidget(new QLabel(tr("speed")), 6, 0);
  jogGrid->addWidget(jogLinear_, 6, 1);
  jogGrid->addWidget(new QLabel(tr("turn rate")), 7, 0);
  jogGrid->addWidget(jogAngular_, 7, 1);
  left->addWidget(jogBox);
  jogTimer_ = new QTimer(this);
  jogTimer_->setInterval(50);  // well inside the 0.2 s command timeout
  connect(jogTimer_, &QTimer::timeout, this, [this] {
    if (jogAxis_ >= 0 && !jog(jogAxis_, jogDirection_)) jogTimer_->stop();
  });

  stop_ = new QPushButton(tr("STOP (Esc)"));
  stop_->setObjectName("robotStop");
  stop_->setMinimumHeight(64);
  stop_->setStyleSheet("QPushButton { background: #c62828; color: white; font-size: 20px; font-weight: bold; }");
  connect(stop_, &QPushButton::clicked, this, &RobotPage::stop);
  resume_ = new QPushButton(tr("Resume"));
  connect(resume_, &QPushButton::clicked, this, &RobotPage::resume);
  left->addWidget(stop_);
  left->addWidget(resume_);
  left->addStretch(1);

  auto* right = new QVBoxLayout;
  layout->addLayout(right, 1);
  auto* servoBox = new QGroupBox(tr("Servo"));
  auto* servoForm = new QFormLayout(servoBox);
  controller_ = new QComboBox;
  for (const std::string& n : classicalControllerNames()) controller_->addItem(QString::fromStdString(n));
  observer_ = new QComboBox;
  observer_->addItems({"gt", "apriltag"});
  camera_ = new QLineEdit("sim");
  camera_->setToolTip(tr("sim, v4l2:N, file:PATH or folder:PATH"));
  episode_ = new QSpinBox;
  episode_->setRange(0, 1000000);
  gain_ = spin(0.4, 0.01, 5.0, 0.1, 2, "");
  servo_ = new QPushButton(tr("Servo to the episode's desired pose"));
  servoForm->addRow(tr("Controller"), controller_);
  servoForm->addRow(tr("Observer"), observer_);
  servoForm->addRow(tr("Camera"), camera_);
  servoForm->addRow(tr("Episode (seed 1)"), episode_);
  servoForm->addRow(tr("Gain λ"), gain_);
  servoForm->addRow(servo_);
  right->addWidget(servoBox);
  connect(servo_, &QPushButton::clicked, this, [this] {
    if (servoRunning()) servoCancel_ = true;
    else startServo();
  });
  image_ = new KeypointImageView;
  right->addWidget(image_, 1);
  log_ = new QPlainTextEdit;
  log_->setReadOnly(true);
  log_->setMaximumBlockCount(500);
  log_->setMaximumHeight(120);
  right->addWidget(log_);

  refresh_ = new QTimer(this);
  refresh_->setInterval(100);
  connect(refresh_, &QTimer::timeout, this, &RobotPage::refreshState);
  servoWatcher_ = new QFutureWatcher<ServoLoopResult>(this);
  connect(servoWatcher_, &QFutureWatcher<ServoLoopResult>::finished, this, [this] {
    const ServoLoopResult r = servoWatcher_->result();
    servo_->setText(tr("Servo to the episode's desired pose"));
    say(tr("servo: %1 after %2 steps%3").arg(QString::fromStdString(r.endReason)).arg(r.steps)
            .arg(r.message.empty() ? QString() : ": " + QString::fromStdString(r.message)));
    Q_EMIT servoFinished(r.converged, QString::fromStdString(r.endReason));
  });
  setConnectedUi(false);
}

RobotPage::~RobotPage() {
  servoStop_ = true;
  servoWatcher_->waitForFinished();
  if (robot_) robot_->halt();
}

void RobotPage::say(const QString& message) {
  lastMessage_ = message;
  log_->appendPlainText(message);
  Q_EMIT statusChanged(message);
}

bool RobotPage::isConnected() const { return robot_ && robot_->connected(); }
bool RobotPage::servoRunning() const { return servoWatcher_->isRunning(); }

void RobotPage::setConnectedUi(bool connected) {
  connect_->setText(connected ? tr("Disconnect") : tr("Connect"));
  robotKind_->setEnabled(!connected);
  for (QDoubleSpinBox* s : {maxLinear_, maxAngular_, zMin_}) s->setEnabled(!connected);
  servo_->setEnabled(connected);
}

bool RobotPage::connectRobot() {
  if (servoRunning()) return false;
  SafetyLimits limits;
  limits.maxLinearSpeed = maxLinear_->value();
  limits.maxAngularSpeed = maxAngular_->value();
  limits.workspace.min().z() = zMin_->value();
  const Workcell cell = Workcell::standard();
  const ObjectModel object = ObjectModel::loadByNameOrPath("apriltag");
  try {
    if (robotKind_->currentData().toString() == "sim") {
      SimRobotOptions o;
      o.limits = limits;
      o.arm = SimulatedUr5Options::inWorkcell(cell, object);
      auto sim = std::make_shared<SimRobot>(o);
      const EpisodeSpec e = EpisodeSampler(object, CameraModel::defaultCamera(), ProtocolConfig::simulation(), 1).episode(episode_->value());
      sim->arm().moveFlangeTo(cell.flangeFor(e.oMc0));
      robot_ = sim;
    } else {
      UrDriverOptions o;
      o.host = host_->text().trimmed().toStdString();
      o.rtdePort = rtdePort_->value();
      o.scriptPort = scriptPort_->value();
      o.limits = limits;
      o.eMc = cell.eMc;
      robot_ = std::make_shared<UrDriver>(o);
    }
    robot_->connect();
  } catch (const std::exception& e) {
    robot_.reset();
    say(tr("connect failed: %1").arg(QString::fromUtf8(e.what())));
    setConnectedUi(false);
    return false;
  }
  say(tr("connected to %1").arg(QString::fromStdString(robot_->name())));
  setConnectedUi(true);
  refresh_->start();
  refreshState();
  previewFrame();
  return true;
}

bool RobotPage::previewFrame() {
  if (!robot_) return false;
  const ObjectModel object = ObjectModel::loadByNameOrPath("apriltag");
  const CameraModel camera = CameraModel::defaultCamera();
  try {
    auto source = makeCameraSource(camera_->text().trimmed().toStdString(), camera,
                                   SimulatedCameraSetup{robot_.get(), object, Workcell::standard(), SceneStyle{"lab", 1, {}}});
    const std::optional<RgbImage> frame = source->grab();
    if (!frame) return false;
    image_->setCamera(camera);
    image_->setBackground(QImage(frame->data.data(), frame->width, frame->height, frame->width * 3, QImage::Format_RGB888).copy());
  } catch (const std::exception& e) {
    say(tr("camera: %1").arg(QString::fromUtf8(e.what())));
    return false;
  }
  return true;
}

void RobotPage::disconnectRobot() {
  servoStop_ = true;
  servoWatcher_->waitForFinished();
  refresh_->stop();
  if (robot_) {
    robot_->halt();
    robot_->disconnect();
  }
  robot_.reset();
  state_->setText(tr("not connected"));
  setConnectedUi(false);
  say(tr("disconnected"));
}

void RobotPage::refreshState() {
  if (!robot_) return;
  if (!robot_->connected()) {
    state_->setText(tr("connection lost: %1").arg(QString::fromStdString(robot_->connectionError())));
    return;
  }
  const RobotState s = robot_->state();
  state_->setText(tr("robot %1 · safety %2 · program %3%4")
                      .arg(QString::fromStdString(robotModeName(s.robotMode)), QString::fromStdString(safetyModeName(s.safetyMode)),
                           QString::fromStdString(runtimeStateName(s.runtimeState)),
                           robot_->stopLatched() ? tr(" · STOP latched") : QString()));
  const Eigen::Vector3d p = s.bMe.translation(), r = rotationToThetaU(s.bMe.linear());
  pose_->setText(tr("TCP  x %1  y %2  z %3 m   rx %4  ry %5  rz %6 rad")
                     .arg(p.x(), 0, 'f', 4).arg(p.y(), 0, 'f', 4).arg(p.z(), 0, 'f', 4)
                     .arg(r.x(), 0, 'f', 3).arg(r.y(), 0, 'f', 3).arg(r.z(), 0, 'f', 3));
  QStringList q;
  for (int i = 0; i < 6; ++i) q << QString::number(s.q(i) * 180.0 / M_PI, 'f', 1);
  joints_->setText(tr("joints (deg)  %1").arg(q.join("  ")));
}

bool RobotPage::jog(int axis, int direction) {
  if (!robot_) {
    say(tr("jog: not connected"));
    return false;
  }
  Twist v = Twist::Zero();
  v(axis) = direction * (axis < 3 ? jogLinear_->value() : jogAngular_->value());
  const CommandOutcome out = robot_->sendFlangeTwist(v);
  if (!out.sent) say(tr("jog refused: %1").arg(QString::fromStdString(out.reason)));
  return out.sent;
}

void RobotPage::stop() {
  servoStop_ = true;
  jogTimer_->stop();
  if (robot_) robot_->stop();
  say(tr("STOP: the robot is stopped and latched; Resume to move again"));
}

void RobotPage::resume() {
  if (!robot_) return;
  robot_->resume();
  say(tr("resumed"));
}

bool RobotPage::startServo() {
  if (!robot_ || servoRunning()) return false;
  const ObjectModel object = ObjectModel::loadByNameOrPath("apriltag");
  const CameraModel camera = CameraModel::defaultCamera();
  const Workcell cell = Workcell::standard();
  const EpisodeSpec e = EpisodeSampler(object, camera, ProtocolConfig::simulation(), 1).episode(episode_->value());
  std::shared_ptr<CameraSource> source;
  std::shared_ptr<Observer> observer;
  std::shared_ptr<Controller> controller;
  try {
    source = makeCameraSource(camera_->text().trimmed().toStdString(), camera,
                              SimulatedCameraSetup{robot_.get(), object, cell, SceneStyle{"lab", 1, {}}});
    observer = makeObserver(observer_->currentText().toStdString(), object, camera);
    controller = makeAnyController(controller_->currentText().toStdString(), {camera, object, gain_->value()}, "");
  } catch (const std::exception& error) {
    say(tr("servo: %1").arg(QString::fromUtf8(error.what())));
    return false;
  }
  image_->setCamera(camera);
  image_->setObject(object);
  image_->clearTrajectories();
  servoStop_ = false;
  servoCancel_ = false;
  servo_->setText(tr("Stop servoing"));
  say(tr("servo: episode %1 with %2").arg(episode_->value()).arg(controller_->currentText()));
  std::shared_ptr<Robot> robot = robot_;
  const DesiredObservation desired = desiredFromPose(object, camera, e.oMd);
  QPointer<RobotPage> self(this);
  servoWatcher_->setFuture(QtConcurrent::run([=]() {
    ServoLoop loop(*robot, *source, *observer, *controller, object, camera);
    loop.setFrameCallback([self](const RgbImage& frame) {
      const QImage image = QImage(frame.data.data(), frame.width, frame.height, frame.width * 3, QImage::Format_RGB888).copy();
      QMetaObject::invokeMethod(self, [self, image] {
        if (self) self->image_->setBackground(image);
      }, Qt::QueuedConnection);
    });
    return loop.run(desired, ServoLoopOptions{}, [self, this](const StepRecord& step) {
      QMetaObject::invokeMethod(self, [self, step] {
        if (self) self->image_->showStep(step);
      }, Qt::QueuedConnection);
      return !servoCancel_.load();
    }, &servoStop_);
  }));
  return true;
}

}  // namespace hyperservo
