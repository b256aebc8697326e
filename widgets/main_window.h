#pragma once
// The workbench: a project's Annotate, Servo, Train and Robot pages, a status bar,
// recent projects and window state kept with QSettings, and a STOP action
// (Esc) that halts all motion from every page. Without a project it shows a
// start view: open the sample project, a new project, a folder, or a recent one.
//
//   MainWindow window;
//   window.openProject("my_project");
//   window.show();

#include "data/project.h"

#include <QMainWindow>

class QAction;
class QLabel;
class QListWidget;
class QMenu;
class QStackedWidget;
class QTabWidget;

namespace hyperservo {

class AnnotatePage;
class RobotPage;
class ServoPage;
class TrainPage;

class MainWindow : public QMainWindow {
  Q_OBJECT
 public:
  explicit MainWindow(QWidget* parent = nullptr);
  ~MainWindow() override;

  // Returns false (and says why in a message box unless quiet) on bad input.
  bool openProject(const QString& folder, bool quiet = false);
  void newProjectDialog();
  void openProjectDialog();
  // Makes the sample project on first use (~/HyperServo/sample_apriltag) and opens it.
  bool openSampleProject();
  bool hasProject() const { return hasProject_; }
  const Project& project() const { return project_; }

  AnnotatePage* annotatePage() const { return annotate_; }
  ServoPage* servoPage() const { return servo_; }
  TrainPage* trainPage() const { return train_; }
  RobotPage* robotPage() const { return robot_; }
  QTabWidget* pages() const { return pages_; }
  QWidget* startView() const { return start_; }
  bool showsStartView() const;
  QStringList pageNames() const;
  // One PNG per page into `dir` (annotate.png, servo.png, train.png, robot.png).
  QStringList saveScreenshots(const QString& dir);

  static QStringList recentProjects();

 protected:
  void closeEvent(QCloseEvent* event) override;

 private:
  void emergencyStop();
  void rememberProject(const QString& folder);
  void rebuildRecentMenu();
  QWidget* buildStartView();
  void showError(const QString& message);

  Project project_;
  bool hasProject_ = false;
  QStackedWidget* stack_ = nullptr;
  QWidget* start_ = nullptr;
  QListWidget* recentList_ = nullptr;
  QTabWidget* pages_ = nullptr;
  AnnotatePage* annotate_ = nullptr;
  ServoPage* servo_ = nullptr;
  TrainPage* train_ = nullptr;
  RobotPage* robot_ = nullptr;
  QMenu* recentMenu_ = nullptr;
  QLabel* projectLabel_ = nullptr;
  QLabel* progressLabel_ = nullptr;
};

}  // namespace hyperservo
