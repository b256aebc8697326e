#pragma once
// The neural controllers of the paper (DESIGN §4), described without LibTorch:
// their parameter layout is shared by the LibTorch trainer and the Eigen
// servo loop.
//
//   ArchitectureSpec hpn{Architecture::Hpn, /*keypoints=*/4};
//   ParameterCounts c = countParameters(hpn);  // trainable 532,486, in the loop 69,638

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace hyperservo {

// ObjectHpn ("ohpn", issue 31): HPN-NC whose hyper network also reads the
// object's 3D keypoints, so one model servoes objects it never trained on. It
// generates the low-level NC's first layer as well as its last, and its output
// is taken relative to the one at e = 0, so it rests at every goal. It adds a
// generated gain times an IBVS step L+ e, which makes the law near every goal
// the one IBVS has, and leaves the network the rest.
enum class Architecture { Fcn, Hpn, DenseNet, Ae, ObjectHpn };

// The interaction matrix of ObjectHpn's IBVS step: the desired view's, L*, or
// ViSP's MEAN, (L* + L(s, Z))/2, with the current depths Z estimated from the
// image (objectMeanIbvsStep), so the step stays good far from the goal. With
// Mean the low-level NC also reads the step: six numbers in the camera's
// motion, whatever the object, which its correction can be a function of.
enum class IbvsInteraction { Desired, Mean };

// ObjectHpn's keypoint slots: an object of up to this many keypoints fills the
// first of them, in its file's order; the rest are masked out.
constexpr int kObjectKeypointSlots = 8;
// Per slot, what ObjectHpn's hyper network reads: x*, y* (normalized), the
// keypoint's X, Y, Z in the desired camera's frame in decimetres, and 1 for a
// filled slot (0 for an empty one, whose other entries are 0).
constexpr int kObjectConditionPerSlot = 6;
constexpr double kObjectPointScale = 10.0;  // metres to decimetres: values of order one

struct ArchitectureSpec {
  Architecture architecture = Architecture::Hpn;
  int keypoints = 4;
  int hidden = 256;       // FCN, low-level NC, hyper net and AE-NC controller widths
  int denseGrowth = 209;  // DenseNet-NC: units per dense layer (~281k parameters for n = 4)
  int denseLayers = 4;
  int latent = 8;     // AE-NC latent size
  int aeHidden = 64;  // AE-NC encoder/decoder hidden width
  // ObjectHpn only; a model file without the field is Desired, the first design.
  IbvsInteraction ibvsInteraction = IbvsInteraction::Mean;

  // The low-level NC's input, the keypoint error (ObjectHpn: 2 per slot).
  int inputSize() const { return 2 * keypoints; }
  // What ObjectHpn's generated first layer reads: the error, and with the mean interaction the IBVS step too.
  int firstLayerInputs() const {
    return inputSize() + (architecture == Architecture::ObjectHpn && ibvsInteraction == IbvsInteraction::Mean ? 6 : 0);
  }
  // What fixes the controller for one desired pose: s* (ObjectHpn: the condition above).
  int conditionSize() const {
    return architecture == Architecture::ObjectHpn ? kObjectConditionPerSlot * keypoints : inputSize();
  }
  bool hasHyperNet() const { return architecture == Architecture::Hpn || architecture == Architecture::ObjectHpn; }
  // What the hyper net generates: the last layer, hidden x 6 weights + 6
  // biases; ObjectHpn also the first, firstLayerInputs x hidden weights + hidden
  // biases, so the error is read as the object's geometry asks.
  int generatedLastSize() const { return hidden * 6 + 6; }
  int generatedFirstSize() const { return hidden * firstLayerInputs() + hidden; }
  // ObjectHpn's 6 x 6 gain on the IBVS step (objectDesiredIbvsStep, objectMeanIbvsStep).
  static constexpr int kGeneratedGainSize = 36;
  int generatedSize() const {
    return generatedLastSize() +
           (architecture == Architecture::ObjectHpn ? generatedFirstSize() + kGeneratedGainSize : 0);
  }
};

std::string architectureName(Architecture architecture);        // "hpn", "fcn", "densenet", "ae", "ohpn"
std::string ibvsInteractionName(IbvsInteraction interaction);   // "desired", "mean"
IbvsInteraction parseIbvsInteraction(const std::string& name);  // throws InputError
std::string architectureLongName(Architecture architecture);    // "HPN-NC", ...
Architecture parseArchitecture(const std::string& name);        // throws InputError

struct ParameterCounts {
  std::int64_t trainable = 0;  // trained in stage 1
  std::int64_t inLoop = 0;     // evaluated at every servo step
  std::int64_t frozen = 0;     // AE-NC's auto-encoder, trained before and then frozen
};
ParameterCounts countParameters(const ArchitectureSpec& spec);

// Every tensor of the model and its shape, in file order (weights are [out, in]).
std::vector<std::pair<std::string, std::vector<std::int64_t>>> parameterLayout(const ArchitectureSpec& spec);

// ObjectHpn's condition: normalized desired keypoints (x1, y1, ...) and the
// object's keypoints in the desired camera's frame (metres; see
// objectConditionForView, which finds them by PnP), one per slot. Laid out in three
// blocks: the padded s* (2 per slot), then X, Y, Z (3 per slot), then the
// mask flags (1 per slot), so the condition opens with the padded s*. Throws
// std::invalid_argument when they differ in count or exceed the slots.
Eigen::VectorXf objectCondition(const ArchitectureSpec& spec, const Eigen::VectorXf& sStarNormalized,
                                const std::vector<Eigen::Vector3d>& objectPoints);
// ObjectHpn's interaction matrix at the desired view [2 slots x 6]: each
// filled slot's rows from x*, y* and its depth Z* in the desired camera, zero
// rows for the empty ones.
Eigen::MatrixXd objectDesiredInteraction(const ArchitectureSpec& spec, const Eigen::VectorXf& condition);
// Its pseudo-inverse [6 x 2 slots], the step of IbvsInteraction::Desired.
Eigen::MatrixXf objectDesiredIbvsStep(const ArchitectureSpec& spec, const Eigen::VectorXf& condition);
// IbvsInteraction::Mean's estimate of the current depths is Z*_k times this
// factor: the desired keypoints' spread over the current ones' (RMS distance to
// their mean over the filled slots), held to [1/4, 4].
double objectDepthRatio(const float* sStar, const float* current, const float* mask, int slots);
// The step v solving (L* + L(s, Z))/2 v = s* - s in least squares, for the
// padded normalized current keypoints s; `desiredInteraction` is objectDesiredInteraction.
Eigen::Matrix<float, 6, 1> objectMeanIbvsStep(const ArchitectureSpec& spec, const Eigen::VectorXf& condition,
                                              const Eigen::MatrixXd& desiredInteraction,
                                              const Eigen::VectorXf& current);

// Normalized keypoints padded with zeros to the spec's slots (ObjectHpn), or as they are.
Eigen::VectorXf paddedKeypoints(const ArchitectureSpec& spec, const Eigen::VectorXf& normalized);

}  // namespace hyperservo
