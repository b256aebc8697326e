#include "main_window.h"

#include "annotate_page.h"
#include "new_project_dialog.h"
#include "robot_page.h"
#include "sample_project.h"
#include "scene_view_3d.h"
#include "servo_page.h"
#include "train_page.h"

#include <QAction>
#include <QApplication>
#include <QCloseEvent>
#include <QDir>
#include <QFile>
#include <QFileDialog>
#include <QHBoxLayout>
#include <QLabel>
#include <QListWidget>
#include <QMenuBar>
#include <QMessageBox>
#include <QPainter>
#include <QPushButton>
#include <QSaveFile>
#include <QSettings>
#include <QStackedWidget>
#include <QStatusBar>
#include <QTabWidget>
#include <QToolBar>
#include <QUndoStack>
#include <QVBoxLayout>

namespace hyperservo {

namespace {
constexpr int kMaxRecent = 8;
constexpr char kOrganization[] = "HyperServo";
constexpr char kApplication[] = "HyperServo";
}  // namespace

MainWindow::MainWindow(QWidget* parent) : QMainWindow(parent) {
  setWindowTitle("HyperServo");
  pages_ = new QTabWidget(this);
  annotate_ = new AnnotatePage(this);
  servo_ = new ServoPage(PageParts::standard(), this);
  train_ = new TrainPage(this);
  pages_->addTab(annotate_, tr("Annotate"));
  pages_->addTab(servo_, tr("Servo"));
  pages_->addTab(train_, tr("Train"));
  robot_ = new RobotPage(PageParts::standard(), this);
  pages_->addTab(robot_, tr("Robot"));
  stack_ = new QStackedWidget(this);
  start_ = buildStartView();
  stack_->addWidget(start_);
  stack_->addWidget(pages_);
  setCentralWidget(stack_);

  QMenu* file = menuBar()->addMenu(tr("&File"));
  file->addAction(tr("&New project…"), QKeySequence::New, this, &MainWindow::newProjectDialog);
  file->addAction(tr("&Open project…"), QKeySequence::Open, this, &MainWindow::openProjectDialog);
  recentMenu_ = file->addMenu(tr("Open &recent"));
  file->addSeparator();
  file->addAction(tr("&Quit"), QKeySequence::Quit, this, &QWidget::close);
  QMenu* edit = menuBar()->addMenu(tr("&Edit"));
  QAction* undo = annotate_->undoStack()->createUndoAction(this, tr("&Undo"));
  QAction* redo = annotate_->undoStack()->createRedoAction(this, tr("&Redo"));
  edit->addAction(undo);
  edit->addAction(redo);

  // STOP halts everything that moves, from any page.
  auto* stop = new QAction(tr("STOP (Esc)"), this);
  stop->setShortcut(Qt::Key_Escape);
  stop->setShortcutContext(Qt::ApplicationShortcut);
  connect(stop, &QAction::triggered, this, &MainWindow::emergencyStop);
  QToolBar* toolbar = addToolBar(tr("Safety"));
  toolbar->setObjectName("safety");
  toolbar->addAction(stop);
  if (QWidget* button = toolbar->widgetForAction(stop)) {
    button->setStyleSheet("QToolButton { background: #c62828; color: white; font-weight: bold; padding: 6px 18px; }");
  }

  projectLabel_ = new QLabel(tr("no project: File → New or Open"), this);
  progressLabel_ = new QLabel(this);
  statusBar()->addWidget(projectLabel_, 1);
  statusBar()->addPermanentWidget(progressLabel_);

  connect(annotate_, &AnnotatePage::progressChanged, progressLabel_, &QLabel::setText);
  connect(annotate_, &AnnotatePage::errorOccurred, this,
          [this](const QString& m) { statusBar()->showMessage(m, 8000); });
  connect(servo_, &ServoPage::statusChanged, this, [this](const QString& m) { statusBar()->showMessage(m, 5000); });
  connect(servo_, &ServoPage::errorOccurred, this, [this](const QString& m) { statusBar()->showMessage(m, 8000); });
  connect(robot_, &RobotPage::statusChanged, this, [this](const QString& m) { statusBar()->showMessage(m, 8000); });
  connect(train_, &TrainPage::statusChanged, this, [this](const QString& m) { statusBar()->showMessage(m, 8000); });
  connect(train_, &TrainPage::projectChanged, this, [this](const Project& p) {
    project_ = p;
    servo_->setProject(p);
    robot_->setProject(p);
    annotate_->setObserverModel(p.observerModel);
  });
  connect(pages_, &QTabWidget::currentChanged, this,
          [](int index) { QSettings(kOrganization, kApplication).setValue("page", index); });

  const QSettings s(kOrganization, kApplication);
  restoreGeometry(s.value("geometry").toByteArray());
  pages_->setCurrentIndex(s.value("page", 0).toInt());
  rebuildRecentMenu();
  resize(size().expandedTo(QSize(1280, 800)));
}

MainWindow::~MainWindow() = default;

QStringList MainWindow::pageNames() const { return {"annotate", "servo", "train", "robot"}; }

bool MainWindow::openProject(const QString& folder, bool quiet) {
  try {
    Project project = Project::open(folder.toStdString());
    annotate_->setProject(project);
    servo_->setProject(project);
    train_->setProject(project);
    robot_->setProject(project);
    project_ = project;
    hasProject_ = true;
    stack_->setCurrentWidget(pages_);
  } catch (const std::exception& e) {
    if (quiet)
      statusBar()->showMessage(QString::fromUtf8(e.what()));
    else
      showError(QString::fromUtf8(e.what()));
    return false;
  }
  setWindowTitle(QString("HyperServo — %1").arg(QDir(folder).dirName()));
  projectLabel_->setText(tr("%1 · object %2 (%3 keypoints)")
                             .arg(QDir(folder).absolutePath(), QString::fromStdString(project_.object.name))
                             .arg(project_.object.size()));
  rememberProject(QDir(folder).absolutePath());
  return true;
}

void MainWindow::newProjectDialog() {
  NewProjectDialog dialog(this);
  if (dialog.exec() != QDialog::Accepted) return;
  try {
    dialog.createProject();
  } catch (const std::exception& e) {
    showError(QString::fromUtf8(e.what()));
    return;
  }
  openProject(dialog.folder());
}

void MainWindow::openProjectDialog() {
  const QString folder = QFileDialog::getExistingDirectory(this, tr("Open project folder"));
  if (!folder.isEmpty()) openProject(folder);
}

bool MainWindow::openSampleProject() {
  try {
    return openProject(ensureSampleProject());
  } catch (const std::exception& e) {
    showError(tr("The sample project cannot be made: %1").arg(QString::fromUtf8(e.what())));
    return false;
  }
}

bool MainWindow::showsStartView() const { return stack_->currentWidget() == start_; }

QWidget* MainWindow::buildStartView() {
  auto* view = new QWidget(this);
  view->setObjectName("startView");
  auto* outer = new QVBoxLayout(view);
  outer->addStretch(1);
  auto* column = new QVBoxLayout;
  auto* title = new QLabel(
      tr("<h1>HyperServo</h1>"
         "<p>Visual servoing to any desired pose: define an object's keypoints, train the controller in "
         "simulation (stage 1), label images and train the keypoint detector (stage 2), fine-tune both end "
         "to end (stage 3), and servo a simulated or real UR arm.</p>"
         "<p>New here? Open the sample project: an AprilTag with a trained controller, ready to servo.</p>"));
  title->setWordWrap(true);
  title->setFixedWidth(600);
  column->addWidget(title);
  const std::pair<QString, QString> actions[] = {{"startSample", tr("Open the sample project (AprilTag)")},
                                                 {"startNew", tr("New project…")},
                                                 {"startOpen", tr("Open project folder…")}};
  for (const auto& [name, label] : actions) {
    auto* b = new QPushButton(label);
    b->setObjectName(name);
    b->setMinimumHeight(36);
    b->setFixedWidth(600);
    column->addWidget(b);
    if (name == "startSample") connect(b, &QPushButton::clicked, this, [this] { openSampleProject(); });
    if (name == "startNew") connect(b, &QPushButton::clicked, this, &MainWindow::newProjectDialog);
    if (name == "startOpen") connect(b, &QPushButton::clicked, this, &MainWindow::openProjectDialog);
  }
  column->addWidget(new QLabel(tr("Recent projects (double-click to open)")));
  recentList_ = new QListWidget;
  recentList_->setObjectName("startRecent");
  recentList_->setFixedWidth(600);
  recentList_->setMaximumHeight(180);
  connect(recentList_, &QListWidget::itemActivated, this, [this](QListWidgetItem* item) { openProject(item->text()); });
  column->addWidget(recentList_);
  auto* row = new QHBoxLayout;
  row->addStretch(1);
  row->addLayout(column);
  row->addStretch(1);
  outer->addLayout(row);
  outer->addStretch(2);
  return view;
}

void MainWindow::emergencyStop() {
  servo_->stop();
  robot_->stop();
  statusBar()->showMessage(tr("STOP: playback halted, robot stopped"), 5000);
}

QStringList MainWindow::recentProjects() {
  return QSettings(kOrganization, kApplication).value("recentProjects").toStringList();
}

void MainWindow::rememberProject(const QString& folder) {
  QStringList recent = recentProjects();
  recent.removeAll(folder);
  recent.prepend(folder);
  while (recent.size() > kMaxRecent) recent.removeLast();
  QSettings(kOrganization, kApplication).setValue("recentProjects", recent);
  rebuildRecentMenu();
}

void MainWindow::rebuildRecentMenu() {
  recentMenu_->clear();
  if (recentList_) recentList_->clear();
  for (const QString& folder : recentProjects()) {
    // Headless runs open temporary sample projects; gone ones are not offered.
    if (!QFile::exists(QDir(folder).filePath("project.json"))) continue;
    recentMenu_->addAction(folder, this, [this, folder] { openProject(folder); });
    if (recentList_) recentList_->addItem(folder);
  }
  recentMenu_->setEnabled(!recentMenu_->isEmpty());
}

void MainWindow::showError(const QString& message) { QMessageBox::warning(this, tr("HyperServo"), message); }

QStringList MainWindow::saveScreenshots(const QString& dir) {
  QDir().mkpath(dir);
  QStringList written;
  const QStringList names = pageNames();
  // The Robot page shows the simulated UR5 connected, with its camera's view.
  if (!robot_->isConnected()) robot_->connectRobot();
  for (int i = 0; i < pages_->count(); ++i) {
    pages_->setCurrentIndex(i);
    QApplication::processEvents();
    QPixmap pixmap = grab();
    // OpenGL surfaces are painted again through the software path, which grab() always sees.
    for (SceneView3D* view : pages_->widget(i)->findChildren<SceneView3D*>()) {
      if (!view->isVisible() || !view->usesOpenGl()) continue;
      QPainter painter(&pixmap);
      painter.drawImage(QRect(view->mapTo(this, QPoint(0, 0)), view->size()), view->renderImage(view->size()));
    }
    const QString file = QDir(dir).filePath(names.value(i, QString::number(i)) + ".png");
    QSaveFile out(file);  // temporary file, then rename
    if (out.open(QIODevice::WriteOnly) && pixmap.save(&out, "PNG") && out.commit()) written << file;
  }
  return written;
}

void MainWindow::closeEvent(QCloseEvent* event) {
  QSettings s(kOrganization, kApplication);
  s.setValue("geometry", saveGeometry());
  QMainWindow::closeEvent(event);
}

}  // namespace hyperservo
