// model_file.cpp: .hsm files saved and loaded, and corrupt, foreign or
// mismatched ones refused.
#include "nn/model_file.h"

#include "nn/neural_controller.h"
#include "util/errors.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace hyperservo {
namespace {

namespace fs = std::filesystem;

std::string temp(const std::string& name) {
  return (fs::temp_directory_path() / ("hyperservo_model_" + name)).string();
}

ModelFile sample() {
  ModelFile m;
  m.metadata = {{"format", "hyperservo-controller"}, {"architecture", "fcn"}, {"keypoints", 4}, {"hidden", 8}};
  ArchitectureSpec spec{Architecture::Fcn, 4};
  spec.hidden = 8;
  for (const auto& [name, shape] : parameterLayout(spec)) {
    NamedTensor t{name, shape, {}};
    for (std::int64_t i = 0; i < t.numel(); ++i) t.values.push_back(0.01f * static_cast<float>(i % 17));
    m.tensors.push_back(t);
  }
  return m;
}

std::string bytesOf(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void writeBytes(const std::string& path, const std::string& bytes) { std::ofstream(path, std::ios::binary) << bytes; }

std::string loadError(const std::string& path) {
  try {
    const ModelFile m = ModelFile::load(path);
    const ObjectModel tag = ObjectModel::loadByNameOrPath("apriltag");
    NeuralNetwork::fromModel(m, &tag);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(ModelFile, SaveThenLoadGivesTheSameTensors) {
  const ModelFile m = sample();
  m.save(temp("ok.hsm"));
  const ModelFile back = ModelFile::load(temp("ok.hsm"));
  EXPECT_EQ(back.metadata, m.metadata);
  ASSERT_EQ(back.tensors.size(), m.tensors.size());
  for (std::size_t i = 0; i < m.tensors.size(); ++i) {
    EXPECT_EQ(back.tensors[i].name, m.tensors[i].name);
    EXPECT_EQ(back.tensors[i].shape, m.tensors[i].shape);
    EXPECT_EQ(back.tensors[i].values, m.tensors[i].values);
  }
  EXPECT_EQ(loadError(temp("ok.hsm")), "");
}

TEST(ModelFile, TruncatedCorruptedOrForeignFilesAreRefused) {
  sample().save(temp("src.hsm"));
  const std::string bytes = bytesOf(temp("src.hsm"));
  for (std::size_t keep : {std::size_t(0), std::size_t(10), std::size_t(40), bytes.size() / 2, bytes.size() - 1}) {
    writeBytes(temp("cut.hsm"), bytes.substr(0, keep));
    const std::string message = loadError(temp("cut.hsm"));
    EXPECT_NE(message.find(temp("cut.hsm")), std::string::npos) << keep;
    EXPECT_TRUE(message.find("truncated") != std::string::npos || message.find("corrupted") != std::string::npos ||
                message.find("not a HyperServo model") != std::string::npos)
        << keep << ": " << message;
  }
  std::string flipped = bytes;
  flipped[bytes.size() - 100] ^= 0x40;  // inside the last tensor's values
  writeBytes(temp("flip.hsm"), flipped);
  EXPECT_NE(loadError(temp("flip.hsm")).find("checksum mismatch"), std::string::npos);
  writeBytes(temp("text.hsm"), "{\"not\": \"a model\"}");
  EXPECT_NE(loadError(temp("text.hsm")).find("not a HyperServo model file"), std::string::npos);
  EXPECT_NE(loadError(temp("missing.hsm")).find("cannot open"), std::string::npos);
}

TEST(ModelFile, KeypointCountMustMatchTheObject) {
  const ModelFile m = sample();
  m.save(temp("four.hsm"));
  const ObjectModel port = ObjectModel::loadByNameOrPath("charging_port");
  try {
    NeuralNetwork::fromModel(ModelFile::load(temp("four.hsm")), &port);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("model has 4 keypoints but object \"charging_port\" has 5"), std::string::npos)
        << e.what();
  }
}

TEST(ModelFile, TensorsMustFitTheArchitecture) {
  ModelFile m = sample();
  m.tensors[0].shape = {8, 10};
  m.tensors[0].values.resize(80);
  m.save(temp("shape.hsm"));
  EXPECT_NE(loadError(temp("shape.hsm")).find("wrong shape"), std::string::npos);
  ModelFile notController = sample();
  notController.metadata["format"] = "something-else";
  notController.save(temp("format.hsm"));
  EXPECT_NE(loadError(temp("format.hsm")).find("not a controller model"), std::string::npos);
  ModelFile missing = sample();
  missing.tensors.pop_back();
  missing.save(temp("missingtensor.hsm"));
  EXPECT_NE(loadError(temp("missingtensor.hsm")).find("has no tensor \"nc.2.bias\""), std::string::npos);
}

}  // namespace
}  // namespace hyperservo
