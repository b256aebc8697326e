#pragma once
// The Train page: stage 1 (DAgger controller training) with the paper's
// hyperparameters, Start and Stop. Start runs `hyperservo train controller
// ... --progress jsonl` as a child process and reads its JSON lines: a
// progress bar with ETA, live loss and validation SR / TS curves, the child's
// stderr in the panel. A crash of the child leaves the GUI running and says
// what happened. The run list shows every run of the project with its
// metrics; a chosen run's best model becomes the project's controller.

#include "data/project.h"

#include <QJsonObject>
#include <QProcess>
#include <QWidget>

class QComboBox;
class QDoubleSpinBox;
class QLabel;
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
  void readOutput();
  void handleLine(const QByteArray& line);
  void plotEpoch(int epoch, double loss, const QJsonObject& line);
  void finished(int exitCode, QProcess::ExitStatus status);
  void appendLog(const QString& text);

  Project project_;
  bool hasProject_ = false;
  QString trainer_;
  QString runDir_;
  QProcess* process_ = nullptr;
  QByteArray pending_;
  qint64 startedMs_ = 0;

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
