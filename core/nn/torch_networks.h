#pragma once
// LibTorch versions of the neural controllers, for training. Include only
// from core's training sources and tests: widgets never see torch types.
//
//   ControllerNet net(ArchitectureSpec{Architecture::Hpn, 4});
//   torch::Tensor v = net->forward(sStar, s);   // [B, 6], 0.15 tanh
//   net->exportTo(modelFile);                   // weights for the Eigen loop

#include "nn/architecture.h"
#include "nn/model_file.h"

#include <torch/torch.h>

namespace hyperservo {

class ControllerNetImpl : public torch::nn::Module {
 public:
  explicit ControllerNetImpl(const ArchitectureSpec& spec);

  // Batched normalized desired and current keypoints, [B, 2n] each.
  torch::Tensor forward(const torch::Tensor& sStar, const torch::Tensor& keypoints);
  // AE-NC: the auto-encoder's reconstruction of s*.
  torch::Tensor reconstruct(const torch::Tensor& sStar);
  // Parameters trained in stage 1 (AE-NC's auto-encoder excluded).
  std::vector<torch::Tensor> controllerParameters();
  std::vector<torch::Tensor> autoEncoderParameters();

  const ArchitectureSpec& spec() const { return spec_; }
  void exportTo(ModelFile& file) const;    // tensors in parameterLayout order
  void importFrom(const ModelFile& file);  // throws InputError on shape mismatch

 private:
  torch::Tensor encode(const torch::Tensor& sStar);
  std::map<std::string, torch::nn::Linear> layers_;
  ArchitectureSpec spec_;
};
TORCH_MODULE(ControllerNet);

// Stage 1's imitation loss, shared by stage 3's L_NC: "mse", or "relative",
// the squared error over (|V|^2 + floor^2), which weighs the small commands
// near the goal as much as the large ones far from it.
torch::Tensor controllerImitationLoss(const torch::Tensor& prediction, const torch::Tensor& target,
                                      const std::string& loss, double relativeFloor);
// Throws InputError naming `field` (a configuration field, or a file and its field) unless `loss` is mse or relative.
void checkImitationLossName(const std::string& loss, const std::string& field);

}  // namespace hyperservo
