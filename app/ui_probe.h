#pragma once
// What the workbench shows, written as JSON for a test that drives the real
// window from outside (tests/app/gui_window_test.cpp clicks through the X
// server, as a user does): where the named widgets, buttons and tabs are on
// the screen, which page is up, and what each page is doing. Switched on by
// HYPERSERVO_UI_MAP=FILE; the file is rewritten (temporary file, then
// rename) five times a second.
//
//   UiProbe probe(window, "/tmp/ui.json");

#include <QObject>
#include <QString>

#include <chrono>

class QTimer;

namespace hyperservo {

class MainWindow;

class UiProbe : public QObject {
  Q_OBJECT
 public:
  UiProbe(MainWindow& window, QString file, std::chrono::steady_clock::time_point launched);

 protected:
  bool eventFilter(QObject* watched, QEvent* event) override;

 private:
  void write();

  MainWindow& window_;
  QString file_;
  std::chrono::steady_clock::time_point launched_;
  double firstPaintMs_ = -1.0;
  QTimer* timer_ = nullptr;
};

}  // namespace hyperservo
