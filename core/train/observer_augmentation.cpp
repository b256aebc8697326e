#include "train/observer_augmentation.h"

#include "observe/observer.h"
#include "render/image.h"
#include "scene/object_pose.h"

#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <string>

namespace hyperservo {

namespace {

// A random homography about the image centre: rotation, scale, shift and a
// little perspective.
cv::Mat randomHomography(SeededRandom& random, int width, int height) {
  const double angle = random.uniform(-0.35, 0.35), scale = random.uniform(0.8, 1.2);
  const double tx = random.uniform(-0.12, 0.12) * width, ty = random.uniform(-0.12, 0.12) * height;
  const double cosScaled = std::cos(angle) * scale, sinScaled = std::sin(angle) * scale;
  const cv::Matx33d toCentre(1, 0, -width / 2.0, 0, 1, -height / 2.0, 0, 0, 1);
  const cv::Matx33d similarity(cosScaled, -sinScaled, tx, sinScaled, cosScaled, ty, 0, 0, 1);
  const cv::Matx33d perspective(1, 0, 0, 0, 1, 0, random.uniform(-3e-4, 3e-4), random.uniform(-3e-4, 3e-4), 1);
  const cv::Matx33d back(1, 0, width / 2.0, 0, 1, height / 2.0, 0, 0, 1);
  return cv::Mat(back * perspective * similarity * toCentre);
}

cv::Point2f meanOf(const std::vector<cv::Point2f>& points) {
  cv::Point2f sum(0, 0);
  for (const auto& p : points) sum += p;
  return sum * (1.0f / points.size());
}

cv::Scalar randomColour(SeededRandom& random) {
  return cv::Scalar(random.uniform(0, 255), random.uniform(0, 255), random.uniform(0, 255));
}

// Procedural backgrounds for replacement (domain randomisation, as in Tobin
// et al. 2017): none of them is a texture of the rendered scenes; together
// they cover smooth shading, periodic patterns, high-contrast clutter with
// corners and edges, and fine grain, so that the detector learns the object
// and not its table.
cv::Mat smoothBackground(SeededRandom& random, int width, int height) {
  cv::Mat small(6, 8, CV_8UC3);
  for (int y = 0; y < small.rows; ++y)
    for (int x = 0; x < small.cols; ++x) {
      const cv::Scalar colour = randomColour(random);
      small.at<cv::Vec3b>(y, x) = cv::Vec3b(cv::saturate_cast<uchar>(colour[0]), cv::saturate_cast<uchar>(colour[1]),
                                            cv::saturate_cast<uchar>(colour[2]));
    }
  cv::Mat big;
  cv::resize(small, big, cv::Size(width, height), 0, 0, cv::INTER_CUBIC);
  return big;
}

cv::Mat stripeBackground(SeededRandom& random, int width, int height) {
  const cv::Scalar colourOn = randomColour(random), colourOff = randomColour(random);
  const double angle = random.uniform(0, M_PI), period = random.uniform(4, 60), duty = random.uniform(0.2, 0.8);
  const double cx = std::cos(angle), cy = std::sin(angle);
  const bool crossed = random.uniform(0, 1) < 0.4;  // a grid or plaid
  cv::Mat out(height, width, CV_8UC3);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const double along = (x * cx + y * cy) / period, across = (-x * cy + y * cx) / period;
      bool on = along - std::floor(along) < duty;
      if (crossed) on = on != (across - std::floor(across) < duty);
      const cv::Scalar& colour = on ? colourOn : colourOff;
      out.at<cv::Vec3b>(y, x) = cv::Vec3b(cv::saturate_cast<uchar>(colour[0]), cv::saturate_cast<uchar>(colour[1]),
                                          cv::saturate_cast<uchar>(colour[2]));
    }
  return out;
}

cv::Mat clutterBackground(SeededRandom& random, int width, int height) {
  cv::Mat out(height, width, CV_8UC3, randomColour(random));
  const int shapes = static_cast<int>(random.uniform(15, 80));
  for (int i = 0; i < shapes; ++i) {
    const cv::Point centre(static_cast<int>(random.uniform(0, width)), static_cast<int>(random.uniform(0, height)));
    const int size = static_cast<int>(random.uniform(4, 0.25 * width));
    const double kind = random.uniform(0, 1);
    if (kind < 0.4) {
      const cv::RotatedRect box(centre, cv::Size2f(size, static_cast<float>(random.uniform(4, 0.25 * width))),
                                static_cast<float>(random.uniform(0, 180)));
      cv::Point2f corners[4];
      box.points(corners);
      std::vector<cv::Point> polygon(corners, corners + 4);
      cv::fillConvexPoly(out, polygon, randomColour(random), cv::LINE_AA);
    } else if (kind < 0.7) {
      cv::ellipse(out, centre, cv::Size(size / 2 + 1, static_cast<int>(random.uniform(2, 0.15 * width))),
                  random.uniform(0, 180), 0, 360, randomColour(random), -1, cv::LINE_AA);
    } else {
      const cv::Point end(static_cast<int>(random.uniform(0, width)), static_cast<int>(random.uniform(0, height)));
      cv::line(out, centre, end, randomColour(random), static_cast<int>(random.uniform(1, 6)), cv::LINE_AA);
    }
  }
  return out;
}

cv::Mat grainBackground(SeededRandom& random, int width, int height) {
  const int cell = static_cast<int>(random.uniform(1, 6));
  cv::Mat small(height / cell + 1, width / cell + 1, CV_8UC3);
  cv::randu(small, cv::Scalar::all(0), cv::Scalar::all(255));
  cv::Mat big;
  cv::resize(small, big, cv::Size(width, height), 0, 0, cv::INTER_NEAREST);
  return 0.5 * big + 0.5 * smoothBackground(random, width, height);
}

// Printed matter (a page, a label, a manual left on the bench): lines of
// random words in one of OpenCV's Hershey fonts, in one to three columns,
// turned by any angle. Small dark marks in rows look like holes and corners
// at a glance; the detector must learn to pass them over.
cv::Mat printBackground(SeededRandom& random, int width, int height) {
  static const int fonts[] = {cv::FONT_HERSHEY_SIMPLEX, cv::FONT_HERSHEY_PLAIN,   cv::FONT_HERSHEY_DUPLEX,
                              cv::FONT_HERSHEY_COMPLEX, cv::FONT_HERSHEY_TRIPLEX, cv::FONT_HERSHEY_COMPLEX_SMALL};
  static const char letters[] = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789.,-:;()";
  const bool inverted = random.uniform(0, 1) < 0.15;  // light print on a dark page
  const double paper = random.uniform(150, 250), ink = random.uniform(0, 90);
  const cv::Scalar tint(random.uniform(-15, 15), random.uniform(-15, 15), random.uniform(-15, 15));
  const cv::Scalar pageColour = cv::Scalar::all(inverted ? ink : paper) + tint;
  const cv::Scalar inkColour = cv::Scalar::all(inverted ? paper : ink) + tint;
  const int side = static_cast<int>(std::ceil(std::hypot(width, height))) + 2;  // the page covers the view at any turn
  cv::Mat page(side, side, CV_8UC3, pageColour);
  const int font = fonts[static_cast<int>(random.uniform(0, 1) * 6) % 6];
  const double scale =
      random.uniform(0, 1) < 0.1 ? random.uniform(1.0, 1.6) : random.uniform(0.3, 1.0);  // now and then a headline
  const int thickness = random.uniform(0, 1) < 0.7 ? 1 : 2;
  int baseline = 0;
  const int lineHeight = cv::getTextSize("Hg", font, scale, thickness, &baseline).height + baseline;
  const int spacing = std::max(4, static_cast<int>(lineHeight * random.uniform(1.1, 2.0)));
  const int columns = 1 + static_cast<int>(random.uniform(0, 3)) % 3;
  const int gutter = static_cast<int>(random.uniform(8, 40));
  const int columnWidth = (side - (columns + 1) * gutter) / columns;
  for (int c = 0; c < columns; ++c) {
    const int left = gutter + c * (columnWidth + gutter);
    for (int y = spacing; y < side; y += spacing) {
      if (random.uniform(0, 1) < 0.08) continue;  // a paragraph break
      std::string line;
      int lineWidth = 0;
      for (int misses = 0; misses < 3;) {  // a word that does not fit: try a shorter one, then end the line
        std::string word;
        const int length = 1 + static_cast<int>(random.uniform(0, 9));
        for (int i = 0; i < length; ++i)
          word += letters[static_cast<int>(random.uniform(0, 1) * (sizeof(letters) - 1)) % (sizeof(letters) - 1)];
        const std::string next = line.empty() ? word : line + " " + word;
        const int nextWidth = cv::getTextSize(next, font, scale, thickness, &baseline).width;
        if (nextWidth > columnWidth) {
          ++misses;
          continue;
        }
        line = next;
        lineWidth = nextWidth;
      }
      if (lineWidth > 0) cv::putText(page, line, cv::Point(left, y), font, scale, inkColour, thickness, cv::LINE_AA);
    }
  }
  const cv::Mat turn = cv::getRotationMatrix2D(cv::Point2f(side / 2.0f, side / 2.0f), random.uniform(0, 360), 1.0);
  cv::Mat turned;
  cv::warpAffine(page, turned, turn, page.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT);
  return turned(cv::Rect((side - width) / 2, (side - height) / 2, width, height)).clone();
}

}  // namespace

