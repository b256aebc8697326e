#pragma once
// New project: a folder, and the object either built in, loaded from a JSON
// file, or typed as 3D points in a table (name, x, y, z in metres, colour).
// The object is validated by core before the dialog accepts.

#include "data/project.h"
#include "scene/object_model.h"

#include <QDialog>

class QComboBox;
class QLabel;
class QLineEdit;
class QTableWidget;
class QTabWidget;

namespace hyperservo {

class NewProjectDialog : public QDialog {
  Q_OBJECT
 public:
  explicit NewProjectDialog(QWidget* parent = nullptr);
  QString folder() const;
  // Valid after accept().
  const ObjectModel& object() const { return object_; }
  // Builds the object from the chosen source; throws InputError.
  ObjectModel buildObject() const;
  QTableWidget* pointTable() const { return points_; }
  void setFolder(const QString& folder);
  void chooseTableSource();

  void accept() override;
  // The project the dialog describes (after accept()), written to its folder.
  // It servoes in simulation before any training: with the shipped
  // any-object controller when the object has up to eight keypoints, else PBVS.
  // Throws InputError as Project::create does.
  Project createProject() const;

 private:
  QLineEdit* folder_ = nullptr;
  QTabWidget* source_ = nullptr;
  QComboBox* builtIn_ = nullptr;
  QLineEdit* file_ = nullptr;
  QLineEdit* objectName_ = nullptr;
  QTableWidget* points_ = nullptr;
  QLabel* error_ = nullptr;
  ObjectModel object_;
};

}  // namespace hyperservo
