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
cv::Mat randomHomography(SeededRandom& r, int w, int h) {
  const double angle = r.uniform(-0.35, 0.35), scale = r.uniform(0.8, 1.2);
  const double tx = r.uniform(-0.12, 0.12) * w, ty = r.uniform(-0.12, 0.12) * h;
  const double c = std::cos(angle) * scale, s = std::sin(angle) * scale;
  const cv::Matx33d toCentre(1, 0, -w / 2.0, 0, 1, -h / 2.0, 0, 0, 1);
  const cv::Matx33d similarity(c, -s, tx, s, c, ty, 0, 0, 1);
  const cv::Matx33d perspective(1, 0, 0, 0, 1, 0, r.uniform(-3e-4, 3e-4), r.uniform(-3e-4, 3e-4), 1);
  const cv::Matx33d back(1, 0, w / 2.0, 0, 1, h / 2.0, 0, 0, 1);
  return cv::Mat(back * perspective * similarity * toCentre);
}

cv::Point2f meanOf(const std::vector<cv::Point2f>& points) {
  cv::Point2f sum(0, 0);
  for (const auto& p : points) sum += p;
  return sum * (1.0f / points.size());
}

cv::Scalar randomColour(SeededRandom& r) { return cv::Scalar(r.uniform(0, 255), r.uniform(0, 255), r.uniform(0, 255)); }

// Procedural backgrounds for replacement (domain randomisation, as in Tobin
// et al. 2017): none of them is a texture of the rendered scenes; together
// they cover smooth shading, periodic patterns, high-contrast clutter with
// corners and edges, and fine grain, so that the detector learns the object
// and not its table.
cv::Mat smoothBackground(SeededRandom& r, int w, int h) {
  cv::Mat small(6, 8, CV_8UC3);
  for (int y = 0; y < small.rows; ++y)
    for (int x = 0; x < small.cols; ++x) {
      const cv::Scalar c = randomColour(r);
      small.at<cv::Vec3b>(y, x) =
          cv::Vec3b(cv::saturate_cast<uchar>(c[0]), cv::saturate_cast<uchar>(c[1]), cv::saturate_cast<uchar>(c[2]));
    }
  cv::Mat big;
  cv::resize(small, big, cv::Size(w, h), 0, 0, cv::INTER_CUBIC);
  return big;
}

cv::Mat stripeBackground(SeededRandom& r, int w, int h) {
  const cv::Scalar a = randomColour(r), b = randomColour(r);
  const double angle = r.uniform(0, M_PI), period = r.uniform(4, 60), duty = r.uniform(0.2, 0.8);
  const double cx = std::cos(angle), cy = std::sin(angle);
  const bool crossed = r.uniform(0, 1) < 0.4;  // a grid or plaid
  cv::Mat out(h, w, CV_8UC3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double t = (x * cx + y * cy) / period, u = (-x * cy + y * cx) / period;
      bool on = t - std::floor(t) < duty;
      if (crossed) on = on != (u - std::floor(u) < duty);
      const cv::Scalar& c = on ? a : b;
      out.at<cv::Vec3b>(y, x) =
          cv::Vec3b(cv::saturate_cast<uchar>(c[0]), cv::saturate_cast<uchar>(c[1]), cv::saturate_cast<uchar>(c[2]));
    }
  return out;
}

cv::Mat clutterBackground(SeededRandom& r, int w, int h) {
  cv::Mat out(h, w, CV_8UC3, randomColour(r));
  const int shapes = static_cast<int>(r.uniform(15, 80));
  for (int i = 0; i < shapes; ++i) {
    const cv::Point centre(static_cast<int>(r.uniform(0, w)), static_cast<int>(r.uniform(0, h)));
    const int size = static_cast<int>(r.uniform(4, 0.25 * w));
    const double kind = r.uniform(0, 1);
    if (kind < 0.4) {
      const cv::RotatedRect box(centre, cv::Size2f(size, static_cast<float>(r.uniform(4, 0.25 * w))),
                                static_cast<float>(r.uniform(0, 180)));
      cv::Point2f corners[4];
      box.points(corners);
      std::vector<cv::Point> polygon(corners, corners + 4);
      cv::fillConvexPoly(out, polygon, randomColour(r), cv::LINE_AA);
    } else if (kind < 0.7) {
      cv::ellipse(out, centre, cv::Size(size / 2 + 1, static_cast<int>(r.uniform(2, 0.15 * w))), r.uniform(0, 180), 0,
                  360, randomColour(r), -1, cv::LINE_AA);
    } else {
      const cv::Point end(static_cast<int>(r.uniform(0, w)), static_cast<int>(r.uniform(0, h)));
      cv::line(out, centre, end, randomColour(r), static_cast<int>(r.uniform(1, 6)), cv::LINE_AA);
    }
  }
  return out;
}

