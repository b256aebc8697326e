#include "nn/module_tensors.h"

#include "util/errors.h"

#include <vector>

namespace hyperservo {

void exportModuleTensors(const torch::nn::Module& module, ModelFile& file) {
  file.tensors.clear();
  auto add = [&](const std::string& name, const torch::Tensor& value) {
    const torch::Tensor tensor = value.detach().to(torch::kCPU).to(torch::kFloat32).contiguous();
    NamedTensor out;
    out.name = name;
    out.shape.assign(tensor.sizes().begin(), tensor.sizes().end());
    out.values.assign(tensor.data_ptr<float>(), tensor.data_ptr<float>() + tensor.numel());
    file.tensors.push_back(std::move(out));
  };
  for (const auto& p : module.named_parameters()) add(p.key(), p.value());
  for (const auto& b : module.named_buffers()) add(b.key(), b.value());
}

void importModuleTensors(torch::nn::Module& module, const ModelFile& file, const std::string& kind) {
  torch::NoGradGuard noGrad;
  auto load = [&](const std::string& name, torch::Tensor& target) {
    const NamedTensor& tensor = file.tensor(name);
    if (std::vector<int64_t>(target.sizes().begin(), target.sizes().end()) != tensor.shape) {
      throw InputError(file.sourceFile + ": tensor " + name + " has the wrong shape for this " + kind);
    }
    target.copy_(
        torch::from_blob(const_cast<float*>(tensor.values.data()), target.sizes(), torch::kFloat32).to(target.dtype()));
  };
  for (auto& p : module.named_parameters()) load(p.key(), p.value());
  for (auto& b : module.named_buffers()) load(b.key(), b.value());
}

}  // namespace hyperservo
