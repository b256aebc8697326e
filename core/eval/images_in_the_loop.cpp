#include "eval/images_in_the_loop.h"

#include "observe/desired_registration.h"
#include "observe/observer.h"
#include "render/renderer.h"

namespace hyperservo {

void observeRenderedImages(EpisodeOptions& options, Renderer& renderer, Observer& observer,
                           DesiredImageRegistration* registration, RegistrationCounts* counts) {
  if (!registration) {
    options.observeDesired = nullptr;
    options.observe = [&renderer, &observer](
                          const Pose& oMc,
                          const std::optional<Eigen::VectorXd>& previous) -> std::optional<Eigen::VectorXd> {
      const RgbImage image = renderer.render(oMc);
      const Observation seen = observer.observe({&image, oMc, previous});
      if (!seen.found) return std::nullopt;
      return seen.pixels;
    };
    return;
  }
  options.observeDesired = [&renderer, &observer, registration](
                               const Pose& oMd,
                               const std::optional<Eigen::VectorXd>&) -> std::optional<Eigen::VectorXd> {
    const RgbImage image = renderer.render(oMd);
    const Observation seen = observer.observe({&image, oMd, std::nullopt});
    if (!seen.found) {
      registration->clear();
      return std::nullopt;
    }
    registration->setDesired(image, seen.pixels);
    return seen.pixels;
  };
  options.observe = [&renderer, &observer, registration, counts](
                        const Pose& oMc,
                        const std::optional<Eigen::VectorXd>& previous) -> std::optional<Eigen::VectorXd> {
    const RgbImage image = renderer.render(oMc);
    const Observation seen = observer.observe({&image, oMc, previous});
    if (counts) ++counts->observedFrames;
    const std::optional<RegisteredKeypoints> keypoints = registration->frameKeypoints(image, seen, previous);
    if (!keypoints) return std::nullopt;
    if (keypoints->registered && counts) {
      ++counts->registeredFrames;
      if (!seen.found) ++counts->bridgedFrames;
    }
    return keypoints->pixels;
  };
}

}  // namespace hyperservo
