#pragma once
// The QtTest suites' strict fixture: a test during which Qt or core warns
// fails, as the GoogleTest suites fail on core's warnings. Call it from each
// test class's init(). The offscreen platform's one notice, that it cannot
// resize windows from size hints, is the platform's and is let through.
//
//   void init() { test_support::failOnWarnings(); }

#include "util/warnings.h"

#include <QRegularExpression>
#include <QtTest>

namespace test_support {

inline void failOnWarnings() {
  QTest::failOnWarning(
      QRegularExpression(QStringLiteral("^(?!This plugin does not support propagateSizeHints\\(\\)$)")));
  hyperservo::setWarningSink([](const std::string& message) { qWarning("core warned: %s", message.c_str()); });
}

}  // namespace test_support
