// The Eigen servo-loop forward against the LibTorch forward, for every architecture.
#include "nn/torch_networks.h"

#include "nn/neural_controller.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>

namespace hyperservo {
namespace {

class EigenEqualsTorch : public ::testing::TestWithParam<std::tuple<Architecture, int, IbvsInteraction>> {};

TEST_P(EigenEqualsTorch, ForwardWithin1e5) {
  const auto [architecture, keypoints, interaction] = GetParam();
  torch::manual_seed(3);
  ArchitectureSpec spec;
  spec.architecture = architecture;
  spec.keypoints = keypoints;
  spec.ibvsInteraction = interaction;
  ControllerNet net(spec);
  // Moderate weights so that the tanh is not saturated and differences show.
  {
    torch::NoGradGuard guard;
    for (auto& p : net->parameters()) p.mul_(2.0);
  }
  ModelFile file;
  net->exportTo(file);
  file.metadata = {{"format", "hyperservo-controller"},
                   {"architecture", architectureName(architecture)},
                   {"keypoints", keypoints},
                   {"hidden", spec.hidden},
                   {"ibvs_interaction", ibvsInteractionName(interaction)}};
  // One file per process: CTest runs the parameterised cases side by side.
  const std::string path =
      (std::filesystem::temp_directory_path() / ("hyperservo_eigen_torch_" + std::to_string(::getpid()) + ".hsm"))
          .string();
  file.save(path);
  const NeuralNetwork eigen = NeuralNetwork::fromModel(ModelFile::load(path));

  // ObjectHpn's s* is its condition, wider than the keypoints it opens with.
  const int batch = 64, d = spec.inputSize(), conditionSize = spec.conditionSize();
  torch::Tensor sStar = 0.5 * torch::randn({batch, conditionSize});
  if (architecture == Architecture::ObjectHpn) {
    // A condition as a view gives it: every slot but the last filled, keypoints 1 to 3 dm in front.
    std::vector<float> rows;
    for (int b = 0; b < batch; ++b) {
      std::vector<Eigen::Vector3d> seen;
      Eigen::VectorXf desired(2 * (keypoints - 1));
      for (int k = 0; k + 1 < keypoints; ++k) {
        const Eigen::Vector3d point = Eigen::Vector3d::Random() * 0.05 + Eigen::Vector3d(0, 0, 0.2);
        seen.push_back(point);
        desired.segment<2>(2 * k) = (point.head<2>() / point.z()).cast<float>();
      }
      const Eigen::VectorXf condition = objectCondition(spec, desired, seen);
      rows.insert(rows.end(), condition.data(), condition.data() + conditionSize);
    }
    sStar = torch::from_blob(rows.data(), {batch, conditionSize}, torch::kFloat32).clone();
  }
  const torch::Tensor s = sStar.narrow(1, 0, d) + 0.3 * torch::randn({batch, d});
  const torch::Tensor reference = net->forward(sStar, s).detach();
  double largest = 0.0, spread = 0.0;
  for (int b = 0; b < batch; ++b) {
    const Eigen::VectorXf desired =
        Eigen::Map<const Eigen::VectorXf>(sStar[b].contiguous().data_ptr<float>(), conditionSize);
    const Eigen::VectorXf current = Eigen::Map<const Eigen::VectorXf>(s[b].contiguous().data_ptr<float>(), d);
    const Eigen::Matrix<float, 6, 1> v = eigen.forward(eigen.prepare(desired), current);
    for (int k = 0; k < 6; ++k) {
      largest = std::max(largest, std::abs(double(v(k)) - reference[b][k].item<double>()));
      spread = std::max(spread, std::abs(double(v(k))));
    }
  }
  EXPECT_LT(largest, 1e-5) << architectureName(architecture);
  EXPECT_GT(spread, 1e-3) << "outputs must not be trivially zero";

  // Save then load into a fresh LibTorch network: the same outputs.
  ControllerNet reloaded(spec);
  reloaded->importFrom(ModelFile::load(path));
  EXPECT_TRUE(torch::equal(reloaded->forward(sStar, s), net->forward(sStar, s)));
}

INSTANTIATE_TEST_SUITE_P(AllArchitectures, EigenEqualsTorch,
                         ::testing::Combine(::testing::Values(Architecture::Fcn, Architecture::Hpn,
                                                              Architecture::DenseNet, Architecture::Ae,
                                                              Architecture::ObjectHpn),
                                            ::testing::Values(4, 5), ::testing::Values(IbvsInteraction::Mean)));
// ObjectHpn models from before the mean interaction.
INSTANTIATE_TEST_SUITE_P(DesiredInteraction, EigenEqualsTorch,
                         ::testing::Combine(::testing::Values(Architecture::ObjectHpn), ::testing::Values(4, 5),
                                            ::testing::Values(IbvsInteraction::Desired)));

TEST(TorchNetworks, AutoEncoderIsFrozenInTheControllerLoss) {
  ControllerNet net(ArchitectureSpec{Architecture::Ae, 4});
  const torch::Tensor sStar = torch::randn({8, 8}), s = torch::randn({8, 8});
  net->forward(sStar, s).sum().backward();
  for (auto& p : net->autoEncoderParameters())
    EXPECT_FALSE(p.grad().defined() && p.grad().abs().sum().item<double>() > 0);
  for (auto& p : net->controllerParameters()) EXPECT_TRUE(p.grad().defined());
}

TEST(TorchNetworks, HyperNetGetsGradients) {
  ControllerNet net(ArchitectureSpec{Architecture::Hpn, 4});
  const torch::Tensor sStar = torch::randn({8, 8}), s = torch::randn({8, 8});
  net->forward(sStar, s).pow(2).sum().backward();
  for (auto& p : net->controllerParameters()) {
    ASSERT_TRUE(p.grad().defined());
    EXPECT_GT(p.grad().abs().sum().item<double>(), 0.0);
  }
}

}  // namespace
}  // namespace hyperservo
