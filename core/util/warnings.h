#pragma once
// What a user should hear of that is not an error (a message the robot's
// controller sent), through one sink: stderr by default, a front end's log,
// or the test suites' strict main, which fails the test that warns.
//
//   warn("controller: C204A3: joint position deviates");
//   WarningSink previous = setWarningSink([&](const std::string& m) { log(m); });

#include <functional>
#include <string>

namespace hyperservo {

using WarningSink = std::function<void(const std::string& message)>;

// From any thread; the sink is called outside any lock of ours.
void warn(const std::string& message);
// Installs `sink` (empty: stderr) and returns the one it replaces.
WarningSink setWarningSink(WarningSink sink);

}  // namespace hyperservo
