#pragma once
// The neural controllers of the paper (DESIGN §4), described without LibTorch:
// their parameter layout is shared by the LibTorch trainer and the Eigen
// servo loop.
//
//   ArchitectureSpec hpn{Architecture::Hpn, /*keypoints=*/4};
//   ParameterCounts c = countParameters(hpn);  // trainable 532,486, in the loop 69,638

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace hyperservo {

enum class Architecture { Fcn, Hpn, DenseNet, Ae };

struct ArchitectureSpec {
  Architecture architecture = Architecture::Hpn;
  int keypoints = 4;
  int hidden = 256;       // FCN, low-level NC, hyper net and AE-NC controller widths
  int denseGrowth = 209;  // DenseNet-NC: units per dense layer (~281k parameters for n = 4)
  int denseLayers = 4;
  int latent = 8;     // AE-NC latent size
  int aeHidden = 64;  // AE-NC encoder/decoder hidden width

  int inputSize() const { return 2 * keypoints; }
  // Size of the generated last layer: hidden x 6 weights + 6 biases.
  int generatedSize() const { return hidden * 6 + 6; }
};

std::string architectureName(Architecture architecture);      // "hpn", "fcn", "densenet", "ae"
std::string architectureLongName(Architecture architecture);  // "HPN-NC", ...
Architecture parseArchitecture(const std::string& name);      // throws InputError

struct ParameterCounts {
  std::int64_t trainable = 0;  // trained in stage 1
  std::int64_t inLoop = 0;     // evaluated at every servo step
  std::int64_t frozen = 0;     // AE-NC's auto-encoder, trained before and then frozen
};
ParameterCounts countParameters(const ArchitectureSpec& spec);

// Every tensor of the model and its shape, in file order (weights are [out, in]).
std::vector<std::pair<std::string, std::vector<std::int64_t>>> parameterLayout(const ArchitectureSpec& spec);

}  // namespace hyperservo
