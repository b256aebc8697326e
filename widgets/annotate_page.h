#pragma once
// The Annotate page: the click-to-annotate labeler of a project's images.
// Every edit is an undoable command and is saved at once (temporary file,
// then rename), so a kill loses at most the edit in flight.
//
//   AnnotatePage page;
//   page.setProject(project);   // loads annotations.json, lists images/

#include "data/annotations.h"
#include "data/project.h"

#include <QWidget>

#include <memory>

class QLabel;
class QPushButton;
class QListView;
class QListWidget;
class QUndoStack;

namespace hyperservo {

class AnnotationCanvas;
class Observer;
class ImageListModel;

class AnnotatePage : public QWidget {
  Q_OBJECT
 public:
  explicit AnnotatePage(QWidget* parent = nullptr);
  ~AnnotatePage() override;

  // Throws InputError when annotations.json is not valid for the project.
  void setProject(const Project& project);
  const AnnotationSet& annotations() const { return annotations_; }
  QUndoStack* undoStack() const { return undo_; }
  AnnotationCanvas* canvas() const { return canvas_; }
  int currentImage() const { return image_; }
  int currentKeypoint() const;
  QString progressText() const;

  void showImage(int index);
  void nextImage(int step);
  void nextUnlabeledImage();
  void selectKeypoint(int index);
  void toggleHelp();
  // Import merges a COCO file into the project (one undo step per changed label
  // is not kept: import clears the undo history); export writes a copy.
  // COCO keypoints JSON, or DeepLabCut's CollectedData CSV (by its .csv name).
  void importLabels(const QString& file);
  void exportCoco(const QString& file) const;

  // Predict-then-correct: the project's observer (stage 2) on the current
  // image places its predictions for the keypoints still unlabelled, as one
  // undo step; they are then edited like clicks. Returns how many it placed
  // (0 with a message when there is no observer or it finds nothing).
  int predictCurrent();
  // The project's observer changed (a stage-2 run chosen on the Train page).
  void setObserverModel(const std::string& model);

  // Applies a label as an undoable command; the command's redo saves.
  void edit(int image, int keypoint, const KeypointLabel& label, const QString& text);
  // Used by the undo commands: sets the label, saves and refreshes.
  void applyLabel(int image, int keypoint, const KeypointLabel& label);

 Q_SIGNALS:
  void progressChanged(const QString& text);
  void errorOccurred(const QString& message);

 protected:
  // The labelling keys act at once: the canvas takes the keyboard when the page shows.
  void showEvent(QShowEvent* event) override;

 private:
  void refreshCanvas();
  void refreshKeypointList();
  void save();
  void place(int keypoint, QPointF pixel);
  void cycle(int keypoint);
  void removeCurrent();

  Project project_;
  bool hasProject_ = false;
  AnnotationSet annotations_;
  int image_ = -1;
  QImage loaded_;

  AnnotationCanvas* canvas_ = nullptr;
  QListView* imageList_ = nullptr;
  std::unique_ptr<ImageListModel> model_;
  QListWidget* keypointList_ = nullptr;
  QLabel* progress_ = nullptr;
  QLabel* imageInfo_ = nullptr;
  QUndoStack* undo_ = nullptr;
  bool helpShown_ = false;
  std::unique_ptr<Observer> predictor_;
  std::string predictorModel_;
  QPushButton* predictButton_ = nullptr;
};

}  // namespace hyperservo
