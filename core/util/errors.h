#pragma once
#include <stdexcept>
#include <string>

namespace hyperservo {

// A user-supplied file or value is invalid. The message names the file and
// the field (e.g. "objects/x.json: keypoints[2].position[1]: expected a finite
// number"); the CLI prints it and exits with code 2.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace hyperservo
