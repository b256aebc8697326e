#pragma once
// Validated reading of user JSON files and atomic writing of results.
//
//   JsonDocument doc = JsonDocument::load("camera.json");
//   double fx = doc.root().positiveNumber("fx");
//
// Every accessor throws InputError naming the file and the field's path.

#include "util/errors.h"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace hyperservo {

class JsonField {
 public:
  JsonField(const nlohmann::json& value, std::string file, std::string path);

  const nlohmann::json& raw() const { return value_; }
  const std::string& path() const { return path_; }
  bool has(const std::string& key) const;

  JsonField member(const std::string& key) const;  // required member
  JsonField element(std::size_t index) const;      // required array element
  std::size_t arraySize() const;                   // throws unless an array
  void requireObject() const;

  double number(const std::string& key) const;  // finite number
  double positiveNumber(const std::string& key) const;
  int positiveInteger(const std::string& key) const;
  std::string string(const std::string& key) const;
  bool boolean(const std::string& key) const;  // true or false
  std::vector<double> numbers(const std::string& key, std::size_t expectedSize) const;

  double asNumber() const;
  std::string asString() const;

  [[noreturn]] void fail(const std::string& what) const;

 private:
  const nlohmann::json& value_;
  std::string file_;
  std::string path_;
};

class JsonDocument {
 public:
  static JsonDocument load(const std::string& file);
  JsonField root() const { return JsonField(json_, file_, ""); }
  const std::string& file() const { return file_; }

 private:
  nlohmann::json json_;
  std::string file_;
};

// The whole file as bytes; throws InputError("<path>: cannot open <what>").
std::string readFileBytes(const std::string& path, const std::string& what = "file");

// Writes `contents` to `path` through a temporary file in the same folder and
// a rename, so a reader never sees a half-written file.
void writeFileAtomically(const std::string& path, const std::string& contents);

}  // namespace hyperservo