cv::Mat proceduralBackground(BackgroundKind kind, SeededRandom& random, int width, int height) {
  switch (kind) {
    case BackgroundKind::Smooth:
      return smoothBackground(random, width, height);
    case BackgroundKind::Stripes:
      return stripeBackground(random, width, height);
    case BackgroundKind::Clutter:
      return clutterBackground(random, width, height);
    case BackgroundKind::Grain:
      return grainBackground(random, width, height);
    case BackgroundKind::Print:
      return printBackground(random, width, height);
  }
  return smoothBackground(random, width, height);
}

namespace {

cv::Mat randomBackground(SeededRandom& random, int width, int height) {
  const double pick = random.uniform(0, 1);
  const BackgroundKind kind = pick < 0.2    ? BackgroundKind::Smooth
                              : pick < 0.4  ? BackgroundKind::Stripes
                              : pick < 0.65 ? BackgroundKind::Clutter
                              : pick < 0.8  ? BackgroundKind::Grain
                                            : BackgroundKind::Print;
  cv::Mat background = proceduralBackground(kind, random, width, height);
  cv::Mat noise(height, width, CV_8UC3);
  cv::randn(noise, cv::Scalar::all(0), cv::Scalar::all(random.uniform(2, 20)));
  return background + noise;
}

}  // namespace

