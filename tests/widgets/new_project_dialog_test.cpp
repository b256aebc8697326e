// new_project_dialog.cpp: an object typed in as 3D points becomes the
// project's object; a cell that is not a number or points on one line keep the
// dialog open and say what is wrong.
#include "new_project_dialog.h"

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
