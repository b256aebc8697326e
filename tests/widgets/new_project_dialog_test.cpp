// new_project_dialog.cpp: an object typed in as 3D points becomes the
// project's object; a cell that is not a number or points on one line keep the
// dialog open and say what is wrong; the new project servoes with the
// any-object controller at once.
#include "new_project_dialog.h"

#include "nn/neural_controller.h"

#include <QDir>
#include <QLabel>
#include <QLineEdit>
#include <QTableWidget>
#include <QtTest>

#include "strict_qt_test.h"

using namespace hyperservo;

class NewProjectDialogTest : public QObject {
  Q_OBJECT
 private Q_SLOTS:
  void init() { test_support::failOnWarnings(); }
  void typedPointsBecomeTheObject();
  void aBadCellOrPointsOnALineKeepTheDialogOpenAndSaySo();
  void aNewProjectServoesWithTheAnyObjectControllerAtOnce();
};

namespace {

void typePoints(NewProjectDialog& dialog, const QVector<QStringList>& rows) {
  dialog.chooseTableSource();
  QTableWidget* table = dialog.pointTable();
  table->setRowCount(static_cast<int>(rows.size()));
  for (int row = 0; row < rows.size(); ++row)
    for (int column = 0; column < rows[row].size(); ++column)
      table->setItem(row, column, new QTableWidgetItem(rows[row][column]));
}

QString shownError(const NewProjectDialog& dialog) {
  QString text;
  for (const QLabel* label : dialog.findChildren<QLabel*>())
    if (label->text().contains("point table")) text = label->text();
  return text;
}

}  // namespace

void NewProjectDialogTest::typedPointsBecomeTheObject() {
  NewProjectDialog dialog;
  dialog.setFolder("/tmp/hyperservo_new_project_dialog");
  typePoints(dialog, {{"a", "0", "0", "0", "#ff0000"},
                      {"b", "0.04", "0", "0", "#00ff00"},
                      {"c", "0.04", "0.03", "0.01", "#0000ff"},
                      {"d", "0", "0.03", "0", "#ffff00"}});
  dialog.accept();
  QCOMPARE(dialog.result(), int(QDialog::Accepted));
  QCOMPARE(dialog.object().size(), std::size_t(4));
  QCOMPARE(dialog.object().keypoints[2].name, std::string("c"));
  QVERIFY(dialog.object().keypoints[2].position.isApprox(Eigen::Vector3d(0.04, 0.03, 0.01)));
}

void NewProjectDialogTest::aNewProjectServoesWithTheAnyObjectControllerAtOnce() {
  for (const int count : {5, 9}) {
    const QString folder = QDir::temp().filePath(QString("hyperservo_new_project_any_%1").arg(count));
    QDir(folder).removeRecursively();
    NewProjectDialog dialog;
    dialog.setFolder(folder);
    QVector<QStringList> rows;
    for (int k = 0; k < count; ++k)
      rows.push_back(
          {QString("k%1").arg(k), QString::number(0.011 * k), QString::number(0.0007 * k * k), "0", "#ff0000"});
    typePoints(dialog, rows);
    dialog.accept();
    QVERIFY2(dialog.result() == QDialog::Accepted, qPrintable(shownError(dialog)));
    dialog.createProject();
    const Project opened = Project::open(folder.toStdString());
    if (count <= 8) {
      // Up to eight keypoints: the shipped any-object controller, before any training.
      QCOMPARE(opened.controller, std::string("ohpn"));
      QCOMPARE(opened.controllerModel, anyObjectModelFor(opened.object));
      QVERIFY(makeAnyController("ohpn", {opened.camera, opened.object}, opened.controllerModelPath()) != nullptr);
    } else {
      QCOMPARE(opened.controller, std::string("pbvs"));
      QVERIFY(opened.controllerModel.empty());
    }
    QDir(folder).removeRecursively();
  }
}

void NewProjectDialogTest::aBadCellOrPointsOnALineKeepTheDialogOpenAndSaySo() {
  NewProjectDialog dialog;
  dialog.setFolder("/tmp/hyperservo_new_project_dialog");
  typePoints(
      dialog,
      {{"a", "0", "0", "0", "#ff0000"}, {"b", "four cm", "0", "0", "#00ff00"}, {"c", "0.08", "0", "0", "#0000ff"}});
  dialog.accept();
  QVERIFY(dialog.result() != QDialog::Accepted);
  QVERIFY2(shownError(dialog).contains("row 2, x (m): \"four cm\" is not a number"), qPrintable(shownError(dialog)));
  dialog.pointTable()->item(1, 1)->setText("0.04");
  dialog.accept();
  QVERIFY(dialog.result() != QDialog::Accepted);
  QVERIFY2(shownError(dialog).contains("one line"), qPrintable(shownError(dialog)));
}

QTEST_MAIN(NewProjectDialogTest)
#include "new_project_dialog_test.moc"
