#pragma once
// A LibTorch module's parameters and buffers to and from a model file's named
// tensors, by their module paths. Include only from core's LibTorch sources.

#include "nn/model_file.h"

#include <torch/torch.h>

#include <string>

namespace hyperservo {

// Replaces file.tensors with the module's parameters and buffers (float32, CPU).
void exportModuleTensors(const torch::nn::Module& module, ModelFile& file);
// Copies each named tensor into the module; throws InputError naming the file
// and tensor when one is missing or of another shape than this `kind` of network has.
void importModuleTensors(torch::nn::Module& module, const ModelFile& file, const std::string& kind);

}  // namespace hyperservo
