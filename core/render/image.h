#pragma once
// An 8-bit RGB image, rows top to bottom (what the renderer draws, what
// observers read, what OpenCV's imread gives after BGR -> RGB).

#include "geometry/camera.h"

#include <cstdint>
#include <string>
#include <vector>

namespace hyperservo {

struct RgbImage {
  int width = 0, height = 0;
  std::vector<std::uint8_t> data;  // width * height * 3

  RgbImage() = default;
  RgbImage(int imageWidth, int imageHeight)
      : width(imageWidth), height(imageHeight), data(static_cast<std::size_t>(imageWidth) * imageHeight * 3, 0) {}
  bool empty() const { return width == 0 || height == 0; }
  std::uint8_t* pixel(int column, int row) {
    return data.data() + (static_cast<std::size_t>(row) * width + column) * 3;
  }
  const std::uint8_t* pixel(int column, int row) const {
    return data.data() + (static_cast<std::size_t>(row) * width + column) * 3;
  }
};

// PNG, JPEG, BMP... through OpenCV. Throws InputError naming the file: missing,
// unreadable or not an image.
RgbImage loadImage(const std::string& file);
// loadImage for a camera: also refuses an image whose size is not the
// camera's, naming both sizes.
RgbImage loadCameraImage(const std::string& file, const CameraModel& camera);
// Writes through a temporary file and a rename; the format follows the extension.
void saveImage(const RgbImage& image, const std::string& file);
// Whether a file name ends in .png, .jpg, .jpeg or .bmp (any case).
bool isImageFileName(const std::string& path);
// The image files (png, jpg, jpeg, bmp) in a folder, sorted; throws InputError
// when the folder is missing or holds none.
std::vector<std::string> listBackgroundImages(const std::string& folder);
// The image files (png, jpg, bmp) of a folder in name order; InputError
// prefixed with `where` (the flag and value) for a missing or empty folder.
std::vector<std::string> listImageFiles(const std::string& folder, const std::string& where);
// The image files under a folder and its subfolders (wallpaper packages keep
// each picture in NAME/contents/images/), sorted; InputError as above.
std::vector<std::string> listImageFilesRecursively(const std::string& folder, const std::string& where);

}  // namespace hyperservo
