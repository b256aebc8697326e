#include "train_page.h"

#include "nn/neural_controller.h"
#include "time_series_chart.h"
#include "train/run_index.h"
#include "util/json_io.h"

#include <QCheckBox>
#include <QComboBox>
#include <QCoreApplication>
#include <QDateTime>
#include <QDir>
#include <QDoubleSpinBox>
#include <QFile>
#include <QFileDialog>
#include <QFormLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QJsonDocument>
#include <QJsonObject>
#include <QLabel>
#include <QLineEdit>
#include <QPixmap>
#include <QPlainTextEdit>
#include <QProgressBar>
#include <QPushButton>
#include <QSpinBox>
#include <QSplitter>
#include <QStackedWidget>
#include <QTableWidget>
#include <QVBoxLayout>

#include <algorithm>
#include <filesystem>

namespace hyperservo {

namespace {
QSpinBox* spin(QWidget* parent, int lo, int hi, int value) {
  auto* s = new QSpinBox(parent);
  s->setRange(lo, hi);
  s->setValue(value);
  return s;
}
}  // namespace

TrainPage::TrainPage(QWidget* parent) : QWidget(parent), trainer_(QCoreApplication::applicationFilePath()) {
  QWidget* stage1 = buildStage1Box();
  QWidget* stage2 = buildStage2Box();
  QWidget* stage3 = buildStage3Box();
  stage_ = new QComboBox(this);
  stage_->addItems({tr("Stage 1 — controller"), tr("Stage 2 — observer"), tr("Stage 3 — end to end")});
  auto* stages = new QStackedWidget(this);
  stages->addWidget(stage1);
  stages->addWidget(stage2);
  stages->addWidget(stage3);
  QWidget* controls = buildControls();
  lossChart_ = new TimeSeriesChart(tr("training loss"), tr("epoch"), this);
  validationChart_ =
      new TimeSeriesChart(tr("validation: SR (%) and TS (steps / 10); keypoint error (px)"), tr("epoch"), this);
  log_ = new QPlainTextEdit(this);
  log_->setReadOnly(true);
  log_->setMaximumBlockCount(5000);
  QWidget* runsBox = buildRunsBox();

  auto* left = new QWidget(this);
  auto* leftLayout = new QVBoxLayout(left);
  leftLayout->setContentsMargins(0, 0, 0, 0);
  leftLayout->addWidget(stage_);
  leftLayout->addWidget(stages);
  leftLayout->addWidget(controls);
  leftLayout->addWidget(runsBox, 1);
  left->setMaximumWidth(520);
  auto* charts = new QSplitter(Qt::Vertical, this);
  charts->addWidget(lossChart_);
  charts->addWidget(validationChart_);
  charts->addWidget(log_);
  auto* layout = new QHBoxLayout(this);
  layout->addWidget(left);
  layout->addWidget(charts, 1);

  connect(stage_, &QComboBox::currentIndexChanged, this, [this, stages](int index) {
    stages->setCurrentIndex(index);
    if (!isTraining()) {
      refreshRuns();
      lossChart_->clearCurves();
      validationChart_->clearCurves();
      if (runs_->rowCount() > 0) runs_->setCurrentCell(0, 0);
    }
  });
  connect(startButton_, &QPushButton::clicked, this, &TrainPage::start);
  connect(stopButton_, &QPushButton::clicked, this, &TrainPage::stop);
}

// Stage 1: the controller's DAgger schedule.
QWidget* TrainPage::buildStage1Box() {
  arch_ = new QComboBox(this);
  for (const std::string& name : neuralControllerNames()) {
    // ohpn trains on procedural objects (`train controller --object any`), not on the project's one object.
    if (name == architectureName(Architecture::ObjectHpn)) continue;
    arch_->addItem(QString::fromStdString(name));
  }
  teacher_ = new QComboBox(this);
  teacher_->addItems({"pbvs", "pbvs-centroid", "pbvs-scaled", "pbvs-centroid-scaled"});
  loss_ = new QComboBox(this);
  loss_->addItems({"mse", "relative"});
  // The paper's schedule (DESIGN §5).
  epochs_ = spin(this, 1, 100000, 100);
  steps_ = spin(this, 1, 10000000, 10000);
  batches_ = spin(this, 1, 1000000, 500);
  batchSize_ = spin(this, 1, 65536, 512);
  lr_ = new QDoubleSpinBox(this);
  lr_->setDecimals(6);
  lr_->setRange(1e-6, 1.0);
  lr_->setSingleStep(1e-4);
  lr_->setValue(1e-3);
  evalEvery_ = spin(this, 1, 100000, 5);
  evalTrials_ = spin(this, 1, 100000, 100);
  auto* stage1 = new QGroupBox(tr("Stage 1 — controller (DAgger with a PBVS teacher)"), this);
  auto* form = new QFormLayout(stage1);
  form->addRow(tr("Architecture"), arch_);
  form->addRow(tr("Teacher"), teacher_);
  form->addRow(tr("Loss"), loss_);
  form->addRow(tr("Epochs"), epochs_);
  form->addRow(tr("Steps per epoch"), steps_);
  form->addRow(tr("Batches per epoch"), batches_);
  form->addRow(tr("Batch size"), batchSize_);
  form->addRow(tr("Learning rate"), lr_);
  form->addRow(tr("Validate every"), evalEvery_);
  form->addRow(tr("Validation episodes"), evalTrials_);
  return stage1;
}

QWidget* TrainPage::buildStage2Box() {
  // Stage 2: the paper's batches of 8 and Adam 1e-3; epochs over the labelled images.
  backbone_ = new QComboBox(this);
  backbone_->addItems({"light", "resnet18"});
  observerEpochs_ = spin(this, 1, 100000, 60);
  observerBatchSize_ = spin(this, 1, 4096, 8);
  observerCount_ = spin(this, 0, 100000000, 0);
  observerCount_->setSpecialValueText(tr("all"));
  observerLr_ = new QDoubleSpinBox(this);
  observerLr_->setDecimals(6);
  observerLr_->setRange(1e-6, 1.0);
  observerLr_->setSingleStep(1e-4);
  observerLr_->setValue(1e-3);
  augment_ = new QCheckBox(tr("background, rotation, scale, shift, homography, light"), this);
  augment_->setChecked(true);
  observerTurns_ = new QDoubleSpinBox(this);
  observerTurns_->setRange(0.0, 1.0);
  observerTurns_->setSingleStep(0.1);
  observerTurns_->setValue(0.0);
  observerTurns_->setSpecialValueText(tr("none"));
  observerTurns_->setToolTip(
      tr("Share of the augmented images also turned by up to 180 degrees about the object: "
         "which keypoint is which must then come from the object's look (few annotations)."));
  QObject::connect(augment_, &QCheckBox::toggled, observerTurns_, &QWidget::setEnabled);
  // Heatmap cell in input pixels: 4 is the light backbone's default, resnet18 has 8 only.
  observerStride_ = new QComboBox(this);
  observerStride_->addItems({"4", "8"});
  QObject::connect(backbone_, &QComboBox::currentTextChanged, this, [this](const QString& backbone) {
    const bool light = backbone == "light";
    observerStride_->setCurrentText(light ? "4" : "8");
    observerStride_->setEnabled(light);
  });
  // Without labels: KOVIS's keypoints, learnt from rendered views of the object.
  observerLabels_ = new QComboBox(this);
  observerLabels_->addItems({tr("annotated images (heatmaps)"), tr("none: unsupervised keypoints (KOVIS)")});
  observerLabels_->setToolTip(
      tr("Unsupervised: an autoencoder learns K keypoints that let it rebuild rendered views' depth and a "
         "segmentation of the object's parts; no one names them, and only a controller trained on them can "
         "servo with them (hyperservo train controller --keypoint-observer)."));
  unsupervisedKeypoints_ = spin(this, 2, 32, 8);
  unsupervisedViews_ = spin(this, 32, 10000000, 3000);
  keypointPreview_ = new QLabel(this);
  keypointPreview_->setAlignment(Qt::AlignCenter);
  keypointPreview_->setMinimumHeight(0);
  auto* stage2 = new QGroupBox(tr("Stage 2 — observer (heatmaps on the labelled images)"), this);
  auto* form2 = new QFormLayout(stage2);
  form2->addRow(tr("Labels"), observerLabels_);
  form2->addRow(tr("Unsupervised keypoints"), unsupervisedKeypoints_);
  form2->addRow(tr("Rendered views"), unsupervisedViews_);
  form2->addRow(tr("Backbone"), backbone_);
  form2->addRow(tr("Epochs"), observerEpochs_);
  form2->addRow(tr("Batch size"), observerBatchSize_);
  form2->addRow(tr("Training images"), observerCount_);
  form2->addRow(tr("Learning rate"), observerLr_);
  form2->addRow(tr("Heatmap stride"), observerStride_);
  form2->addRow(tr("Augmentation"), augment_);
  form2->addRow(tr("Turned images (any roll)"), observerTurns_);
  form2->addRow(tr("Background photos"), photosRow(observerPhotos_));
  form2->addRow(keypointPreview_);
  // The labelled images' fields mean nothing without labels, and the reverse.
  QObject::connect(observerLabels_, &QComboBox::currentIndexChanged, this, [this, stage2](int index) {
    const bool unsupervised = index == 1;
    for (QWidget* labelled : std::initializer_list<QWidget*>{backbone_, observerCount_, observerStride_, augment_,
                                                             observerTurns_, observerPhotos_})
      labelled->setEnabled(!unsupervised);
    unsupervisedKeypoints_->setEnabled(unsupervised);
    unsupervisedViews_->setEnabled(unsupervised);
    // Each kind's own schedule, unless the user changed it: 60 epochs in batches of 8, or 20 in batches of 32.
    const int epochsFrom = unsupervised ? 60 : 20, batchFrom = unsupervised ? 8 : 32;
    if (observerEpochs_->value() == epochsFrom) observerEpochs_->setValue(unsupervised ? 20 : 60);
    if (observerBatchSize_->value() == batchFrom) observerBatchSize_->setValue(unsupervised ? 32 : 8);
    stage2->setTitle(unsupervised ? tr("Stage 2 — observer (unsupervised keypoints from rendered views)")
                                  : tr("Stage 2 — observer (heatmaps on the labelled images)"));
    if (!unsupervised) keypointPreview_->clear();
  });
  unsupervisedKeypoints_->setEnabled(false);
  unsupervisedViews_->setEnabled(false);
  return stage2;
}

void TrainPage::setObserverUnsupervised(bool unsupervised, int keypoints, int renderedViews) {
  observerLabels_->setCurrentIndex(unsupervised ? 1 : 0);
  unsupervisedKeypoints_->setValue(keypoints);
  unsupervisedViews_->setValue(renderedViews);
}

void TrainPage::showKeypointPreview(const QString& runFolder) {
  const QPixmap preview(QDir(runFolder).filePath("preview.png"));
  if (preview.isNull()) {
    keypointPreview_->clear();
    return;
  }
  keypointPreview_->setPixmap(preview.scaledToWidth(std::min(480, preview.width()), Qt::SmoothTransformation));
  keypointPreview_->setToolTip(tr("The keypoints this run found on six of its validation views: %1")
                                   .arg(QDir(runFolder).filePath("preview.png")));
}

QWidget* TrainPage::buildStage3Box() {
  // Stage 3: the paper's 5 DAgger epochs of 2,000 steps.
  e2eEpochs_ = spin(this, 1, 100000, 5);
  e2eSteps_ = spin(this, 1, 10000000, 2000);
  e2eIterations_ = spin(this, 1, 10000000, 500);
  e2eScene_ = new QComboBox(this);
  e2eScene_->addItems({"unseen", "lab"});
  e2eLr_ = new QDoubleSpinBox(this);
  e2eLr_->setDecimals(6);
  e2eLr_->setRange(1e-7, 1.0);
  e2eLr_->setSingleStep(1e-5);
  e2eLr_->setValue(1e-4);
  auto* stage3 = new QGroupBox(tr("Stage 3 — end to end (observer and controller together)"), this);
  auto* form3 = new QFormLayout(stage3);
  form3->addRow(new QLabel(tr("Fine-tunes the project's controller and observer on its labelled images\n"
                              "and on robot data collected in simulation (L_NC + L_NO + L_E2E)."),
                           this));
  form3->addRow(tr("DAgger epochs"), e2eEpochs_);
  form3->addRow(tr("Steps per epoch"), e2eSteps_);
  form3->addRow(tr("Iterations per epoch"), e2eIterations_);
  form3->addRow(tr("Scene"), e2eScene_);
  form3->addRow(tr("Learning rate"), e2eLr_);
  form3->addRow(tr("Background photos"), photosRow(e2ePhotos_));
  return stage3;
}

// Start, Stop and the progress of the running stage.
QWidget* TrainPage::buildControls() {
  startButton_ = new QPushButton(tr("Start"), this);
  stopButton_ = new QPushButton(tr("Stop"), this);
  // Names for the real-window test, which finds widgets by them.
  startButton_->setObjectName("trainStart");
  stopButton_->setObjectName("trainStop");
  epochs_->setObjectName("trainEpochs");
  steps_->setObjectName("trainSteps");
  batches_->setObjectName("trainBatches");
  evalTrials_->setObjectName("trainEvalTrials");
  stopButton_->setEnabled(false);
  progress_ = new QProgressBar(this);
  progress_->setRange(0, 100);
  progress_->setValue(0);
  eta_ = new QLabel(this);
  auto* controls = new QWidget(this);
  auto* controlsLayout = new QVBoxLayout(controls);
  controlsLayout->setContentsMargins(0, 0, 0, 0);
  auto* buttons = new QHBoxLayout;
  buttons->addWidget(startButton_);
  buttons->addWidget(stopButton_);
  controlsLayout->addLayout(buttons);
  controlsLayout->addWidget(progress_);
  controlsLayout->addWidget(eta_);

  return controls;
}

// The stage's runs, and making one the project's model.
QWidget* TrainPage::buildRunsBox() {
  runs_ = new QTableWidget(0, 6, this);
  runs_->setHorizontalHeaderLabels({tr("run"), tr("arch"), tr("epochs"), tr("best SR"), tr("TS"), tr("wall")});
  runs_->horizontalHeader()->setSectionResizeMode(QHeaderView::ResizeToContents);
  runs_->horizontalHeader()->setStretchLastSection(true);
  runs_->verticalHeader()->hide();
  runs_->setSelectionBehavior(QAbstractItemView::SelectRows);
  runs_->setEditTriggers(QAbstractItemView::NoEditTriggers);
  auto* useButton = new QPushButton(tr("Use as project model"), this);
  auto* refreshButton = new QPushButton(tr("Refresh"), this);

  auto* runsBox = new QGroupBox(tr("Runs"), this);
  auto* runsLayout = new QVBoxLayout(runsBox);
  runsLayout->addWidget(runs_);
  auto* runButtons = new QHBoxLayout;
  runButtons->addWidget(refreshButton);
  runButtons->addWidget(useButton);
  runsLayout->addLayout(runButtons);

  connect(refreshButton, &QPushButton::clicked, this, &TrainPage::refreshRuns);
  connect(useButton, &QPushButton::clicked, this, [this] { useRun(runs_->currentRow()); });
  connect(runs_, &QTableWidget::currentCellChanged, this, [this](int row) { showRunCurves(row); });
  return runsBox;
}

// A folder field with its Browse button: photographs replace half of the augmented backgrounds (DESIGN §5).
QWidget* TrainPage::photosRow(QLineEdit*& field) {
  field = new QLineEdit(this);
  field->setPlaceholderText(tr("none: procedural backgrounds only"));
  auto* browse = new QPushButton(tr("Browse…"), this);
  QObject::connect(browse, &QPushButton::clicked, this, [this, field] {
    const QString folder =
        QFileDialog::getExistingDirectory(this, tr("Folder of background photographs"), field->text());
    if (!folder.isEmpty()) setBackgroundPhotos(folder);
  });
  auto* row = new QWidget(this);
  auto* layout = new QHBoxLayout(row);
  layout->setContentsMargins(0, 0, 0, 0);
  layout->addWidget(field, 1);
  layout->addWidget(browse);
  return row;
}

TrainPage::~TrainPage() {
  if (process_ && process_->state() != QProcess::NotRunning) {
    process_->terminate();  // the trainer stops cleanly on SIGTERM and keeps its best model
    if (!process_->waitForFinished(5000)) process_->kill();
  }
}

void TrainPage::setProject(const Project& project) {
  project_ = project;
  hasProject_ = true;
  refreshRuns();
  if (runs_->rowCount() > 0) runs_->setCurrentCell(0, 0);  // the newest run's curves
}

void TrainPage::setEpochs(int epochs) { epochs_->setValue(epochs); }
void TrainPage::setObserverEpochs(int epochs) { observerEpochs_->setValue(epochs); }
void TrainPage::setObserverTurnShare(double share) { observerTurns_->setValue(share); }
void TrainPage::setStage(Stage stage) { stage_->setCurrentIndex(stage); }
TrainPage::Stage TrainPage::stage() const { return static_cast<Stage>(stage_->currentIndex()); }
std::string TrainPage::stageFolder() const {
  return stage() == ObserverStage ? "observer" : stage() == EndToEndStage ? "e2e" : "controller";
}
QStringList TrainPage::stageArguments(const QString& runDir) const {
  if (stage() == ObserverStage) return observerArguments(runDir);
  if (stage() == EndToEndStage) return e2eArguments(runDir);
  return controllerArguments(runDir);
}
void TrainPage::setEndToEndSchedule(int epochs, int stepsPerEpoch, int iterations) {
  e2eEpochs_->setValue(epochs);
  e2eSteps_->setValue(stepsPerEpoch);
  e2eIterations_->setValue(iterations);
}

void TrainPage::setObserverBackbone(const QString& backbone) { backbone_->setCurrentText(backbone); }
void TrainPage::setBackgroundPhotos(const QString& folder) {
  observerPhotos_->setText(folder);
  e2ePhotos_->setText(folder);
}

QStringList TrainPage::e2eArguments(const QString& runDir) const {
  const QDir dir(runDir);
  QStringList args = {"train",
                      "e2e",
                      "--controller-model",
                      QString::fromStdString(project_.controllerModelPath()),
                      "--observer-model",
                      QString::fromStdString(project_.observerModelPath()),
                      "--dataset",
                      QString::fromStdString(project_.annotationsFile()),
                      "--images",
                      QString::fromStdString(project_.imagesDir()),
                      "--object",
                      dir.filePath("object.json"),
                      "--camera",
                      dir.filePath("camera.json"),
                      "--scene",
                      e2eScene_->currentText(),
                      "--epochs",
                      QString::number(e2eEpochs_->value()),
                      "--steps-per-epoch",
                      QString::number(e2eSteps_->value()),
                      "--iterations",
                      QString::number(e2eIterations_->value()),
                      "--lr",
                      QString::number(e2eLr_->value(), 'g', 8),
                      "--out",
                      runDir,
                      "--progress",
                      "jsonl"};
  if (!e2ePhotos_->text().trimmed().isEmpty()) args << "--background-photos" << e2ePhotos_->text().trimmed();
  return args;
}

QStringList TrainPage::observerArguments(const QString& runDir) const {
  const QDir dir(runDir);
  if (observerLabels_->currentIndex() == 1) {
    return {"train",
            "observer",
            "--unsupervised",
            "--keypoints",
            QString::number(unsupervisedKeypoints_->value()),
            "--train-images",
            QString::number(unsupervisedViews_->value()),
            "--object",
            dir.filePath("object.json"),
            "--camera",
            dir.filePath("camera.json"),
            "--epochs",
            QString::number(observerEpochs_->value()),
            "--batch-size",
            QString::number(observerBatchSize_->value()),
            "--lr",
            QString::number(observerLr_->value(), 'g', 8),
            "--out",
            runDir,
            "--progress",
            "jsonl"};
  }
  QStringList args = {"train",        "observer",
                      "--dataset",    QString::fromStdString(project_.annotationsFile()),
                      "--images",     QString::fromStdString(project_.imagesDir()),
                      "--object",     dir.filePath("object.json"),
                      "--camera",     dir.filePath("camera.json"),
                      "--backbone",   backbone_->currentText(),
                      "--epochs",     QString::number(observerEpochs_->value()),
                      "--batch-size", QString::number(observerBatchSize_->value()),
                      "--lr",         QString::number(observerLr_->value(), 'g', 8),
                      "--out",        runDir,
                      "--progress",   "jsonl"};
  if (observerCount_->value() > 0) args << "--count" << QString::number(observerCount_->value());
  if (!augment_->isChecked()) args << "--no-augment";
  if (augment_->isChecked() && observerTurns_->value() > 0)
    args << "--augment-turns" << QString::number(observerTurns_->value(), 'g', 6);
  args << "--stride" << observerStride_->currentText();
  if (!observerPhotos_->text().trimmed().isEmpty()) args << "--background-photos" << observerPhotos_->text().trimmed();
  return args;
}
void TrainPage::setStepsPerEpoch(int steps) { steps_->setValue(steps); }
void TrainPage::setBatches(int batches) { batches_->setValue(batches); }
void TrainPage::setEvalEvery(int epochs) { evalEvery_->setValue(epochs); }
void TrainPage::setEvalTrials(int trials) { evalTrials_->setValue(trials); }

QStringList TrainPage::controllerArguments(const QString& runDir) const {
  const QDir dir(runDir);
  return {"train",
          "controller",
          "--arch",
          arch_->currentText(),
          "--object",
          dir.filePath("object.json"),
          "--camera",
          dir.filePath("camera.json"),
          "--teacher",
          teacher_->currentText(),
          "--loss",
          loss_->currentText(),
          "--epochs",
          QString::number(epochs_->value()),
          "--steps-per-epoch",
          QString::number(steps_->value()),
          "--batches",
          QString::number(batches_->value()),
          "--batch-size",
          QString::number(batchSize_->value()),
          "--lr",
          QString::number(lr_->value(), 'g', 8),
          "--eval-every",
          QString::number(evalEvery_->value()),
          "--eval-trials",
          QString::number(evalTrials_->value()),
          "--out",
          runDir,
          "--progress",
          "jsonl"};
}

bool TrainPage::isTraining() const { return process_ && process_->state() != QProcess::NotRunning; }

QString TrainPage::log() const { return log_->toPlainText(); }

void TrainPage::appendLog(const QString& text) {
  const QString trimmed = text.trimmed();
  if (!trimmed.isEmpty()) log_->appendPlainText(trimmed);
}

void TrainPage::start() {
  if (!hasProject_ || isTraining()) return;
  if (stage() == EndToEndStage && (project_.controllerModel.empty() || project_.observerModel.empty())) {
    appendLog(
        tr("stage 3 needs the project's neural controller (stage 1) and observer (stage 2): choose a run of each "
           "with \"Use as project model\""));
    return;
  }
  // A run folder per start, holding the object and camera the child trains on.
  const QString stamp = QDateTime::currentDateTime().toString("yyyyMMdd-HHmmss");
  runDir_ = QDir(QString::fromStdString(project_.runsDir(stageFolder()))).filePath(stamp);
  try {
    std::filesystem::create_directories(runDir_.toStdString());
    writeFileAtomically(QDir(runDir_).filePath("object.json").toStdString(), project_.object.toJson().dump(2) + "\n");
    writeFileAtomically(QDir(runDir_).filePath("camera.json").toStdString(), project_.camera.toJson());
  } catch (const std::exception& e) {
    appendLog(tr("cannot prepare the run folder: %1").arg(QString::fromUtf8(e.what())));
    return;
  }
  lossChart_->clearCurves();
  validationChart_->clearCurves();
  log_->clear();
  progress_->setValue(0);
  eta_->clear();
  pending_.clear();

  delete process_;
  process_ = new QProcess(this);
  connect(process_, &QProcess::readyReadStandardOutput, this, &TrainPage::readOutput);
  connect(process_, &QProcess::readyReadStandardError, this,
          [this] { appendLog(QString::fromUtf8(process_->readAllStandardError())); });
  connect(process_, &QProcess::finished, this, &TrainPage::finished);
  connect(process_, &QProcess::errorOccurred, this, [this](QProcess::ProcessError error) {
    if (error == QProcess::FailedToStart) {
      appendLog(tr("could not start the trainer %1: %2").arg(trainer_, process_->errorString()));
      startButton_->setEnabled(true);
      stopButton_->setEnabled(false);
      Q_EMIT trainingFinished(-1, true);
    }
  });
  const QStringList args = stageArguments(runDir_);
  appendLog("$ " + trainer_ + " " + args.join(' '));
  startedMs_ = QDateTime::currentMSecsSinceEpoch();
  startButton_->setEnabled(false);
  stopButton_->setEnabled(true);
  process_->start(trainer_, args);
  Q_EMIT statusChanged(
      tr("training %1 in %2").arg(stage() == ObserverStage ? tr("the observer") : arch_->currentText(), runDir_));
}

void TrainPage::stop() {
  if (!isTraining()) return;
  appendLog(tr("stopping: the trainer finishes its step and keeps its best model"));
  process_->terminate();
}

void TrainPage::readOutput() {
  pending_ += process_->readAllStandardOutput();
  int newline;
  while ((newline = pending_.indexOf('\n')) >= 0) {
    handleLine(pending_.left(newline));
    pending_.remove(0, newline + 1);
  }
}

void TrainPage::handleLine(const QByteArray& line) {
  if (line.trimmed().isEmpty()) return;
  QJsonParseError error;
  const QJsonObject j = QJsonDocument::fromJson(line, &error).object();
  if (error.error != QJsonParseError::NoError) {
    appendLog(QString::fromUtf8(line));
    return;
  }
  const QString event = j.value("event").toString();
  if (event == "epoch") {
    const int epoch = j.value("epoch").toInt(), epochs = std::max(1, j.value("epochs").toInt());
    progress_->setValue(100 * epoch / epochs);
    const double wall = j.value("wall_s").toDouble();
    const double eta = epoch > 0 ? wall / epoch * (epochs - epoch) : 0.0;
    eta_->setText(tr("epoch %1 of %2 · %3 s elapsed · about %4 s left")
                      .arg(epoch)
                      .arg(epochs)
                      .arg(wall, 0, 'f', 0)
                      .arg(eta, 0, 'f', 0));
    plotEpoch(epoch, j.value("loss").toDouble(), j);
  } else if ((event == "done" || event == "stopped") && j.contains("best_validation_e2e")) {
    appendLog(tr("%1: %2 epochs, best E2E validation loss %3, models %4 and %5")
                  .arg(event)
                  .arg(j.value("epochs_done").toInt())
                  .arg(j.value("best_validation_e2e").toDouble(), 0, 'g', 4)
                  .arg(j.value("best_controller").toString(), j.value("best_observer").toString()));
  } else if ((event == "done" || event == "stopped") && j.contains("best_validation_error_px")) {
    appendLog(tr("%1: %2 epochs, best validation error %3 px, model %4")
                  .arg(event)
                  .arg(j.value("epochs_done").toInt())
                  .arg(j.value("best_validation_error_px").toDouble(), 0, 'f', 2)
                  .arg(j.value("best_model").toString()));
  } else if (event == "done" || event == "stopped") {
    appendLog(tr("%1: %2 epochs, best validation SR %3 %, model %4")
                  .arg(event)
                  .arg(j.value("epochs_done").toInt())
                  .arg(100.0 * j.value("best_success_rate").toDouble(), 0, 'f', 1)
                  .arg(j.value("best_model").toString()));
  } else {
    appendLog(QString::fromUtf8(line));
  }
}

void TrainPage::plotEpoch(int epoch, double loss, const QJsonObject& line) {
  if (line.contains("loss_e2e")) {
    // Stage 3: the three terms apart (their scales differ by orders of magnitude).
    lossChart_->append("L_NC", {double(epoch), line.value("loss_nc").toDouble()}, QColor(220, 120, 40));
    lossChart_->append("L_NO", {double(epoch), line.value("loss_no").toDouble()}, QColor(60, 110, 200));
    lossChart_->append("L_E2E", {double(epoch), line.value("loss_e2e").toDouble()}, QColor(60, 160, 60));
    validationChart_->append("E2E validation", {double(epoch), line.value("validation_e2e").toDouble()},
                             QColor(160, 60, 160));
    return;
  }
  lossChart_->append("loss", {double(epoch), loss}, QColor(220, 120, 40));
  if (line.contains("consistency_rms_px")) {
    validationChart_->append("keypoint consistency px", {double(epoch), line.value("consistency_rms_px").toDouble()},
                             QColor(160, 60, 160));
  }
  if (line.contains("validation_error_px")) {
    validationChart_->append("keypoint error px", {double(epoch), line.value("validation_error_px").toDouble()},
                             QColor(160, 60, 160));
  }
  if (line.contains("success_rate")) {
    validationChart_->append("SR %", {double(epoch), 100.0 * line.value("success_rate").toDouble()},
                             QColor(60, 160, 60));
    if (line.value("ts_mean").isDouble()) {  // null when no episode succeeded
      validationChart_->append("TS / 10", {double(epoch), line.value("ts_mean").toDouble() / 10.0},
                               QColor(60, 110, 200));
    }
  }
}

void TrainPage::showRunCurves(int row) {
  if (isTraining() || row < 0 || row >= runs_->rowCount()) return;
  const QString folder = runs_->item(row, 0)->data(Qt::UserRole + 2).toString();
  QFile file(QDir(folder).filePath("log.jsonl"));
  if (!file.open(QIODevice::ReadOnly)) return;
  lossChart_->clearCurves();
  validationChart_->clearCurves();
  if (stage() == ObserverStage) showKeypointPreview(folder);
  while (!file.atEnd()) {
    const QJsonObject j = QJsonDocument::fromJson(file.readLine()).object();
    if (j.contains("epoch")) plotEpoch(j.value("epoch").toInt(), j.value("loss").toDouble(), j);
  }
}

void TrainPage::finished(int exitCode, QProcess::ExitStatus status) {
  readOutput();
  appendLog(QString::fromUtf8(process_->readAllStandardError()));
  const bool crashed = status == QProcess::CrashExit;
  if (crashed) {
    appendLog(tr("the trainer crashed (%1); the GUI is fine, and the run folder keeps the last finished epoch: %2")
                  .arg(process_->errorString(), runDir_));
  } else if (exitCode == 130) {
    appendLog(tr("stopped; resume with: hyperservo %1 --resume").arg(stageArguments(runDir_).join(' ')));
  } else if (exitCode != 0) {
    appendLog(tr("the trainer failed with exit code %1 (see above)").arg(exitCode));
  }
  startButton_->setEnabled(true);
  stopButton_->setEnabled(false);
  if (stage() == ObserverStage && observerLabels_->currentIndex() == 1) showKeypointPreview(runDir_);
  refreshRuns();
  Q_EMIT statusChanged(crashed         ? tr("training crashed")
                       : exitCode == 0 ? tr("training done")
                                       : tr("training ended (exit %1)").arg(exitCode));
  Q_EMIT trainingFinished(exitCode, crashed);
}

void TrainPage::refreshRuns() {
  if (!hasProject_) return;
  const std::vector<RunInfo> runs = listRuns(project_.runsDir(stageFolder()));
  const bool observer = stage() == ObserverStage, e2e = stage() == EndToEndStage;
  runs_->setHorizontalHeaderLabels({tr("run"), observer ? tr("backbone") : tr("arch"), tr("epochs"),
                                    observer ? tr("best error")
                                    : e2e    ? tr("best E2E val")
                                             : tr("best SR"),
                                    tr("TS"), tr("wall")});
  runs_->setRowCount(static_cast<int>(runs.size()));
  for (int row = 0; row < static_cast<int>(runs.size()); ++row) {
    const RunInfo& r = runs[row];
    auto cell = [&](int column, const QString& text) {
      auto* item = new QTableWidgetItem(text);
      if (column == 0) item->setData(Qt::UserRole, QString::fromStdString(r.bestModel));
      if (column == 0) item->setData(Qt::UserRole + 1, QString::fromStdString(r.architecture));
      if (column == 0) item->setData(Qt::UserRole + 2, QString::fromStdString(r.folder));
      if (!r.problem.empty()) item->setToolTip(QString::fromStdString(r.problem));
      runs_->setItem(row, column, item);
    };
    cell(0, QString::fromStdString(r.name));
    cell(1, QString::fromStdString(r.architecture));
    cell(2, QString("%1/%2").arg(r.epochsDone).arg(r.epochsPlanned));
    if (e2e)
      cell(3, r.bestValidationE2e ? QString::number(*r.bestValidationE2e, 'g', 3) : QString("–"));
    else if (observer)
      cell(3, r.bestValidationErrorPx ? QString("%1 px").arg(*r.bestValidationErrorPx, 0, 'f', 2) : QString("–"));
    else
      cell(3, r.bestSuccessRate ? QString("%1 %").arg(100.0 * *r.bestSuccessRate, 0, 'f', 1) : QString("–"));
    cell(4, r.bestTsMean ? QString::number(*r.bestTsMean, 'f', 1) : QString("–"));
    cell(5, r.wallSeconds ? QString("%1 s").arg(*r.wallSeconds, 0, 'f', 0) : QString("–"));
  }
}

int TrainPage::runCount() const { return runs_->rowCount(); }

void TrainPage::useRun(int row) {
  if (!hasProject_ || row < 0 || row >= runs_->rowCount()) return;
  const QString model = runs_->item(row, 0)->data(Qt::UserRole).toString();
  if (model.isEmpty()) {
    Q_EMIT statusChanged(tr("run %1 has no best model yet").arg(runs_->item(row, 0)->text()));
    return;
  }
  const std::string relative = std::filesystem::relative(model.toStdString(), project_.folder).generic_string();
  if (stage() == EndToEndStage) {
    // Both fine-tuned models become the project's.
    const QString folder = runs_->item(row, 0)->data(Qt::UserRole + 2).toString();
    project_.controllerModel =
        std::filesystem::relative(QDir(folder).filePath("best_controller.hsm").toStdString(), project_.folder)
            .generic_string();
    project_.observerModel =
        std::filesystem::relative(QDir(folder).filePath("best_observer.hsm").toStdString(), project_.folder)
            .generic_string();
  } else if (stage() == ObserverStage &&
             runs_->item(row, 0)->data(Qt::UserRole + 1).toString() == QLatin1String("unsupervised")) {
    Q_EMIT statusChanged(tr("run %1's keypoints are not the object's: train a controller on them with "
                            "hyperservo train controller --keypoint-observer %2")
                             .arg(runs_->item(row, 0)->text(), model));
    return;
  } else if (stage() == ObserverStage) {
    project_.observerModel = relative;
  } else {
    project_.controller = runs_->item(row, 0)->data(Qt::UserRole + 1).toString().toStdString();
    project_.controllerModel = relative;
  }
  try {
    project_.save();
  } catch (const std::exception& e) {
    Q_EMIT statusChanged(QString::fromUtf8(e.what()));
    return;
  }
  Q_EMIT statusChanged(stage() == ObserverStage
                           ? tr("project observer: %1").arg(model)
                           : tr("project controller: %1 (%2)").arg(QString::fromStdString(project_.controller), model));
  Q_EMIT projectChanged(project_);
}

}  // namespace hyperservo
