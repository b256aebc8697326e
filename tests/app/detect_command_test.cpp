// `hyperservo detect` as a user runs it: one image, a folder, a video, a labelled set scored.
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

}  // namespace
}  // namespace hyperservo::cli_test
