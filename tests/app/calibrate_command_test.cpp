// `hyperservo calibrate` as a user runs it: bad input refused with its name.
#include <gtest/gtest.h>

#include "cli_runner.h"

namespace hyperservo::cli_test {
namespace {

TEST(CalibrateCommand, BadInputIsRefusedWithItsName) {
  expectRefused({
      {"calibrate lens --images /tmp --out /tmp/x.json", "expected camera or hand-eye"},
      {"calibrate camera --images /nonexistent --out /tmp/x.json", "--images /nonexistent: not a folder"},
      {"calibrate camera --images /tmp --board 9by6 --out /tmp/x.json", "--board: expected COLUMNSxROWS"},
      {"calibrate hand-eye --images /tmp --poses /nonexistent.jsonl --out /tmp/x.json",
       "/nonexistent.jsonl: cannot read"},
  });
}

}  // namespace
}  // namespace hyperservo::cli_test
