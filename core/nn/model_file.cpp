#include "nn/model_file.h"

#include "util/errors.h"
#include "util/hash.h"
#include "util/json_io.h"

#include <cstring>
#include <fstream>
#include <sstream>

namespace hyperservo {

namespace {

constexpr char kMagic[] = "HYPERSERVO-MODEL";  // 16 bytes, then the version
constexpr std::uint32_t kVersion = 1;
constexpr std::uint64_t kMaxTensorValues = 1ULL << 28;

template <typename T>
void put(std::string& out, T value) {
  out.append(reinterpret_cast<const char*>(&value), sizeof value);
}

// Reads from the file's bytes with bounds checks; every overrun is "truncated".
class Reader {
 public:
  Reader(const std::string& bytes, std::size_t end, std::string file)
      : bytes_(bytes), end_(end), file_(std::move(file)) {}
  template <typename T>
  T get() {
    T value;
    need(sizeof value);
    std::memcpy(&value, bytes_.data() + pos_, sizeof value);
    pos_ += sizeof value;
    return value;
  }
  std::string take(std::size_t count) {
    need(count);
    std::string taken = bytes_.substr(pos_, count);
    pos_ += count;
    return taken;
  }
  void copyFloats(float* out, std::size_t count) {
    need(count * sizeof(float));
    std::memcpy(out, bytes_.data() + pos_, count * sizeof(float));
    pos_ += count * sizeof(float);
  }
  bool atEnd() const { return pos_ == end_; }

 private:
  void need(std::size_t count) const {
    if (count > end_ - pos_) throw InputError(file_ + ": model file is truncated");
  }
  const std::string& bytes_;
  std::size_t end_;
  std::size_t pos_ = 0;
  std::string file_;
};

}  // namespace

std::int64_t NamedTensor::numel() const {
  std::int64_t elements = 1;
  for (std::int64_t d : shape) elements *= d;
  return elements;
}

void ModelFile::save(const std::string& path) const {
  std::string out(kMagic, 16);
  put(out, kVersion);
  const std::string meta = metadata.dump();
  put(out, static_cast<std::uint64_t>(meta.size()));
  out += meta;
  put(out, static_cast<std::uint32_t>(tensors.size()));
  for (const NamedTensor& t : tensors) {
    if (t.numel() != static_cast<std::int64_t>(t.values.size())) {
      throw std::logic_error("tensor " + t.name + ": shape and value count disagree");
    }
    put(out, static_cast<std::uint32_t>(t.name.size()));
    out += t.name;
    put(out, static_cast<std::uint32_t>(t.shape.size()));
    for (std::int64_t d : t.shape) put(out, d);
    out.append(reinterpret_cast<const char*>(t.values.data()), t.values.size() * sizeof(float));
  }
  put(out, fnv1a(out.data(), out.size()));
  writeFileAtomically(path, out);
}

ModelFile ModelFile::load(const std::string& path) {
  const std::string bytes = readFileBytes(path, "model file");
  if (bytes.size() < 16 || bytes.compare(0, 16, kMagic) != 0) {
    throw InputError(path + ": not a HyperServo model file");
  }
  if (bytes.size() < 16 + 4 + 8) throw InputError(path + ": model file is truncated");
  std::uint64_t stored;
  std::memcpy(&stored, bytes.data() + bytes.size() - 8, 8);
  Reader reader(bytes, bytes.size() - 8, path);
  reader.take(16);
  const auto version = reader.get<std::uint32_t>();
  if (version != kVersion) {
    throw InputError(path + ": model file version " + std::to_string(version) + " is not supported (expected " +
                     std::to_string(kVersion) + ")");
  }
  ModelFile model;
  model.sourceFile = path;
  const auto metaSize = reader.get<std::uint64_t>();
  if (metaSize > bytes.size()) throw InputError(path + ": model file is truncated");
  try {
    model.metadata = nlohmann::json::parse(reader.take(metaSize));
  } catch (const nlohmann::json::exception&) {
    throw InputError(path + ": model metadata is corrupted");
  }
  const auto count = reader.get<std::uint32_t>();
  for (std::uint32_t i = 0; i < count; ++i) {
    NamedTensor tensor;
    const auto nameSize = reader.get<std::uint32_t>();
    if (nameSize > 4096) throw InputError(path + ": model file is corrupted (tensor name)");
    tensor.name = reader.take(nameSize);
    const auto dims = reader.get<std::uint32_t>();
    if (dims > 8) throw InputError(path + ": model file is corrupted (tensor " + tensor.name + ")");
    std::uint64_t values = 1;
    for (std::uint32_t d = 0; d < dims; ++d) {
      const auto size = reader.get<std::int64_t>();
      if (size < 0 || static_cast<std::uint64_t>(size) > kMaxTensorValues) {
        throw InputError(path + ": model file is corrupted (tensor " + tensor.name + " shape)");
      }
      tensor.shape.push_back(size);
      values *= static_cast<std::uint64_t>(size);
      if (values > kMaxTensorValues)
        throw InputError(path + ": model file is corrupted (tensor " + tensor.name + " size)");
    }
    tensor.values.resize(values);
    reader.copyFloats(tensor.values.data(), values);
    model.tensors.push_back(std::move(tensor));
  }
  if (!reader.atEnd()) throw InputError(path + ": model file is corrupted (trailing bytes)");
  if (fnv1a(bytes.data(), bytes.size() - 8) != stored) {
    throw InputError(path + ": model file is corrupted (checksum mismatch)");
  }
  return model;
}

bool ModelFile::hasTensor(const std::string& name) const {
  for (const NamedTensor& t : tensors)
    if (t.name == name) return true;
  return false;
}

const NamedTensor& ModelFile::tensor(const std::string& name) const {
  for (const NamedTensor& t : tensors)
    if (t.name == name) return t;
  throw InputError(sourceFile + ": model has no tensor \"" + name + "\"");
}

}  // namespace hyperservo
