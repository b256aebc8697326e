#include "new_project_dialog.h"

#include "nn/neural_controller.h"

#include "util/errors.h"

#include <QComboBox>
#include <QDialogButtonBox>
#include <QFileDialog>
#include <QFormLayout>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QLineEdit>
#include <QPushButton>
#include <QTabWidget>
#include <QTableWidget>
#include <QVBoxLayout>

namespace hyperservo {

NewProjectDialog::NewProjectDialog(QWidget* parent) : QDialog(parent) {
  setWindowTitle(tr("New project"));
  folder_ = new QLineEdit(this);
  folder_->setObjectName("newProjectFolder");
  auto* browseFolder = new QPushButton(tr("…"), this);
  builtIn_ = new QComboBox(this);
  for (const std::string& name : ObjectModel::builtInNames()) builtIn_->addItem(QString::fromStdString(name));
  file_ = new QLineEdit(this);
  auto* browseFile = new QPushButton(tr("…"), this);
  objectName_ = new QLineEdit("my_object", this);
  points_ = new QTableWidget(4, 5, this);
  points_->setHorizontalHeaderLabels({tr("name"), tr("x (m)"), tr("y (m)"), tr("z (m)"), tr("colour")});
  points_->horizontalHeader()->setSectionResizeMode(QHeaderView::Stretch);
  const char* colors[] = {"#e6194b", "#3cb44b", "#4363d8", "#f58231", "#911eb4", "#42d4f4", "#f032e6", "#bfef45"};
  for (int r = 0; r < 4; ++r) {
    points_->setItem(r, 0, new QTableWidgetItem(QString("p%1").arg(r)));
    for (int c = 1; c <= 3; ++c) points_->setItem(r, c, new QTableWidgetItem("0"));
    points_->setItem(r, 4, new QTableWidgetItem(colors[r]));
  }
  auto* addRow = new QPushButton(tr("Add point"), this);
  auto* removeRow = new QPushButton(tr("Remove point"), this);
  error_ = new QLabel(this);
  error_->setStyleSheet("color: #d33");
  error_->setWordWrap(true);

  source_ = new QTabWidget(this);
  auto* builtInPage = new QWidget;
  auto* builtInLayout = new QFormLayout(builtInPage);
  builtInLayout->addRow(tr("Object"), builtIn_);
  auto* filePage = new QWidget;
  auto* fileLayout = new QHBoxLayout(filePage);
  fileLayout->addWidget(file_);
  fileLayout->addWidget(browseFile);
  auto* tablePage = new QWidget;
  auto* tableLayout = new QVBoxLayout(tablePage);
  auto* nameRow = new QFormLayout;
  nameRow->addRow(tr("Object name"), objectName_);
  tableLayout->addLayout(nameRow);
  tableLayout->addWidget(points_);
  auto* rowButtons = new QHBoxLayout;
  rowButtons->addWidget(addRow);
  rowButtons->addWidget(removeRow);
  tableLayout->addLayout(rowButtons);
  source_->addTab(builtInPage, tr("Built-in object"));
  source_->addTab(filePage, tr("Object file"));
  source_->addTab(tablePage, tr("My 3D points"));

  auto* folderRow = new QHBoxLayout;
  folderRow->addWidget(folder_);
  folderRow->addWidget(browseFolder);
  auto* buttons = new QDialogButtonBox(QDialogButtonBox::Ok | QDialogButtonBox::Cancel, this);
  auto* layout = new QVBoxLayout(this);
  auto* form = new QFormLayout;
  form->addRow(tr("Project folder"), folderRow);
  layout->addLayout(form);
  layout->addWidget(source_);
  layout->addWidget(error_);
  layout->addWidget(buttons);

  connect(buttons, &QDialogButtonBox::accepted, this, &NewProjectDialog::accept);
  connect(buttons, &QDialogButtonBox::rejected, this, &NewProjectDialog::reject);
  connect(browseFolder, &QPushButton::clicked, this, [this] {
    const QString dir = QFileDialog::getExistingDirectory(this, tr("Project folder"));
    if (!dir.isEmpty()) folder_->setText(dir);
  });
  connect(browseFile, &QPushButton::clicked, this, [this] {
    const QString file = QFileDialog::getOpenFileName(this, tr("Object model"), QString(), tr("Object JSON (*.json)"));
    if (!file.isEmpty()) file_->setText(file);
  });
  connect(addRow, &QPushButton::clicked, this, [this, colors] {
    const int r = points_->rowCount();
    points_->insertRow(r);
    points_->setItem(r, 0, new QTableWidgetItem(QString("p%1").arg(r)));
    for (int c = 1; c <= 3; ++c) points_->setItem(r, c, new QTableWidgetItem("0"));
    points_->setItem(r, 4, new QTableWidgetItem(colors[r % 8]));
  });
  connect(removeRow, &QPushButton::clicked, this, [this] {
    if (points_->rowCount() > 0)
      points_->removeRow(points_->currentRow() >= 0 ? points_->currentRow() : points_->rowCount() - 1);
  });
}

QString NewProjectDialog::folder() const { return folder_->text(); }
void NewProjectDialog::setFolder(const QString& folder) { folder_->setText(folder); }
void NewProjectDialog::chooseTableSource() { source_->setCurrentIndex(2); }

ObjectModel NewProjectDialog::buildObject() const {
  switch (source_->currentIndex()) {
    case 0:
      return ObjectModel::loadByNameOrPath(builtIn_->currentText().toStdString());
    case 1:
      if (file_->text().isEmpty()) throw InputError("choose an object file");
      return ObjectModel::load(file_->text().toStdString());
    default: {
      nlohmann::json keypoints = nlohmann::json::array();
      for (int r = 0; r < points_->rowCount(); ++r) {
        auto text = [&](int c) { return points_->item(r, c) ? points_->item(r, c)->text().trimmed() : QString(); };
        nlohmann::json position = nlohmann::json::array();
        for (int c = 1; c <= 3; ++c) {
          bool ok = false;
          const double value = text(c).toDouble(&ok);
          if (!ok) {
            throw InputError(QString("point table row %1, %2: \"%3\" is not a number")
                                 .arg(r + 1)
                                 .arg(points_->horizontalHeaderItem(c)->text(), text(c))
                                 .toStdString());
          }
          position.push_back(value);
        }
        keypoints.push_back(
            {{"name", text(0).toStdString()}, {"position", position}, {"color", text(4).toStdString()}});
      }
      return ObjectModel::parse({{"name", objectName_->text().toStdString()}, {"keypoints", keypoints}}, "point table");
    }
  }
}

void NewProjectDialog::accept() {
  if (folder_->text().trimmed().isEmpty()) {
    error_->setText(tr("choose a project folder"));
    return;
  }
  try {
    object_ = buildObject();
  } catch (const std::exception& e) {
    error_->setText(QString::fromUtf8(e.what()));
    return;
  }
  QDialog::accept();
}

Project NewProjectDialog::createProject() const {
  Project project = Project::create(folder().toStdString(), object_, CameraModel::defaultCamera());
  const std::string anyObject = anyObjectModelFor(project.object);
  if (!anyObject.empty()) {
    project.controller = architectureName(Architecture::ObjectHpn);
    project.controllerModel = anyObject;
    project.save();
  }
  return project;
}

}  // namespace hyperservo
