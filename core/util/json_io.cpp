#include "util/json_io.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <system_error>

#include <fcntl.h>
#include <unistd.h>

namespace hyperservo {

namespace {
std::string typeName(const nlohmann::json& value) { return value.type_name(); }
}  // namespace

JsonField::JsonField(const nlohmann::json& value, std::string file, std::string path)
    : value_(value), file_(std::move(file)), path_(std::move(path)) {}

void JsonField::fail(const std::string& what) const {
  std::string where = file_;
  where += ": ";
  where += path_.empty() ? std::string("(top level)") : path_;
  throw InputError(where + ": " + what);
}

void JsonField::requireObject() const {
  if (!value_.is_object()) fail("expected an object, got " + typeName(value_));
}

bool JsonField::has(const std::string& key) const { return value_.is_object() && value_.contains(key); }

JsonField JsonField::member(const std::string& key) const {
  requireObject();
  const std::string childPath = path_.empty() ? key : path_ + "." + key;
  auto it = value_.find(key);
  if (it == value_.end()) JsonField(value_, file_, childPath).fail("missing field");
  return JsonField(*it, file_, childPath);
}

std::size_t JsonField::arraySize() const {
  if (!value_.is_array()) fail("expected an array, got " + typeName(value_));
  return value_.size();
}

JsonField JsonField::element(std::size_t index) const {
  const std::size_t size = arraySize();
  const std::string childPath = path_ + "[" + std::to_string(index) + "]";
  if (index >= size) JsonField(value_, file_, childPath).fail("missing array element");
  return JsonField(value_[index], file_, childPath);
}

double JsonField::asNumber() const {
  if (!value_.is_number()) fail("expected a number, got " + typeName(value_));
  const double number = value_.get<double>();
  if (!std::isfinite(number)) fail("expected a finite number, got " + value_.dump());
  return number;
}

std::string JsonField::asString() const {
  if (!value_.is_string()) fail("expected a string, got " + typeName(value_));
  return value_.get<std::string>();
}

double JsonField::number(const std::string& key) const { return member(key).asNumber(); }

double JsonField::positiveNumber(const std::string& key) const {
  JsonField field = member(key);
  const double number = field.asNumber();
  if (!(number > 0.0)) field.fail("expected a positive number, got " + field.raw().dump());
  return number;
}

int JsonField::positiveInteger(const std::string& key) const {
  JsonField field = member(key);
  const double number = field.asNumber();
  if (!field.raw().is_number_integer() && std::floor(number) != number) {
    field.fail("expected a whole number, got " + field.raw().dump());
  }
  if (number < 1 || number > 1e6) field.fail("expected a whole number in [1, 1000000], got " + field.raw().dump());
  return static_cast<int>(number);
}

std::string JsonField::string(const std::string& key) const { return member(key).asString(); }

bool JsonField::boolean(const std::string& key) const {
  JsonField field = member(key);
  if (!field.raw().is_boolean()) field.fail("expected true or false, got " + field.raw().dump());
  return field.raw().get<bool>();
}

std::vector<double> JsonField::numbers(const std::string& key, std::size_t expectedSize) const {
  JsonField field = member(key);
  const std::size_t size = field.arraySize();
  if (size != expectedSize) {
    field.fail("expected " + std::to_string(expectedSize) + " numbers, got " + std::to_string(size));
  }
  std::vector<double> out;
  for (std::size_t i = 0; i < size; ++i) out.push_back(field.element(i).asNumber());
  return out;
}

namespace {

// Builds the DOM like nlohmann's own parser while tracking the path of the
// value being read, so that a syntax error or an out-of-range number is
// reported as "keypoints[1].position[2]" rather than as a byte offset.
class PathTrackingParser : public nlohmann::detail::json_sax_dom_parser<nlohmann::json> {
  using Base = nlohmann::detail::json_sax_dom_parser<nlohmann::json>;

 public:
  explicit PathTrackingParser(nlohmann::json& result) : Base(result, true) {}

