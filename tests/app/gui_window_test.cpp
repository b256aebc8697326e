// gui_command.cpp in a real window: the test starts its own Xvfb, launches
// the real `hyperservo gui --sample` on it (the xcb platform, Qt's OpenGL
// widgets) and drives it through the X server with XTest, as a user does:
// every page, three keypoints clicked on the Annotate page (checked in
// annotations.json on disk), a Servo episode played with the 3D view on
// screen, a one-epoch stage-1 training started and stopped, the Robot page
// connected to the simulated UR5, recovered through the Dashboard and jogged.
// Where widgets are comes from the app's HYPERSERVO_UI_MAP file. Any page
// that shows a blank window, or a process that dies, fails the test.
//
// HYPERSERVO_SCREENSHOTS=DIR keeps a PNG of each page and of the start view (the README's pictures).

#include "data/annotations.h"
#include "data/project.h"
#include "geometry/camera.h"
#include "render/image.h"
#include "scene/episode_sampler.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <thread>

// Last: Xlib's macros (None, Bool, Status) would break the headers above.
#include <X11/XKBlib.h>
#include <X11/Xlib.h>
#include <X11/Xutil.h>
#include <X11/extensions/XTest.h>
#include <X11/keysym.h>

namespace hyperservo {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using nlohmann::json;

std::string readFile(const fs::path& file) {
  std::ifstream in(file);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// One Xvfb, one workbench process and the X connection that drives it, for the whole suite.
struct Session {
  fs::path root;
  int display = -1;
  pid_t xvfb = -1, app = -1;
  int appStatus = 0;
  bool appEnded = false;
  bool quitRequested = false;
  Display* x = nullptr;
  Clock::time_point launched;
  json map;

  fs::path mapFile() const { return root / "ui.json"; }
  fs::path logFile() const { return root / "gui.log"; }
  fs::path sampleProject() const { return root / "home" / "HyperServo" / "sample_apriltag"; }
  std::string logTail() const {
    const std::string log = readFile(logFile());
    return log.size() > 3000 ? log.substr(log.size() - 3000) : log;
  }

  static pid_t spawn(const std::vector<std::string>& argv, const std::map<std::string, std::string>& env,
                     const fs::path& log) {
    const pid_t pid = fork();
    if (pid != 0) return pid;
    for (const auto& [name, value] : env) setenv(name.c_str(), value.c_str(), 1);
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (fd >= 0) {
      dup2(fd, 1);
      dup2(fd, 2);
    }
    std::vector<char*> args;
    for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    execvp(args[0], args.data());
    _exit(127);
  }

  void startXvfb() {
    for (int n = 90; n < 200 && !x; ++n) {
      if (fs::exists("/tmp/.X" + std::to_string(n) + "-lock")) continue;
      xvfb = spawn({"Xvfb", ":" + std::to_string(n), "-screen", "0", "1600x1000x24", "-nolisten", "tcp", "-noreset"},
                   {}, root / "xvfb.log");
      const std::string name = ":" + std::to_string(n);
      for (int i = 0; i < 100 && !x; ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        if (waitpid(xvfb, nullptr, WNOHANG) == xvfb) break;  // that display was taken after all
        x = XOpenDisplay(name.c_str());
      }
      if (x) display = n;
    }
  }

  void launch(const std::vector<std::string>& guiArgs = {"--sample"}) {
    fs::create_directories(root / "home");
    fs::create_directories(root / "runtime");
    ::chmod((root / "runtime").c_str(), 0700);
    fs::remove(mapFile());
    appEnded = quitRequested = false;
    launched = Clock::now();
    std::vector<std::string> argv = {HYPERSERVO_BINARY, "gui"};
    argv.insert(argv.end(), guiArgs.begin(), guiArgs.end());
    app = spawn(argv,
                {{"DISPLAY", ":" + std::to_string(display)},
                 {"QT_QPA_PLATFORM", "xcb"},
                 {"HOME", (root / "home").string()},
                 {"XDG_CONFIG_HOME", (root / "home" / ".config").string()},
                 {"XDG_RUNTIME_DIR", (root / "runtime").string()},
                 {"HYPERSERVO_UI_MAP", mapFile().string()}},
                logFile());
  }

  bool alive() {
    if (appEnded) return false;
    if (waitpid(app, &appStatus, WNOHANG) == app) appEnded = true;
    return !appEnded;
  }

  // Reads the app's map until `ready` holds; false when the time is up or the app died.
  bool waitFor(const std::function<bool(const json&)>& ready, double seconds) {
    const auto end = Clock::now() + std::chrono::duration<double>(seconds);
    while (Clock::now() < end) {
      if (!alive()) return false;
      try {
        map = json::parse(readFile(mapFile()));
        if (ready(map)) return true;
      } catch (const std::exception&) {
        // not written yet
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return false;
  }
  void pause(double seconds) { std::this_thread::sleep_for(std::chrono::duration<double>(seconds)); }

  void moveTo(int px, int py) {
    XTestFakeMotionEvent(x, -1, px, py, CurrentTime);
    XFlush(x);
    pause(0.05);
  }
  void click(int px, int py) {
    moveTo(px, py);
    XTestFakeButtonEvent(x, 1, True, CurrentTime);
    XTestFakeButtonEvent(x, 1, False, CurrentTime);
    XFlush(x);
    pause(0.15);
  }
  static std::pair<int, int> centre(const json& rect) {
    return {rect[0].get<int>() + rect[2].get<int>() / 2, rect[1].get<int>() + rect[3].get<int>() / 2};
  }
  // Clicks what the map calls `key` in `section` ("widgets", "buttons", "tabs").
  // Waits until the widget has stayed in one place for two fresh maps, since a page lays itself out
  // again as it fills (a log line, an image), then clicks its centre.
  bool clickNamed(const std::string& section, const std::string& key) {
    json last;
    const auto end = Clock::now() + std::chrono::seconds(10);
    while (Clock::now() < end) {
      pause(0.25);
      if (!waitFor([&](const json& m) { return m[section].contains(key); }, 10)) return false;
      const json rect = map[section][key];
      if (rect == last) {
        const auto [cx, cy] = centre(rect);
        click(cx, cy);
        return true;
      }
      last = rect;
    }
    return false;
  }
  void key(KeySym sym, KeySym modifier = NoSymbol) {
    const KeyCode code = XKeysymToKeycode(x, sym);
    const KeyCode mod = modifier == NoSymbol ? 0 : XKeysymToKeycode(x, modifier);
    if (mod) XTestFakeKeyEvent(x, mod, True, CurrentTime);
    XTestFakeKeyEvent(x, code, True, CurrentTime);
    XTestFakeKeyEvent(x, code, False, CurrentTime);
    if (mod) XTestFakeKeyEvent(x, mod, False, CurrentTime);
    XFlush(x);
    pause(0.08);
  }
  // Types text as key strokes, with Shift where the character needs it (_ on the - key).
  void type(const std::string& text) {
    static const std::map<char, KeySym> punctuation = {
        {'/', XK_slash}, {'_', XK_underscore}, {'.', XK_period}, {'-', XK_minus}, {' ', XK_space}};
    for (char c : text) {
      const auto p = punctuation.find(c);
      const KeySym sym = p != punctuation.end() ? p->second : XStringToKeysym(std::string(1, c).c_str());
      const KeyCode code = XKeysymToKeycode(x, sym);
      const bool shifted = XkbKeycodeToKeysym(x, code, 0, 0) != sym;
      key(sym, shifted ? XK_Shift_L : NoSymbol);
    }
  }
  // Replaces a spin box's value as a user does: click it, select all, type.
  bool setField(const std::string& name, const std::string& value) {
    if (!clickNamed("widgets", name)) return false;
    key(XK_a, XK_Control_L);
    type(value);
    key(XK_Tab);
    return true;
  }
  // Without a window manager nobody gives the window the keyboard: do it as a WM does on a click.
  void focusWindow() {
    Window rootReturn, parent, *children = nullptr;
    unsigned int count = 0;
    XQueryTree(x, DefaultRootWindow(x), &rootReturn, &parent, &children, &count);
    for (unsigned int i = 0; i < count; ++i) {
      char* name = nullptr;
      XWindowAttributes a;
      if (XFetchName(x, children[i], &name) && name) {
        const bool ours = std::string(name).rfind("HyperServo", 0) == 0;
        XFree(name);
        if (ours && XGetWindowAttributes(x, children[i], &a) && a.map_state == IsViewable) {
          XSetInputFocus(x, children[i], RevertToParent, CurrentTime);
          XRaiseWindow(x, children[i]);
        }
      }
    }
    if (children) XFree(children);
    XFlush(x);
    pause(0.2);
  }

  // The screen in a rectangle, as the user sees it.
  RgbImage grab(const json& rect) {
    const int gx = rect[0], gy = rect[1], w = rect[2], h = rect[3];
    RgbImage image(w, h);
    XImage* xi = XGetImage(x, DefaultRootWindow(x), gx, gy, static_cast<unsigned>(w), static_cast<unsigned>(h),
                           AllPlanes, ZPixmap);
    if (!xi) return image;
    for (int v = 0; v < h; ++v) {
      for (int u = 0; u < w; ++u) {
        const unsigned long p = XGetPixel(xi, u, v);
        std::uint8_t* q = image.pixel(u, v);
        q[0] = (p >> 16) & 0xff;
        q[1] = (p >> 8) & 0xff;
        q[2] = p & 0xff;
      }
    }
    XDestroyImage(xi);
    return image;
  }
  // The share of pixels that differ from the most common colour: 0 for a blank area.
  static double drawnShare(const RgbImage& image) {
    std::map<std::uint32_t, int> counts;
    for (int v = 0; v < image.height; v += 2) {
      for (int u = 0; u < image.width; u += 2) {
        const std::uint8_t* p = image.pixel(u, v);
        ++counts[(p[0] << 16) | (p[1] << 8) | p[2]];
      }
    }
    int most = 0, total = 0;
    for (const auto& [colour, n] : counts) {
      most = std::max(most, n);
      total += n;
    }
    return total ? 1.0 - static_cast<double>(most) / total : 0.0;
  }
  json windowRect() {
    // The page area: from the tab bar's top-left to the window's size, as the map gives it.
    return map["widgets"].value("mainWindow", json::array({0, 0, 1280, 800}));
  }
  void keepScreenshot(const std::string& name) {
    const char* dir = std::getenv("HYPERSERVO_SCREENSHOTS");
    if (!dir || !*dir) return;
    fs::create_directories(dir);
    saveImage(grab(windowRect()), (fs::path(dir) / (name + ".png")).string());
  }
};

Session* session = nullptr;

class RealWindow : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    session = new Session;
    session->root = fs::temp_directory_path() / ("hyperservo_window_" + std::to_string(::getpid()));
    fs::remove_all(session->root);
    fs::create_directories(session->root);
    session->startXvfb();
    if (session->x) session->launch();
  }
  static void TearDownTestSuite() {
    if (session->app > 0 && session->alive()) {
      kill(session->app, SIGKILL);
      waitpid(session->app, nullptr, 0);
    }
    if (session->x) XCloseDisplay(session->x);
    if (session->xvfb > 0) {
      kill(session->xvfb, SIGTERM);
      waitpid(session->xvfb, nullptr, 0);
    }
    fs::remove_all(session->root);
    delete session;
  }
  void SetUp() override {
    ASSERT_NE(session->x, nullptr) << "no Xvfb display could be started";
    // After the Ctrl+Q step the next step launches the workbench again itself.
    if (!session->quitRequested) ASSERT_TRUE(session->alive()) << "the workbench died:\n" << session->logTail();
  }
  void TearDown() override {
    if (!session->quitRequested) EXPECT_TRUE(session->alive()) << "the workbench died:\n" << session->logTail();
  }
  // Ctrl+Q as a user presses it: the workbench ends by itself, with exit status 0.
  void quitWithCtrlQ() {
    session->focusWindow();
    session->quitRequested = true;
    session->key(XK_q, XK_Control_L);
    const auto end = Clock::now() + std::chrono::seconds(20);
    while (session->alive() && Clock::now() < end) session->pause(0.1);
    ASSERT_FALSE(session->alive()) << "Ctrl+Q did not close the workbench";
    EXPECT_TRUE(WIFEXITED(session->appStatus)) << "ended by signal " << WTERMSIG(session->appStatus) << "\n"
                                               << session->logTail();
    if (WIFEXITED(session->appStatus)) EXPECT_EQ(WEXITSTATUS(session->appStatus), 0);
  }
  // The page is up and draws something over most of the window.
  void expectPageDrawn(const std::string& page) {
    ASSERT_TRUE(session->waitFor([&](const json& m) { return m["page"] == page; }, 10)) << page << " never came up";
    session->pause(0.5);
    const double share = Session::drawnShare(session->grab(session->windowRect()));
    EXPECT_GT(share, 0.15) << page << " looks blank";
  }
};

TEST_F(RealWindow, OpensTheSampleProjectAndDrawsItsFirstFrame) {
  ASSERT_TRUE(
      session->waitFor([](const json& m) { return m["first_paint_ms"].get<double>() > 0 && !m["tabs"].empty(); }, 60))
      << session->logTail();
  const double wall = std::chrono::duration<double, std::milli>(Clock::now() - session->launched).count();
  std::cout << "[ measure  ] launch to first drawn frame: " << session->map["first_paint_ms"].get<double>()
            << " ms in the app, " << wall << " ms from exec, seen from outside\n";
  EXPECT_EQ(session->map["project"], session->sampleProject().string());
  session->focusWindow();
}

TEST_F(RealWindow, AnnotatePageTakesThreeClickedKeypoints) {
  ASSERT_TRUE(session->clickNamed("tabs", "annotate"));
  expectPageDrawn("annotate");
  session->focusWindow();
  const int before = session->map["annotate"]["image"];
  session->key(XK_u);  // the next image without labels
  ASSERT_TRUE(session->waitFor([&](const json& m) { return m["annotate"]["image"] != before; }, 5));
  const int image = session->map["annotate"]["image"];
  const double ox = session->map["annotate"]["image_origin"][0], oy = session->map["annotate"]["image_origin"][1];
  const double step = session->map["annotate"]["pixel_step"];
  // The first three corners, where the sample project drew them (its views are episodes of seed 2024).
  const Project project = Project::open(session->sampleProject().string());
  const EpisodeSpec view =
      EpisodeSampler(project.object, project.camera, ProtocolConfig::simulation(), 2024).episode(image);
  const Projection corners = projectPoints(project.camera, view.oMc0, project.object.points());
  for (int k = 0; k < 3; ++k) {
    session->click(static_cast<int>(std::lround(ox + corners.pixels(2 * k) * step)),
                   static_cast<int>(std::lround(oy + corners.pixels(2 * k + 1) * step)));
  }
  session->pause(1.5);  // autosave
  const AnnotationSet onDisk = AnnotationSet::loadCoco(project.annotationsFile(), project.object);
  int labelled = 0;
  for (const KeypointLabel& k : onDisk.image(image).keypoints) labelled += k.labeled() ? 1 : 0;
  EXPECT_EQ(labelled, 3) << "image " << image << " in " << project.annotationsFile();
  for (int k = 0; k < 3; ++k) {
    // A screen pixel is 1 / step image pixels: a click lands within one of them.
    EXPECT_NEAR(onDisk.image(image).keypoints[k].u, corners.pixels(2 * k), 1.0 / step + 0.5) << "corner " << k;
    EXPECT_NEAR(onDisk.image(image).keypoints[k].v, corners.pixels(2 * k + 1), 1.0 / step + 0.5) << "corner " << k;
  }
  session->keepScreenshot("annotate");
}

TEST_F(RealWindow, ServoPagePlaysAnEpisodeInTheOpenGlView) {
  ASSERT_TRUE(session->clickNamed("tabs", "servo"));
  expectPageDrawn("servo");
  ASSERT_TRUE(session->waitFor(
      [](const json& m) { return m["servo"]["frames"].get<int>() > 1 && !m["servo"]["running"].get<bool>(); }, 60));
  // "Camera on": the simulated UR5, the combo's next entry: one notch of the wheel over it.
  ASSERT_TRUE(session->waitFor([](const json& m) { return m["widgets"].contains("servoCarrier"); }, 5));
  const auto [cx, cy] = Session::centre(session->map["widgets"]["servoCarrier"]);
  session->moveTo(cx, cy);
  XTestFakeButtonEvent(session->x, 5, True, CurrentTime);  // wheel down
  XTestFakeButtonEvent(session->x, 5, False, CurrentTime);
  XFlush(session->x);
  ASSERT_TRUE(session->waitFor([](const json& m) { return m["servo"]["carrier"] == "ur5"; }, 5))
      << "the UR5 was not chosen";
  ASSERT_TRUE(session->waitFor(
      [](const json& m) {
        return m["servo"]["frames"].get<int>() > 1 && !m["servo"]["running"].get<bool>() &&
               m["servo"]["scene"]["arm"].get<bool>();
      },
      60));
  EXPECT_TRUE(session->map["servo"]["scene"]["arm"].get<bool>()) << "the UR5 is not drawn";
  EXPECT_TRUE(session->map["servo"]["scene"]["opengl"].get<bool>())
      << "the 3D view fell back to software on a real display";
  const double framesBefore = session->map["servo"]["scene"]["frames"];
  ASSERT_TRUE(session->clickNamed("widgets", "servoRun"));
  // Past the 60 steps after which the old renderer corrupted Qt's glyphs and crashed.
  ASSERT_TRUE(session->waitFor([](const json& m) { return m["servo"]["frame"].get<int>() >= 80; }, 30));
  const json scene = session->map["servo"]["scene"];
  std::cout << "[ measure  ] Servo page 3D view at 1x: " << scene["fps"].get<double>() << " frames/s, "
            << scene["frames"].get<double>() - framesBefore << " frames drawn, at step "
            << session->map["servo"]["frame"] << " of " << session->map["servo"]["frames"] << "\n";
  EXPECT_GT(scene["frames"].get<double>(), framesBefore + 60);
  EXPECT_GT(scene["fps"].get<double>(), 5.0);  // 10 steps a second at 1x
  const double share = Session::drawnShare(session->grab(session->map["widgets"]["servoScene"]));
  EXPECT_GT(share, 0.3) << "the 3D view looks blank";
  session->keepScreenshot("servo");
}

TEST_F(RealWindow, TrainPageStartsAndStopsAOneEpochStageOneTraining) {
  ASSERT_TRUE(session->clickNamed("tabs", "train"));
  expectPageDrawn("train");
  session->focusWindow();
  ASSERT_TRUE(session->setField("trainEpochs", "1"));
  ASSERT_TRUE(session->setField("trainSteps", "2000"));
  ASSERT_TRUE(session->setField("trainBatches", "400"));
  ASSERT_TRUE(session->setField("trainEvalTrials", "5"));
  ASSERT_TRUE(session->clickNamed("widgets", "trainStart"));
  ASSERT_TRUE(session->waitFor([](const json& m) { return m["train"]["training"].get<bool>(); }, 10));
  session->pause(3.0);
  session->keepScreenshot("train");
  ASSERT_TRUE(session->clickNamed("widgets", "trainStop"));
  ASSERT_TRUE(session->waitFor([](const json& m) { return !m["train"]["training"].get<bool>(); }, 20));
  const fs::path runs = session->sampleProject() / "runs" / "controller";
  ASSERT_TRUE(fs::exists(runs)) << runs;
  bool configured = false;
  for (const auto& run : fs::directory_iterator(runs)) configured |= fs::exists(run.path() / "config.json");
  EXPECT_TRUE(configured) << "no run folder with its config.json in " << runs;
}

TEST_F(RealWindow, RobotPageConnectsRecoversThroughTheDashboardAndJogs) {
  ASSERT_TRUE(session->clickNamed("tabs", "robot"));
  expectPageDrawn("robot");
  ASSERT_TRUE(session->clickNamed("widgets", "robotConnect"));
  ASSERT_TRUE(session->waitFor(
      [](const json& m) { return m["robot"]["connected"].get<bool>() && m["robot"].contains("tcp"); }, 15));
  EXPECT_TRUE(session->map["robot"]["scene"]["arm"].get<bool>()) << "the UR5 is not drawn";
  EXPECT_TRUE(session->map["robot"]["scene"]["opengl"].get<bool>());
  session->pause(0.5);
  session->keepScreenshot("robot");

  // Powered off, the arm refuses to jog; powered on with its brakes released, it moves.
  ASSERT_TRUE(session->clickNamed("widgets", "dashboard_power_off"));
  ASSERT_TRUE(session->waitFor(
      [](const json& m) { return m["robot"]["message"].get<std::string>().find("Powering off") != std::string::npos; },
      5));
  ASSERT_TRUE(session->clickNamed("widgets", "jog_X_plus"));
  EXPECT_TRUE(session->waitFor(
      [](const json& m) { return m["robot"]["message"].get<std::string>().find("POWER_OFF") != std::string::npos; }, 5))
      << session->map["robot"]["message"];
  ASSERT_TRUE(session->clickNamed("widgets", "dashboard_brake_release"));
  ASSERT_TRUE(session->waitFor(
      [](const json& m) {
        return m["robot"]["message"].get<std::string>().find("Brake releasing") != std::string::npos;
      },
      5));

  const double x0 = session->map["robot"]["tcp"][0];
  ASSERT_TRUE(session->waitFor([](const json& m) { return m["widgets"].contains("jog_X_plus"); }, 5));
  const auto [jx, jy] = Session::centre(session->map["widgets"]["jog_X_plus"]);
  session->moveTo(jx, jy);
  XTestFakeButtonEvent(session->x, 1, True, CurrentTime);
  XFlush(session->x);
  session->pause(0.8);
  XTestFakeButtonEvent(session->x, 1, False, CurrentTime);
  XFlush(session->x);
  session->pause(0.6);
  ASSERT_TRUE(session->waitFor([](const json&) { return true; }, 1));
  const double moved = session->map["robot"]["tcp"][0].get<double>() - x0;
  EXPECT_GT(moved, 0.005) << session->map["robot"]["message"];  // 2 cm/s for 0.8 s, less the ramps
  EXPECT_LT(moved, 0.03);
}

TEST_F(RealWindow, EveryPageAgainThenQuitsCleanly) {
  for (const char* page : {"annotate", "servo", "train", "robot"}) {
    ASSERT_TRUE(session->clickNamed("tabs", page));
    expectPageDrawn(page);
  }
  quitWithCtrlQ();
}

// `hyperservo gui` with no project: the start view, then File → New as a newcomer does.
TEST_F(RealWindow, WithoutAProjectTheStartViewAndFileNewLeadToEveryPage) {
  session->launch({});
  ASSERT_TRUE(session->waitFor([](const json& m) { return m["first_paint_ms"].get<double>() > 0; }, 60))
      << session->logTail();
  std::cout << "[ measure  ] `gui` (start view) launch to first drawn frame: "
            << std::chrono::duration<double, std::milli>(Clock::now() - session->launched).count() << " ms from exec\n";
  EXPECT_EQ(session->map["page"], "start");
  EXPECT_GT(Session::drawnShare(session->grab(session->windowRect())), 0.05) << "the start view looks blank";
  session->keepScreenshot("start");
  ASSERT_TRUE(session->map["buttons"].contains("window/Open the sample project (AprilTag)"));
  ASSERT_TRUE(session->clickNamed("widgets", "startNew"));
  ASSERT_TRUE(session->waitFor([](const json& m) { return m["widgets"].contains("newProjectFolder"); }, 10));
  const fs::path folder = session->root / "home" / "my_tag_project";
  ASSERT_TRUE(session->clickNamed("widgets", "newProjectFolder"));
  session->key(XK_a, XK_Control_L);
  session->type(folder.string());
  session->key(XK_Return);
  ASSERT_TRUE(session->waitFor([](const json& m) { return m["page"] != "start"; }, 15)) << session->logTail();
  EXPECT_TRUE(fs::exists(folder / "project.json"));
  EXPECT_EQ(session->map["project"], folder.string());
  for (const char* page : {"annotate", "servo", "train", "robot"}) {
    ASSERT_TRUE(session->clickNamed("tabs", page));
    expectPageDrawn(page);
  }
  quitWithCtrlQ();
}

}  // namespace
}  // namespace hyperservo