cv::Mat grainBackground(SeededRandom& r, int w, int h) {
  const int cell = static_cast<int>(r.uniform(1, 6));
  cv::Mat small(h / cell + 1, w / cell + 1, CV_8UC3);
  cv::randu(small, cv::Scalar::all(0), cv::Scalar::all(255));
  cv::Mat big;
  cv::resize(small, big, cv::Size(w, h), 0, 0, cv::INTER_NEAREST);
  return 0.5 * big + 0.5 * smoothBackground(r, w, h);
}

// Printed matter (a page, a label, a manual left on the bench): lines of
// random words in one of OpenCV's Hershey fonts, in one to three columns,
// turned by any angle. Small dark marks in rows look like holes and corners
// at a glance; the detector must learn to pass them over.
cv::Mat printBackground(SeededRandom& r, int w, int h) {
  static const int fonts[] = {cv::FONT_HERSHEY_SIMPLEX, cv::FONT_HERSHEY_PLAIN,   cv::FONT_HERSHEY_DUPLEX,
                              cv::FONT_HERSHEY_COMPLEX, cv::FONT_HERSHEY_TRIPLEX, cv::FONT_HERSHEY_COMPLEX_SMALL};
  static const char letters[] = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789.,-:;()";
  const bool inverted = r.uniform(0, 1) < 0.15;  // light print on a dark page
  const double paper = r.uniform(150, 250), ink = r.uniform(0, 90);
  const cv::Scalar tint(r.uniform(-15, 15), r.uniform(-15, 15), r.uniform(-15, 15));
  const cv::Scalar pageColour = cv::Scalar::all(inverted ? ink : paper) + tint;
  const cv::Scalar inkColour = cv::Scalar::all(inverted ? paper : ink) + tint;
  const int side = static_cast<int>(std::ceil(std::hypot(w, h))) + 2;  // the page covers the view at any turn
  cv::Mat page(side, side, CV_8UC3, pageColour);
  const int font = fonts[static_cast<int>(r.uniform(0, 1) * 6) % 6];
  const double scale = r.uniform(0, 1) < 0.1 ? r.uniform(1.0, 1.6) : r.uniform(0.3, 1.0);  // now and then a headline
  const int thickness = r.uniform(0, 1) < 0.7 ? 1 : 2;
  int baseline = 0;
  const int lineHeight = cv::getTextSize("Hg", font, scale, thickness, &baseline).height + baseline;
  const int spacing = std::max(4, static_cast<int>(lineHeight * r.uniform(1.1, 2.0)));
  const int columns = 1 + static_cast<int>(r.uniform(0, 3)) % 3;
  const int gutter = static_cast<int>(r.uniform(8, 40));
  const int columnWidth = (side - (columns + 1) * gutter) / columns;
  for (int c = 0; c < columns; ++c) {
    const int left = gutter + c * (columnWidth + gutter);
    for (int y = spacing; y < side; y += spacing) {
      if (r.uniform(0, 1) < 0.08) continue;  // a paragraph break
      std::string line;
      int width = 0;
      for (int misses = 0; misses < 3;) {  // a word that does not fit: try a shorter one, then end the line
        std::string word;
        const int length = 1 + static_cast<int>(r.uniform(0, 9));
        for (int i = 0; i < length; ++i)
          word += letters[static_cast<int>(r.uniform(0, 1) * (sizeof(letters) - 1)) % (sizeof(letters) - 1)];
        const std::string next = line.empty() ? word : line + " " + word;
        const int nextWidth = cv::getTextSize(next, font, scale, thickness, &baseline).width;
        if (nextWidth > columnWidth) {
          ++misses;
          continue;
        }
        line = next;
        width = nextWidth;
      }
      if (width > 0) cv::putText(page, line, cv::Point(left, y), font, scale, inkColour, thickness, cv::LINE_AA);
    }
  }
  const cv::Mat turn = cv::getRotationMatrix2D(cv::Point2f(side / 2.0f, side / 2.0f), r.uniform(0, 360), 1.0);
  cv::Mat turned;
  cv::warpAffine(page, turned, turn, page.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT);
  return turned(cv::Rect((side - w) / 2, (side - h) / 2, w, h)).clone();
}

}  // namespace

cv::Mat proceduralBackground(BackgroundKind kind, SeededRandom& r, int w, int h) {
  switch (kind) {
    case BackgroundKind::Smooth:
      return smoothBackground(r, w, h);
    case BackgroundKind::Stripes:
      return stripeBackground(r, w, h);
    case BackgroundKind::Clutter:
      return clutterBackground(r, w, h);
    case BackgroundKind::Grain:
      return grainBackground(r, w, h);
    case BackgroundKind::Print:
      return printBackground(r, w, h);
  }
  return smoothBackground(r, w, h);
}

