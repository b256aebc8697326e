#pragma once
// Images in the servo loop: each camera pose rendered, then observed.
//
//   Renderer renderer(camera);
//   EpisodeOptions options;
//   observeRenderedImages(options, renderer, *observer);             // the observer alone
//   observeRenderedImages(options, renderer, *observer, &registration, &counts);  // registered frames
//   runner.run(spec, controller, options);

#include "eval/episode_runner.h"

namespace hyperservo {

class DesiredImageRegistration;
class Observer;
class Renderer;

// What a registration did over the frames observed.
struct RegistrationCounts {
  long observedFrames = 0;    // current frames given to the observer
  long registeredFrames = 0;  // registered against the desired image
  long bridgedFrames = 0;     // of those, frames the observer had missed
};

// Sets options.observe: render the pose, observe (tracking from the previous
// keypoints), the keypoints when found. With a registration, also
// options.observeDesired, which sets the desired image of each episode in it,
// and every frame is registered against that image (a frame the observer
// missed from the last frame's keypoints), counted in `counts` when given.
// The references must outlive the options' functions.
void observeRenderedImages(EpisodeOptions& options, Renderer& renderer, Observer& observer,
                           DesiredImageRegistration* registration = nullptr, RegistrationCounts* counts = nullptr);

}  // namespace hyperservo
