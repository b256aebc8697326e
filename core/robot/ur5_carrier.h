#pragma once
// The simulated UR5 carrying the camera through an episode, in simulated time
// (an episode of 600 steps takes milliseconds, not a minute): each step's
// camera twist becomes a speedl of the flange, and the arm's joint speed and
// position limits, its acceleration ramps and its protective stops on
// collision decide where the camera goes.
//
//   EpisodeOptions options;
//   options.carrier = simulatedUr5Carrier(object, Workcell::standard());
//   EpisodeResult r = runner.run(spec, controller, options);  // r.trajectory[k].robotJoints

#include "robot/camera_carrier.h"
#include "robot/workcell.h"
#include "scene/object_model.h"

namespace hyperservo {

// Accelerations are the Robot interface's default limits (0.5 m/s², 1 rad/s²),
// as on the Robot page. One carrier serves one episode at a time.
CameraCarrier simulatedUr5Carrier(const ObjectModel& object, const Workcell& cell);
// Builds the robot that carries the camera through an episode (a page takes one from outside).
using CarrierFactory = std::function<CameraCarrier(const ObjectModel& object, const Workcell& cell)>;

}  // namespace hyperservo
