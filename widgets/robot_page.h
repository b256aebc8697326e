#pragma once
// The Robot page: connect to the simulated UR5 or a UR by address, watch its
// modes, TCP pose and the live arm in 3D, recover it through the Dashboard
// (power, brakes, protective stop, safety popup), set the safety limits,
// jog, capture a desired view and servo back to it (or to an episode's
// desired pose) with the project's object, controller and observer, with
// the live camera image, and a large STOP (also Esc from every page).
// Everything goes through core's Robot and its safety layer; the servo loop
// runs on a worker thread.
//
//   RobotPage page;
//   page.setProject(project);     // its object, camera, controller, observer
//   page.connectRobot();          // with the fields' settings
//   page.captureDesiredView();    // I*: desired_view.png in the project
//   page.jog(0, +1);              // one jog command along base x
//   page.startServo();            // back to the captured view
//   page.stop();

#include "data/project.h"
#include "page_parts.h"
#include "render/image.h"
#include "robot/servo_loop.h"
#include "scene/episode_sampler.h"

#include <QFutureWatcher>
#include <QWidget>

#include <atomic>
#include <memory>
#include <optional>

class QCheckBox;
class QComboBox;
class QDoubleSpinBox;
class QLabel;
class QLineEdit;
class QPlainTextEdit;
class QPushButton;
class QSpinBox;
class QTimer;

namespace hyperservo {

class KeypointImageView;
class Robot;
class RobotDashboard;
class SceneView3D;

class RobotPage : public QWidget {
  Q_OBJECT
 public:
  // The robot, camera and observers come from `parts` (PageParts::standard(): the real ones).
  explicit RobotPage(PageParts parts, QWidget* parent = nullptr);
  explicit RobotPage(QWidget* parent = nullptr) : RobotPage(PageParts::standard(), parent) {}
  ~RobotPage() override;

  // The object, camera, controller and observer to servo with; until one is
  // set the page uses the AprilTag with PBVS. Disconnects a connected robot
  // whose scene is no longer the project's.
  void setProject(const Project& project);

  // Connects with the page's fields; returns false and says why in the log.
  bool connectRobot();
  void disconnectRobot();
  bool isConnected() const;
  // One jog command: axis 0-5 (x, y, z, rx, ry, rz), direction +1 or -1,
  // in the base frame; the robot stops by itself when jogging ends.
  bool jog(int axis, int direction);
  // A Dashboard command ("power on", "power off", "brake release", "unlock
  // protective stop", "close safety popup"); false, and the reply in the
  // log, when the controller refuses it.
  bool dashboardCommand(const QString& command);
  // The current camera frame becomes the desired view I* (kept in the
  // project as desired_view.png) and the servo target.
  bool captureDesiredView();
  bool hasDesiredView() const { return desiredImage_.has_value(); }
  // The servo loop on a worker thread; servoFinished when it ends.
  bool startServo();
  bool servoRunning() const;
  // One frame of the camera (sim, or the device named) into the image view.
  bool previewFrame();
  void stop();  // STOP: latched until Resume
  void resume();

  // The connected robot's latest state (none when not connected).
  std::optional<RobotState> robotState() const;
  // The fields, for a test or a probe: findChild by name (robotKind, robotHost, rtdePort, scriptPort,
  // dashboardPort, servoGain, servoController, servoObserver, servoTarget, registerToDesired, robotState, robotPose).
  SceneView3D* sceneView() const { return scene_; }
  QString lastMessage() const { return lastMessage_; }

 Q_SIGNALS:
  void statusChanged(const QString& message);
  void servoFinished(bool converged, const QString& reason);

 private:
  // The control column's boxes, each with its fields and their connections.
  QWidget* buildConnectionBox();
  QWidget* buildStateBox();
  QWidget* buildDashboardBox();
  QWidget* buildLimitsBox();
  QWidget* buildJogBox();
  QWidget* buildServoBox();
  // The project's observer model for the neural observer; the others take none.
  std::string observerModelFor(const std::string& observerName) const;
  void refreshState();
  void refreshChoices();
  void say(const QString& message);
  void setConnectedUi(bool connected);
  std::optional<RgbImage> grabFrame(std::optional<Pose>* truePose = nullptr);
  QString desiredViewFile() const;
  EpisodeSpec episode() const;  // the chosen episode of seed 1 (initial and desired poses)

  PageParts parts_;
  Project project_;
  bool hasProject_ = false;
  std::shared_ptr<Robot> robot_;
  std::unique_ptr<RobotDashboard> dashboard_;
  QComboBox* robotKind_ = nullptr;
  QLineEdit* host_ = nullptr;
  QSpinBox *rtdePort_ = nullptr, *scriptPort_ = nullptr, *dashboardPort_ = nullptr;
  QPushButton *connect_ = nullptr, *servo_ = nullptr, *stop_ = nullptr, *resume_ = nullptr, *capture_ = nullptr;
  QDoubleSpinBox *maxLinear_ = nullptr, *maxAngular_ = nullptr, *zMin_ = nullptr, *jogLinear_ = nullptr,
                 *jogAngular_ = nullptr, *gain_ = nullptr;
  QComboBox *controller_ = nullptr, *observer_ = nullptr, *target_ = nullptr;
  QCheckBox* register_ = nullptr;
  QSpinBox* episode_ = nullptr;
  QLineEdit* camera_ = nullptr;
  QLabel *state_ = nullptr, *pose_ = nullptr, *joints_ = nullptr, *dashboardState_ = nullptr, *desiredThumb_ = nullptr;
  QPlainTextEdit* log_ = nullptr;
  KeypointImageView* image_ = nullptr;
  SceneView3D* scene_ = nullptr;
  QTimer *refresh_ = nullptr, *jogTimer_ = nullptr;
  int jogAxis_ = -1, jogDirection_ = 0;
  std::optional<RgbImage> desiredImage_;
  std::optional<DesiredObservation> desiredView_;
  std::vector<Eigen::Vector3d> path_;     // camera origins of the running servo, object frame
  std::atomic<bool> servoStop_{false};    // STOP: the loop stops the robot and latches
  std::atomic<bool> servoCancel_{false};  // "Stop servoing": the loop halts the robot
  QFutureWatcher<ServoLoopResult>* servoWatcher_ = nullptr;
  QString lastMessage_;
};

}  // namespace hyperservo
