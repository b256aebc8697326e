// robot_commands.cpp: `hyperservo servo` against `hyperservo emulate-ur`, two
// processes over loopback TCP, as a user rehearses before touching a real arm.
#include "cli_runner.h"
#include "scratch_folder.h"

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include <signal.h>
#include <cstdio>
#include <thread>

namespace hyperservo::cli_test {
namespace {

// An emulator child process; its first stdout line gives the ports.
struct Emulator {
  FILE* pipe = nullptr;
  int rtdePort = 0, scriptPort = 0;
  pid_t pid = 0;
  explicit Emulator(const std::string& flags) {
    const std::string command = std::string(HYPERSERVO_BINARY) +
                                " emulate-ur --rtde-port 0 --script-port 0 --dashboard-port 0 --quiet --duration 60 " +
                                flags;
    pipe = popen(command.c_str(), "r");
    char line[512] = {0};
    if (pipe && std::fgets(line, sizeof line, pipe)) {
      const auto j = nlohmann::json::parse(line);
      rtdePort = j.at("rtde_port");
      scriptPort = j.at("script_port");
      pid = j.at("pid").get<pid_t>();
    }
  }
  ~Emulator() {
    if (pipe) {
      // Only this emulator: ctest runs other tests' emulators beside it.
      if (pid > 0) ::kill(pid, SIGINT);
      pclose(pipe);
    }
  }
  std::string robotFlags() const {
    return "--robot ur://127.0.0.1:" + std::to_string(rtdePort) + " --script-port " + std::to_string(scriptPort);
  }
};

TEST(ServoCommand, LogsEveryStepAsEvalTrajectoriesThroughTheEmulator) {
  Emulator emulator("--seed 1 --episode 3");
  ASSERT_GT(emulator.rtdePort, 0);
  const auto dir = test_support::scratchFolder("servo_cli");
  const CommandResult r = hyperservo(
      "servo " + emulator.robotFlags() +
      " --camera sim --observer apriltag --controller pbvs --seed 1 --episode 3 --steps 15 --out " + dir.string());
  EXPECT_EQ(r.exitCode, 1) << r.err;  // 15 steps are too few to converge
  const auto summary = nlohmann::json::parse(readFile(dir / "summary.json"));
  EXPECT_EQ(summary.at("end_reason"), "max_steps");
  EXPECT_EQ(summary.at("steps"), 15);
  EXPECT_NEAR(summary.at("period_ms_mean").get<double>(), 100.0, 25.0);  // 10 Hz
  const std::string lines = readFile(dir / "trajectory.jsonl");
  int count = 0;
  for (std::size_t at = 0; (at = lines.find('\n', at)) != std::string::npos; ++at) ++count;
  EXPECT_EQ(count, 15);
  const auto first = nlohmann::json::parse(lines.substr(0, lines.find('\n')));
  for (const char* field : {"step", "oMc", "s", "s_star", "v"})
    EXPECT_TRUE(first.contains(field)) << field << " in " << first.dump();
}

TEST(ServoCommand, CtrlCStopsTheRobotAndExits130) {
  Emulator emulator("--seed 1 --episode 3");
  ASSERT_GT(emulator.rtdePort, 0);
  // Matched by this emulator's port, so a servo run by a test beside this one is
  // not hit; anchored at the start, so the shell that runs the command is not hit.
  const std::string interrupt =
      "pkill -INT -f '^[^ ]*hyperservo servo --robot ur://127.0.0.1:" + std::to_string(emulator.rtdePort) +
      " ' >/dev/null 2>&1";
  std::thread interrupter([interrupt] {
    std::this_thread::sleep_for(std::chrono::milliseconds(3000));  // past start-up, even on a loaded machine
    std::system(interrupt.c_str());
  });
  const CommandResult r =
      hyperservo("servo " + emulator.robotFlags() + " --camera sim --controller pbvs --seed 1 --episode 3");
  interrupter.join();
  EXPECT_EQ(r.exitCode, 130) << r.err;
  EXPECT_NE(r.out.find("\"end_reason\":\"interrupted\""), std::string::npos) << r.out;
}

TEST(ServoCommand, ASimulatedRobotServosWithoutAnEmulator) {
  const CommandResult r =
      hyperservo("servo --robot sim --camera sim --controller pbvs --lambda 1.5 --seed 2 --episode 1 --steps 200");
  EXPECT_EQ(r.exitCode, 0) << r.out << r.err;
  const auto summary = nlohmann::json::parse(r.out);
  EXPECT_TRUE(summary.at("converged").get<bool>());
  EXPECT_LT(summary.at("final_te_cm").get<double>(), 1.0);
}

TEST(ServoCommand, BadInputIsRefusedWithItsName) {
  expectRefused({
      {"servo --robot kuka://1.2.3.4", "--robot: expected sim or ur://HOST"},
      {"servo --robot sim --camera folder:/nonexistent/x", "--camera folder:/nonexistent/x: not a folder"},
      {"servo --robot sim --camera webcam", "--camera: unknown camera \"webcam\""},
      {"servo --robot sim --camera v4l2:abc --observer apriltag", "expected v4l2:N"},
      {"servo --robot sim --camera file:/nonexistent.mp4 --observer apriltag", "no such file"},
      {"servo --robot sim --hand-eye /nonexistent.json", "/nonexistent.json"},
      {"servo --robot sim --controller magic", "magic"},
      {"servo --robot sim --register-desired",
       "--register-desired: registers the frames against the desired image; give --desired-image FILE"},
  });
  const CommandResult unreachable = hyperservo("servo --robot ur://127.0.0.1:1 --camera sim");
  EXPECT_EQ(unreachable.exitCode, 1);
  EXPECT_NE(unreachable.err.find("127.0.0.1:1"), std::string::npos) << unreachable.err;
}

}  // namespace
}  // namespace hyperservo::cli_test