  bool null() { return value(Base::null()); }
  bool boolean(bool item) { return value(Base::boolean(item)); }
  bool number_integer(number_integer_t item) { return value(Base::number_integer(item)); }
  bool number_unsigned(number_unsigned_t item) { return value(Base::number_unsigned(item)); }
  bool number_float(number_float_t item, const string_t& text) { return value(Base::number_float(item, text)); }
  bool string(string_t& item) { return value(Base::string(item)); }
  bool binary(binary_t& item) { return value(Base::binary(item)); }
  bool start_object(std::size_t elements) {
    frames_.push_back({false, 0, ""});
    return Base::start_object(elements);
  }
  bool key(string_t& name) {
    frames_.back().key = name;
    return Base::key(name);
  }
  bool end_object() {
    frames_.pop_back();
    return value(Base::end_object());
  }
  bool start_array(std::size_t elements) {
    frames_.push_back({true, 0, ""});
    return Base::start_array(elements);
  }
  bool end_array() {
    frames_.pop_back();
    return value(Base::end_array());
  }
  bool parse_error(std::size_t position, const std::string& token, const nlohmann::detail::exception& error) {
    errorPosition_ = position;
    errorToken_ = token;
    errorIsRange_ = error.id == 406;
    return false;
  }

  std::string path() const {
    std::string joined;
    for (const Frame& f : frames_) {
      if (f.isArray)
        joined += "[" + std::to_string(f.index) + "]";
      else if (!f.key.empty())
        joined += (joined.empty() ? "" : ".") + f.key;
    }
    return joined;
  }
  std::size_t errorPosition() const { return errorPosition_; }
  const std::string& errorToken() const { return errorToken_; }
  bool errorIsRange() const { return errorIsRange_; }

 private:
  struct Frame {
    bool isArray;
    std::size_t index;
    std::string key;
  };
  // After a complete value, an enclosing array moves to its next element.
  bool value(bool ok) {
    if (!frames_.empty() && frames_.back().isArray) ++frames_.back().index;
    return ok;
  }
  std::vector<Frame> frames_;
  std::size_t errorPosition_ = 0;
  std::string errorToken_;
  bool errorIsRange_ = false;
};

std::string lineAndColumn(const std::string& text, std::size_t position) {
  std::size_t line = 1, column = 1;
  for (std::size_t i = 0; i + 1 < position && i < text.size(); ++i) {
    if (text[i] == '\n') {
      ++line;
      column = 1;
    } else {
      ++column;
    }
  }
  return "line " + std::to_string(line) + ", column " + std::to_string(column);
}

}  // namespace

std::string readFileBytes(const std::string& path, const std::string& what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open " + what);
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

JsonDocument JsonDocument::load(const std::string& file) {
  const std::string text = readFileBytes(file);
  JsonDocument doc;
  doc.file_ = file;
  PathTrackingParser parser(doc.json_);
  if (!nlohmann::json::sax_parse(text, &parser)) {
    const std::string path = parser.path();
    const std::string where = file + ": " + (path.empty() ? "" : path + ": ");
    if (parser.errorIsRange()) {
      throw InputError(where + "expected a finite number, got " + parser.errorToken());
    }
    throw InputError(where + "not valid JSON at " + lineAndColumn(text, parser.errorPosition()) + " (near '" +
                     parser.errorToken() + "')");
  }
  return doc;
}

void writeFileAtomically(const std::string& path, const std::string& contents) {
  const std::string temporary = path + ".tmp" + std::to_string(::getpid());
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error(path + ": cannot write (cannot create " + temporary + ")");
    out << contents;
    out.flush();
    if (!out) {
      std::remove(temporary.c_str());
      throw std::runtime_error(path + ": write failed");
    }
  }
  // Flush to disk before the rename so a crash cannot leave an empty file.
  const int fd = ::open(temporary.c_str(), O_RDONLY);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
  if (std::rename(temporary.c_str(), path.c_str()) != 0) {
    std::remove(temporary.c_str());
    throw std::runtime_error(path + ": cannot rename " + temporary + " into place");
  }
}

}  // namespace hyperservo
