#pragma once
// The UR emulator's options for a test: loopback, each service on any free port.

#include "robot/ur_emulator.h"

namespace test_support {

inline hyperservo::UrEmulatorOptions loopbackEmulator() {
  hyperservo::UrEmulatorOptions options;
  options.rtdePort = options.scriptPort = options.dashboardPort = 0;
  return options;
}

}  // namespace test_support
