#pragma once
// The HyperServo model file: JSON metadata (architecture, object, camera,
// keypoint order, normalization, training command, metrics) plus named
// float32 tensors, closed by a checksum. Readable without LibTorch, so the
// servo loop and `hyperservo info` never need it.
//
//   ModelFile m = ModelFile::load("resources/models/apriltag_hpn.hsm");
//   const NamedTensor& w = m.tensor("hyper.0.weight");
//   m.save("copy.hsm");  // atomic

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace hyperservo {

struct NamedTensor {
  std::string name;
  std::vector<std::int64_t> shape;
  std::vector<float> values;  // row-major
  std::int64_t numel() const;
};

struct ModelFile {
  nlohmann::json metadata = nlohmann::json::object();
  std::vector<NamedTensor> tensors;

  // Throws InputError naming the file: not a model file, truncated, corrupted
  // (checksum), or inconsistent tensor sizes.
  static ModelFile load(const std::string& path);
  void save(const std::string& path) const;

  const NamedTensor& tensor(const std::string& name) const;  // throws InputError
  bool hasTensor(const std::string& name) const;
  std::string sourceFile;
};

}  // namespace hyperservo
