#pragma once
// The Servo page: one episode in the 3D scene and in the camera image, with
// playback (run, pause, step, reset, speed), the keypoint error, TE and RE
// curves, several controllers side by side on the same episode (the paper's
// Fig. 16), the desired camera set by sampling or by dragging it, and export
// of the trajectory (the JSONL of `eval --trajectories`) and of a PNG.
//
// Episodes run in core (runSideBySide) on worker threads; the page replays
// the recorded steps at 10 Hz times the chosen speed, live while the episode
// still runs (Run or Play before it has finished).

#include "data/project.h"
#include "eval/episode_comparison.h"
#include "page_parts.h"
#include "render/renderer.h"

#include <QFutureWatcher>
#include <QWidget>

#include <memory>

class QCheckBox;
class QComboBox;
class QLabel;
class QLineEdit;
class QListWidget;
class QPushButton;
class QSpinBox;
class QTimer;

namespace hyperservo {

class KeypointImageView;
class SceneView3D;
class TimeSeriesChart;

class ServoPage : public QWidget {
  Q_OBJECT
 public:
  // The observers and the UR5 carrying the camera come from `parts`.
  explicit ServoPage(PageParts parts, QWidget* parent = nullptr);
  explicit ServoPage(QWidget* parent = nullptr) : ServoPage(PageParts::standard(), parent) {}
  ~ServoPage() override;

  void setProject(const Project& project);
  void setController(const QString& name, const QString& modelFile);
  // Controllers run beside the main one on the same episode.
  void setComparedControllers(const QStringList& names);
  void setEpisode(int seed, int index);
  // "none" (keypoints only), "lab" or "unseen" rendered images.
  void setCameraImage(const QString& style);
  // "gt" or, on rendered images, "apriltag" or "neural" (the project's observer model).
  void setObserver(const QString& name);

  // Runs the episode for every chosen controller (asynchronous; finished() tells).
  void runEpisode();
  bool isRunning() const;
  void play();
  void pause();
  void stepOnce();
  void reset();
  void setSpeed(double factor);
  void seek(int frame);  // shows step `frame` (clamped), paused
  void stop();           // the global STOP: halts playback

  // Writes the main controller's trajectory as JSON lines; returns false and
  // reports through errorOccurred on failure.
  bool exportTrajectory(const QString& file);
  bool exportPng(const QString& file);

  int frame() const { return frame_; }
  int frameCount() const;
  const std::vector<ComparedRun>& runs() const { return runs_; }
  // Ticks of live playback that found no next step yet (the episode behind
  // the playback), since the last runEpisode().
  int stalledTicks() const { return stalledTicks_; }
  bool playing() const;
  SceneView3D* sceneView() const { return scene_; }
  // "free": the protocol's free camera; "ur5": the simulated UR5 carries the
  // camera (its joint limits, accelerations and protective stops), drawn in 3D.
  void setCameraCarrier(const QString& carrier);
  QString cameraCarrier() const;

 Q_SIGNALS:
  void finished();
  void statusChanged(const QString& text);
  void errorOccurred(const QString& message);

 private:
  QWidget* buildPanel();
  void connectChoices();
  void rerunWithNewChoices();
  EpisodeSpec currentSpec() const;
  std::vector<ControllerChoice> choices() const;
  void showFrame(int frame);
  void episodeDone();
  void refreshControllerBox();
  // The runs shown: the finished ones, or while the episode runs, its steps so far.
  const std::vector<ComparedRun>& shownRuns() const { return runs_.empty() ? liveRuns_ : runs_; }
  void pullLiveSteps();
  void playbackTick();

  Project project_;
  bool hasProject_ = false;
  std::optional<Pose> customDesired_;
  std::vector<ComparedRun> runs_;
  struct LiveSteps;
  std::shared_ptr<LiveSteps> live_;    // filled by the running episode's threads
  std::vector<ComparedRun> liveRuns_;  // what of it the page has taken
  bool liveShown_ = false;             // live playback has shown its first step
  int stalledTicks_ = 0;
  int frame_ = 0;
  std::uint64_t sceneSeed() const;
  double speed_ = 1.0;
  QFutureWatcher<std::vector<ComparedRun>>* watcher_ = nullptr;
  QTimer* timer_ = nullptr;

  SceneView3D* scene_ = nullptr;
  KeypointImageView* image_ = nullptr;
  TimeSeriesChart* errorChart_ = nullptr;
  TimeSeriesChart* teChart_ = nullptr;
  TimeSeriesChart* reChart_ = nullptr;
  QComboBox* controller_ = nullptr;
  QLineEdit* model_ = nullptr;
  QComboBox* observer_ = nullptr;
  QCheckBox* registerToDesired_ = nullptr;
  QComboBox* carrier_ = nullptr;
  QComboBox* sceneStyle_ = nullptr;
  PageParts parts_;
  std::unique_ptr<Renderer> renderer_;  // the camera image of the shown step
  QSpinBox* seed_ = nullptr;
  QSpinBox* index_ = nullptr;
  QListWidget* compare_ = nullptr;
  QComboBox* speedBox_ = nullptr;
  QLabel* result_ = nullptr;
  QLabel* frameLabel_ = nullptr;
};

}  // namespace hyperservo
