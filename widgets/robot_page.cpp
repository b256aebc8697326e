#include "robot_page.h"

#include "qt_image.h"

#include "keypoint_image_view.h"
#include "scene_view_3d.h"

#include "control/controller.h"
#include "nn/neural_controller.h"
#include "observe/desired_registration.h"
#include "observe/observer.h"
#include "robot/camera_source.h"
#include "robot/sim_robot.h"
#include "robot/ur_dashboard.h"
#include "robot/workcell.h"
#include "scene/episode_sampler.h"
#include "util/errors.h"
#include "util/resources.h"

#include <QCheckBox>
#include <QComboBox>
#include <QDir>
#include <QDoubleSpinBox>
#include <QFile>
#include <QFormLayout>
#include <QGridLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QLabel>
#include <QLineEdit>
#include <QMetaObject>
#include <QPixmap>
#include <QPlainTextEdit>
#include <QPointer>
#include <QPushButton>
#include <QScrollArea>
#include <QScrollBar>
#include <QSpinBox>
#include <QSplitter>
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

constexpr char kDesiredViewFile[] = "desired_view.png";

}  // namespace

RobotPage::RobotPage(PageParts parts, QWidget* parent) : QWidget(parent), parts_(std::move(parts)) {
  project_.object = ObjectModel::loadByNameOrPath("apriltag");
  auto* layout = new QHBoxLayout(this);
  // The controls scroll on small screens; the views take the rest.
  auto* controls = new QWidget;
  auto* left = new QVBoxLayout(controls);
  left->setContentsMargins(0, 0, 0, 0);
  auto* scroll = new QScrollArea;
  scroll->setWidget(controls);
  scroll->setWidgetResizable(true);
  scroll->setHorizontalScrollBarPolicy(Qt::ScrollBarAlwaysOff);
  layout->addWidget(scroll, 0);

  left->addWidget(buildConnectionBox());

  left->addWidget(buildStateBox());

  left->addWidget(buildDashboardBox());

  left->addWidget(buildLimitsBox());

  left->addWidget(buildJogBox());

  left->addWidget(buildServoBox());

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
  // As wide as the controls want, plus the scroll bar: nothing is cut on the right.
  scroll->setMinimumWidth(controls->minimumSizeHint().width() + scroll->verticalScrollBar()->sizeHint().width() + 6);

  auto* right = new QVBoxLayout;
  layout->addLayout(right, 1);
  auto* views = new QSplitter(Qt::Horizontal);
  scene_ = new SceneView3D;
  scene_->setObjectName("robotScene");
  scene_->setDesiredEditable(false);
  image_ = new KeypointImageView;
  views->addWidget(scene_);
  views->addWidget(image_);
  views->setStretchFactor(0, 1);
  views->setStretchFactor(1, 1);
  right->addWidget(views, 1);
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
    servo_->setText(tr("Servo"));
    say(tr("servo: %1 after %2 steps%3")
            .arg(QString::fromStdString(r.endReason))
            .arg(r.steps)
            .arg(r.message.empty() ? QString() : ": " + QString::fromStdString(r.message)));
    Q_EMIT servoFinished(r.converged, QString::fromStdString(r.endReason));
  });
  scene_->setScene(project_.object, project_.camera);
  refreshChoices();
  setConnectedUi(false);
}

