#pragma once
// The optimizer state of a run folder (optimizer.pt), for stop and resume.
// LibTorch header: trainers only.

#include <torch/torch.h>

#include <filesystem>
#include <string>

namespace hyperservo {

// Through a temporary file and a rename, like every file of a run.
inline void saveOptimizer(torch::optim::Optimizer& optimizer, const std::filesystem::path& file) {
  torch::serialize::OutputArchive archive;
  optimizer.save(archive);
  const std::filesystem::path temporary = file.string() + ".tmp";
  archive.save_to(temporary.string());
  std::filesystem::rename(temporary, file);
}

inline void loadOptimizer(torch::optim::Optimizer& optimizer, const std::filesystem::path& file) {
  torch::serialize::InputArchive archive;
  archive.load_from(file.string());
  optimizer.load(archive);
}

}  // namespace hyperservo
