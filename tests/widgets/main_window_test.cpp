// main_window.cpp: the start view a newcomer sees without a project, the
// sample project it opens, the recent projects it lists, and every page
// getting the opened project (the Robot page included).
#include "main_window.h"

#include "robot_page.h"
#include "servo_page.h"

#include "strict_qt_test.h"

#include <QComboBox>
#include <QDir>
#include <QListWidget>
#include <QPushButton>
#include <QTemporaryDir>
#include <QtTest>

using namespace hyperservo;

class MainWindowTest : public QObject {
  Q_OBJECT
 private Q_SLOTS:
  void init() { test_support::failOnWarnings(); }
  void initTestCase() {
    // A home of its own: the sample project and the settings (recent projects) go there.
    QVERIFY(home_.isValid());
    qputenv("HOME", home_.path().toUtf8());
    qputenv("XDG_CONFIG_HOME", QDir(home_.path()).filePath(".config").toUtf8());
  }

  void withoutAProjectTheStartViewOffersTheSample() {
    MainWindow window;
    window.show();
    QVERIFY(QTest::qWaitForWindowExposed(&window));
    QVERIFY(window.showsStartView());
    QVERIFY(window.startView()->isVisible());
    auto* sample = window.startView()->findChild<QPushButton*>("startSample");
    QVERIFY(sample);
    QTest::mouseClick(sample, Qt::LeftButton);
    QTRY_VERIFY_WITH_TIMEOUT(window.hasProject(), 20000);
    QVERIFY(!window.showsStartView());
    QCOMPARE(QString::fromStdString(window.project().folder),
             QDir(home_.path()).filePath("HyperServo/sample_apriltag"));
    // The Robot page servoes the project's object with the project's controller.
    QCOMPARE(window.robotPage()->findChild<QComboBox*>("servoController")->currentData().toString(),
             QString("project"));
  }

  void theStartViewListsRecentProjectsAndOpensOne() {
    MainWindow window;
    window.show();
    QVERIFY(window.showsStartView());
    auto* recent = window.startView()->findChild<QListWidget*>("startRecent");
    QVERIFY(recent);
    QCOMPARE(recent->count(), 1);  // the sample, opened by the test before
    QCOMPARE(recent->item(0)->text(), QDir(home_.path()).filePath("HyperServo/sample_apriltag"));
    Q_EMIT recent->itemActivated(recent->item(0));
    QVERIFY(window.hasProject());
    QVERIFY(!window.showsStartView());
  }

  void aBadProjectKeepsTheStartView() {
    MainWindow window;
    QVERIFY(!window.openProject(QDir(home_.path()).filePath("no_such_project"), true));
    QVERIFY(window.showsStartView());
  }

 private:
  QTemporaryDir home_;
};

QTEST_MAIN(MainWindowTest)
#include "main_window_test.moc"