QWidget* RobotPage::buildConnectionBox() {
  auto* connection = new QGroupBox(tr("Connection"));
  auto* form = new QFormLayout(connection);
  robotKind_ = new QComboBox;
  robotKind_->setObjectName("robotKind");
  robotKind_->addItem(tr("Simulated UR5"), "sim");
  robotKind_->addItem(tr("UR robot (RTDE + URScript)"), "ur");
  host_ = new QLineEdit("127.0.0.1");
  host_->setObjectName("robotHost");
  rtdePort_ = new QSpinBox;
  rtdePort_->setObjectName("rtdePort");
  rtdePort_->setRange(1, 65535);
  rtdePort_->setValue(30004);
  scriptPort_ = new QSpinBox;
  scriptPort_->setObjectName("scriptPort");
  scriptPort_->setRange(1, 65535);
  scriptPort_->setValue(30002);
  scriptPort_->setToolTip(tr("URScript on 30002 needs Remote Control mode on e-Series robots"));
  dashboardPort_ = new QSpinBox;
  dashboardPort_->setObjectName("dashboardPort");
  dashboardPort_->setRange(1, 65535);
  dashboardPort_->setValue(29999);
  connect_ = new QPushButton(tr("Connect"));
  connect_->setObjectName("robotConnect");
  form->addRow(tr("Robot"), robotKind_);
  form->addRow(tr("Address"), host_);
  form->addRow(tr("RTDE port"), rtdePort_);
  form->addRow(tr("Script port"), scriptPort_);
  form->addRow(tr("Dashboard port"), dashboardPort_);
  form->addRow(connect_);
  auto updateAddress = [this] {
    const bool ur = robotKind_->currentData().toString() == "ur";
    for (QWidget* w : std::initializer_list<QWidget*>{host_, rtdePort_, scriptPort_, dashboardPort_}) w->setEnabled(ur);
  };
  connect(robotKind_, &QComboBox::currentIndexChanged, this, updateAddress);
  updateAddress();
  connect(connect_, &QPushButton::clicked, this, [this] { isConnected() ? disconnectRobot() : (void)connectRobot(); });
  return connection;
}

QWidget* RobotPage::buildStateBox() {
  auto* stateBox = new QGroupBox(tr("State"));
  auto* stateLayout = new QVBoxLayout(stateBox);
  state_ = new QLabel(tr("not connected"));
  state_->setObjectName("robotState");
  pose_ = new QLabel("-");
  pose_->setObjectName("robotPose");
  joints_ = new QLabel("-");
  for (QLabel* l : {state_, pose_, joints_}) {
    l->setTextInteractionFlags(Qt::TextSelectableByMouse);
    l->setWordWrap(true);
    stateLayout->addWidget(l);
  }
  return stateBox;
}

QWidget* RobotPage::buildDashboardBox() {
  // Dashboard: what a teach pendant does to get an arm moving again.
  auto* dashboardBox = new QGroupBox(tr("Dashboard (power, brakes, protective stop)"));
  auto* dashboardGrid = new QGridLayout(dashboardBox);
  const std::pair<const char*, QString> commands[] = {{"power on", tr("Power on")},
                                                      {"brake release", tr("Brake release")},
                                                      {"power off", tr("Power off")},
                                                      {"unlock protective stop", tr("Unlock protective stop")},
                                                      {"close safety popup", tr("Close safety popup")}};
  int cell = 0;
  for (const auto& [command, label] : commands) {
    auto* b = new QPushButton(label);
    b->setObjectName(QString("dashboard_%1").arg(QString(command).replace(' ', '_')));
    const QString c = command;
    connect(b, &QPushButton::clicked, this, [this, c] { dashboardCommand(c); });
    dashboardGrid->addWidget(b, cell / 2, cell % 2);
    ++cell;
  }
  dashboardState_ = new QLabel("-");
  dashboardState_->setWordWrap(true);
  dashboardGrid->addWidget(dashboardState_, 3, 0, 1, 2);
  return dashboardBox;
}

QWidget* RobotPage::buildLimitsBox() {
  auto* limits = new QGroupBox(tr("Safety limits (applied at connect)"));
  auto* limitsForm = new QFormLayout(limits);
  maxLinear_ = spin(0.15, 0.001, 0.5, 0.01, 3, " m/s");
  maxAngular_ = spin(0.15, 0.001, 1.0, 0.01, 3, " rad/s");
  zMin_ = spin(0.02, -0.5, 1.0, 0.01, 3, " m");
  limitsForm->addRow(tr("Per-axis speed"), maxLinear_);
  limitsForm->addRow(tr("Per-axis turn rate"), maxAngular_);
  limitsForm->addRow(tr("Lowest flange/camera z"), zMin_);
  return limits;
}

