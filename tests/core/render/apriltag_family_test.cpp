// apriltag_family.cpp: libapriltag's families by name, and an unknown one
// refused naming the object file's field.
#include "render/apriltag_family.h"

#include "util/errors.h"

#include <gtest/gtest.h>

namespace hyperservo {
namespace {

TEST(AprilTagFamily, EachKnownFamilyHasItsCodesAndBits) {
  const std::pair<const char*, int> families[] = {{"tag36h11", 36}, {"tag25h9", 25}, {"tag16h5", 16}};
  for (const auto& [name, bits] : families) {
    const AprilTagFamily family(name, "objects/tag.json");
    ASSERT_NE(family.get(), nullptr) << name;
    EXPECT_EQ(static_cast<int>(family.get()->nbits), bits) << name;
    EXPECT_GT(family.get()->ncodes, 0u) << name;
  }
}

TEST(AprilTagFamily, AnUnknownFamilyNamesTheFileAndField) {
  try {
    AprilTagFamily family("tag99h1", "objects/tag.json");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("objects/tag.json: appearance.family"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace hyperservo
