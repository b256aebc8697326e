// `hyperservo camera convert`: camera intrinsics between our JSON and the
// files of OpenCV, ROS and ViSP. Every --camera and --intrinsics flag also
// reads those files directly.

#include "commands.h"

#include "geometry/camera_files.h"
#include "util/errors.h"

#include <filesystem>
#include <iostream>

namespace hyperservo::cli {

namespace {

struct ConvertOptions {
  std::string in;
  std::string out;
  std::string format = "auto";
};

CameraFormat outputFormat(const ConvertOptions& o) {
  if (o.format != "auto") return *parseCameraFormat(o.format);
  if (const std::optional<CameraFormat> format = cameraFormatForOutput(o.out)) return *format;
  throw InputError("--out: " + o.out + ": cannot tell the format from \"" +
                   std::filesystem::path(o.out).extension().string() +
                   "\"; give --format json|opencv-yaml|opencv-xml|ros|visp");
}

int runConvert(const ConvertOptions& o) {
  const CameraModel camera = CameraModel::load(o.in);
  const CameraFormat format = outputFormat(o);
  for (const std::string& note : saveCameraFile(camera, o.out, format))
    std::cerr << "hyperservo camera convert: " << note << "\n";
  std::cout << nlohmann::json{{"in", o.in},
                              {"out", o.out},
                              {"format", cameraFormatName(format)},
                              {"camera", camera.toJsonObject()}}
                   .dump()
            << std::endl;
  return 0;
}

}  // namespace

void declareCamera(CommandLine& cli) {
  CLI::App* camera =
      addCommandGroup(cli, "camera", "camera intrinsics files: ours, OpenCV's, ROS's and ViSP's", "expected convert");
  auto o = std::make_shared<ConvertOptions>();
  CLI::App* convert = camera->add_subcommand(
      "convert",
      "read a camera file (our JSON, OpenCV YAML/XML, ROS camera_info YAML, ViSP XML) and write it in another format");
  convert->add_option("in", o->in, "the camera file to read; its format is told from its name and content")->required();
  convert->add_option("--out", o->out, "the file to write: .json ours, .yml OpenCV YAML, .yaml ROS, .xml OpenCV XML")
      ->required();
  convert->add_option("--format", o->format, "the output format, when the name does not say it (ViSP's XML: visp)")
      ->check(CLI::IsMember({"auto", "json", "opencv-yaml", "opencv-xml", "ros", "visp"}));
  cli.onRun(convert, [o] { return runConvert(*o); });
}

}  // namespace hyperservo::cli
