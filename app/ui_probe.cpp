#include "ui_probe.h"

#include "annotate_page.h"
#include "annotation_canvas.h"
#include "main_window.h"
#include "robot/robot.h"
#include "robot_page.h"
#include "scene_view_3d.h"
#include "servo_page.h"
#include "train_page.h"

#include <QAbstractButton>
#include <QCoreApplication>
#include <QEvent>
#include <QJsonArray>
#include <QJsonDocument>
#include <QJsonObject>
#include <QSaveFile>
#include <QTabBar>
#include <QTabWidget>
#include <QTimer>

namespace hyperservo {

namespace {

QJsonArray globalRect(const QWidget* w, QRect local) {
  const QPoint topLeft = w->mapToGlobal(local.topLeft());
  return {topLeft.x(), topLeft.y(), local.width(), local.height()};
}

QJsonObject sceneViewState(const SceneView3D* view) {
  QJsonObject o;
  o["opengl"] = view->usesOpenGl();
  o["frames"] = static_cast<double>(view->framesDrawn());
  o["fps"] = view->frameRate();
  o["arm"] = view->showsArm();
  o["visible"] = view->isVisible();
  return o;
}

}  // namespace

UiProbe::UiProbe(MainWindow& window, QString file, std::chrono::steady_clock::time_point launched)
    : QObject(&window), window_(window), file_(std::move(file)), launched_(launched) {
  window_.installEventFilter(this);
  timer_ = new QTimer(this);
  timer_->setInterval(200);
  connect(timer_, &QTimer::timeout, this, &UiProbe::write);
  timer_->start();
}

bool UiProbe::eventFilter(QObject* watched, QEvent* event) {
  if (watched == &window_ && event->type() == QEvent::Paint && firstPaintMs_ < 0) {
    firstPaintMs_ = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - launched_).count();
    QTimer::singleShot(0, this, &UiProbe::write);  // at once: a test times the launch by this file
  }
  return QObject::eventFilter(watched, event);
}

void UiProbe::write() {
  QJsonObject widgets, buttons, tabs;
  const QStringList names = window_.pageNames();
  for (QWidget* w : window_.findChildren<QWidget*>()) {
    if (!w->isVisible()) continue;
    const QRect rect(QPoint(0, 0), w->size());
    if (!w->objectName().isEmpty() && !w->objectName().startsWith("qt_"))
      widgets[w->objectName()] = globalRect(w, rect);
    if (auto* b = qobject_cast<QAbstractButton*>(w); b && !b->text().isEmpty()) {
      // "page/text": which page holds the button, "window" outside the pages.
      QString page = "window";
      for (int i = 0; i < window_.pages()->count(); ++i) {
        if (window_.pages()->widget(i)->isAncestorOf(b)) page = names.value(i);
      }
      const QString key = page + "/" + b->text().remove('&');
      if (!buttons.contains(key)) buttons[key] = globalRect(b, rect);
    }
  }
  widgets["mainWindow"] = globalRect(&window_, QRect(QPoint(0, 0), window_.size()));
  QTabBar* bar = window_.pages()->tabBar();
  for (int i = 0; i < bar->count(); ++i) {
    if (bar->isVisible()) tabs[names.value(i)] = globalRect(bar, bar->tabRect(i));
  }
  const AnnotatePage* annotate = window_.annotatePage();
  const AnnotationCanvas* canvas = annotate->canvas();
  // The image's top-left pixel and one pixel step on the screen: clicks at image coordinates.
  const QPointF origin = canvas->imageToWidget(QPointF(0, 0)), step = canvas->imageToWidget(QPointF(1, 1)) - origin;
  const QPoint originGlobal = canvas->mapToGlobal(QPoint(0, 0));
  QJsonObject state;
  state["pid"] = static_cast<double>(QCoreApplication::applicationPid());
  state["first_paint_ms"] = firstPaintMs_;
  state["page"] = window_.showsStartView() ? QString("start") : names.value(window_.pages()->currentIndex());
  state["project"] = window_.hasProject() ? QString::fromStdString(window_.project().folder) : QString();
  QJsonObject annotateState;
  annotateState["image"] = annotate->currentImage();
  annotateState["image_origin"] = QJsonArray{originGlobal.x() + origin.x(), originGlobal.y() + origin.y()};
  annotateState["pixel_step"] = step.x();
  state["annotate"] = annotateState;
  QJsonObject servo;
  servo["frame"] = window_.servoPage()->frame();
  servo["frames"] = window_.servoPage()->frameCount();
  servo["running"] = window_.servoPage()->isRunning();
  servo["carrier"] = window_.servoPage()->cameraCarrier();
  servo["scene"] = sceneViewState(window_.servoPage()->sceneView());
  state["servo"] = servo;
  QJsonObject train;
  train["training"] = window_.trainPage()->isTraining();
  state["train"] = train;
  QJsonObject robot;
  robot["connected"] = window_.robotPage()->isConnected();
  robot["scene"] = sceneViewState(window_.robotPage()->sceneView());
  robot["message"] = window_.robotPage()->lastMessage();
  if (const std::optional<RobotState> s = window_.robotPage()->robotState()) {
    const Eigen::Vector3d p = s->bMe.translation();
    robot["tcp"] = QJsonArray{p.x(), p.y(), p.z()};
  }
  state["robot"] = robot;
  state["widgets"] = widgets;
  state["buttons"] = buttons;
  state["tabs"] = tabs;
  QSaveFile out(file_);
  if (out.open(QIODevice::WriteOnly)) {
    out.write(QJsonDocument(state).toJson(QJsonDocument::Compact));
    out.commit();
  }
}

}  // namespace hyperservo
