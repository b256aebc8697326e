#pragma once
// What the Robot and Servo pages build their robot, camera and observer with:
// core's factories, handed in from outside, so that a test can give a page
// fakes and the page never names a concrete robot or camera.
//
//   PageParts parts = PageParts::standard();
//   parts.makeRobot = [&](const RobotRequest&) { return RobotConnection{fakeRobot, nullptr}; };
//   RobotPage page(parts);

#include "observe/observer.h"
#include "robot/camera_source.h"
#include "robot/robot_factory.h"
#include "robot/ur5_carrier.h"

namespace hyperservo {

struct PageParts {
  RobotFactory makeRobot;          // the Robot page's robot and its Dashboard
  CameraSourceFactory makeCamera;  // the Robot page's camera
  ObserverFactory makeObserver;    // both pages' observers
  CarrierFactory makeCarrier;      // the Servo page's UR5 carrying the camera

  // The real ones: the simulated UR5 or a UR, the simulated camera or a device, the observers by name.
  static PageParts standard() {
    PageParts parts;
    parts.makeRobot = hyperservo::makeRobot;
    parts.makeCamera = [](const std::string& spec, const CameraModel& camera,
                          const std::optional<SimulatedCameraSetup>& sim) {
      return makeCameraSource(spec, camera, sim);
    };
    parts.makeObserver = standardObserverFactory();
    parts.makeCarrier = simulatedUr5Carrier;
    return parts;
  }
};

}  // namespace hyperservo
