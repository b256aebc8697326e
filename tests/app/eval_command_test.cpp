// `hyperservo eval` as a user runs it: exit codes, messages, files.
#include "cli_runner.h"
#include "util/json_io.h"

#include <gtest/gtest.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>

extern char** environ;

namespace hyperservo {
namespace {

namespace fs = std::filesystem;
using hyperservo::cli_test::CommandResult;
using hyperservo::cli_test::expectRefused;
using hyperservo::cli_test::hyperservo;
using hyperservo::cli_test::readFile;

fs::path scratch(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("hyperservo_cli_" + name);
  fs::remove_all(p);
  return p;
}

fs::path writeObject(const std::string& name, const std::string& text) {
  const fs::path p = fs::temp_directory_path() / ("hyperservo_cli_" + name + ".json");
  std::ofstream(p) << text;
  return p;
}

TEST(EvalCommand, PrintsThePapersTableRowAndWritesItsFiles) {
  const fs::path dir = scratch("pbvs");
  const CommandResult r =
      hyperservo("eval --object apriltag --controller pbvs --trials 10 --seed 4 --trajectories --out " + dir.string());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.out.find("| Controller | SR (%) | TS (0.1 s) | RE (rad) | TE (cm)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("| pbvs | "), std::string::npos) << r.out;
  const auto summary = JsonDocument::load((dir / "summary.json").string()).root().raw();
  EXPECT_EQ(summary["trials"], 10);
  EXPECT_EQ(summary["controller"], "pbvs");
  EXPECT_EQ(summary["object"], "apriltag");
  EXPECT_TRUE(fs::exists(dir / "episodes.jsonl"));
  for (int i = 0; i < 10; ++i) {
    char name[16];
    std::snprintf(name, sizeof name, "%04d.jsonl", i);
    EXPECT_TRUE(fs::exists(dir / "trajectories" / name)) << name;
  }
}

TEST(EvalCommand, SameSeedSameEpisodesAcrossRunsAndControllers) {
  const fs::path a = scratch("seed_a"), b = scratch("seed_b"), c = scratch("seed_c");
  ASSERT_EQ(hyperservo("eval --controller ibvs-mean --trials 8 --seed 9 --out " + a.string()).exitCode, 0);
  ASSERT_EQ(hyperservo("eval --controller ibvs-mean --trials 8 --seed 9 --out " + b.string()).exitCode, 0);
  ASSERT_EQ(hyperservo("eval --controller pbvs-pnp --trials 8 --seed 9 --out " + c.string()).exitCode, 0);
  EXPECT_EQ(readFile(a / "episodes.jsonl"), readFile(b / "episodes.jsonl"));
  std::ifstream ia(a / "episodes.jsonl"), ic(c / "episodes.jsonl");
  std::string la, lc;
  while (std::getline(ia, la) && std::getline(ic, lc)) {
    const auto ja = nlohmann::json::parse(la), jc = nlohmann::json::parse(lc);
    EXPECT_EQ(ja["oMd"], jc["oMd"]);
    EXPECT_EQ(ja["oMc0"], jc["oMc0"]);
  }
}

TEST(EvalCommand, ProgressJsonLinesEndWithTheSummary) {
  const fs::path dir = scratch("jsonl");
  const CommandResult r = hyperservo("eval --trials 5 --progress jsonl --out " + dir.string());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  std::istringstream lines(r.out);
  std::string line, last;
  int progress = 0;
  while (std::getline(lines, line)) {
    const auto j = nlohmann::json::parse(line);  // every line is JSON
    if (j["event"] == "progress") ++progress;
    last = line;
  }
  EXPECT_GE(progress, 1);
  const auto done = nlohmann::json::parse(last);
  EXPECT_EQ(done["event"], "done");
  EXPECT_EQ(done["trials"], 5);
}

TEST(EvalCommand, BadObjectFilesExitWithCode2AndNameFileAndField) {
  const std::pair<std::string, std::string> cases[] = {
      {"not JSON at all", "not valid JSON"},
      {R"({"keypoints": []})", "name: missing field"},
      {R"({"name": "x", "keypoints": "abc"})", "keypoints: expected an array"},
      {R"({"name": "x", "keypoints": [{"name": "a", "position": [0, 0, 1e999], "color": "#ffffff"}]})",
       "keypoints[0].position[2]: expected a finite number"},
      {R"({"name": "x", "keypoints": [{"name": "a", "position": [0, 0, 0], "color": "#ffffff"},
           {"name": "b", "position": [1, 0, 0], "color": "#ffffff"}]})",
       "at least 3 keypoints"},
      {R"({"name": "x", "keypoints": [{"name": "a", "position": [0, 0, 0], "color": "#ffffff"},
           {"name": "b", "position": [1, 0, 0], "color": "#ffffff"},
           {"name": "b", "position": [0, 1, 0], "color": "#ffffff"}]})",
       "keypoints[2].name: duplicate"},
  };
  int i = 0;
  for (const auto& [text, expected] : cases) {
    const fs::path file = writeObject("bad" + std::to_string(i++), text);
    const CommandResult r =
        hyperservo("eval --object " + file.string() + " --trials 2 --out " + scratch("bad").string());
    EXPECT_EQ(r.exitCode, 2) << text;
    EXPECT_NE(r.err.find(file.string()), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(expected), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(scratch("bad") / "summary.json"));
  }
}

