// `hyperservo`: the workbench's command line. Every subcommand runs headless.

#include "commands.h"

#include "robot/robot.h"
#include "util/allocator.h"
#include "util/errors.h"

#include <cstring>
#include <exception>
#include <iostream>
#include <string>

namespace hyperservo::cli {

void printUsage() {
  std::cout <<
      "usage: hyperservo COMMAND [OPTIONS]\n"
      "\n"
      "commands:\n"
      "  eval     servo a simulated camera on seeded episodes and report SR, TS, RE, TE\n"
      "           --object NAME|FILE    apriltag, charging_port, toy_horse or a JSON file (apriltag)\n"
      "           --controller NAME     pbvs, pbvs-centroid, ibvs-current, ibvs-desired,\n"
      "                                 ibvs-mean, pbvs-pnp (pbvs)\n"
      "           --trials N (500)  --seed S (1)  --out DIR (required)\n"
      "           --episodes LIST       only these episodes of the seed, e.g. 38,64,70-72\n"
      "           --trajectories        also write DIR/trajectories/NNNN.jsonl\n"
      "           --noise-px SIGMA      Gaussian pixel noise on observed keypoints (0)\n"
      "           --lambda L            controller gain (0.4)\n"
      "           --camera FILE         camera JSON (resources/cameras/default.json)\n"
      "           --protocol sim|real|FILE  thresholds and ranges (sim)\n"
      "           --progress bar|jsonl|none\n"
      "           --model FILE          for the neural controllers hpn, fcn, densenet, ae\n"
      "           --observer gt|apriltag|neural [--observer-model FILE]  images in the loop (gt)\n"
      "           --scene lab|unseen    scene style of the rendered images (lab)\n"
      "           --backgrounds DIR     your own table images for unseen scenes\n"
      "           --failure-frames DIR  each failed episode's desired, first and last frames\n"
      "           --register-desired    near the goal, each frame's keypoints registered against\n"
      "                                 the desired image (Lucas-Kanade), not the observer's alone\n"
      "           --jobs N              episodes on N threads at once, the same results (1)\n"
      "           --shard I/N           only the I-th of N blocks of the episodes (0 <= I < N); `merge` joins them\n"
      "           --profile             where the time went, per stage, to stderr and DIR/profile.json\n"
      "  train controller   stage 1: DAgger imitation of a PBVS teacher (see the README)\n"
      "           --arch hpn|fcn|densenet|ae  --object NAME|FILE  --out RUN_DIR\n"
      "           [--teacher pbvs|pbvs-centroid[-scaled]|pbvs-scaled] [--epochs 100] [--steps-per-epoch 10000]\n"
      "           [--batches 500] [--batch-size 512] [--lr 1e-3] [--loss mse|relative] [--failure-steps 0] [--keypoint-noise-px 0]\n"
      "           [--eval-every 5] [--eval-trials 100] [--resume] [--init MODEL --desired-poses FILE]\n"
      "  train observer     stage 2: heatmap keypoint detector on labelled images\n"
      "           --dataset annotations.json [--images DIR] --object NAME|FILE --out RUN_DIR\n"
      "           [--count N] [--backbone light|resnet18] [--stride 4|8] [--epochs 60] [--batch-size 8] [--validate-every 1]\n"
      "           [--pretrained FILE] [--background-photos DIR] [--no-augment] [--augment-after-px 20] [--augment-by 0.3] [--augment-warmup 10] [--augment-warmup-batches 600] [--augment-turns 0] [--occluded-peak 0.4] [--lr-schedule cosine|constant] [--resume]\n"
      "  train e2e          stage 3: observer and controller fine-tuned together, end to end\n"
      "           --controller-model FILE --observer-model FILE --dataset annotations.json [--images DIR]\n"
      "           --object NAME|FILE [--robot sim|ur5-sim|ur://HOST[:PORT] [--script-port 30002]] [--scene unseen]\n"
      "           [--epochs 5] [--steps-per-epoch 2000]\n"
      "           [--iterations 500] [--nc-batch 512] [--no-batch 2] [--e2e-batch 1] [--lr 1e-4] [--beta 0.5]\n"
      "           [--e2e-weight 1] [--no-weight 1] [--nc-weight 1] [--teacher NAME] [--nc-loss mse|relative]\n"
      "           [--controller-lr 1e-5] [--nc-rehearsal-steps 10000] [--e2e-controller-share 1] [--count N]\n"
      "           [--motion-label-batch 0 (labels from the robot's motion per L_NO batch)]\n"
      "           [--backgrounds DIR] [--background-photos DIR]\n"
      "           --out RUN_DIR [--resume] [--progress jsonl]\n"
      "  info MODEL [--json]    architecture, parameter counts, object, camera, training command\n"
      "  bench    every controller on the same episodes: table.md and table.json\n"
      "           --object NAME|FILE --trials 500 --seed S [--models DIR] --out DIR [--jobs N] [--shard I/N]\n"
      "  render   synthetic labelled images: DIR/images/, annotations.json (COCO), poses.jsonl\n"
      "           --object NAME|FILE --count N --scene lab|unseen|plain --seed S --out DIR\n"
      "           [--camera FILE] [--backgrounds DIR] [--supersampling 1] [--shard I/N]\n"
      "           [--view-angles MIN:MAX]  cameras from all round, MIN to MAX degrees off the table's normal\n"
      "           [--rest-on -z|+z|-y|+y|-x|+x[,...]]  the object's face on the table, one of the list per image (-z)\n"
      "  merge    the shards of one eval, bench or render run (--shard I/N) into the files one run writes\n"
      "           DIR... --out DIR\n"
      "  detect   keypoints and PnP pose cMo of the object in one image\n"
      "           --observer gt|apriltag|neural [--model FILE] --object NAME|FILE --image FILE [--camera FILE]\n"
      "           [--camera-pose FILE (gt)] [--views 8 (neural)] [--json]; exit 1 when the object is not found\n"
      "           or --dataset annotations.json [--images DIR]: per-keypoint error on a labelled set\n"
      "  servo    the live loop at 10 Hz: image -> observer -> controller -> robot\n"
      "           --robot sim|ur://HOST[:RTDE_PORT] [--script-port 30002] --camera sim|v4l2:N|file:PATH|folder:PATH\n"
      "           --object NAME|FILE --controller NAME [--model FILE] [--observer gt|apriltag|neural]\n"
      "           [--observer-model FILE] [--desired-pose FILE | --desired-image FILE [--register-desired]] [--seed S --episode I]\n"
      "           [--steps 600] [--rate 10] [--lambda 0.4] [--intrinsics FILE] [--hand-eye FILE]\n"
      "           [--scene lab|unseen] [--out DIR]; exit 0 converged, 1 not, 130 Ctrl-C (robot stopped)\n"
      "  emulate-ur   a UR controller on loopback: RTDE, URScript and Dashboard, backed by the simulated UR5\n"
      "           [--host 127.0.0.1] [--rtde-port 30004] [--script-port 30002] [--dashboard-port 29999] [--object NAME] [--seed S --episode I]\n"
      "           faults: [--drop-after S] [--protective-stop-after S] [--delay-ms D] [--stale-after S]\n"
      "           [--inputs-in-use NAME,...] [--duration S] [--quiet]\n"
      "  calibrate camera    intrinsics from chessboard images -> camera JSON\n"
      "           --images DIR --board 9x6 (inner corners) --square 0.025 (m) --out camera.json\n"
      "  calibrate hand-eye  eMc from flange poses and views of a fixed chessboard\n"
      "           --images DIR --poses FILE.jsonl ({\"image\", \"bMe\" | \"tcp_pose\"} per line)\n"
      "           --intrinsics camera.json --board 9x6 --square 0.025\n"
      "           [--method tsai|park|horaud|andreff|daniilidis] --out hand_eye.json (for servo --hand-eye)\n"
      "  gui      the workbench (also: hyperservo with no arguments)\n"
      "           [--project DIR | --sample]  a project folder, or the sample in ~/HyperServo\n"
      "           [--headless --screenshot DIR]  one PNG per page, no display needed\n"
      "\n"
      "exit codes: 0 done, 1 failure, 2 bad input, 130 stopped\n";
}

}  // namespace hyperservo::cli

