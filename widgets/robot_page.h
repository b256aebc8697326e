#pragma once
// The Robot page: connect to the simulated UR5 or a UR by address, watch its
// modes and TCP pose, set the safety limits, jog, servo to a desired pose
// with the live camera image, and a large STOP (also Esc from every page).
// Everything goes through core's Robot and its safety layer; the servo loop
// runs on a worker thread.
//
//   RobotPage page;
//   page.connectRobot();          // with the fields' settings
//   page.jog(0, +1);              // one jog command along base x
//   page.stop();

#include <QFutureWatcher>
#include <QWidget>

#include <atomic>
#include <memory>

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
struct ServoLoopResult;

class RobotPage : public QWidget {
  Q_OBJECT
 public:
  explicit RobotPage(QWidget* parent = nullptr);
  ~RobotPage() override;

  // Connects with the page's fields; returns false and says why in the log.
  bool connectRobot();
  void disconnectRobot();
  bool isConnected() const;
  // One jog command: axis 0-5 (x, y, z, rx, ry, rz), direction +1 or -1,
  // in the base frame; the robot stops by itself when jogging ends.
  bool jog(int axis, int direction);
  // The servo loop on a worker thread; servoFinished when it ends.
  bool startServo();
  bool servoRunning() const;
  // One frame of the camera (sim, or the device named) into the image view.
  bool previewFrame();
  void stop();    // STOP: latched until Resume
  void resume();

  QComboBox* robotKind() const { return robotKind_; }
  QLineEdit* hostField() const { return host_; }
  QSpinBox* rtdePortField() const { return rtdePort_; }
  QSpinBox* scriptPortField() const { return scriptPort_; }
  QDoubleSpinBox* gainField() const { return gain_; }
  QLabel* stateLabel() const { return state_; }
  QLabel* poseLabel() const { return pose_; }
  QString lastMessage() const { return lastMessage_; }
  Robot* robot() const { return robot_.get(); }

 Q_SIGNALS:
  void statusChanged(const QString& message);
  void servoFinished(bool converged, const QString& reason);

 private:
  void refreshState();
  void say(const QString& message);
  void setConnectedUi(bool connected);

  std::shared_ptr<Robot> robot_;
  QComboBox* robotKind_ = nullptr;
  QLineEdit* host_ = nullptr;
  QSpinBox *rtdePort_ = nullptr, *scriptPort_ = nullptr;
  QPushButton *connect_ = nullptr, *servo_ = nullptr, *stop_ = nullptr, *resume_ = nullptr;
  QDoubleSpinBox *maxLinear_ = nullptr, *maxAngular_ = nullptr, *zMin_ = nullptr, *jogLinear_ = nullptr,
                 *jogAngular_ = nullptr, *gain_ = nullptr;
  QComboBox *controller_ = nullptr, *observer_ = nullptr;
  QSpinBox* episode_ = nullptr;
  QLineEdit* camera_ = nullptr;
  QLabel *state_ = nullptr, *pose_ = nullptr, *joints_ = nullptr;
  QPlainTextEdit* log_ = nullptr;
  KeypointImageView* image_ = nullptr;
  QTimer *refresh_ = nullptr, *jogTimer_ = nullptr;
  int jogAxis_ = -1, jogDirection_ = 0;
  std::atomic<bool> servoStop_{false};    // STOP: the loop stops the robot and latches
  std::atomic<bool> servoCancel_{false};  // "Stop servoing": the loop halts the robot
  QFutureWatcher<ServoLoopResult>* servoWatcher_ = nullptr;
  QString lastMessage_;
};

}  // namespace hyperservo