std::vector<cv::Point2f> projectedObjectOutline(const CameraModel& camera, const ObjectModel& object,
                                                const Eigen::VectorXd& pixels, double maxRigidPx) {
  // 4 keypoints at least: with 3, PnP has no redundancy to reject a bad label.
  if (!(object.collisionMax.array() > object.collisionMin.array()).any() || object.size() < 4) return {};
  if (!pixels.allFinite()) return {};
  const std::optional<Pose> cMo = estimateObjectPose(camera, object, pixels);
  if (!cMo || rigidReprojectionRmsPx(camera, object, pixels, *cMo) > maxRigidPx) return {};
  const Eigen::AlignedBox3d box(object.collisionMin, object.collisionMax);
  std::vector<cv::Point2f> corners;
  for (int i = 0; i < 8; ++i) {
    const std::optional<Eigen::Vector2d> uv =
        camera.project(*cMo * box.corner(static_cast<Eigen::AlignedBox3d::CornerType>(i)));
    if (!uv) return {};
    corners.emplace_back(static_cast<float>(uv->x()), static_cast<float>(uv->y()));
  }
  std::vector<cv::Point2f> hull;
  cv::convexHull(corners, hull);
  return hull;
}

BackgroundPhotos::BackgroundPhotos(const std::vector<std::string>& files) {
  for (const std::string& file : files) {
    const RgbImage image = loadImage(file);  // InputError names the file
    cv::Mat photo(image.height, image.width, CV_8UC3, const_cast<std::uint8_t*>(image.data.data()));
    const double scale = std::min(1.0, static_cast<double>(kMaximumWidth) / photo.cols);
    cv::Mat kept;
    cv::resize(photo, kept, cv::Size(), scale, scale, cv::INTER_AREA);
    photos_.push_back(kept);  // resize allocates: no view of `image` survives it
  }
}

cv::Mat BackgroundPhotos::randomRegion(SeededRandom& random, int width, int height) const {
  const cv::Mat& photo = photos_[static_cast<std::size_t>(random.uniform(0, 1) * photos_.size()) % photos_.size()];
  // A region of the output's aspect ratio, a third to all of what fits.
  const double fit = std::min(static_cast<double>(photo.cols) / width, static_cast<double>(photo.rows) / height);
  const double scale = fit * random.uniform(1.0 / 3.0, 1.0);
  const int rw = std::max(1, static_cast<int>(width * scale)), rh = std::max(1, static_cast<int>(height * scale));
  const int left = static_cast<int>(random.uniform(0, 1) * (photo.cols - rw + 1)) % (photo.cols - rw + 1);
  const int top = static_cast<int>(random.uniform(0, 1) * (photo.rows - rh + 1)) % (photo.rows - rh + 1);
  cv::Mat region;
  cv::resize(photo(cv::Rect(left, top, rw, rh)), region, cv::Size(width, height), 0, 0, cv::INTER_AREA);
  if (random.uniform(0, 1) < 0.5) cv::flip(region, region, 1);
  return region;
}