int main(int argc, char** argv) {
  using namespace hyperservo;
  keepFreedMemoryInTheHeap();
  if (argc < 2) {
    // No arguments: the workbench (or, without a display, a hint and exit 2).
    try {
      return cli::runGui(0, argv + 1);
    } catch (const std::exception& e) {
      std::cerr << "hyperservo: " << e.what() << "\n";
      return 1;
    }
  }
  if (!std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h") ||
      !std::strcmp(argv[1], "help")) {
    cli::printUsage();
    return 0;
  }
  const std::string command = argv[1];
  try {
    if (command == "eval") return cli::runEval(argc - 2, argv + 2);
    if (command == "train") return cli::runTrain(argc - 2, argv + 2);
    if (command == "info") return cli::runInfo(argc - 2, argv + 2);
    if (command == "bench") return cli::runBench(argc - 2, argv + 2);
    if (command == "gui") return cli::runGui(argc - 2, argv + 2);
    if (command == "render") return cli::runRender(argc - 2, argv + 2);
    if (command == "detect") return cli::runDetect(argc - 2, argv + 2);
    if (command == "emulate-ur") return cli::runEmulateUr(argc - 2, argv + 2);
    if (command == "servo") return cli::runServo(argc - 2, argv + 2);
    if (command == "calibrate") return cli::runCalibrate(argc - 2, argv + 2);
    if (command == "merge") return cli::runMerge(argc - 2, argv + 2);
    std::cerr << "hyperservo: unknown command \"" << command << "\"; see hyperservo --help\n";
    return 2;
  } catch (const InputError& e) {
    std::cerr << "hyperservo " << command << ": " << e.what() << "\n";
    return 2;
  } catch (const RobotError& e) {
    std::cerr << "hyperservo " << command << ": robot: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "hyperservo " << command << ": error: " << e.what() << "\n";
    return 1;
  }
}
