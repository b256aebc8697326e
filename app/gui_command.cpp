// `hyperservo` with no arguments, and `hyperservo gui`: the Qt workbench.
// `gui --headless --screenshot DIR [--project DIR]` needs no display;
// `gui --sample` opens (and first creates) ~/HyperServo/sample_apriltag.

#include "commands.h"

#include "main_window.h"
#include "sample_project.h"
#include "servo_page.h"
#include "ui_probe.h"
#include "util/errors.h"

#include <QApplication>
#include <QDir>
#include <QElapsedTimer>
#include <QFile>
#include <QTabWidget>
#include <QTemporaryDir>
#include <QTimer>

#include <chrono>
#include <cstdlib>
#include <iostream>

namespace hyperservo::cli {

namespace {

struct GuiOptions {
  std::string project;
  bool headless = false;
  bool sample = false;
  std::string screenshots;
};

int runGui(const GuiOptions& o) {
  const auto launched = std::chrono::steady_clock::now();
  const std::string& projectDir = o.project;
  const bool headless = o.headless;
  const bool sample = o.sample;
  const std::string& screenshots = o.screenshots;
  if (!screenshots.empty() && !headless) throw InputError("--screenshot: needs --headless");
  if (headless && screenshots.empty()) throw InputError("--headless: needs --screenshot DIR");
  if (sample && !projectDir.empty()) throw InputError("--sample: give either --sample or --project");
  if (!projectDir.empty()) Project::open(projectDir);  // a bad project is refused before any window

  auto isSet = [](const char* name) {
    const char* value = std::getenv(name);
    return value && *value;
  };
  const bool hasDisplay = isSet("DISPLAY") || isSet("WAYLAND_DISPLAY");
  if (headless || !hasDisplay) {
    if (!headless && !isSet("QT_QPA_PLATFORM")) {
      std::cerr << "hyperservo: no display (DISPLAY is not set). Run a subcommand, e.g.\n"
                   "  hyperservo eval --object apriltag --controller pbvs --out runs/pbvs\n"
                   "or `hyperservo gui --headless --screenshot DIR`; see hyperservo --help\n";
      return 2;
    }
    if (headless) qputenv("QT_QPA_PLATFORM", "offscreen");
  }
  int qtArgc = 1;
  char* qtArgv[] = {const_cast<char*>("hyperservo"), nullptr};
  QApplication app(qtArgc, qtArgv);
  QApplication::setApplicationName("HyperServo");
  QApplication::setOrganizationName("HyperServo");

  MainWindow window;
  QTemporaryDir sampleRoot;
  QString folder = QString::fromStdString(projectDir);
  if (sample) {
    folder = ensureSampleProject();  // ~/HyperServo/sample_apriltag, made once
  } else if (folder.isEmpty() && headless) {
    folder = QDir(sampleRoot.path()).filePath("sample_apriltag");
    createSampleProject(folder);
  }
  if (!folder.isEmpty() && !window.openProject(folder, headless) && headless) {
    throw InputError("--project: cannot open " + folder.toStdString());
  }
  if (headless) {
    window.resize(1440, 900);
    window.show();
    // Let the Servo page's first episode arrive before the pictures.
    QElapsedTimer waited;
    waited.start();
    while (window.hasProject() && window.servoPage()->runs().empty() && waited.elapsed() < 30000) {
      QApplication::processEvents(QEventLoop::AllEvents, 50);
    }
    QApplication::processEvents();
    window.servoPage()->seek(window.servoPage()->frameCount() / 2);  // mid-episode: both cameras and the path so far
    const QStringList files = window.saveScreenshots(QString::fromStdString(screenshots));
    for (const QString& f : files) std::cout << f.toStdString() << "\n";
    return files.size() == window.pages()->count() ? 0 : 1;
  }
  // A test driving the real window reads where everything is from this file.
  if (const QString map = qEnvironmentVariable("HYPERSERVO_UI_MAP"); !map.isEmpty()) new UiProbe(window, map, launched);
  window.show();
  return app.exec();
}

}  // namespace

void declareGui(CommandLine& cli) {
  auto o = std::make_shared<GuiOptions>();
  CLI::App* command = cli.root().add_subcommand("gui", "the workbench (also: hyperservo with no command)");
  command->add_option("--project", o->project, "a project folder to open");
  command->add_flag("--sample", o->sample, "open the sample project in ~/HyperServo (made on first use)");
  command->add_flag("--headless", o->headless, "no window: with --screenshot, one PNG per page; no display needed");
  command->add_option("--screenshot", o->screenshots, "the folder for --headless's screenshots");
  cli.onRun(command, [o] { return runGui(*o); });
  // No command at all: the workbench with nothing preselected.
  cli.onRun(&cli.root(), [] { return runGui(GuiOptions{}); });
}

}  // namespace hyperservo::cli
