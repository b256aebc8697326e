// `hyperservo render`, `detect` and `eval --observer` as a user runs them.

#include "cli_runner.h"
#include "scratch_folder.h"

#include "data/annotations.h"
#include "scene/object_model.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include <fstream>
#include <utility>
#include <vector>

namespace hyperservo::cli_test {
namespace {

namespace fs = std::filesystem;

using test_support::scratchFolder;

TEST(RenderCommand, WritesImagesCocoAndPoses) {
  const fs::path out = scratchFolder("hyperservo_render");
  const CommandResult r =
      hyperservo("render --object apriltag --count 6 --scene unseen --seed 4 --progress none --out " + out.string());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const AnnotationSet set =
      AnnotationSet::loadCoco((out / "annotations.json").string(), ObjectModel::loadByNameOrPath("apriltag"));
  EXPECT_EQ(set.size(), 6);
  EXPECT_EQ(set.labeledImages(), 6);
  for (int i = 0; i < set.size(); ++i) EXPECT_TRUE(fs::exists(out / "images" / set.image(i).file));
  std::ifstream poses(out / "poses.jsonl");
  int lines = 0;
  for (std::string line; std::getline(poses, line); ++lines) EXPECT_EQ(nlohmann::json::parse(line)["oMc"].size(), 16u);
  EXPECT_EQ(lines, 6);
  EXPECT_TRUE(fs::exists(out / "camera.json"));
}

TEST(RenderCommand, ViewsFromAllRoundOverTheFacesAskedAndClearErrorsForBadOnes) {
  const fs::path out = scratchFolder("hyperservo_render_all_round");
  const CommandResult r = hyperservo(
      "render --object toy_horse --count 4 --scene plain --seed 2 --rest-on -y,-z --view-angles 50:70"
      " --progress none --out " +
      out.string());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  std::ifstream poses(out / "poses.jsonl");
  int lines = 0;
  for (std::string line; std::getline(poses, line); ++lines) {
    const auto j = nlohmann::json::parse(line);
    EXPECT_EQ(j["resting_face"].size(), 3u);
    // Off the normal of the table under that face, measured to the centroid (the camera looks within 2 cm of it).
    EXPECT_GT(j["off_table_normal_deg"].get<double>(), 40.0);
    EXPECT_LT(j["off_table_normal_deg"].get<double>(), 80.0);
  }
  EXPECT_EQ(lines, 4);
  for (const auto& [flags, named] : std::vector<std::pair<std::string, std::string>>{
           {"--view-angles 70", "--view-angles: expected MIN:MAX"},
           {"--view-angles 10:95", "--view-angles: expected MIN:MAX"},
           {"--view-angles a:20", "--view-angles: expected MIN:MAX"},
           {"--rest-on -y,up", "--rest-on: expected a list of -z, +z, -y, +y, -x, +x"},
           {"--rest-on -y", "--rest-on -y needs --view-angles MIN:MAX"}}) {
    const fs::path bad = scratchFolder("hyperservo_render_bad");
    const CommandResult e =
        hyperservo("render --object toy_horse --count 1 --progress none " + flags + " --out " + bad.string());
    EXPECT_EQ(e.exitCode, 2) << flags;
    EXPECT_NE(e.err.find(named), std::string::npos) << e.err;
    EXPECT_FALSE(fs::exists(bad / "annotations.json")) << flags;
  }
}

TEST(DetectCommand, FindsTheRenderedTagAndItsPose) {
  const fs::path out = scratchFolder("hyperservo_detect");
  ASSERT_EQ(hyperservo("render --object apriltag --count 2 --scene lab --seed 9 --progress none --out " + out.string())
                .exitCode,
            0);
  const CommandResult r =
      hyperservo("detect --observer apriltag --object apriltag --json --image " + (out / "images/00000.png").string());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_TRUE(j["found"].get<bool>());
  ASSERT_EQ(j["keypoints"].size(), 4u);
  // The detection agrees with the label written by render.
  const AnnotationSet set =
      AnnotationSet::loadCoco((out / "annotations.json").string(), ObjectModel::loadByNameOrPath("apriltag"));
  for (int k = 0; k < 4; ++k) {
    EXPECT_NEAR(j["keypoints"][k]["u"].get<double>(), set.image(0).keypoints[k].u, 0.75);
    EXPECT_NEAR(j["keypoints"][k]["v"].get<double>(), set.image(0).keypoints[k].v, 0.75);
    EXPECT_EQ(j["keypoints"][k]["state"], "visible");
  }
  ASSERT_EQ(j["cMo"].size(), 16u);
  // The ground-truth observer at the pose from poses.jsonl gives the same keypoints.
  std::ifstream poses(out / "poses.jsonl");
  std::string line;
  std::getline(poses, line);
  std::ofstream(out / "pose.json") << line;
  const CommandResult gt =
      hyperservo("detect --observer gt --object apriltag --json --image " + (out / "images/00000.png").string() +
                 " --camera-pose " + (out / "pose.json").string());
  ASSERT_EQ(gt.exitCode, 0) << gt.err;
  EXPECT_NEAR(nlohmann::json::parse(gt.out)["keypoints"][2]["u"].get<double>(), set.image(0).keypoints[2].u, 1e-9);
}

// The cells of one CSV line.
std::vector<std::string> cells(const std::string& line) {
  std::vector<std::string> out(1);
  for (char c : line) {
    if (c == ',')
      out.emplace_back();
    else
      out.back() += c;
  }
  return out;
}

TEST(DetectCommand, EveryFrameOfAFolderAndAVideoAsJsonLinesAndDeepLabCutCsv) {
  const fs::path dir = scratchFolder("hyperservo_detect_frames");
  ASSERT_EQ(hyperservo("render --object apriltag --count 4 --scene lab --seed 21 --progress none --out " + dir.string())
                .exitCode,
            0);
  const ObjectModel tag = ObjectModel::loadByNameOrPath("apriltag");
  const AnnotationSet truth = AnnotationSet::loadCoco((dir / "annotations.json").string(), tag);

  const CommandResult folder =
      hyperservo("detect --observer apriltag --object apriltag --images " + (dir / "images").string() +
                 " --progress none --out " + (dir / "folder").string());
  ASSERT_EQ(folder.exitCode, 0) << folder.err;
  std::ifstream jsonl(dir / "folder.jsonl");
  int frames = 0;
  for (std::string line; std::getline(jsonl, line); ++frames) {
    const auto j = nlohmann::json::parse(line);
    EXPECT_EQ(j["frame"], frames);
    ASSERT_TRUE(j["found"].get<bool>()) << line;
    const AnnotatedImage& labels =
        truth.image(truth.indexOf(fs::path(j["image"].get<std::string>()).filename().string()));
    for (int k = 0; k < 4; ++k) EXPECT_NEAR(j["keypoints"][k]["u"].get<double>(), labels.keypoints[k].u, 0.75);
  }
  EXPECT_EQ(frames, 4);
  // DeepLabCut's layout: scorer, bodyparts, coords rows, then a row per frame.
  std::ifstream csv(dir / "folder.csv");
  std::vector<std::vector<std::string>> rows;
  for (std::string line; std::getline(csv, line);) rows.push_back(cells(line));
  ASSERT_EQ(rows.size(), 3u + 4u);
  EXPECT_EQ(rows[0][0], "scorer");
  EXPECT_EQ(rows[1][0], "bodyparts");
  EXPECT_EQ(rows[1][1], "corner_1");
  EXPECT_EQ(rows[1][4], "corner_2");
  EXPECT_EQ(rows[2][1] + rows[2][2] + rows[2][3], "xylikelihood");
  EXPECT_EQ(rows[3][0], "00000.png");
  EXPECT_NEAR(std::stod(rows[3][4]), truth.image(0).keypoints[1].u, 0.75);
  EXPECT_EQ(rows[3][3], "1");

  // The same frames as a video: MJPEG in AVI, which OpenCV writes and reads itself.
  cv::VideoWriter writer((dir / "frames.avi").string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10,
                         cv::Size(640, 480));
  ASSERT_TRUE(writer.isOpened());
  for (int i = 0; i < 4; ++i) writer.write(cv::imread((dir / "images" / truth.image(i).file).string()));
  writer.release();
  const CommandResult video =
      hyperservo("detect --observer apriltag --object apriltag --video " + (dir / "frames.avi").string() +
                 " --progress none --out " + (dir / "video.jsonl").string());
  ASSERT_EQ(video.exitCode, 0) << video.err;
  std::ifstream videoLines(dir / "video.jsonl");
  int videoFrames = 0, found = 0;
  for (std::string line; std::getline(videoLines, line); ++videoFrames)
    found += nlohmann::json::parse(line)["found"].get<bool>();
  EXPECT_EQ(videoFrames, 4);
  EXPECT_EQ(found, 4);
  EXPECT_TRUE(fs::exists(dir / "video.csv"));

  expectRefused({{"detect --observer apriltag --object apriltag --images " + (dir / "images").string(),
                  "--out: required with --images"},
                 {"detect --observer gt --object apriltag --images " + (dir / "images").string() + " --out " +
                      (dir / "x").string(),
                  "--observer gt: needs a camera pose per frame"},
                 {"detect --observer apriltag --object apriltag --video " + (dir / "none.avi").string() + " --out " +
                      (dir / "x").string(),
                  "none.avi: no such file"}});
}

TEST(DetectCommand, ScoresALabelledSetImageByImage) {
  const fs::path dir = scratchFolder("hyperservo_detect_set");
  ASSERT_EQ(hyperservo("render --object apriltag --count 2 --scene lab --seed 9 --progress none --out " +
                       (dir / "tags").string())
                .exitCode,
            0);
  ASSERT_EQ(
      hyperservo("render --object charging_port --count 1 --scene lab --progress none --out " + (dir / "port").string())
          .exitCode,
      0);
  // The second labelled image now shows no tag.
  fs::copy_file(dir / "port/images/00000.png", dir / "tags/images/00001.png", fs::copy_options::overwrite_existing);
  const CommandResult r = hyperservo("detect --observer apriltag --object apriltag --json --dataset " +
                                     (dir / "tags/annotations.json").string());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["images"], 2);
  EXPECT_EQ(j["found"], 1);
  ASSERT_EQ(j["per_image"].size(), 2u);
  EXPECT_EQ(j["per_image"][0]["file"], "00000.png");
  EXPECT_TRUE(j["per_image"][0]["found"].get<bool>());
  EXPECT_LT(j["per_image"][0]["mean_error_px"].get<double>(), 0.75);
  EXPECT_NEAR(j["per_image"][0]["mean_error_px"].get<double>(), j["mean_error_px"].get<double>(), 1e-9);
  EXPECT_EQ(j["per_image"][1]["file"], "00001.png");
  EXPECT_FALSE(j["per_image"][1]["found"].get<bool>());
  EXPECT_FALSE(j["per_image"][1]["message"].get<std::string>().empty());
  EXPECT_EQ(j["keypoints"][0]["scored"], 1);

