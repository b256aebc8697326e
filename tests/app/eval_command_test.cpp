// `hyperservo eval` as a user runs it: exit codes, messages, files; with images
// in the loop, registration and failure frames.
#include "cli_runner.h"
#include "scratch_folder.h"
#include "util/json_io.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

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

// --object procedural: a family of objects nobody defined, each with its own
// controller; an any-object model in a bench's models folder becomes a row.
TEST(EvalCommand, ProceduralObjectsAndTheAnyObjectModelInTheBench) {
  const fs::path dir = scratch("procedural");
  const CommandResult teacher = hyperservo(
      "eval --object procedural --objects 4 --object-seed 1500000 --trials 2 "
      "--seed 3 --controller pbvs-centroid-scaled --progress none --out " +
      (dir / "teacher").string());
  ASSERT_EQ(teacher.exitCode, 0) << teacher.err;
  EXPECT_NE(teacher.out.find("| procedural | 8 | 100.0 |"), std::string::npos) << teacher.out;
  const auto summary = JsonDocument::load((dir / "teacher" / "summary.json").string()).root().raw();
  EXPECT_EQ(summary["all"]["trials"], 8);
  EXPECT_EQ(summary["on_table"]["trials"].get<int>() + summary["raised"]["trials"].get<int>(), 8);
  EXPECT_TRUE(fs::exists(dir / "teacher" / "table.md"));

  // A one-epoch any-object model: ohpn reads each object, so it runs on all of them and on a paper object.
  const CommandResult trained = hyperservo(
      "train controller --arch ohpn --object any --epochs 1 --steps-per-epoch 200 --batches 2 "
      "--batch-size 32 --eval-trials 2 --threads 1 --progress none --out " +
      (dir / "train").string());
  ASSERT_EQ(trained.exitCode, 0) << trained.err;
  fs::create_directories(dir / "models");
  fs::copy_file(dir / "train" / "best.hsm", dir / "models" / "any_object_ohpn.hsm");
  const std::string model = (dir / "models" / "any_object_ohpn.hsm").string();
  const CommandResult any = hyperservo("eval --object procedural --objects 3 --trials 1 --controller ohpn --model " +
                                       model + " --progress none --out " + (dir / "any").string());
  ASSERT_EQ(any.exitCode, 0) << any.err;
  const CommandResult bench =
      hyperservo("bench --object toy_horse --trials 2 --seed 2 --models " + (dir / "models").string() +
                 " --progress none --out " + (dir / "bench").string());
  ASSERT_EQ(bench.exitCode, 0) << bench.err;
  EXPECT_NE(readFile(dir / "bench" / "table.md").find("Object-HPN-NC (any_object_ohpn.hsm)"), std::string::npos);

  expectRefused({
      {"eval --object procedural --observer apriltag --out /tmp/x", "--observer: procedural objects"},
      {"eval --object procedural --episodes 3 --out /tmp/x", "--episodes: not with --object procedural"},
      {"eval --object apriltag --objects 3 --out /tmp/x", "--objects: only with --object procedural"},
      {"eval --object procedural --controller hpn --model " + model + " --out /tmp/x", "controller, not hpn"},
      {"train controller --arch hpn --object any --out /tmp/x", "only ohpn reads the object"},
      {"train controller --arch ohpn --object any --object-seed 2000099 --out /tmp/x",
       "validation objects must lie below the training objects"},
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

// Images in the loop.
namespace hyperservo::cli_test {
namespace {

namespace fs = std::filesystem;
using test_support::scratchFolder;

TEST(EvalCommand, ImagesInTheLoopServoOnDetectedCorners) {
  const fs::path out = scratchFolder("hyperservo_eval_images");
  // PBVS on the poses PnP finds from the detections: a wrong observer fails it.
  const CommandResult r = hyperservo(
      "eval --object apriltag --controller pbvs-pnp --observer apriltag --scene lab --trials 2 "
      "--seed 3 --trajectories --progress none --out " +
      out.string());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const auto summary = nlohmann::json::parse(readFile(out / "summary.json"));
  EXPECT_EQ(summary["observer"], "apriltag");
  EXPECT_EQ(summary["scene"], "lab");
  EXPECT_EQ(summary["successes"], 2);
  // The controller saw the detections, not the exact projections.
  std::ifstream trajectory(out / "trajectories/0000.jsonl");
  std::string line;
  std::getline(trajectory, line);
  const auto step = nlohmann::json::parse(line);
  double difference = 0;
  for (std::size_t i = 0; i < step["s"].size(); ++i) {
    difference += std::abs(step["s"][i].get<double>() - step["s_observed"][i].get<double>());
  }
  EXPECT_GT(difference, 0.0);
  EXPECT_LT(difference, 8 * 1.0);
}

TEST(EvalCommand, RegisterDesiredCountsTheFramesRegisteredAgainstTheDesiredImage) {
  const fs::path out = scratchFolder("hyperservo_eval_register");
  const CommandResult r = hyperservo(
      "eval --object apriltag --controller pbvs-pnp --observer apriltag --scene lab --trials 2 "
      "--seed 3 --register-desired --progress none --out " +
      out.string());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const auto summary = nlohmann::json::parse(readFile(out / "summary.json"));
  EXPECT_EQ(summary["successes"], 2);
  EXPECT_TRUE(summary["register_to_desired"].get<bool>());
  const long observed = summary["observed_frames"], registered = summary["registered_frames"];
  EXPECT_GT(registered, 0);
  EXPECT_LT(registered, observed) << "the first frames are too far from the goal to register";
  EXPECT_EQ(summary["bridged_frames"], 0) << "the AprilTag observer misses no lab frame";
}

TEST(EvalCommand, TheShippedStageThreeModelsServoOnTheirOwnKeypointsAndRegistration) {
  // HPN-NC reads only the keypoints: a wrong observer or a wrong registration fails it.
  const fs::path out = scratchFolder("hyperservo_eval_neural");
  const std::string models = std::string(HYPERSERVO_SOURCE_DIR) + "/resources/models/e2e_unseen/";
  const CommandResult r =
      hyperservo("eval --object apriltag --controller hpn --model " + models +
                 "apriltag_hpn.hsm "
                 "--observer neural --observer-model " +
                 models +
                 "apriltag_observer.hsm "
                 "--scene unseen --register-desired --trials 2 --seed 3 --trajectories --progress none --out " +
                 out.string());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const auto summary = nlohmann::json::parse(readFile(out / "summary.json"));
  EXPECT_EQ(summary["successes"], 2);
  EXPECT_GT(summary["registered_frames"].get<long>(), 0);
  // Near the goal the controller's keypoints are the registered ones, within a pixel or two of the truth.
  std::ifstream trajectory(out / "trajectories/0000.jsonl");
  std::string line, acted, last;  // the final line is the end state, which no controller saw
  while (std::getline(trajectory, line)) acted = std::exchange(last, line);
  const auto step = nlohmann::json::parse(acted);
  double worst = 0;
  for (std::size_t i = 0; i < step["s"].size(); ++i) {
    worst = std::max(worst, std::abs(step["s"][i].get<double>() - step["s_observed"][i].get<double>()));
  }
  EXPECT_GT(worst, 0.0);
  EXPECT_LT(worst, 4.0);
}

TEST(EvalCommand, FailureFramesShowWhatTheObserverMadeOfEachFailedEpisode) {
  const fs::path out = scratchFolder("hyperservo_eval_failures");
  // Three steps are too few to converge: every episode fails with max_steps.
  ASSERT_EQ(hyperservo("eval --trials 1 --progress none --out " + (out / "gt").string()).exitCode, 0);
  auto protocol = nlohmann::json::parse(readFile(out / "gt/protocol.json"));
  protocol["max_steps"] = 3;
  std::ofstream(out / "short.json") << protocol.dump();
  const CommandResult r = hyperservo(
      "eval --object apriltag --controller pbvs --observer apriltag --scene lab --trials 2 --seed 3 "
      "--protocol " +
      (out / "short.json").string() + " --progress none --out " + (out / "run").string() + " --failure-frames " +
      (out / "frames").string());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  std::ifstream failures(out / "frames/failures.jsonl");
  int lines = 0;
  for (std::string line; std::getline(failures, line); ++lines) {
    const auto episode = nlohmann::json::parse(line);
    EXPECT_EQ(episode["index"], lines);
    EXPECT_EQ(episode["reason"], "max_steps");
    for (const char* frame : {"desired", "first", "last"}) {
      const auto& f = episode[frame];
      EXPECT_TRUE(f["found"].get<bool>()) << frame;
      EXPECT_LT(f["error_px"].get<double>(), 0.5) << frame;  // the AprilTag observer on a lab render
      const std::string stem = (out / "frames" / f["image"].get<std::string>()).replace_extension().string();
      EXPECT_TRUE(fs::exists(stem + ".png")) << stem;
      EXPECT_NE(readFile(stem + ".png"), readFile(stem + "_marked.png")) << "the marked frame shows the keypoints";
    }
  }
  EXPECT_EQ(lines, 2);
  const CommandResult noImages = hyperservo("eval --trials 1 --progress none --out " + (out / "x").string() +
                                            " --failure-frames " + (out / "y").string());
  EXPECT_EQ(noImages.exitCode, 2);
  EXPECT_NE(noImages.err.find("--failure-frames: the frames come from images in the loop"), std::string::npos)
      << noImages.err;
}

}  // namespace
}  // namespace hyperservo::cli_test
