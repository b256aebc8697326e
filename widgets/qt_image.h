#pragma once
// Core's images as Qt's: the one conversion the pages use.
//
//   image_->setBackground(toQImage(renderer.render(oMc)));

#include "render/image.h"

#include <QImage>

namespace hyperservo {

// A deep copy: the QImage outlives the RgbImage.
inline QImage toQImage(const RgbImage& image) {
  return QImage(image.data.data(), image.width, image.height, image.width * 3, QImage::Format_RGB888).copy();
}

}  // namespace hyperservo