ObserverSample augmentSample(const ObserverSample& in, SeededRandom& random, const BackgroundPhotos* photos,
                             double turnShare) {
  // A fresh image: a copied cv::Mat shares its pixels, and the warp below
  // would then write into the training set itself.
  ObserverSample out;
  out.keypoints = in.keypoints;
  out.labeled = in.labeled;
  out.occluded = in.occluded;
  const int width = in.image.cols, height = in.image.rows;
  cv::Mat image = in.image;
  // Background replacement: keep the object (its outline, or else the
  // keypoints' hull widened), repaint the rest.
  std::vector<cv::Point2f> labeled;
  for (std::size_t k = 0; k < in.keypoints.size(); ++k)
    if (in.labeled[k]) labeled.push_back(in.keypoints[k]);
  if (labeled.size() >= 3 && random.uniform(0, 1) < 0.5) {
    const std::vector<cv::Point2f>& around = in.outline.empty() ? labeled : in.outline;
    const cv::Point2f centre = meanOf(around);
    std::vector<cv::Point2f> hull;
    cv::convexHull(around, hull);
    std::vector<cv::Point> widened;
    for (const auto& p : hull) {
      if (in.outline.empty()) {
        widened.emplace_back(centre + 1.6f * (p - centre));
      } else {
        // The box's edges, plus 1.5 px for the antialiased rim.
        const cv::Point2f outward = p - centre;
        const float length = std::max(1e-3f, std::sqrt(outward.dot(outward)));
        widened.emplace_back(p + (1.5f / length) * outward);
      }
    }
    cv::Mat mask = cv::Mat::zeros(height, width, CV_8U);
    cv::fillConvexPoly(mask, widened, 255);
    image = photos && !photos->empty() && random.uniform(0, 1) < 0.5 ? photos->randomRegion(random, width, height)
                                                                     : randomBackground(random, width, height);
    in.image.copyTo(image, mask);
  }
  cv::Mat homography = randomHomography(random, width, height);
  // Drawn only when asked for, so that runs without turns keep their random sequence.
  if (turnShare > 0 && random.uniform(0, 1) < turnShare && !labeled.empty()) {
    const cv::Point2f centre = meanOf(labeled);
    const double angle = random.uniform(-M_PI, M_PI), cosAngle = std::cos(angle), sinAngle = std::sin(angle);
    const cv::Matx33d turn(cosAngle, -sinAngle, centre.x - cosAngle * centre.x + sinAngle * centre.y, sinAngle,
                           cosAngle, centre.y - sinAngle * centre.x - cosAngle * centre.y, 0, 0, 1);
    homography = cv::Mat(cv::Matx33d(homography) * turn);
  }
  cv::warpPerspective(image, out.image, homography, cv::Size(width, height), cv::INTER_LINEAR, cv::BORDER_REFLECT);
  std::vector<cv::Point2f> moved;
  cv::perspectiveTransform(in.keypoints, moved, homography);
  for (std::size_t k = 0; k < moved.size(); ++k) {
    out.keypoints[k] = moved[k];
    if (moved[k].x < 0 || moved[k].y < 0 || moved[k].x > width - 1 || moved[k].y > height - 1) out.labeled[k] = false;
  }
  // Light: gain and offset, a colour tint; then the camera: blur and noise
  // (as wide as a poorly lit scene, wider than the lab renders).
  out.image.convertTo(out.image, -1, random.uniform(0.7, 1.3), random.uniform(-25, 25));
  if (random.uniform(0, 1) < 0.5) {
    const cv::Scalar tint(random.uniform(0.8, 1.2), random.uniform(0.8, 1.2), random.uniform(0.8, 1.2));
    cv::multiply(out.image, tint, out.image);
  }
  if (random.uniform(0, 1) < 0.4) cv::GaussianBlur(out.image, out.image, cv::Size(0, 0), random.uniform(0.4, 1.5));
  if (random.uniform(0, 1) < 0.5) {
    cv::Mat noise(height, width, CV_16SC3);
    cv::randn(noise, cv::Scalar::all(0), cv::Scalar::all(random.uniform(1, 8)));
    cv::Mat sum;
    out.image.convertTo(sum, CV_16SC3);
    sum += noise;
    sum.convertTo(out.image, CV_8UC3);
  }
  return out;
}

}  // namespace hyperservo
