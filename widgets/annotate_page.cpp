#include "annotate_page.h"

#include "data/deeplabcut_csv.h"

#include "annotation_canvas.h"
#include "observe/observer.h"
#include "render/image.h"
#include "util/errors.h"

#include <filesystem>

#include <QAbstractListModel>
#include <QAction>
#include <QCache>
#include <QDir>
#include <QFileDialog>
#include <QHBoxLayout>
#include <QImageReader>
#include <QLabel>
#include <QListView>
#include <QListWidget>
#include <QPainter>
#include <QPixmap>
#include <QPushButton>
#include <QSplitter>
#include <QUndoCommand>
#include <QUndoStack>
#include <QVBoxLayout>

namespace hyperservo {

// The project's images for the list: names, labelled marks, split and
// thumbnails decoded only for the rows on screen.
class ImageListModel : public QAbstractListModel {
 public:
  ImageListModel(const AnnotationSet& set, QObject* parent) : QAbstractListModel(parent), set_(set) {}
  void reset(const QString& imagesDir) {
    beginResetModel();
    imagesDir_ = imagesDir;
    thumbnails_.clear();
    endResetModel();
  }
  void imageChanged(int row) { Q_EMIT dataChanged(index(row), index(row)); }
  int rowCount(const QModelIndex& parent) const override { return parent.isValid() ? 0 : set_.size(); }
  QVariant data(const QModelIndex& index, int role) const override {
    if (!index.isValid() || index.row() >= set_.size()) return {};
    const AnnotatedImage& image = set_.image(index.row());
    const int labeled = image.labeledCount();
    switch (role) {
      case Qt::DisplayRole:
        return QString("%1 %2\n%3/%4 keypoints · %5")
            .arg(labeled > 0 ? QStringLiteral("✓") : QStringLiteral("○"))
            .arg(QString::fromStdString(image.file))
            .arg(labeled)
            .arg(set_.keypointCount())
            .arg(image.split == Split::Train ? QStringLiteral("train") : QStringLiteral("validation"));
      case Qt::ForegroundRole:
        return labeled > 0 ? QVariant() : QVariant(QColor(150, 150, 150));
      case Qt::ToolTipRole:
        return QString::fromStdString(image.file);
      case Qt::DecorationRole: {
        if (QPixmap* cached = thumbnails_.object(index.row())) return *cached;
        QImageReader reader(QDir(imagesDir_).filePath(QString::fromStdString(image.file)));
        const QSize size = reader.size();
        if (size.isValid()) reader.setScaledSize(size.scaled(72, 54, Qt::KeepAspectRatio));
        QPixmap pixmap = QPixmap::fromImage(reader.read());
        if (pixmap.isNull()) {
          pixmap = QPixmap(72, 54);
          pixmap.fill(QColor(90, 30, 30));
        }
        thumbnails_.insert(index.row(), new QPixmap(pixmap));
        return pixmap;
      }
    }
    return {};
  }

 private:
  const AnnotationSet& set_;
  QString imagesDir_;
  mutable QCache<int, QPixmap> thumbnails_{400};
};

namespace {

class SetLabelCommand : public QUndoCommand {
 public:
  SetLabelCommand(AnnotatePage* page, int image, int keypoint, KeypointLabel before, KeypointLabel after,
                  const QString& text)
      : QUndoCommand(text), page_(page), image_(image), keypoint_(keypoint), before_(before), after_(after) {}
  void redo() override { page_->applyLabel(image_, keypoint_, after_); }
  void undo() override { page_->applyLabel(image_, keypoint_, before_); }

