// json_io.cpp: atomic writes, and field paths in errors.
#include "util/json_io.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace hyperservo {
namespace {

TEST(JsonIo, AtomicWriteReplacesTheFileWhole) {
  const auto path = (std::filesystem::temp_directory_path() / "hyperservo_atomic.json").string();
  writeFileAtomically(path, "first");
  writeFileAtomically(path, "second, longer");
  std::ifstream in(path);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(text, "second, longer");
  EXPECT_THROW(writeFileAtomically("/nonexistent-folder/x.json", "x"), std::runtime_error);
}

TEST(JsonIo, FieldPathsAppearInErrors) {
  const nlohmann::json j = nlohmann::json::parse(R"({"a": {"b": [1, "x"]}})");
  const JsonField root(j, "f.json", "");
  try {
    root.member("a").member("b").element(1).asNumber();
    FAIL();
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "f.json: a.b[1]: expected a number, got string");
  }
  try {
    root.member("a").member("c");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "f.json: a.c: missing field");
  }
}

}  // namespace
}  // namespace hyperservo
