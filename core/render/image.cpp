#include "render/image.h"

#include "util/errors.h"
#include "util/json_io.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cctype>
#include <filesystem>

namespace hyperservo {

RgbImage loadImage(const std::string& file) {
  if (!std::filesystem::exists(file)) throw InputError(file + ": no such image file");
  if (std::filesystem::is_directory(file)) throw InputError(file + ": is a folder, not an image");
  const std::string bytes = readFileBytes(file, "image");
  const cv::Mat encoded(1, static_cast<int>(bytes.size()), CV_8U, const_cast<char*>(bytes.data()));
  cv::Mat bgr;
  try {
    bgr = cv::imdecode(encoded, cv::IMREAD_COLOR);
  } catch (const cv::Exception&) {
    bgr.release();
  }
  if (bgr.empty()) throw InputError(file + ": not a readable image (PNG, JPEG, BMP, TIFF...)");
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  RgbImage image(rgb.cols, rgb.rows);
  for (int y = 0; y < rgb.rows; ++y) std::copy_n(rgb.ptr<std::uint8_t>(y), rgb.cols * 3, image.pixel(0, y));
  return image;
}

RgbImage loadCameraImage(const std::string& file, const CameraModel& camera) {
  RgbImage image = loadImage(file);
  if (image.width != camera.width || image.height != camera.height) {
    throw InputError(file + ": image is " + std::to_string(image.width) + "x" + std::to_string(image.height) +
                     ", the camera is " + std::to_string(camera.width) + "x" + std::to_string(camera.height) +
                     " (give the camera it was taken with)");
  }
  return image;
}

void saveImage(const RgbImage& image, const std::string& file) {
  const cv::Mat rgb(image.height, image.width, CV_8UC3, const_cast<std::uint8_t*>(image.data.data()));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  std::vector<std::uint8_t> encoded;
  const std::string ext = std::filesystem::path(file).extension().string();
  if (!cv::imencode(ext.empty() ? ".png" : ext, bgr, encoded)) throw InputError(file + ": cannot encode image");
  writeFileAtomically(file, std::string(encoded.begin(), encoded.end()));
}

bool isImageFileName(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char character) { return std::tolower(character); });
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".bmp";
}

namespace {

template <typename DirectoryIterator>
std::vector<std::string> imageFilesUnder(const std::string& folder, const std::string& where) {
  if (!std::filesystem::is_directory(folder)) throw InputError(where + ": not a folder");
  std::vector<std::string> files;
  for (const auto& entry : DirectoryIterator(folder)) {
    if (entry.is_regular_file() && isImageFileName(entry.path().string())) files.push_back(entry.path().string());
  }
  if (files.empty()) throw InputError(where + ": holds no png, jpg or bmp images");
  std::sort(files.begin(), files.end());
  return files;
}

}  // namespace

std::vector<std::string> listImageFiles(const std::string& folder, const std::string& where) {
  return imageFilesUnder<std::filesystem::directory_iterator>(folder, where);
}

std::vector<std::string> listImageFilesRecursively(const std::string& folder, const std::string& where) {
  return imageFilesUnder<std::filesystem::recursive_directory_iterator>(folder, where);
}

std::vector<std::string> listBackgroundImages(const std::string& folder) {
  return namingField("backgrounds", [&] { return listImageFiles(folder, folder); });
}

}  // namespace hyperservo