QWidget* RobotPage::buildJogBox() {
  auto* jogBox = new QGroupBox(tr("Jog (hold; base frame)"));
  auto* jogGrid = new QGridLayout(jogBox);
  const char* axes[] = {"X", "Y", "Z", "Rx", "Ry", "Rz"};
  for (int axis = 0; axis < 6; ++axis) {
    for (int direction : {-1, 1}) {
      auto* b = new QPushButton(QString("%1%2").arg(direction > 0 ? "+" : "−").arg(axes[axis]));
      b->setAutoRepeat(false);
      b->setObjectName(QString("jog_%1_%2").arg(axes[axis]).arg(direction > 0 ? "plus" : "minus"));
      jogGrid->addWidget(b, axis / 2, (axis % 2) * 2 + (direction > 0 ? 1 : 0));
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
  jogGrid->addWidget(new QLabel(tr("speed")), 3, 0, 1, 2);
  jogGrid->addWidget(jogLinear_, 3, 2, 1, 2);
  jogGrid->addWidget(new QLabel(tr("turn rate")), 4, 0, 1, 2);
  jogGrid->addWidget(jogAngular_, 4, 2, 1, 2);
  jogTimer_ = new QTimer(this);
  jogTimer_->setInterval(50);  // well inside the 0.2 s command timeout
  connect(jogTimer_, &QTimer::timeout, this, [this] {
    if (jogAxis_ >= 0 && !jog(jogAxis_, jogDirection_)) jogTimer_->stop();
  });
  return jogBox;
}

QWidget* RobotPage::buildServoBox() {
  auto* servoBox = new QGroupBox(tr("Servo"));
  auto* servoForm = new QFormLayout(servoBox);
  controller_ = new QComboBox;
  controller_->setObjectName("servoController");
  observer_ = new QComboBox;
  observer_->setObjectName("servoObserver");
  camera_ = new QLineEdit("sim");
  camera_->setToolTip(tr("sim, v4l2:N, file:PATH or folder:PATH"));
  target_ = new QComboBox;
  target_->setObjectName("servoTarget");
  target_->addItem(tr("Episode's desired pose"), "episode");
  target_->addItem(tr("Captured desired view"), "captured");
  episode_ = new QSpinBox;
  episode_->setRange(0, 1000000);
  gain_ = spin(0.4, 0.01, 5.0, 0.1, 2, "");
  gain_->setObjectName("servoGain");
  register_ = new QCheckBox(tr("Register frames against the desired image"));
  register_->setObjectName("registerToDesired");
  register_->setToolTip(
      tr("Near the goal, each frame's keypoints are the desired ones moved by the measured image motion "
         "(as `servo --register-desired`)"));
  capture_ = new QPushButton(tr("Capture desired view"));
  capture_->setObjectName("captureDesired");
  servo_ = new QPushButton(tr("Servo"));
  servo_->setObjectName("servoStart");
  servoForm->addRow(tr("Controller"), controller_);
  servoForm->addRow(tr("Observer"), observer_);
  servoForm->addRow(tr("Camera"), camera_);
  servoForm->addRow(tr("Target"), target_);
  servoForm->addRow(tr("Episode (seed 1)"), episode_);
  servoForm->addRow(tr("Gain λ"), gain_);
  servoForm->addRow(register_);
  servoForm->addRow(capture_);
  desiredThumb_ = new QLabel(tr("no desired view captured"));
  desiredThumb_->setMinimumHeight(60);
  servoForm->addRow(desiredThumb_);
  servoForm->addRow(servo_);
  connect(capture_, &QPushButton::clicked, this, [this] { captureDesiredView(); });
  connect(servo_, &QPushButton::clicked, this, [this] {
    if (servoRunning())
      servoCancel_ = true;
    else
      startServo();
  });
  auto updateRegister = [this] {
    register_->setEnabled(target_->currentData().toString() == "captured" &&
                          observer_->currentData().toString() != "gt");
  };
  connect(target_, &QComboBox::currentIndexChanged, this, updateRegister);
  connect(observer_, &QComboBox::currentIndexChanged, this, updateRegister);
  return servoBox;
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

std::string RobotPage::observerModelFor(const std::string& observerName) const {
  return observerName == "neural" ? project_.observerModelPath() : std::string();
}

bool RobotPage::isConnected() const { return robot_ && robot_->connected(); }

std::optional<RobotState> RobotPage::robotState() const {
  if (!isConnected()) return std::nullopt;
  return robot_->state();
}
bool RobotPage::servoRunning() const { return servoWatcher_->isRunning(); }

void RobotPage::setProject(const Project& project) {
  if (servoRunning()) {
    servoCancel_ = true;
    servoWatcher_->waitForFinished();
  }
  // The simulated arm's collision world holds the object: connect again for a new one.
  if (robot_ && robotKind_->currentData().toString() == "sim") disconnectRobot();
  project_ = project;
  hasProject_ = true;
  desiredImage_.reset();
  desiredView_.reset();
  desiredThumb_->setText(tr("no desired view captured"));
  const QString file = desiredViewFile();
  if (!file.isEmpty() && QFile::exists(file)) {
    try {
      desiredImage_ = loadCameraImage(file.toStdString(), project_.camera);
      desiredThumb_->setPixmap(
          QPixmap::fromImage(toQImage(*desiredImage_)).scaledToHeight(90, Qt::SmoothTransformation));
    } catch (const std::exception& e) {
      say(tr("desired view: %1").arg(QString::fromUtf8(e.what())));
    }
  }
  scene_->setScene(project_.object, project_.camera);
  image_->setCamera(project_.camera);
  image_->setObject(project_.object);
  refreshChoices();
}

void RobotPage::refreshChoices() {
  const QSignalBlocker a(controller_), b(observer_);
  controller_->clear();
  const std::string modelPath = project_.controllerModelPath();
  if (hasProject_ && !modelPath.empty()) {
    controller_->addItem(tr("%1 (the project's model)").arg(QString::fromStdString(project_.controller)), "project");
  }
  for (const std::string& n : classicalControllerNames())
    controller_->addItem(QString::fromStdString(n), QString::fromStdString(n));
  const int own = controller_->findData(QString::fromStdString(project_.controller));
  controller_->setCurrentIndex(controller_->findData("project") >= 0 ? 0 : std::max(0, own));

  observer_->clear();
  observer_->addItem(tr("ground truth (simulated camera only)"), "gt");
  if (project_.object.appearance.value("type", "") == "apriltag")
    observer_->addItem(tr("AprilTag detector"), "apriltag");
  if (!project_.observerModel.empty()) observer_->addItem(tr("neural (the project's observer)"), "neural");
  // The project's own observer when it has one, else the truth of the simulated camera.
  observer_->setCurrentIndex(std::max(0, observer_->findData("neural")));
  target_->setCurrentIndex(desiredImage_ ? 1 : 0);
  register_->setEnabled(target_->currentData().toString() == "captured" && observer_->currentData().toString() != "gt");
}

EpisodeSpec RobotPage::episode() const {
  return EpisodeSampler(project_.object, project_.camera, ProtocolConfig::simulation(), 1).episode(episode_->value());
}

QString RobotPage::desiredViewFile() const {
  if (!hasProject_ || project_.folder.empty()) return {};
  return QDir(QString::fromStdString(project_.folder)).filePath(kDesiredViewFile);
}

void RobotPage::setConnectedUi(bool connected) {
  connect_->setText(connected ? tr("Disconnect") : tr("Connect"));
  robotKind_->setEnabled(!connected);
  for (QDoubleSpinBox* s : {maxLinear_, maxAngular_, zMin_}) s->setEnabled(!connected);
  servo_->setEnabled(connected);
  capture_->setEnabled(connected);
}

bool RobotPage::connectRobot() {
  if (servoRunning()) return false;
  SafetyLimits limits;
  limits.maxLinearSpeed = maxLinear_->value();
  limits.maxAngularSpeed = maxAngular_->value();
  limits.workspace.min().z() = zMin_->value();
  RobotRequest request;
  request.spec = robotKind_->currentData().toString() == "sim"
                     ? "sim"
                     : "ur://" + host_->text().trimmed().toStdString() + ":" + std::to_string(rtdePort_->value());
  request.object = project_.object;
  request.limits = limits;
  request.scriptPort = scriptPort_->value();
  request.dashboardPort = dashboardPort_->value();
  try {
    RobotConnection connection = parts_.makeRobot(request);
    if (connection.simulated && !connection.simulated->arm().moveFlangeTo(request.cell.flangeFor(episode().oMc0))) {
      throw InputError("the UR5 cannot reach episode " + std::to_string(episode_->value()) + "'s initial camera pose");
    }
    robot_ = std::move(connection.robot);
    dashboard_ = std::move(connection.dashboard);
    robot_->connect();
  } catch (const std::exception& e) {
    dashboard_.reset();
    robot_.reset();
    say(tr("connect failed: %1").arg(QString::fromUtf8(e.what())));
    setConnectedUi(false);
    return false;
  }
  say(tr("connected to %1").arg(QString::fromStdString(robot_->name())));
  // The arm can be watched and jogged without the Dashboard; say so when it is not there.
  try {
    if (!dashboard_) throw std::runtime_error("this robot has none");
    dashboard_->connect();
    dashboardState_->setText(
        tr("robot mode %1 · safety %2")
            .arg(QString::fromStdString(dashboard_->robotMode()), QString::fromStdString(dashboard_->safetyStatus())));
  } catch (const std::exception& e) {
    dashboardState_->setText(tr("Dashboard not reachable: %1").arg(QString::fromUtf8(e.what())));
  }
  path_.clear();
  setConnectedUi(true);
  refresh_->start();
  refreshState();
  previewFrame();
  return true;
}

bool RobotPage::dashboardCommand(const QString& command) {
  if (!dashboard_) {
    say(tr("dashboard: not connected"));
    return false;
  }
  try {
    const DashboardReply reply = dashboard_->command(command.toStdString());
    dashboardState_->setText(
        tr("robot mode %1 · safety %2")
            .arg(QString::fromStdString(dashboard_->robotMode()), QString::fromStdString(dashboard_->safetyStatus())));
    say(tr("dashboard: %1 -> %2").arg(command, QString::fromStdString(reply.text)));
    refreshState();
    return reply.accepted;
  } catch (const std::exception& e) {
    say(tr("dashboard: %1: %2").arg(command, QString::fromUtf8(e.what())));
    return false;
  }
}

std::optional<RgbImage> RobotPage::grabFrame(std::optional<Pose>* truePose) {
  if (!robot_) return std::nullopt;
  auto source = parts_.makeCamera(
      camera_->text().trimmed().toStdString(), project_.camera,
      SimulatedCameraSetup{robot_.get(), project_.object, Workcell::standard(), SceneStyle{SceneKind::Lab, 1, {}}});
  std::optional<RgbImage> frame = source->grab();
  if (truePose) *truePose = source->lastTruePose();
  return frame;
}

bool RobotPage::previewFrame() {
  try {
    const std::optional<RgbImage> frame = grabFrame();
    if (!frame) return false;
    image_->setCamera(project_.camera);
    image_->setBackground(toQImage(*frame));
  } catch (const std::exception& e) {
    say(tr("camera: %1").arg(QString::fromUtf8(e.what())));
    return false;
  }
  return true;
}

bool RobotPage::captureDesiredView() {
  if (!robot_ || servoRunning()) {
    say(tr("capture: %1").arg(robot_ ? tr("servoing") : tr("not connected")));
    return false;
  }
  try {
    std::optional<Pose> truePose;
    const std::optional<RgbImage> frame = grabFrame(&truePose);
    if (!frame) throw InputError("the camera gave no frame");
    const std::string observerName = observer_->currentData().toString().toStdString();
    DesiredObservation desired;
    if (observerName == "gt") {
      if (!truePose) throw InputError("the ground-truth observer needs the simulated camera");
      desired = desiredFromPose(project_.object, project_.camera, *truePose);
    } else {
      std::unique_ptr<Observer> observer =
          parts_.makeObserver(observerName, project_.object, project_.camera, observerModelFor(observerName));
      desired = desiredFromImage(project_.object, project_.camera, *observer, *frame, "the captured desired view");
    }
    const QString file = desiredViewFile();
    if (!file.isEmpty()) saveImage(*frame, file.toStdString());  // temporary file, then rename
    desiredImage_ = frame;
    desiredView_ = desired;
    desiredThumb_->setPixmap(QPixmap::fromImage(toQImage(*frame)).scaledToHeight(90, Qt::SmoothTransformation));
    target_->setCurrentIndex(target_->findData("captured"));
    scene_->setDesiredPose(desired.oMd);
    image_->setBackground(toQImage(*frame));
    say(file.isEmpty() ? tr("desired view captured (no project: kept until the window closes)")
                       : tr("desired view captured: %1").arg(file));
  } catch (const std::exception& e) {
    say(tr("capture: %1").arg(QString::fromUtf8(e.what())));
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
  dashboard_.reset();  // first: the simulated one acts on the robot's arm
  robot_.reset();
  state_->setText(tr("not connected"));
  dashboardState_->setText("-");
  scene_->setArm(std::nullopt);
  scene_->setCurrentPose(std::nullopt);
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
                      .arg(QString::fromStdString(robotModeName(s.robotMode)),
                           QString::fromStdString(safetyModeName(s.safetyMode)),
                           QString::fromStdString(runtimeStateName(s.runtimeState)),
                           robot_->stopLatched() ? tr(" · STOP latched") : QString()));
  const Eigen::Vector3d p = s.bMe.translation(), r = rotationToThetaU(s.bMe.linear());
  pose_->setText(tr("TCP  x %1  y %2  z %3 m   rx %4  ry %5  rz %6 rad")
                     .arg(p.x(), 0, 'f', 4)
                     .arg(p.y(), 0, 'f', 4)
                     .arg(p.z(), 0, 'f', 4)
                     .arg(r.x(), 0, 'f', 3)
                     .arg(r.y(), 0, 'f', 3)
                     .arg(r.z(), 0, 'f', 3));
  QStringList q;
  for (int i = 0; i < 6; ++i) q << QString::number(s.q(i) * 180.0 / M_PI, 'f', 1);
  joints_->setText(tr("joints (deg)  %1").arg(q.join("  ")));

  // The live arm: its joints from RTDE (or the simulator), the object where the work cell puts it.
  const Workcell cell = Workcell::standard();
  scene_->setArm(armInObject(s.q, cell));
  const Pose oMc = cell.cameraInObject(s.bMe);
  scene_->setCurrentPose(oMc);
  if (servoRunning()) {
    if (path_.empty() || (path_.back() - oMc.translation()).norm() > 1e-4) path_.push_back(oMc.translation());
    scene_->setTrajectories({{path_, QColor(255, 170, 60), tr("camera path")}});
  }
  if (target_->currentData().toString() == "captured" && desiredView_) {
    scene_->setDesiredPose(desiredView_->oMd);
  } else {
    scene_->setDesiredPose(episode().oMd);
  }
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
  const ObjectModel object = project_.object;
  const CameraModel camera = project_.camera;
  const bool toCapturedView = target_->currentData().toString() == "captured";
  const std::string observerName = observer_->currentData().toString().toStdString();
  std::shared_ptr<CameraSource> source;
  std::shared_ptr<Observer> observer;
  std::shared_ptr<Controller> controller;
  std::shared_ptr<DesiredImageRegistration> registration;
  DesiredObservation desired;
  try {
    if (toCapturedView) {
      if (!desiredImage_) throw InputError("no desired view: capture one first");
      if (!desiredView_) {
        // A view kept in the project from an earlier session: its keypoints come from the observer now.
        if (observerName == "gt")
          throw InputError("a desired view from disk needs an image observer (AprilTag or neural)");
        std::unique_ptr<Observer> o = parts_.makeObserver(observerName, object, camera, observerModelFor(observerName));
        desiredView_ = desiredFromImage(object, camera, *o, *desiredImage_, desiredViewFile().toStdString());
      }
      desired = *desiredView_;
    } else {
      desired = desiredFromPose(object, camera, episode().oMd);
    }
    const std::string cameraSpec = camera_->text().trimmed().toStdString();
    if (observerName == "gt" && cameraSpec != "sim")
      throw InputError("the ground-truth observer needs the simulated camera");
    source = parts_.makeCamera(
        cameraSpec, camera,
        SimulatedCameraSetup{robot_.get(), object, Workcell::standard(), SceneStyle{SceneKind::Lab, 1, {}}});
    observer = parts_.makeObserver(observerName, object, camera, observerModelFor(observerName));
    const bool projectModel = controller_->currentData().toString() == "project";
    controller =
        makeAnyController(projectModel ? project_.controller : controller_->currentData().toString().toStdString(),
                          {camera, object, gain_->value()}, projectModel ? project_.controllerModelPath() : "");
    if (register_->isEnabled() && register_->isChecked()) {
      registration = std::make_shared<DesiredImageRegistration>(camera, object);
      registration->setDesired(*desiredImage_, desired.sStar);
    }
  } catch (const std::exception& error) {
    say(tr("servo: %1").arg(QString::fromUtf8(error.what())));
    return false;
  }
  image_->setCamera(camera);
  image_->setObject(object);
  image_->clearTrajectories();
  path_.clear();
  servoStop_ = false;
  servoCancel_ = false;
  servo_->setText(tr("Stop servoing"));
  say(tr("servo: to the %1 with %2, observer %3%4")
          .arg(toCapturedView ? tr("captured desired view") : tr("desired pose of episode %1").arg(episode_->value()))
          .arg(controller_->currentText(), observer_->currentText(), registration ? tr(", registered") : QString()));
  std::shared_ptr<Robot> robot = robot_;
  QPointer<RobotPage> self(this);
  servoWatcher_->setFuture(QtConcurrent::run([=]() {
    ServoLoop loop(*robot, *source, *observer, *controller, object, camera);
    if (registration) loop.setDesiredRegistration(registration.get());
    loop.setFrameCallback([self](const RgbImage& frame) {
      const QImage image = toQImage(frame);
      QMetaObject::invokeMethod(
          self,
          [self, image] {
            if (self) self->image_->setBackground(image);
          },
          Qt::QueuedConnection);
    });
    return loop.run(
        desired, ServoLoopOptions{},
        [self, this](const StepRecord& step) {
          QMetaObject::invokeMethod(
              self,
              [self, step] {
                if (self) self->image_->showStep(step);
              },
              Qt::QueuedConnection);
          return !servoCancel_.load();
        },
        &servoStop_);
  }));
  return true;
}

}  // namespace hyperservo
