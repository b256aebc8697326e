// The Servo page playing episodes live at 1x (10 Hz) with the neural observer
// in the loop: whether the playback ever waits for the running episode, and
// how long the first step takes to show. Offscreen; the sample project.
//
//   QT_QPA_PLATFORM=offscreen build/bench/servo_live_bench [EPISODES (3)] [SCENE (unseen)]

#include "sample_project.h"
#include "servo_page.h"

#include <QApplication>
#include <QElapsedTimer>
#include <QTemporaryDir>

#include <cstdio>
#include <cstdlib>

using namespace hyperservo;

namespace {

// Runs the event loop until `done` holds or `ms` pass.
template <class Done>
bool waitFor(Done done, int ms) {
  QElapsedTimer clock;
  clock.start();
  while (!done() && clock.elapsed() < ms) QApplication::processEvents(QEventLoop::AllEvents, 5);
  return done();
}

}  // namespace

int main(int argc, char** argv) {
  QApplication app(argc, argv);
  const int episodes = argc > 1 ? std::atoi(argv[1]) : 3;
  const QString scene = argc > 2 ? argv[2] : "unseen";
  QTemporaryDir dir;
  ServoPage page;
  page.resize(1400, 900);
  page.show();
  page.setProject(createSampleProject(dir.filePath("p")));
  waitFor([&] { return !page.runs().empty(); }, 60000);
  page.setCameraImage(scene);
  std::printf(
      "| episode | steps | first step shown (ms) | playback ticks that waited for the episode | wall at 1x (s) |\n"
      "| --- | --- | --- | --- | --- |\n");
  for (int e = 0; e < episodes; ++e) {
    page.setEpisode(1, e);
    page.setObserver("neural");  // a rerun too, on the first pass
    QElapsedTimer clock;
    clock.start();
    page.setSpeed(1.0);
    page.play();
    waitFor([&] { return page.frameCount() > 0 && page.playing(); }, 60000);
    const qint64 firstShown = clock.elapsed();
    waitFor([&] { return !page.runs().empty() && page.frame() + 1 >= page.frameCount(); }, 600000);
    std::printf("| %d | %d | %lld | %d | %.1f |\n", e, page.frameCount() - 1, static_cast<long long>(firstShown),
                page.stalledTicks(), clock.elapsed() / 1000.0);
  }
  return 0;
}