TEST(EvalCommand, BadFlagsExitWithCode2) {
  expectRefused({
      {"eval --trials 2 --out /tmp/x --controller teapot", "unknown controller \"teapot\""},
      {"eval --trials zero --out /tmp/x", "--trials: Value zero not in range 1 to 1000000"},
      {"eval --trials 2 --out /tmp/x --noise-px -1", "--noise-px"},
      {"eval --trials 2 --out /tmp/x --frobnicate 3", "--frobnicate: unknown option"},
      {"eval --trials 2", "--out is required"},
      {"eval --trials 2 --out /tmp/x --object teapot", "not a built-in object"},
      {"eval --trials 2 --out /tmp/x --camera /nonexistent.json", "/nonexistent.json: cannot open"},
      {"eval --episodes 3,x --out /tmp/x", "--episodes: \"x\" is not an episode index"},
      {"eval --episodes 3,-1 --out /tmp/x", "--episodes: \"\" is not an episode index"},
      {"eval --episodes 9-4 --out /tmp/x", "--episodes: range 9-4 runs backwards"},
      {"eval --episodes 2,1-3 --out /tmp/x", "--episodes: episode 2 given twice"},
      {"eval --episodes 4, --out /tmp/x", "--episodes: an empty item"},
      {"eval --episodes 4 --trials 5 --out /tmp/x", "--episodes: give either --episodes or --trials"},
      {"frobnicate", "unknown command"},
  });
}

TEST(EvalCommand, CtrlCStopsCleanlyAndKeepsTheFinishedEpisodes) {
  const fs::path dir = scratch("interrupt"), log = scratch("interrupt.log");
  const std::string out = dir.string();
  const char* argv[] = {HYPERSERVO_BINARY, "eval",  "--controller", "pbvs-pnp",  "--trials", "1000000",
                        "--progress",      "jsonl", "--out",        out.c_str(), nullptr};
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid;
  ASSERT_EQ(posix_spawn(&pid, HYPERSERVO_BINARY, &actions, nullptr, const_cast<char**>(argv), environ), 0);
  posix_spawn_file_actions_destroy(&actions);
  // Interrupt once episodes are running (the handler is installed by then).
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (readFile(log).find("\"progress\"") == std::string::npos && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  kill(pid, SIGINT);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 130);
  const auto summary = JsonDocument::load((dir / "summary.json").string()).root().raw();
  EXPECT_GT(summary["trials"].get<int>(), 0);
  EXPECT_LT(summary["trials"].get<int>(), 1000000);
  EXPECT_NE(readFile(log).find("\"event\":\"stopped\""), std::string::npos);
}

}  // namespace
}  // namespace hyperservo