namespace {

cv::Mat randomBackground(SeededRandom& r, int w, int h) {
  const double pick = r.uniform(0, 1);
  const BackgroundKind kind = pick < 0.2    ? BackgroundKind::Smooth
                              : pick < 0.4  ? BackgroundKind::Stripes
                              : pick < 0.65 ? BackgroundKind::Clutter
                              : pick < 0.8  ? BackgroundKind::Grain
                                            : BackgroundKind::Print;
  cv::Mat background = proceduralBackground(kind, r, w, h);
  cv::Mat noise(h, w, CV_8UC3);
  cv::randn(noise, cv::Scalar::all(0), cv::Scalar::all(r.uniform(2, 20)));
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

cv::Mat BackgroundPhotos::randomRegion(SeededRandom& r, int w, int h) const {
  const cv::Mat& photo = photos_[static_cast<std::size_t>(r.uniform(0, 1) * photos_.size()) % photos_.size()];
  // A region of the output's aspect ratio, a third to all of what fits.
  const double fit = std::min(static_cast<double>(photo.cols) / w, static_cast<double>(photo.rows) / h);
  const double scale = fit * r.uniform(1.0 / 3.0, 1.0);
  const int rw = std::max(1, static_cast<int>(w * scale)), rh = std::max(1, static_cast<int>(h * scale));
  const int x = static_cast<int>(r.uniform(0, 1) * (photo.cols - rw + 1)) % (photo.cols - rw + 1);
  const int y = static_cast<int>(r.uniform(0, 1) * (photo.rows - rh + 1)) % (photo.rows - rh + 1);
  cv::Mat region;
  cv::resize(photo(cv::Rect(x, y, rw, rh)), region, cv::Size(w, h), 0, 0, cv::INTER_AREA);
  if (r.uniform(0, 1) < 0.5) cv::flip(region, region, 1);
  return region;
}

ObserverSample augmentSample(const ObserverSample& in, SeededRandom& r, const BackgroundPhotos* photos,
                             double turnShare) {
  // A fresh image: a copied cv::Mat shares its pixels, and the warp below
  // would then write into the training set itself.
  ObserverSample out;
  out.keypoints = in.keypoints;
  out.labeled = in.labeled;
  out.occluded = in.occluded;
  const int w = in.image.cols, h = in.image.rows;
  cv::Mat image = in.image;
  // Background replacement: keep the object (its outline, or else the
  // keypoints' hull widened), repaint the rest.
  std::vector<cv::Point2f> labeled;
  for (std::size_t k = 0; k < in.keypoints.size(); ++k)
    if (in.labeled[k]) labeled.push_back(in.keypoints[k]);
  if (labeled.size() >= 3 && r.uniform(0, 1) < 0.5) {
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
    cv::Mat mask = cv::Mat::zeros(h, w, CV_8U);
    cv::fillConvexPoly(mask, widened, 255);
    image =
        photos && !photos->empty() && r.uniform(0, 1) < 0.5 ? photos->randomRegion(r, w, h) : randomBackground(r, w, h);
    in.image.copyTo(image, mask);
  }
  cv::Mat H = randomHomography(r, w, h);
  // Drawn only when asked for, so that runs without turns keep their random sequence.
  if (turnShare > 0 && r.uniform(0, 1) < turnShare && !labeled.empty()) {
    const cv::Point2f centre = meanOf(labeled);
    const double angle = r.uniform(-M_PI, M_PI), c = std::cos(angle), s = std::sin(angle);
    const cv::Matx33d turn(c, -s, centre.x - c * centre.x + s * centre.y, s, c, centre.y - s * centre.x - c * centre.y,
                           0, 0, 1);
    H = cv::Mat(cv::Matx33d(H) * turn);
  }
  cv::warpPerspective(image, out.image, H, cv::Size(w, h), cv::INTER_LINEAR, cv::BORDER_REFLECT);
  std::vector<cv::Point2f> moved;
  cv::perspectiveTransform(in.keypoints, moved, H);
  for (std::size_t k = 0; k < moved.size(); ++k) {
    out.keypoints[k] = moved[k];
    if (moved[k].x < 0 || moved[k].y < 0 || moved[k].x > w - 1 || moved[k].y > h - 1) out.labeled[k] = false;
  }
  // Light: gain and offset, a colour tint; then the camera: blur and noise
  // (as wide as a poorly lit scene, wider than the lab renders).
  out.image.convertTo(out.image, -1, r.uniform(0.7, 1.3), r.uniform(-25, 25));
  if (r.uniform(0, 1) < 0.5) {
    const cv::Scalar tint(r.uniform(0.8, 1.2), r.uniform(0.8, 1.2), r.uniform(0.8, 1.2));
    cv::multiply(out.image, tint, out.image);
  }
  if (r.uniform(0, 1) < 0.4) cv::GaussianBlur(out.image, out.image, cv::Size(0, 0), r.uniform(0.4, 1.5));
  if (r.uniform(0, 1) < 0.5) {
    cv::Mat noise(h, w, CV_16SC3);
    cv::randn(noise, cv::Scalar::all(0), cv::Scalar::all(r.uniform(1, 8)));
    cv::Mat sum;
    out.image.convertTo(sum, CV_16SC3);
    sum += noise;
    sum.convertTo(out.image, CV_8UC3);
  }
  return out;
}

}  // namespace hyperservo
