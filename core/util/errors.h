#pragma once
#include <stdexcept>
#include <string>

namespace hyperservo {

// A user-supplied file or value is invalid. The message names the file and
// the field (e.g. "objects/x.json: keypoints[2].position[1]: expected a finite
// number"); the CLI prints it and exits with code 2.
//
//   throw InputError::ofField("scene", ": expected lab, unseen or plain, got \"mars\"");
//   // what(): scene: expected ...; the command line prints --scene: expected ...
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;

  // A bad value of a configuration field: the message is the field's name,
  // then `rest` (": expected ..." or " VALUE: ..."), so that a front end can
  // name the field its own way, as the command line names it by its flag.
  static InputError ofField(const std::string& field, const std::string& rest) {
    InputError error(field + rest);
    error.field_ = field;
    error.rest_ = rest;
    return error;
  }
  const std::string& field() const { return field_; }  // empty when the message names a file
  const std::string& rest() const { return rest_; }

 private:
  std::string field_, rest_;
};

// Runs `work`, naming `field` before the message of any InputError it throws
// that names no field yet ("camera folder:shots: holds no png, jpg or bmp images").
template <typename Work>
auto namingField(const std::string& field, Work&& work) -> decltype(work()) {
  try {
    return work();
  } catch (const InputError& error) {
    if (!error.field().empty()) throw;
    throw InputError::ofField(field, std::string(" ") + error.what());
  }
}

}  // namespace hyperservo