 private:
  AnnotatePage* page_;
  int image_, keypoint_;
  KeypointLabel before_, after_;
};

const char* kHelp =
    "Labelling keys\n\n"
    "click            place the current keypoint, then go to the next\n"
    "drag a point     move it\n"
    "right click / V  cycle its state: visible, occluded, unlabelled\n"
    "Delete           remove the current keypoint\n"
    "Tab / Shift+Tab  next / previous keypoint\n"
    "→ or D / ← or A  next / previous image\n"
    "U                next unlabelled image\n"
    "wheel, + / -     zoom;  middle drag or Space+drag: pan\n"
    "F                fit to window\n"
    "P                predict the unlabelled keypoints with the project's observer\n"
    "Ctrl+Z / Ctrl+Shift+Z   undo / redo\n"
    "H or F1          show / hide this help";

}  // namespace

AnnotatePage::AnnotatePage(QWidget* parent) : QWidget(parent) {
  undo_ = new QUndoStack(this);
  canvas_ = new AnnotationCanvas(this);
  model_ = std::make_unique<ImageListModel>(annotations_, this);
  imageList_ = new QListView(this);
  imageList_->setModel(model_.get());
  imageList_->setUniformItemSizes(true);  // no per-row size scan with 10,000 images
  imageList_->setIconSize(QSize(72, 54));
  imageList_->setSelectionMode(QAbstractItemView::SingleSelection);
  imageList_->setMinimumWidth(230);
  keypointList_ = new QListWidget(this);
  progress_ = new QLabel(this);
  imageInfo_ = new QLabel(this);
  imageInfo_->setWordWrap(true);

  auto* importButton = new QPushButton(tr("Import…"), this);
  importButton->setToolTip(
      tr("Labels from COCO keypoints (CVAT, SLEAP, Label Studio) or DeepLabCut's CollectedData CSV"));
  auto* exportButton = new QPushButton(tr("Export COCO…"), this);
  auto* helpButton = new QPushButton(tr("Keys (H)"), this);
  auto* fitButton = new QPushButton(tr("Fit (F)"), this);
  predictButton_ = new QPushButton(tr("Predict (P)"), this);
  predictButton_->setToolTip(
      tr("The project's trained observer places the keypoints still unlabelled; correct them by dragging"));
  predictButton_->setEnabled(false);

  auto* side = new QWidget(this);
  auto* sideLayout = new QVBoxLayout(side);
  sideLayout->addWidget(new QLabel(tr("Keypoints"), side));
  sideLayout->addWidget(keypointList_, 1);
  sideLayout->addWidget(imageInfo_);
  sideLayout->addWidget(progress_);
  sideLayout->addWidget(fitButton);
  sideLayout->addWidget(predictButton_);
  sideLayout->addWidget(helpButton);
  sideLayout->addWidget(importButton);
  sideLayout->addWidget(exportButton);

  auto* splitter = new QSplitter(this);
  splitter->addWidget(imageList_);
  splitter->addWidget(canvas_);
  splitter->addWidget(side);
  splitter->setStretchFactor(1, 1);
  auto* layout = new QHBoxLayout(this);
  layout->setContentsMargins(0, 0, 0, 0);
  layout->addWidget(splitter);

  connect(imageList_->selectionModel(), &QItemSelectionModel::currentChanged, this, [this](const QModelIndex& index) {
    if (index.isValid() && index.row() != image_) showImage(index.row());
  });
  connect(keypointList_, &QListWidget::currentRowChanged, this, [this](int row) {
    if (row >= 0) canvas_->setCurrentKeypoint(row);
  });
  connect(canvas_, &AnnotationCanvas::placeRequested, this, &AnnotatePage::place);
  connect(canvas_, &AnnotationCanvas::moveRequested, this, [this](int k, QPointF pixel) {
    KeypointLabel label = annotations_.image(image_).keypoints[k];
    label.u = pixel.x(), label.v = pixel.y();
    if (!label.labeled()) label.visibility = Visibility::Visible;
    edit(image_, k, label, tr("move %1").arg(QString::fromStdString(project_.object.keypoints[k].name)));
  });
  connect(canvas_, &AnnotationCanvas::cycleRequested, this, &AnnotatePage::cycle);
  connect(canvas_, &AnnotationCanvas::keypointPicked, this, &AnnotatePage::selectKeypoint);
  connect(helpButton, &QPushButton::clicked, this, &AnnotatePage::toggleHelp);
  connect(predictButton_, &QPushButton::clicked, this, [this] { predictCurrent(); });
  connect(fitButton, &QPushButton::clicked, canvas_, &AnnotationCanvas::fitToWindow);
  connect(importButton, &QPushButton::clicked, this, [this] {
    const QString file =
        QFileDialog::getOpenFileName(this, tr("Import keypoint labels"), QString(),
                                     tr("Keypoint labels (*.json *.csv);;COCO JSON (*.json);;DeepLabCut CSV (*.csv)"));
    if (!file.isEmpty()) importLabels(file);
  });
  connect(exportButton, &QPushButton::clicked, this, [this] {
    const QString file = QFileDialog::getSaveFileName(this, tr("Export COCO keypoints"), "annotations_export.json",
                                                      tr("COCO JSON (*.json)"));
    if (!file.isEmpty()) exportCoco(file);
  });

  // Keys act while the page (or any child) has focus.
  auto addKey = [this](const QList<QKeySequence>& keys, auto&& slot) {
    auto* action = new QAction(this);
    action->setShortcuts(keys);
    action->setShortcutContext(Qt::WidgetWithChildrenShortcut);
    connect(action, &QAction::triggered, this, slot);
    addAction(action);
  };
  addKey({Qt::Key_Right, Qt::Key_D}, [this] { nextImage(+1); });
  addKey({Qt::Key_Left, Qt::Key_A}, [this] { nextImage(-1); });
  addKey({Qt::Key_U}, [this] { nextUnlabeledImage(); });
  addKey({Qt::Key_Tab},
         [this] { selectKeypoint((currentKeypoint() + 1) % std::max(1, annotations_.keypointCount())); });
  addKey({Qt::Key_Backtab, QKeySequence(Qt::SHIFT | Qt::Key_Backtab), QKeySequence(Qt::SHIFT | Qt::Key_Tab)}, [this] {
    const int n = std::max(1, annotations_.keypointCount());
    selectKeypoint((currentKeypoint() + n - 1) % n);
  });
  addKey({Qt::Key_V}, [this] { cycle(currentKeypoint()); });
  addKey({Qt::Key_Delete, Qt::Key_Backspace}, [this] { removeCurrent(); });
  addKey({Qt::Key_F}, [this] { canvas_->fitToWindow(); });
  addKey({Qt::Key_H, Qt::Key_F1}, [this] { toggleHelp(); });
  addKey({Qt::Key_P}, [this] { predictCurrent(); });
  addKey({Qt::Key_Plus, Qt::Key_Equal},
         [this] { canvas_->zoomBy(1.25, QPointF(canvas_->width() / 2.0, canvas_->height() / 2.0)); });
  addKey({Qt::Key_Minus}, [this] { canvas_->zoomBy(0.8, QPointF(canvas_->width() / 2.0, canvas_->height() / 2.0)); });
  QAction* undoAction = undo_->createUndoAction(this, tr("Undo"));
  undoAction->setShortcuts(QKeySequence::Undo);
  QAction* redoAction = undo_->createRedoAction(this, tr("Redo"));
  redoAction->setShortcuts({QKeySequence::Redo, QKeySequence(Qt::CTRL | Qt::SHIFT | Qt::Key_Z)});
  for (QAction* a : {undoAction, redoAction}) {
    a->setShortcutContext(Qt::WidgetWithChildrenShortcut);
    addAction(a);
  }
}

AnnotatePage::~AnnotatePage() = default;

void AnnotatePage::showEvent(QShowEvent* event) {
  QWidget::showEvent(event);
  canvas_->setFocus(Qt::OtherFocusReason);
}

void AnnotatePage::setProject(const Project& project) {
  AnnotationSet set(project.object);
  if (QFile::exists(QString::fromStdString(project.annotationsFile()))) {
    set = AnnotationSet::loadCoco(project.annotationsFile(), project.object);
  }
  // New files in images/ join the set; their size is checked when they open.
  const int before = set.size();
  for (const std::string& file : project.listImages()) set.addImage(file, project.camera.width, project.camera.height);
  project_ = project;
  predictButton_->setEnabled(!project.observerModel.empty());
  hasProject_ = true;
  annotations_ = std::move(set);
  undo_->clear();
  model_->reset(QString::fromStdString(project.imagesDir()));
  if (annotations_.size() != before || !QFile::exists(QString::fromStdString(project.annotationsFile()))) save();

  keypointList_->clear();
  for (const Keypoint& k : project.object.keypoints) {
    QPixmap swatch(14, 14);
    swatch.fill(QColor(QString::fromStdString(k.color)));
    keypointList_->addItem(new QListWidgetItem(QIcon(swatch), QString::fromStdString(k.name)));
  }
  image_ = -1;
  if (annotations_.size() > 0)
    showImage(0);
  else
    canvas_->setImage(QImage());
  refreshKeypointList();
  Q_EMIT progressChanged(progressText());
}

int AnnotatePage::currentKeypoint() const { return canvas_->currentKeypoint(); }

QString AnnotatePage::progressText() const {
  return tr("%1 of %2 images labelled").arg(annotations_.labeledImages()).arg(annotations_.size());
}

void AnnotatePage::showImage(int index) {
  if (index < 0 || index >= annotations_.size()) return;
  image_ = index;
  const AnnotatedImage& image = annotations_.image(index);
  const QString path = QDir(QString::fromStdString(project_.imagesDir())).filePath(QString::fromStdString(image.file));
  QImageReader reader(path);
  loaded_ = reader.read();
  if (loaded_.isNull()) {
    Q_EMIT errorOccurred(tr("%1: cannot read image: %2").arg(path, reader.errorString()));
  } else if (loaded_.width() != image.width || loaded_.height() != image.height) {
    annotations_.setImageSize(index, loaded_.width(), loaded_.height());
  }
  canvas_->setImage(loaded_);
  // Sequential labelling starts at the first keypoint without a label.
  int first = 0;
  while (first < annotations_.keypointCount() && image.keypoints[first].labeled()) ++first;
  selectKeypoint(first < annotations_.keypointCount() ? first : 0);
  const QModelIndex row = model_->index(index);
  if (imageList_->currentIndex() != row) imageList_->setCurrentIndex(row);
  imageList_->scrollTo(row);
  imageInfo_->setText(tr("%1 (%2 × %3), %4 split")
                          .arg(QString::fromStdString(image.file))
                          .arg(loaded_.width())
                          .arg(loaded_.height())
                          .arg(image.split == Split::Train ? tr("training") : tr("validation")));
  refreshCanvas();
}

void AnnotatePage::nextImage(int step) {
  if (annotations_.size() == 0) return;
  showImage(std::clamp(image_ + step, 0, annotations_.size() - 1));
}

void AnnotatePage::nextUnlabeledImage() {
  const int next = annotations_.nextUnlabeled(image_);
  if (next >= 0) showImage(next);
}

void AnnotatePage::selectKeypoint(int index) {
  if (index < 0 || index >= annotations_.keypointCount()) return;
  canvas_->setCurrentKeypoint(index);
  if (keypointList_->currentRow() != index) keypointList_->setCurrentRow(index);
}

void AnnotatePage::toggleHelp() {
  helpShown_ = !helpShown_;
  canvas_->setOverlayText(helpShown_ ? QString::fromUtf8(kHelp) : QString());
}

void AnnotatePage::setObserverModel(const std::string& model) {
  project_.observerModel = model;
  predictButton_->setEnabled(!model.empty());
}

int AnnotatePage::predictCurrent() {
  if (image_ < 0) return 0;
  const std::string model = project_.observerModelPath();
  if (model.empty()) {
    Q_EMIT errorOccurred(tr("predict: the project has no observer yet (train one on the Train page, stage 2)"));
    return 0;
  }
  try {
    if (!predictor_ || predictorModel_ != model) {
      predictor_ = makeObserver("neural", project_.object, project_.camera, model);
      predictorModel_ = model;
    }
    const std::string file = (std::filesystem::path(project_.imagesDir()) / annotations_.image(image_).file).string();
    const RgbImage image = loadCameraImage(file, project_.camera);
    const Observation seen = predictor_->observe({&image, std::nullopt});
    const AnnotatedImage& labels = annotations_.image(image_);
    int placed = 0;
    undo_->beginMacro(tr("predict %1").arg(QString::fromStdString(labels.file)));
    for (int k = 0; k < annotations_.keypointCount(); ++k) {
      if (labels.keypoints[k].labeled() || seen.states[k] == Visibility::Unlabeled) continue;
      // The observer's own state: a model that learnt hidden keypoints places them as occluded.
      edit(image_, k, {seen.pixels(2 * k), seen.pixels(2 * k + 1), seen.states[k]},
           tr("predict %1").arg(QString::fromStdString(project_.object.keypoints[k].name)));
      ++placed;
    }
    undo_->endMacro();
    if (placed == 0)
      Q_EMIT errorOccurred(
          tr("predict: nothing new (%1)")
              .arg(QString::fromStdString(seen.message.empty() ? "every keypoint is labelled" : seen.message)));
    return placed;
  } catch (const std::exception& e) {
    Q_EMIT errorOccurred(tr("predict: %1").arg(QString::fromUtf8(e.what())));
    return 0;
  }
}

void AnnotatePage::edit(int image, int keypoint, const KeypointLabel& label, const QString& text) {
  if (image < 0 || image >= annotations_.size()) return;
  const KeypointLabel before = annotations_.image(image).keypoints.at(keypoint);
  if (before == label) return;
  undo_->push(new SetLabelCommand(this, image, keypoint, before, label, text));
}

void AnnotatePage::applyLabel(int image, int keypoint, const KeypointLabel& label) {
  annotations_.setLabel(image, keypoint, label);
  save();
  model_->imageChanged(image);
  if (image != image_) showImage(image);  // undo shows where it acted
  refreshCanvas();
  refreshKeypointList();
  Q_EMIT progressChanged(progressText());
}

void AnnotatePage::place(int keypoint, QPointF pixel) {
  if (image_ < 0 || keypoint < 0 || keypoint >= annotations_.keypointCount()) return;
  edit(image_, keypoint, {pixel.x(), pixel.y(), Visibility::Visible},
       tr("place %1").arg(QString::fromStdString(project_.object.keypoints[keypoint].name)));
  // Sequential mode: on to the next keypoint still without a label.
  const AnnotatedImage& image = annotations_.image(image_);
  for (int step = 1; step < annotations_.keypointCount(); ++step) {
    const int k = (keypoint + step) % annotations_.keypointCount();
    if (!image.keypoints[k].labeled()) {
      selectKeypoint(k);
      return;
    }
  }
}

void AnnotatePage::cycle(int keypoint) {
  if (image_ < 0 || keypoint < 0 || keypoint >= annotations_.keypointCount()) return;
  KeypointLabel label = annotations_.image(image_).keypoints[keypoint];
  if (!label.labeled()) return;  // an unlabelled point has no position to keep
  label.visibility = nextVisibility(label.visibility);
  edit(image_, keypoint, label,
       tr("%1: %2").arg(QString::fromStdString(project_.object.keypoints[keypoint].name),
                        visibilityName(label.visibility)));
}

void AnnotatePage::removeCurrent() {
  if (image_ < 0) return;
  const int k = currentKeypoint();
  edit(image_, k, KeypointLabel{}, tr("remove %1").arg(QString::fromStdString(project_.object.keypoints[k].name)));
}

void AnnotatePage::importLabels(const QString& file) {
  try {
    // DeepLabCut's CSV by its name; anything else is read as COCO, which says so if it is not.
    const AnnotationSet imported = file.endsWith(".csv", Qt::CaseInsensitive)
                                       ? loadDeepLabCutCsv(file.toStdString(), project_.object, project_.imagesDir())
                                       : AnnotationSet::loadCoco(file.toStdString(), project_.object);
    const int changed = annotations_.merge(imported);
    undo_->clear();
    save();
    model_->reset(QString::fromStdString(project_.imagesDir()));
    showImage(std::max(0, image_));
    Q_EMIT progressChanged(tr("imported %1 images from %2 · %3").arg(changed).arg(file, progressText()));
  } catch (const std::exception& e) {
    Q_EMIT errorOccurred(QString::fromUtf8(e.what()));
  }
}

void AnnotatePage::exportCoco(const QString& file) const {
  try {
    annotations_.saveCoco(file.toStdString());
  } catch (const std::exception& e) {
    Q_EMIT const_cast<AnnotatePage*>(this)->errorOccurred(QString::fromUtf8(e.what()));
  }
}

void AnnotatePage::save() {
  if (!hasProject_) return;
  try {
    annotations_.saveCoco(project_.annotationsFile());
  } catch (const std::exception& e) {
    Q_EMIT errorOccurred(tr("autosave failed: %1").arg(QString::fromUtf8(e.what())));
  }
}

void AnnotatePage::refreshCanvas() {
  QVector<CanvasKeypoint> points;
  if (image_ >= 0) {
    const AnnotatedImage& image = annotations_.image(image_);
    for (int k = 0; k < annotations_.keypointCount(); ++k) {
      const Keypoint& model = project_.object.keypoints[k];
      const KeypointLabel& label = image.keypoints[k];
      points.append({QString::fromStdString(model.name), QColor(QString::fromStdString(model.color)),
                     QPointF(label.u, label.v), static_cast<int>(label.visibility), false});
    }
  }
  canvas_->setKeypoints(points);
}

void AnnotatePage::refreshKeypointList() {
  if (image_ < 0) return;
  const AnnotatedImage& image = annotations_.image(image_);
  for (int k = 0; k < keypointList_->count() && k < annotations_.keypointCount(); ++k) {
    const KeypointLabel& label = image.keypoints[k];
    keypointList_->item(k)->setText(QString("%1 — %2").arg(QString::fromStdString(project_.object.keypoints[k].name),
                                                           visibilityName(label.visibility)));
  }
}

}  // namespace hyperservo