  // Corner 1 labelled occluded everywhere: no error to report for it, and the
  // AprilTag observer, which sees every corner it finds, agrees with no occluded label.
  auto coco = nlohmann::json::parse(readFile(dir / "tags/annotations.json"));
  for (auto& annotation : coco["annotations"]) annotation["keypoints"][2] = 1;
  std::ofstream(dir / "tags/occluded.json") << coco.dump();
  const CommandResult o =
      hyperservo("detect --observer apriltag --object apriltag --json --dataset " +
                 (dir / "tags/occluded.json").string() + " --images " + (dir / "tags/images").string());
  ASSERT_EQ(o.exitCode, 0) << o.err;
  const auto k = nlohmann::json::parse(o.out);
  EXPECT_TRUE(k["keypoints"][0]["mean_error_px"].is_null());
  EXPECT_EQ(k["keypoints"][0]["scored"], 0);
  EXPECT_EQ(k["keypoints"][1]["scored"], 1);
  EXPECT_EQ(k["occluded_labels"], 1);  // in the one image where the tag was found
  EXPECT_EQ(k["occluded_agreed"], 0);
  EXPECT_LT(k["occluded_mean_error_px"].get<double>(), 0.75);  // still placed where the label is
  EXPECT_EQ(k["visible_labels"], 3);
  EXPECT_EQ(k["visible_called_occluded"], 0);
  EXPECT_TRUE(j["occluded_mean_error_px"].is_null());  // no occluded label at all
}

TEST(DetectCommand, NoObjectExitsNonZeroAndBadInputIsNamed) {
  const fs::path dir = scratchFolder("hyperservo_detect_bad");
  ASSERT_EQ(
      hyperservo("render --object charging_port --count 1 --scene lab --progress none --out " + dir.string()).exitCode,
      0);
  const CommandResult none =
      hyperservo("detect --observer apriltag --object apriltag --image " + (dir / "images/00000.png").string());
  EXPECT_EQ(none.exitCode, 1);
  EXPECT_NE(none.err.find("not found"), std::string::npos) << none.err;
  std::ofstream(dir / "text.png") << "not an image";
  fs::create_directories(dir / "small");
  ASSERT_EQ(
      hyperservo("render --object apriltag --count 1 --progress none --camera " + std::string(HYPERSERVO_SOURCE_DIR) +
                 "/tests/app/data/camera_320x240.json --out " + (dir / "small").string())
          .exitCode,
      0);
  expectRefused({
      {"detect --object apriltag --image " + (dir / "missing.png").string(), "missing.png: no such image file"},
      {"detect --object apriltag --image " + (dir / "text.png").string(), "text.png: not a readable image"},
      {"detect --object apriltag --image " + dir.string(), "is a folder"},
      {"detect --object apriltag --image " + (dir / "small/images/00000.png").string(),
       "image is 320x240, the camera is 640x480"},
      {"detect --observer apriltag --object charging_port --image " + (dir / "images/00000.png").string(),
       "is not an AprilTag"},
      {"detect --observer gt --object apriltag --image " + (dir / "images/00000.png").string(), "needs --camera-pose"},
      {"detect --observer sift --object apriltag --image " + (dir / "images/00000.png").string(),
       "unknown observer \"sift\""},
      {"detect --observer apriltag --views 2 --object apriltag --image " + (dir / "images/00000.png").string(),
       "--views: only the neural observer"},
      {"detect --observer neural --model " + std::string(HYPERSERVO_SOURCE_DIR) +
           "/resources/models/apriltag_observer.hsm --views 9 --object apriltag --image " +
           (dir / "images/00000.png").string(),
       "--views: Value 9 not in range 1 to 8"},
      {"render --object apriltag --count 1 --scene mars --out " + (dir / "x").string(),
       "--scene: mars not in {lab,unseen,plain}"},
      {"eval --controller pbvs --scene unseen --trials 1 --out " + (dir / "e").string(), "only with an image observer"},
      {"eval --controller pbvs --register-desired --trials 1 --out " + (dir / "e").string(),
       "--register-desired: registers images against the desired image; give --observer apriltag|neural"},
  });
}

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

TEST(InfoCommand, DescribesTheShippedObserver) {
  const CommandResult r =
      hyperservo(std::string("info ") + HYPERSERVO_SOURCE_DIR + "/resources/models/apriltag_observer.hsm");
  EXPECT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.out.find("light backbone"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("hyperservo train observer"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("corner_1 corner_2 corner_3 corner_4"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace hyperservo::cli_test
