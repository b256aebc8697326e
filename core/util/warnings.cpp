#include "util/warnings.h"

#include <iostream>
#include <mutex>

namespace hyperservo {

namespace {

std::mutex sinkMutex;
WarningSink& currentSink() {
  static WarningSink sink;
  return sink;
}

}  // namespace

void warn(const std::string& message) {
  WarningSink sink;
  {
    std::lock_guard<std::mutex> lock(sinkMutex);
    sink = currentSink();
  }
  if (sink) {
    sink(message);
  } else {
    std::cerr << "hyperservo: warning: " << message << "\n";
  }
}

WarningSink setWarningSink(WarningSink sink) {
  std::lock_guard<std::mutex> lock(sinkMutex);
  WarningSink previous = std::move(currentSink());
  currentSink() = std::move(sink);
  return previous;
}

}  // namespace hyperservo
