#include "geometry/camera_files.h"

#include "util/errors.h"
#include "util/json_io.h"

#include <opencv2/core.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <regex>
#include <sstream>

namespace hyperservo {

namespace {

std::string lowerExtension(const std::string& path) {
  std::string extension = std::filesystem::path(path).extension().string();
  for (char& c : extension) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return extension;
}

// Checks what every format must give, naming the file and the field.
CameraModel checked(CameraModel model, const std::string& path) {
  auto fail = [&](const std::string& field, double value, const std::string& why) {
    std::ostringstream text;
    text << path << ": " << field << ": " << why << ", got " << value;
    throw InputError(text.str());
  };
  if (model.width <= 0) fail("image width", model.width, "expected a positive whole number");
  if (model.height <= 0) fail("image height", model.height, "expected a positive whole number");
  if (!(model.fx > 0) || !std::isfinite(model.fx)) fail("fx", model.fx, "expected a positive focal length in pixels");
  if (!(model.fy > 0) || !std::isfinite(model.fy)) fail("fy", model.fy, "expected a positive focal length in pixels");
  if (!std::isfinite(model.cx)) fail("cx", model.cx, "expected a number");
  if (!std::isfinite(model.cy)) fail("cy", model.cy, "expected a number");
  for (double d : model.distortion)
    if (!std::isfinite(d)) fail("distortion", d, "expected finite coefficients");
  return model;
}

// ---- OpenCV FileStorage -------------------------------------------------

cv::FileNode firstNode(const cv::FileStorage& fs, const std::vector<const char*>& names) {
  for (const char* name : names) {
    const cv::FileNode node = fs[name];
    if (!node.empty()) return node;
  }
  return cv::FileNode();
}

CameraModel loadOpenCv(const std::string& path) {
  cv::FileStorage fs;
  try {
    fs.open(path, cv::FileStorage::READ);
  } catch (const cv::Exception& e) {
    throw InputError(path + ": not a readable OpenCV FileStorage file (" + e.msg + ")");
  }
  if (!fs.isOpened()) throw InputError(path + ": not a readable OpenCV FileStorage file");
  CameraModel model;
  cv::Mat cameraMatrix, distortion;
  const cv::FileNode kNode = firstNode(fs, {"camera_matrix", "cameraMatrix", "K"});
  if (kNode.empty()) throw InputError(path + ": camera_matrix: missing field (also looked for cameraMatrix and K)");
  try {
    kNode >> cameraMatrix;
  } catch (const cv::Exception&) {
    throw InputError(path + ": camera_matrix: expected a 3x3 matrix");
  }
  if (cameraMatrix.rows != 3 || cameraMatrix.cols != 3)
    throw InputError(path + ": camera_matrix: expected a 3x3 matrix");
  cameraMatrix.convertTo(cameraMatrix, CV_64F);
  model.fx = cameraMatrix.at<double>(0, 0), model.fy = cameraMatrix.at<double>(1, 1),
  model.cx = cameraMatrix.at<double>(0, 2), model.cy = cameraMatrix.at<double>(1, 2);
  const cv::FileNode dNode = firstNode(fs, {"distortion_coefficients", "distCoeffs", "dist_coeffs", "D"});
  if (!dNode.empty()) {
    try {
      dNode >> distortion;
    } catch (const cv::Exception&) {
      throw InputError(path + ": distortion_coefficients: expected a matrix of 4, 5 or more numbers");
    }
    distortion.convertTo(distortion, CV_64F);
    const int count = static_cast<int>(distortion.total());
    if (count != 0 && count < 4)
      throw InputError(path + ": distortion_coefficients: expected 4, 5 or more numbers, got " + std::to_string(count));
    for (int i = 0; i < std::min(count, 5); ++i)
      model.distortion[static_cast<std::size_t>(i)] = distortion.at<double>(i);
    for (int i = 5; i < count; ++i) {
      if (distortion.at<double>(i) != 0.0) {
        throw InputError(
            path + ": distortion_coefficients: " + std::to_string(count) +
            " coefficients with the rational or thin-prism terms set; HyperServo's model has k1, k2, p1, p2, k3");
      }
    }
  }
  const cv::FileNode widthNode = firstNode(fs, {"image_width", "imageWidth", "width"});
  const cv::FileNode heightNode = firstNode(fs, {"image_height", "imageHeight", "height"});
  if (widthNode.empty()) throw InputError(path + ": image_width: missing field (the image size is needed)");
  if (heightNode.empty()) throw InputError(path + ": image_height: missing field (the image size is needed)");
  model.width = static_cast<int>(widthNode.real()), model.height = static_cast<int>(heightNode.real());
  return checked(model, path);
}

std::string saveOpenCv(const CameraModel& model, const std::string& path, CameraFormat format) {
  // FileStorage writes into memory; the file itself goes through the atomic writer.
  cv::FileStorage fs(format == CameraFormat::OpenCvXml ? ".xml" : ".yml",
                     cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
  fs << "image_width" << model.width << "image_height" << model.height;
  fs << "camera_matrix" << cv::Mat(cv::Matx33d(model.fx, 0, model.cx, 0, model.fy, model.cy, 0, 0, 1));
  fs << "distortion_coefficients" << cv::Mat(cv::Matx<double, 5, 1>(model.distortion.data()));
  (void)path;
  return fs.releaseAndGetString();
}

// ---- ROS camera_info YAML ----------------------------------------------

// The numbers of "KEY: {rows, cols, data: [...]}" or its block form, in the
// subset of YAML that ROS's camera_calibration writes.
std::vector<double> rosMatrix(const std::string& text, const std::string& key, const std::string& path) {
  const std::regex block(key + R"(\s*:[\s\S]*?data\s*:\s*\[([^\]]*)\])");
  std::smatch match;
  if (!std::regex_search(text, match, block))
    throw InputError(path + ": " + key + ": missing field (expected rows, cols and data: [...])");
  std::vector<double> values;
  std::stringstream items(match[1].str());
  std::string item;
  while (std::getline(items, item, ',')) {
    const auto first = item.find_first_not_of(" \t\r\n");
    if (first == std::string::npos) continue;
    try {
      std::size_t used = 0;
      values.push_back(std::stod(item.substr(first), &used));
    } catch (const std::exception&) {
      throw InputError(path + ": " + key + ".data: expected numbers, got \"" + item.substr(first) + "\"");
    }
  }
  return values;
}

int rosInteger(const std::string& text, const std::string& key, const std::string& path) {
  std::smatch match;
  if (!std::regex_search(text, match, std::regex("(^|\\n)" + key + R"(\s*:\s*([0-9]+))"))) {
    throw InputError(path + ": " + key + ": missing field");
  }
  return std::stoi(match[2].str());
}

CameraModel loadRos(const std::string& path, const std::string& raw) {
  // Comments out, so that a commented-out line cannot be read.
  const std::string text = std::regex_replace(raw, std::regex("#[^\\n]*"), "");
  CameraModel model;
  model.width = rosInteger(text, "image_width", path);
  model.height = rosInteger(text, "image_height", path);
  const std::vector<double> cameraMatrix = rosMatrix(text, "camera_matrix", path);
  if (cameraMatrix.size() != 9)
    throw InputError(path + ": camera_matrix.data: expected 9 numbers, got " + std::to_string(cameraMatrix.size()));
  model.fx = cameraMatrix[0], model.cx = cameraMatrix[2], model.fy = cameraMatrix[4], model.cy = cameraMatrix[5];
  std::smatch match;
  if (std::regex_search(text, match, std::regex(R"(distortion_model\s*:\s*["']?([A-Za-z_]+))"))) {
    const std::string name = match[1].str();
    if (name != "plumb_bob" && name != "rational_polynomial") {
      throw InputError(path + ": distortion_model: \"" + name +
                       "\" is not supported (plumb_bob or rational_polynomial with zero rational terms)");
    }
  }
  if (std::regex_search(text, std::regex(R"(distortion_coefficients\s*:)"))) {
    const std::vector<double> distortion = rosMatrix(text, "distortion_coefficients", path);
    for (std::size_t i = 0; i < std::min<std::size_t>(distortion.size(), 5); ++i) model.distortion[i] = distortion[i];
    for (std::size_t i = 5; i < distortion.size(); ++i) {
      if (distortion[i] != 0.0)
        throw InputError(
            path + ": distortion_coefficients: the rational terms are set; HyperServo's model has k1, k2, p1, p2, k3");
    }
  }
  return checked(model, path);
}

std::string number(double value) {
  char text[40];
  std::snprintf(text, sizeof text, "%.10g", value);
  return text;
}

std::string saveRos(const CameraModel& model) {
  std::ostringstream out;
  out << "image_width: " << model.width << "\nimage_height: " << model.height << "\ncamera_name: hyperservo\n"
      << "camera_matrix:\n  rows: 3\n  cols: 3\n  data: [" << number(model.fx) << ", 0, " << number(model.cx) << ", 0, "
      << number(model.fy) << ", " << number(model.cy) << ", 0, 0, 1]\n"
      << "distortion_model: plumb_bob\ndistortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [";
  for (std::size_t i = 0; i < 5; ++i) out << (i ? ", " : "") << number(model.distortion[i]);
  out << "]\nrectification_matrix:\n  rows: 3\n  cols: 3\n  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n"
      << "projection_matrix:\n  rows: 3\n  cols: 4\n  data: [" << number(model.fx) << ", 0, " << number(model.cx)
      << ", 0, 0, " << number(model.fy) << ", " << number(model.cy) << ", 0, 0, 0, 1, 0]\n";
  return out.str();
}

// ---- ViSP XML ------------------------------------------------------------

std::string xmlValue(const std::string& block, const std::string& tag) {
  std::smatch match;
  if (!std::regex_search(block, match, std::regex("<" + tag + R"(>\s*([^<]*?)\s*</)" + tag + ">"))) return "";
  return match[1].str();
}

double xmlNumber(const std::string& block, const std::string& tag, const std::string& path) {
  const std::string text = xmlValue(block, tag);
  if (text.empty()) throw InputError(path + ": " + tag + ": missing field");
  try {
    std::size_t used = 0;
    const double value = std::stod(text, &used);
    if (used != text.size()) throw std::invalid_argument(text);
    return value;
  } catch (const std::exception&) {
    throw InputError(path + ": " + tag + ": expected a number, got \"" + text + "\"");
  }
}

CameraModel loadVisp(const std::string& path, const std::string& text) {
  std::smatch camera;
  if (!std::regex_search(text, camera, std::regex(R"(<camera>([\s\S]*?)</camera>)"))) {
    throw InputError(path + ": camera: missing field (not a ViSP camera file: expected <root><camera>...)");
  }
  const std::string body = camera[1].str();
  CameraModel model;
  model.width = static_cast<int>(xmlNumber(body, "image_width", path));
  model.height = static_cast<int>(xmlNumber(body, "image_height", path));
  // One <model> per projection type; the one with distortion when given, since
  // its kud is OpenCV's k1 (u = u0 + px x (1 + kud r^2)).
  std::string without, with;
  const std::regex modelPattern(R"(<model>([\s\S]*?)</model>)");
  for (std::sregex_iterator it(body.begin(), body.end(), modelPattern), end; it != end; ++it) {
    const std::string modelXml = (*it)[1].str();
    const std::string type = xmlValue(modelXml, "type");
    if (type == "perspectiveProjWithoutDistortion")
      without = modelXml;
    else if (type == "perspectiveProjWithDistortion")
      with = modelXml;
    else
      throw InputError(path + ": model.type: \"" + type +
                       "\" is not supported (perspectiveProjWithoutDistortion or perspectiveProjWithDistortion)");
  }
  const std::string& chosen = !with.empty() ? with : without;
  if (chosen.empty()) throw InputError(path + ": model: missing field");
  model.fx = xmlNumber(chosen, "px", path), model.fy = xmlNumber(chosen, "py", path);
  model.cx = xmlNumber(chosen, "u0", path), model.cy = xmlNumber(chosen, "v0", path);
  if (!with.empty()) model.distortion[0] = xmlNumber(with, "kud", path);
  return checked(model, path);
}

std::string saveVisp(const CameraModel& model, std::vector<std::string>& dropped) {
  for (std::size_t i = 1; i < 5; ++i) {
    if (model.distortion[i] != 0.0) {
      dropped.push_back("ViSP's XML holds one radial coefficient (kud = k1): k2, p1, p2 and k3 were left out");
      break;
    }
  }
  std::ostringstream out;
  out << "<?xml version=\"1.0\"?>\n<root>\n  <camera>\n    <name>Camera</name>\n"
      << "    <image_width>" << model.width << "</image_width>\n    <image_height>" << model.height
      << "</image_height>\n"
      << "    <model>\n      <type>perspectiveProjWithoutDistortion</type>\n      <px>" << number(model.fx)
      << "</px>\n      <py>" << number(model.fy) << "</py>\n      <u0>" << number(model.cx) << "</u0>\n      <v0>"
      << number(model.cy) << "</v0>\n    </model>\n";
  if (model.hasDistortion()) {
    // kdu maps distorted to undistorted; -kud is its first-order inverse.
    out << "    <model>\n      <type>perspectiveProjWithDistortion</type>\n      <px>" << number(model.fx)
        << "</px>\n      <py>" << number(model.fy) << "</py>\n      <u0>" << number(model.cx) << "</u0>\n      <v0>"
        << number(model.cy) << "</v0>\n      <kud>" << number(model.distortion[0]) << "</kud>\n      <kdu>"
        << number(-model.distortion[0]) << "</kdu>\n    </model>\n";
  }
  out << "  </camera>\n</root>\n";
  return out.str();
}

}  // namespace

std::optional<CameraFormat> parseCameraFormat(const std::string& text) {
  if (text == "json") return CameraFormat::Json;
  if (text == "opencv-yaml") return CameraFormat::OpenCvYaml;
  if (text == "opencv-xml") return CameraFormat::OpenCvXml;
  if (text == "ros") return CameraFormat::Ros;
  if (text == "visp") return CameraFormat::Visp;
  return std::nullopt;
}

std::string cameraFormatName(CameraFormat format) {
  switch (format) {
    case CameraFormat::Json:
      return "json";
    case CameraFormat::OpenCvYaml:
      return "opencv-yaml";
    case CameraFormat::OpenCvXml:
      return "opencv-xml";
    case CameraFormat::Ros:
      return "ros";
    case CameraFormat::Visp:
      return "visp";
  }
  return "json";
}

CameraFormat detectCameraFormat(const std::string& path, const std::string& text) {
  const std::string extension = lowerExtension(path);
  if (extension == ".yaml" || extension == ".yml")
    return text.rfind("%YAML", 0) == 0 ? CameraFormat::OpenCvYaml : CameraFormat::Ros;
  if (extension == ".xml")
    return text.find("<opencv_storage>") != std::string::npos ? CameraFormat::OpenCvXml : CameraFormat::Visp;
  return CameraFormat::Json;
}

std::optional<CameraFormat> cameraFormatForOutput(const std::string& path) {
  const std::string extension = lowerExtension(path);
  if (extension == ".json") return CameraFormat::Json;
  if (extension == ".yml") return CameraFormat::OpenCvYaml;
  if (extension == ".yaml") return CameraFormat::Ros;
  if (extension == ".xml") return CameraFormat::OpenCvXml;
  return std::nullopt;
}

CameraModel loadCameraFile(const std::string& path) {
  const std::string extension = lowerExtension(path);
  // Our JSON (any name but YAML and XML) is read once, by the reader that names its fields.
  if (extension != ".yaml" && extension != ".yml" && extension != ".xml")
    return CameraModel::parse(JsonDocument::load(path).root());
  const std::string text = readFileBytes(path, "camera file");
  switch (detectCameraFormat(path, text)) {
    case CameraFormat::Json:
      return CameraModel::parse(JsonDocument::load(path).root());
    case CameraFormat::OpenCvYaml:
    case CameraFormat::OpenCvXml:
      return loadOpenCv(path);
    case CameraFormat::Ros:
      return loadRos(path, text);
    case CameraFormat::Visp:
      return loadVisp(path, text);
  }
  throw std::logic_error("camera format");
}

std::vector<std::string> saveCameraFile(const CameraModel& camera, const std::string& path, CameraFormat format) {
  std::vector<std::string> dropped;
  std::string text;
  switch (format) {
    case CameraFormat::Json:
      text = camera.toJson();
      break;
    case CameraFormat::OpenCvYaml:
    case CameraFormat::OpenCvXml:
      text = saveOpenCv(camera, path, format);
      break;
    case CameraFormat::Ros:
      text = saveRos(camera);
      break;
    case CameraFormat::Visp:
      text = saveVisp(camera, dropped);
      break;
  }
  writeFileAtomically(path, text);
  return dropped;
}

}  // namespace hyperservo
