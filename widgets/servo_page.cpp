#include "servo_page.h"

#include "qt_image.h"

#include "control/controller.h"
#include "eval/evaluation.h"
#include "keypoint_image_view.h"
#include "nn/neural_controller.h"
#include "scene/episode_sampler.h"
#include "scene_view_3d.h"
#include "time_series_chart.h"

#include <QCheckBox>
#include <QComboBox>
#include <QFile>
#include <QFileDialog>
#include <QFormLayout>
#include <QGridLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QLabel>
#include <QLineEdit>
#include <QListWidget>
#include <QPainter>
#include <QPushButton>
#include <QSaveFile>
#include <QSpinBox>
#include <QSplitter>
#include <QTimer>
#include <QVBoxLayout>
#include <QtConcurrent/QtConcurrentRun>

#include <fstream>
#include <limits>
#include <mutex>

namespace hyperservo {

namespace {
const QColor kPalette[] = {QColor(255, 170, 60), QColor(80, 170, 255), QColor(230, 90, 200), QColor(120, 220, 120),
                           QColor(240, 230, 90), QColor(200, 120, 80), QColor(160, 160, 255)};
QColor colorFor(int i) { return kPalette[i % (sizeof kPalette / sizeof kPalette[0])]; }
}  // namespace

ServoPage::ServoPage(PageParts parts, QWidget* parent) : QWidget(parent), parts_(std::move(parts)) {
  scene_ = new SceneView3D(this);
  scene_->setObjectName("servoScene");
  image_ = new KeypointImageView(this);
  errorChart_ = new TimeSeriesChart(tr("keypoint error (px)"), tr("step"), this);
  errorChart_->setObjectName("servoErrorChart");
  teChart_ = new TimeSeriesChart(tr("TE (cm)"), tr("step"), this);
  reChart_ = new TimeSeriesChart(tr("RE (rad)"), tr("step"), this);

  QWidget* panel = buildPanel();
  auto* views = new QSplitter(Qt::Horizontal, this);
  views->addWidget(scene_);
  views->addWidget(image_);
  auto* charts = new QWidget(this);
  auto* chartLayout = new QHBoxLayout(charts);
  chartLayout->setContentsMargins(0, 0, 0, 0);
  chartLayout->addWidget(errorChart_);
  chartLayout->addWidget(teChart_);
  chartLayout->addWidget(reChart_);
  auto* right = new QSplitter(Qt::Vertical, this);
  right->addWidget(views);
  right->addWidget(charts);
  right->setStretchFactor(0, 3);
  right->setStretchFactor(1, 2);
  auto* layout = new QHBoxLayout(this);
  layout->addWidget(panel);
  layout->addWidget(right, 1);

  timer_ = new QTimer(this);
  timer_->setInterval(100);
  connect(timer_, &QTimer::timeout, this, &ServoPage::playbackTick);
  watcher_ = new QFutureWatcher<std::vector<ComparedRun>>(this);
  connect(watcher_, &QFutureWatcher<std::vector<ComparedRun>>::finished, this, &ServoPage::episodeDone);

  connectChoices();
  for (const std::string& name : classicalControllerNames()) {
    auto* item = new QListWidgetItem(QString::fromStdString(name), compare_);
    item->setFlags(item->flags() | Qt::ItemIsUserCheckable);
    item->setCheckState(Qt::Unchecked);
  }
}

// The controls column: its fields, the playback buttons and their actions.
QWidget* ServoPage::buildPanel() {
  controller_ = new QComboBox(this);
  model_ = new QLineEdit(this);
  model_->setPlaceholderText(tr("model file for hpn, fcn, densenet, ae"));
  auto* browse = new QPushButton(tr("…"), this);
  observer_ = new QComboBox(this);
  observer_->addItem(tr("ground truth (projection)"), "gt");
  registerToDesired_ = new QCheckBox(tr("Register frames against the desired image"), this);
  registerToDesired_->setToolTip(
      tr("Near the goal, each frame's keypoints are the desired ones moved by the image "
         "motion Lucas-Kanade measures (image observers only)"));
  registerToDesired_->setEnabled(false);
  sceneStyle_ = new QComboBox(this);
  sceneStyle_->addItem(tr("keypoints only"), "none");
  sceneStyle_->addItem(tr("rendered, lab scene"), "lab");
  sceneStyle_->addItem(tr("rendered, unseen scene"), "unseen");
  sceneStyle_->setCurrentIndex(1);
  seed_ = new QSpinBox(this);
  seed_->setRange(0, 1000000);
  seed_->setValue(1);
  index_ = new QSpinBox(this);
  index_->setRange(0, 1000000);
  auto* sample = new QPushButton(tr("Sample desired pose"), this);
  compare_ = new QListWidget(this);
  compare_->setMaximumHeight(130);
  speedBox_ = new QComboBox(this);
  for (double s : {0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 32.0}) speedBox_->addItem(QString("%1×").arg(s), s);
  speedBox_->setCurrentIndex(2);
  auto* run = new QPushButton(tr("Run"), this);
  run->setObjectName("servoRun");
  auto* pauseButton = new QPushButton(tr("Pause"), this);
  pauseButton->setObjectName("servoPause");
  auto* step = new QPushButton(tr("Step"), this);
  auto* resetButton = new QPushButton(tr("Reset"), this);
  auto* exportJson = new QPushButton(tr("Export trajectory…"), this);
  auto* exportImage = new QPushButton(tr("Export PNG…"), this);
  result_ = new QLabel(this);
  result_->setWordWrap(true);
  frameLabel_ = new QLabel(this);

  auto* modelRow = new QHBoxLayout;
  modelRow->addWidget(model_);
  modelRow->addWidget(browse);
  auto* form = new QFormLayout;
  form->addRow(tr("Controller"), controller_);
  form->addRow(tr("Model"), modelRow);
  form->addRow(tr("Camera image"), sceneStyle_);
  form->addRow(tr("Observer"), observer_);
  form->addRow(QString(), registerToDesired_);
  carrier_ = new QComboBox(this);
  carrier_->setObjectName("servoCarrier");
  carrier_->addItem(tr("free camera (the paper's protocol)"), "free");
  carrier_->addItem(tr("simulated UR5"), "ur5");
  carrier_->setToolTip(
      tr("On the UR5 each step's camera twist is a speedl of the flange: the arm's joint limits, "
         "accelerations and protective stops decide where the camera goes"));
  form->addRow(tr("Camera on"), carrier_);
  form->addRow(tr("Episode seed"), seed_);
  form->addRow(tr("Episode"), index_);
  auto* controls = new QGridLayout;
  controls->addWidget(run, 0, 0);
  controls->addWidget(pauseButton, 0, 1);
  controls->addWidget(step, 1, 0);
  controls->addWidget(resetButton, 1, 1);
  auto* panel = new QWidget(this);
  auto* panelLayout = new QVBoxLayout(panel);
  panelLayout->addLayout(form);
  panelLayout->addWidget(sample);
  panelLayout->addWidget(new QLabel(tr("Also run on the same episode:"), panel));
  panelLayout->addWidget(compare_);
  panelLayout->addLayout(controls);
  auto* speedRow = new QHBoxLayout;
  speedRow->addWidget(new QLabel(tr("Speed"), panel));
  speedRow->addWidget(speedBox_);
  panelLayout->addLayout(speedRow);
  panelLayout->addWidget(frameLabel_);
  panelLayout->addWidget(result_, 1);
  panelLayout->addWidget(exportJson);
  panelLayout->addWidget(exportImage);
  panel->setMaximumWidth(330);

  connect(run, &QPushButton::clicked, this, [this] {
    if (runs_.empty() && !watcher_->isRunning()) runEpisode();
    play();  // live while the episode still runs
  });
  connect(pauseButton, &QPushButton::clicked, this, &ServoPage::pause);
  connect(step, &QPushButton::clicked, this, &ServoPage::stepOnce);
  connect(resetButton, &QPushButton::clicked, this, &ServoPage::reset);
  connect(sample, &QPushButton::clicked, this, [this] {
    customDesired_.reset();
    index_->setValue(index_->value() + 1);
  });
  connect(browse, &QPushButton::clicked, this, [this] {
    const QString file =
        QFileDialog::getOpenFileName(this, tr("Controller model"), model_->text(), tr("Models (*.hsm)"));
    if (file.isEmpty()) return;
    model_->setText(file);
    refreshControllerBox();
    rerunWithNewChoices();
  });
  connect(exportJson, &QPushButton::clicked, this, [this] {
    const QString file =
        QFileDialog::getSaveFileName(this, tr("Export trajectory"), "trajectory.jsonl", tr("JSON lines (*.jsonl)"));
    if (!file.isEmpty()) exportTrajectory(file);
  });
  connect(exportImage, &QPushButton::clicked, this, [this] {
    const QString file = QFileDialog::getSaveFileName(this, tr("Export PNG"), "servo.png", tr("PNG (*.png)"));
    if (!file.isEmpty()) exportPng(file);
  });
  return panel;
}

// Each choice that changes the episode or its runs runs it again.
void ServoPage::connectChoices() {
  // A changed choice invalidates the recorded runs.
  connect(seed_, &QSpinBox::valueChanged, this, [this] {
    customDesired_.reset();
    rerunWithNewChoices();
  });
  connect(index_, &QSpinBox::valueChanged, this, [this] {
    customDesired_.reset();
    rerunWithNewChoices();
  });
  connect(controller_, &QComboBox::currentTextChanged, this, &ServoPage::rerunWithNewChoices);
  connect(model_, &QLineEdit::editingFinished, this, [this] {
    refreshControllerBox();
    rerunWithNewChoices();
  });
  connect(compare_, &QListWidget::itemChanged, this, &ServoPage::rerunWithNewChoices);
  connect(observer_, &QComboBox::currentIndexChanged, this, [this] {
    registerToDesired_->setEnabled(observer_->currentData().toString() != "gt");
    rerunWithNewChoices();
  });
  connect(registerToDesired_, &QCheckBox::toggled, this, &ServoPage::rerunWithNewChoices);
  connect(carrier_, &QComboBox::currentIndexChanged, this, &ServoPage::rerunWithNewChoices);
  connect(sceneStyle_, &QComboBox::currentIndexChanged, this, [this] {
    // An image observer needs rendered images.
    if (sceneStyle_->currentData().toString() == "none" && observer_->currentData().toString() != "gt") {
      const QSignalBlocker block(observer_);
      observer_->setCurrentIndex(0);
    }
    rerunWithNewChoices();
  });
  connect(speedBox_, &QComboBox::currentIndexChanged, this, [this] { setSpeed(speedBox_->currentData().toDouble()); });
  connect(scene_, &SceneView3D::desiredPoseEdited, this, [this] {
    const Pose edited = scene_->desiredPose();
    if (!seesAllKeypoints(project_.object, project_.camera, edited)) {
      Q_EMIT statusChanged(tr("desired camera not moved: some keypoints would leave its image"));
      scene_->setDesiredPose(currentSpec().oMd);
      return;
    }
    customDesired_ = edited;
    rerunWithNewChoices();
  });
}

void ServoPage::rerunWithNewChoices() {
  runs_.clear();
  runEpisode();
}

struct ServoPage::LiveSteps {
  std::mutex mutex;
  std::vector<std::vector<StepRecord>> steps;  // per run, as recorded
};

ServoPage::~ServoPage() { watcher_->waitForFinished(); }

void ServoPage::pullLiveSteps() {
  if (!live_) return;
  const std::lock_guard<std::mutex> lock(live_->mutex);
  for (std::size_t i = 0; i < liveRuns_.size() && i < live_->steps.size(); ++i) {
    std::vector<StepRecord>& have = liveRuns_[i].result.trajectory;
    const std::vector<StepRecord>& recorded = live_->steps[i];
    have.insert(have.end(), recorded.begin() + static_cast<std::ptrdiff_t>(have.size()), recorded.end());
  }
}

void ServoPage::playbackTick() {
  pullLiveSteps();
  const bool live = runs_.empty() && watcher_->isRunning();
  if (live && !liveShown_) {
    // The first step shows as soon as every run has it.
    if (frameCount() > 0) {
      liveShown_ = true;
      showFrame(0);
    }
    return;
  }
  if (frame_ + 1 < frameCount()) {
    showFrame(frame_ + 1);
  } else if (live) {
    ++stalledTicks_;  // the playback caught up with the episode
  } else {
    timer_->stop();
  }
}

bool ServoPage::playing() const { return timer_->isActive(); }

void ServoPage::refreshControllerBox() {
  const QString current = controller_->currentText();
  const QSignalBlocker block(controller_);
  controller_->clear();
  for (const std::string& name : classicalControllerNames()) controller_->addItem(QString::fromStdString(name));
  for (const std::string& name : neuralControllerNames()) controller_->addItem(QString::fromStdString(name));
  controller_->setCurrentText(current.isEmpty() ? "pbvs" : current);
}

void ServoPage::setProject(const Project& project) {
  project_ = project;
  hasProject_ = true;
  customDesired_.reset();
  scene_->setScene(project.object, project.camera);
  image_->setCamera(project.camera);
  image_->setObject(project.object);
  {
    // The AprilTag detector is offered for AprilTag objects.
    const QSignalBlocker block(observer_);
    observer_->clear();
    observer_->addItem(tr("ground truth (projection)"), "gt");
    if (project.object.appearance.value("type", "") == "apriltag")
      observer_->addItem(tr("AprilTag detector"), "apriltag");
    if (!project.observerModelPath().empty() && QFile::exists(QString::fromStdString(project.observerModelPath())))
      observer_->addItem(tr("neural observer (the project's)"), "neural");
  }
  registerToDesired_->setEnabled(observer_->currentData().toString() != "gt");
  renderer_ = std::make_unique<Renderer>(project.camera);
  refreshControllerBox();
  setController(QString::fromStdString(project.controller), QString::fromStdString(project.controllerModelPath()));
}

void ServoPage::setController(const QString& name, const QString& modelFile) {
  {
    const QSignalBlocker a(controller_), b(model_);
    model_->setText(modelFile);
    controller_->setCurrentText(name);
  }
  runs_.clear();
  runEpisode();
}

void ServoPage::setComparedControllers(const QStringList& names) {
  const QSignalBlocker block(compare_);
  for (int i = 0; i < compare_->count(); ++i) {
    compare_->item(i)->setCheckState(names.contains(compare_->item(i)->text()) ? Qt::Checked : Qt::Unchecked);
  }
  runs_.clear();
  runEpisode();
}

void ServoPage::setEpisode(int seed, int index) {
  {
    const QSignalBlocker a(seed_), b(index_);
    seed_->setValue(seed);
    index_->setValue(index);
  }
  customDesired_.reset();
  runs_.clear();
  runEpisode();
}

std::uint64_t ServoPage::sceneSeed() const {
  // The same scene as `eval --scene` gives this episode.
  return streamSeed(static_cast<std::uint64_t>(seed_->value()), static_cast<std::uint64_t>(index_->value()), 41);
}

void ServoPage::setCameraImage(const QString& style) {
  const int index = sceneStyle_->findData(style);
  if (index >= 0) sceneStyle_->setCurrentIndex(index);  // reruns through the combo's signal
}

void ServoPage::setObserver(const QString& name) {
  const int index = observer_->findData(name);
  if (index >= 0) observer_->setCurrentIndex(index);
}

EpisodeSpec ServoPage::currentSpec() const {
  const EpisodeSampler sampler(project_.object, project_.camera, ProtocolConfig::simulation(),
                               static_cast<std::uint64_t>(seed_->value()));
  EpisodeSpec spec = sampler.episode(index_->value());
  if (customDesired_) spec.oMd = *customDesired_;
  return spec;
}

std::vector<ControllerChoice> ServoPage::choices() const {
  std::vector<ControllerChoice> list;
  const std::string model = model_->text().toStdString();
  const std::string main = controller_->currentText().toStdString();
  list.push_back({main, isNeuralControllerName(main) ? model : ""});
  for (int i = 0; i < compare_->count(); ++i) {
    const std::string name = compare_->item(i)->text().toStdString();
    if (compare_->item(i)->checkState() == Qt::Checked && name != main) list.push_back({name, ""});
  }
  return list;
}

bool ServoPage::isRunning() const { return watcher_->isRunning(); }

void ServoPage::runEpisode() {
  if (!hasProject_) return;
  if (watcher_->isRunning()) watcher_->waitForFinished();
  timer_->stop();
  EpisodeSpec spec;
  try {
    spec = currentSpec();
  } catch (const std::exception& e) {
    Q_EMIT errorOccurred(QString::fromUtf8(e.what()));
    return;
  }
  scene_->setDesiredPose(spec.oMd);
  result_->setText(tr("running…"));
  SideBySideOptions options;
  const QString style = sceneStyle_->currentData().toString();
  options.observer = style == "none" ? "gt" : observer_->currentData().toString().toStdString();
  options.sceneStyle = style == "none" ? SceneKind::Lab : sceneKindNamed(style.toStdString());
  options.sceneSeed = sceneSeed();
  options.registerToDesired = options.observer != "gt" && registerToDesired_->isChecked();
  if (carrier_->currentData().toString() == "ur5")
    options.makeCarrier = [make = parts_.makeCarrier, object = project_.object] {
      return make(object, Workcell::standard());
    };
  if (options.observer == "neural") options.observerModel = project_.observerModelPath();
  options.makeObserver = parts_.makeObserver;
  if (renderer_ && style != "none")
    renderer_->setScene(buildScene(project_.object, {options.sceneStyle, options.sceneSeed, {}}));
  // Each run's steps as they come, for live playback.
  const std::vector<ControllerChoice> controllers = choices();
  live_ = std::make_shared<LiveSteps>();
  live_->steps.resize(controllers.size());
  liveRuns_.assign(controllers.size(), ComparedRun{});
  for (std::size_t i = 0; i < controllers.size(); ++i) liveRuns_[i].controller = controllers[i];
  liveShown_ = false;
  stalledTicks_ = 0;
  frame_ = 0;
  options.onStep = [live = live_](std::size_t run, const StepRecord& step) {
    const std::lock_guard<std::mutex> lock(live->mutex);
    live->steps[run].push_back(step);
  };
  watcher_->setFuture(
      QtConcurrent::run([object = project_.object, camera = project_.camera, spec, controllers, options] {
        return runSideBySide(object, camera, ProtocolConfig::simulation(), spec, controllers, options);
      }));
}

void ServoPage::setCameraCarrier(const QString& carrier) {
  const int index = carrier_->findData(carrier);
  if (index >= 0) carrier_->setCurrentIndex(index);  // reruns through the combo's signal
}

QString ServoPage::cameraCarrier() const { return carrier_->currentData().toString(); }

void ServoPage::episodeDone() {
  runs_ = watcher_->result();
  live_.reset();
  liveRuns_.clear();
  QStringList lines;
  for (std::size_t i = 0; i < runs_.size(); ++i) {
    const ComparedRun& r = runs_[i];
    const QString name = QString::fromStdString(r.controller.name);
    if (!r.error.empty()) {
      lines << QString("<span style='color:#e55'>%1: %2</span>")
                   .arg(name, QString::fromStdString(r.error).toHtmlEscaped());
      Q_EMIT errorOccurred(QString::fromStdString(r.error));
      continue;
    }
    lines << QString("<span style='color:%1'>■</span> %2: %3 in %4 steps, RE %5 rad, TE %6 cm")
                 .arg(colorFor(static_cast<int>(i)).name(), name,
                      QString::fromUtf8(r.result.success ? "success" : reasonName(r.result.reason)))
                 .arg(r.result.steps)
                 .arg(r.result.reRad, 0, 'f', 4)
                 .arg(r.result.teCm, 0, 'f', 3);
  }
  result_->setText(lines.join("<br>"));
  // Full curves at once; the playback cursor moves over them.
  errorChart_->clearCurves();
  teChart_->clearCurves();
  reChart_->clearCurves();
  for (std::size_t i = 0; i < runs_.size(); ++i) {
    if (!runs_[i].error.empty()) continue;
    const StepCurves c = stepCurves(runs_[i].result);
    QList<QPointF> e, t, r;
    for (std::size_t k = 0; k < c.teCm.size(); ++k) {
      e.append({double(k), c.keypointErrorPx[k]});
      t.append({double(k), c.teCm[k]});
      r.append({double(k), c.reRad[k]});
    }
    const QString name = QString::fromStdString(runs_[i].controller.name);
    errorChart_->setPoints(name, e, colorFor(static_cast<int>(i)));
    teChart_->setPoints(name, t, colorFor(static_cast<int>(i)));
    reChart_->setPoints(name, r, colorFor(static_cast<int>(i)));
  }
  // Live playback goes on from where it is; otherwise the first step.
  showFrame(timer_->isActive() ? frame_ : 0);
  Q_EMIT finished();
}

int ServoPage::frameCount() const {
  int n = 0;
  if (!runs_.empty()) {
    for (const ComparedRun& r : runs_) n = std::max(n, static_cast<int>(r.result.trajectory.size()));
    return n;
  }
  // Live: the steps every run has, a run that has ended counting as all of them.
  int common = std::numeric_limits<int>::max();
  for (const ComparedRun& r : liveRuns_) {
    const auto& steps = r.result.trajectory;
    n = std::max(n, static_cast<int>(steps.size()));
    const bool ended = !steps.empty() && !steps.back().hasCommand;
    if (!ended) common = std::min(common, static_cast<int>(steps.size()));
  }
  return common == std::numeric_limits<int>::max() ? n : common;
}

void ServoPage::showFrame(int frame) {
  frame_ = std::clamp(frame, 0, std::max(0, frameCount() - 1));
  std::vector<SceneTrajectory> trajectories;
  for (std::size_t i = 0; i < shownRuns().size(); ++i) {
    const auto& steps = shownRuns()[i].result.trajectory;
    SceneTrajectory t;
    t.color = colorFor(static_cast<int>(i));
    t.label = QString::fromStdString(shownRuns()[i].controller.name);
    for (int k = 0; k <= frame_ && k < static_cast<int>(steps.size()); ++k)
      t.positions.push_back(steps[k].oMc.translation());
    trajectories.push_back(std::move(t));
  }
  scene_->setTrajectories(trajectories);
  image_->clearTrajectories();
  if (!shownRuns().empty() && !shownRuns()[0].result.trajectory.empty()) {
    const auto& steps = shownRuns()[0].result.trajectory;
    const int last = std::min<int>(frame_, static_cast<int>(steps.size()) - 1);
    for (int k = 0; k <= last; ++k) image_->showStep(steps[k]);
    scene_->setCurrentPose(steps[last].oMc);
    const Eigen::VectorXd& q = steps[last].robotJoints;
    scene_->setArm(q.size() == 6 ? std::optional<SceneArm>(armInObject(q, Workcell::standard())) : std::nullopt);
    // The camera's rendered image at this step (the renderer is our camera).
    if (renderer_ && sceneStyle_->currentData().toString() != "none") {
      image_->setBackground(toQImage(renderer_->render(steps[last].oMc)));
    } else {
      image_->setBackground(QImage());
    }
  } else {
    scene_->setCurrentPose(std::nullopt);
    scene_->setArm(std::nullopt);
  }
  frameLabel_->setText(tr("step %1 of %2").arg(frame_).arg(std::max(0, frameCount() - 1)));
}

void ServoPage::play() {
  if (runs_.empty()) {
    if (watcher_->isRunning()) timer_->start();  // live: follows the episode as it runs
    return;
  }
  if (frame_ + 1 >= frameCount()) showFrame(0);
  timer_->start();
}

void ServoPage::pause() { timer_->stop(); }

void ServoPage::stepOnce() {
  timer_->stop();
  showFrame(frame_ + 1);
}

void ServoPage::reset() {
  timer_->stop();
  showFrame(0);
}

void ServoPage::stop() { timer_->stop(); }

void ServoPage::seek(int frame) {
  timer_->stop();
  showFrame(frame);
}

void ServoPage::setSpeed(double factor) {
  speed_ = factor;
  timer_->setInterval(std::max(1, static_cast<int>(100.0 / factor)));
}

bool ServoPage::exportTrajectory(const QString& file) {
  if (runs_.empty() || !runs_[0].error.empty()) {
    Q_EMIT errorOccurred(tr("no trajectory to export: run an episode first"));
    return false;
  }
  try {
    std::string lines;
    for (const StepRecord& r : runs_[0].result.trajectory) lines += stepToJson(r, false).dump() + "\n";
    writeFileAtomically(file.toStdString(), lines);
  } catch (const std::exception& e) {
    Q_EMIT errorOccurred(QString::fromUtf8(e.what()));
    return false;
  }
  Q_EMIT statusChanged(tr("trajectory written to %1").arg(file));
  return true;
}

bool ServoPage::exportPng(const QString& file) {
  QPixmap pixmap = grab();
  // The 3D view may draw through OpenGL, which grab() does not see everywhere.
  const QRect sceneRect(scene_->mapTo(this, QPoint(0, 0)), scene_->size());
  QPainter painter(&pixmap);
  painter.drawImage(sceneRect, scene_->renderImage(scene_->size()));
  painter.end();
  QSaveFile out(file);  // temporary file, then rename
  if (!out.open(QIODevice::WriteOnly) || !pixmap.save(&out, "PNG") || !out.commit()) {
    Q_EMIT errorOccurred(tr("%1: cannot write PNG").arg(file));
    return false;
  }
  Q_EMIT statusChanged(tr("view written to %1").arg(file));
  return true;
}

}  // namespace hyperservo
