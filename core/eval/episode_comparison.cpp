#include "eval/episode_comparison.h"

#include "eval/images_in_the_loop.h"
#include "nn/neural_controller.h"
#include "observe/desired_registration.h"
#include "observe/observer.h"
#include "render/renderer.h"

#include <exception>
#include <thread>

namespace hyperservo {

std::vector<ComparedRun> runSideBySide(const ObjectModel& object, const CameraModel& camera,
                                       const ProtocolConfig& protocol, const EpisodeSpec& spec,
                                       const std::vector<ControllerChoice>& controllers,
                                       const SideBySideOptions& side) {
  const EpisodeRunner runner(object, camera, protocol);
  const ControllerContext context{camera, object, side.lambda, protocol.velocityLimit};
  std::vector<ComparedRun> runs(controllers.size());
  auto runOne = [&](std::size_t index) {
    ComparedRun& run = runs[index];
    run.controller = controllers[index];
    try {
      EpisodeOptions options;
      options.noisePx = side.noisePx;
      options.recordTrajectory = true;
      if (side.makeCarrier) options.carrier = side.makeCarrier();
      if (side.onStep) options.onStep = [&side, index](const StepRecord& step) { side.onStep(index, step); };
      std::unique_ptr<Renderer> renderer;
      std::unique_ptr<Observer> observer;
      std::unique_ptr<DesiredImageRegistration> registration;
      if (side.observer != "gt") {
        observer = side.makeObserver ? side.makeObserver(side.observer, object, camera, side.observerModel)
                                     : makeObserver(side.observer, object, camera, side.observerModel);
        renderer = std::make_unique<Renderer>(camera);
        renderer->setScene(buildScene(object, {side.sceneStyle, side.sceneSeed, {}}));
        if (side.registerToDesired) registration = std::make_unique<DesiredImageRegistration>(camera, object);
        observeRenderedImages(options, *renderer, *observer, registration.get());
      }
      const std::unique_ptr<Controller> controller =
          makeAnyController(run.controller.name, context, run.controller.modelFile);
      run.result = runner.run(spec, *controller, options);
    } catch (const std::exception& e) {
      run.error = e.what();
    }
  };
  std::vector<std::thread> threads;
  for (std::size_t i = 1; i < controllers.size(); ++i) threads.emplace_back(runOne, i);
  if (!controllers.empty()) runOne(0);
  for (std::thread& t : threads) t.join();
  return runs;
}

StepCurves stepCurves(const EpisodeResult& run) {
  StepCurves curves;
  for (const StepRecord& r : run.trajectory) {
    curves.keypointErrorPx.push_back(EpisodeRunner::keypointError(r.s, r.sStar));
    const PoseError error = poseError(run.oMd, r.oMc);
    curves.teCm.push_back(error.teCm);
    curves.reRad.push_back(error.reRad);
  }
  return curves;
}

bool seesAllKeypoints(const ObjectModel& object, const CameraModel& camera, const Pose& oMc) {
  const Projection projection = projectPoints(camera, oMc, object.points());
  return projection.allInFront && projection.allInImage;
}

}  // namespace hyperservo
