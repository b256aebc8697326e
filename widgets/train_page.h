#pragma once
// The Train page: a panel per stage with the paper's hyperparameters, Start
// and Stop. Stage 1 runs `hyperservo train controller ... --progress jsonl`,
// stage 2 `hyperservo train observer ...` on the project's labelled images,
// stage 3 `hyperservo train e2e ...` on the project's controller and observer,
// as a child process whose JSON lines give a progress bar with ETA and live
// curves (loss; validation SR and TS for stage 1, validation keypoint error
// for stage 2, the three loss terms and the E2E validation loss for stage 3),
// the child's stderr in the panel. A crash of the child leaves
// the GUI running and says what happened. The run list shows the stage's
// runs with their metrics; a chosen run's best model becomes the project's
// controller (stage 1) or observer (stage 2).

#include "data/project.h"

#include <QJsonObject>
#include <QProcess>
#include <QWidget>

class QCheckBox;
class QComboBox;
class QDoubleSpinBox;
class QLabel;
class QLineEdit;
class QPlainTextEdit;
class QProgressBar;
class QPushButton;
class QSpinBox;
class QTableWidget;

namespace hyperservo {

class TimeSeriesChart;

class TrainPage : public QWidget {
  Q_OBJECT
 public:
  explicit TrainPage(QWidget* parent = nullptr);
  ~TrainPage() override;

  void setProject(const Project& project);
  // The `hyperservo` binary that trains (default: this executable).
  void setTrainerExecutable(const QString& path) { trainer_ = path; }
  // The hyperparameters as command-line flags (after `train controller`).
  QStringList controllerArguments(const QString& runDir) const;
  // The stage-2 hyperparameters as flags (after `train observer`).
  QStringList observerArguments(const QString& runDir) const;
  // Stage 2 without labels: KOVIS's unsupervised keypoints, learnt from
  // rendered views of the project's object (`train observer --unsupervised`).
  void setObserverUnsupervised(bool unsupervised, int keypoints = 8, int renderedViews = 3000);
  // The keypoints a stage-2 run found on six of its validation images
  // (preview.png), shown for the chosen unsupervised run; empty otherwise.
  QLabel* keypointPreview() const { return keypointPreview_; }
  // The stage-3 hyperparameters as flags (after `train e2e`): the project's
  // controller and observer fine-tuned together.
  QStringList e2eArguments(const QString& runDir) const;
  enum Stage { ControllerStage = 0, ObserverStage = 1, EndToEndStage = 2 };
  void setStage(Stage stage);
  Stage stage() const;
  void setObserverEpochs(int epochs);
  // light or resnet18; resnet18 has heatmaps at stride 8 only.
  void setObserverBackbone(const QString& backbone);
  // Share of the augmented images turned by up to 180 degrees about the object
  // (--augment-turns; 0: none), for a camera that rolls freely about it.
  void setObserverTurnShare(double share);
  // A folder of photographs for background replacement in stages 2 and 3 (empty:
  // none); a folder picked with either stage's Browse button goes to both.
  void setBackgroundPhotos(const QString& folder);
  void setEndToEndSchedule(int epochs, int stepsPerEpoch, int iterations);
  void setEpochs(int epochs);
  void setStepsPerEpoch(int steps);
  void setBatches(int batches);
  void setEvalEvery(int epochs);
  void setEvalTrials(int trials);

  void start();
  void stop();
  bool isTraining() const;
  QString runDir() const { return runDir_; }
  QString log() const;
  TimeSeriesChart* lossChart() const { return lossChart_; }
  TimeSeriesChart* validationChart() const { return validationChart_; }
  QProgressBar* progressBar() const { return progress_; }
  void refreshRuns();
  int runCount() const;
  // Makes the best model of run `row` the project's controller.
  void useRun(int row);
  // Shows a finished run's curves from its log.jsonl (while not training).
  void showRunCurves(int row);

 Q_SIGNALS:
  void trainingFinished(int exitCode, bool crashed);
  void projectChanged(const Project& project);
  void statusChanged(const QString& text);

 private:
  // The page's parts, each with its fields and their connections.
  QWidget* buildStage1Box();
  QWidget* buildStage2Box();
  QWidget* buildStage3Box();
  QWidget* buildControls();
  QWidget* buildRunsBox();
  QWidget* photosRow(QLineEdit*& field);
  void readOutput();
  void handleLine(const QByteArray& line);
  void plotEpoch(int epoch, double loss, const QJsonObject& line);
  void finished(int exitCode, QProcess::ExitStatus status);
  void appendLog(const QString& text);
  QStringList stageArguments(const QString& runDir) const;
  std::string stageFolder() const;

  Project project_;
  bool hasProject_ = false;
  QString trainer_;
  QString runDir_;
  QProcess* process_ = nullptr;
  QByteArray pending_;
  qint64 startedMs_ = 0;

  QComboBox* stage_ = nullptr;
  QComboBox* backbone_ = nullptr;
  QComboBox* observerLabels_ = nullptr;
  QSpinBox* unsupervisedKeypoints_ = nullptr;
  QSpinBox* unsupervisedViews_ = nullptr;
  QLabel* keypointPreview_ = nullptr;
  void showKeypointPreview(const QString& runFolder);
  QSpinBox* observerEpochs_ = nullptr;
  QSpinBox* observerBatchSize_ = nullptr;
  QSpinBox* observerCount_ = nullptr;
  QDoubleSpinBox* observerLr_ = nullptr;
  QCheckBox* augment_ = nullptr;
  QDoubleSpinBox* observerTurns_ = nullptr;
  QComboBox* observerStride_ = nullptr;
  QLineEdit* observerPhotos_ = nullptr;
  QLineEdit* e2ePhotos_ = nullptr;
  QSpinBox* e2eEpochs_ = nullptr;
  QSpinBox* e2eSteps_ = nullptr;
  QSpinBox* e2eIterations_ = nullptr;
  QComboBox* e2eScene_ = nullptr;
  QDoubleSpinBox* e2eLr_ = nullptr;
  QComboBox* arch_ = nullptr;
  QComboBox* teacher_ = nullptr;
  QComboBox* loss_ = nullptr;
  QSpinBox* epochs_ = nullptr;
  QSpinBox* steps_ = nullptr;
  QSpinBox* batches_ = nullptr;
  QSpinBox* batchSize_ = nullptr;
  QDoubleSpinBox* lr_ = nullptr;
  QSpinBox* evalEvery_ = nullptr;
  QSpinBox* evalTrials_ = nullptr;
  QPushButton* startButton_ = nullptr;
  QPushButton* stopButton_ = nullptr;
  QProgressBar* progress_ = nullptr;
  QLabel* eta_ = nullptr;
  TimeSeriesChart* lossChart_ = nullptr;
  TimeSeriesChart* validationChart_ = nullptr;
  QPlainTextEdit* log_ = nullptr;
  QTableWidget* runs_ = nullptr;
};

}  // namespace hyperservo
