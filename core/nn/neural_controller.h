#pragma once
// Neural controllers in the servo loop, in plain Eigen (no LibTorch call per
// step). For HPN-NC the hyper net runs once per desired pose and the loop
// runs only the generated low-level NC; AE-NC encodes s* once.
//
//   ModelFile file = ModelFile::load("resources/models/apriltag_hpn.hsm");
//   NeuralController nc(NeuralNetwork::fromModel(file, object), camera);
//   nc.setDesired(desired);              // HPN: generates the last layer
//   Twist v = nc.velocity(state);        // ~µs

#include "control/controller.h"
#include "nn/architecture.h"
#include "nn/model_file.h"

#include <Eigen/Core>

#include <optional>

namespace hyperservo {

// Weights of one architecture, float32 as trained.
class NeuralNetwork {
 public:
  // Throws InputError when the file is not a controller model, its tensors do
  // not match its architecture, or (with `object`) its keypoints differ from
  // the object's.
  static NeuralNetwork fromModel(const ModelFile& file, const ObjectModel* object = nullptr);
  static ArchitectureSpec specFromMetadata(const nlohmann::json& metadata, const std::string& file);

  struct Layer {
    Eigen::MatrixXf weight;  // [out, in], column-major
    Eigen::VectorXf bias;
  };
  // What one desired pose fixes: HPN's generated last layer, AE's latent code.
  struct Prepared {
    Eigen::VectorXf sStar;               // normalized desired keypoints
    Layer generated;                     // HPN: the last layer
    Layer generatedFirst;                // ObjectHpn: the first layer too
    Eigen::VectorXf atRest;              // ObjectHpn: the last layer's output at e = 0, taken off every output
    Eigen::MatrixXf ibvs;                // ObjectHpn, desired interaction: the generated gain times L*+, [6 x inputs]
    Eigen::Matrix<float, 6, 6> gain;     // ObjectHpn, mean interaction: the generated gain
    Eigen::MatrixXd desiredInteraction;  // and L* [inputs x 6], with
    Eigen::VectorXf condition;           // the condition it was built from
    Eigen::VectorXf latent;              // AE only
  };

  const ArchitectureSpec& spec() const { return spec_; }
  // ObjectHpn reads its condition (objectCondition) instead of s*.
  Prepared prepare(const Eigen::VectorXf& sStarNormalized) const;
  // Camera twist (0.15 tanh output) for normalized current keypoints (ObjectHpn: padded).
  Eigen::Matrix<float, 6, 1> forward(const Prepared& prepared, const Eigen::VectorXf& sNormalized) const;
  // AE-NC's reconstruction of s* (for tests and `info`).
  Eigen::VectorXf reconstruct(const Eigen::VectorXf& sStarNormalized) const;

 private:
  int layerIndex(const std::string& name) const;
  const Layer& layer(const std::string& name) const { return layers_[layerIndex(name)].second; }
  void resolveLoopLayers();
  ArchitectureSpec spec_;
  std::vector<std::pair<std::string, Layer>> layers_;
  std::vector<int> loop_;  // indices in layers_ of the layers run at every step, in order
};

// ObjectHpn's condition for a desired view: the desired keypoints and the
// object's keypoints in the desired camera's frame, from PnP on those pixels
// (with three keypoints, of P3P's solutions the one that puts the keypoints'
// centroid nearest the optical axis). The frame makes the condition blind to where the user put the
// object's origin, and gives the hyper network the depths that scale the
// motion. nullopt when PnP finds no pose.
std::optional<Eigen::VectorXf> objectConditionForView(const ArchitectureSpec& spec, const CameraModel& camera,
                                                      const std::vector<Eigen::Vector3d>& objectPoints,
                                                      const Eigen::VectorXd& desiredPixels);

// Normalized image coordinates (x = (u - cx)/fx, y = (v - cy)/fy) of pixels
// (u1, v1, ...): the networks' input normalization.
Eigen::VectorXf normalizeKeypoints(const CameraModel& camera, const Eigen::VectorXd& pixels);

class NeuralController : public Controller {
 public:
  // `objectPoints`: the object's keypoints, which an ObjectHpn network reads with s*.
  NeuralController(NeuralNetwork network, const CameraModel& camera, std::vector<Eigen::Vector3d> objectPoints = {});
  std::string name() const override { return architectureName(network_.spec().architecture); }
  void setDesired(const DesiredObservation& desired) override;
  Twist velocity(const ServoState& state) override;

 private:
  NeuralNetwork network_;
  CameraModel camera_;
  std::vector<Eigen::Vector3d> objectPoints_;
  NeuralNetwork::Prepared prepared_;
  bool prepared_ok_ = true;  // ObjectHpn: false when PnP found no pose for the desired view (it stays still)
};

// A classical controller by name, or a neural one (hpn, fcn, densenet, ae, ohpn)
// loaded from `modelPath`, whose architecture must match the name.
std::unique_ptr<Controller> makeAnyController(const std::string& name, const ControllerContext& context,
                                              const std::string& modelPath);
// The shipped any-object controller (resources/models/any_object_ohpn.hsm),
// which servoes an object of up to kObjectKeypointSlots keypoints before any
// training: its path, or "" when it is not shipped or the object has more.
std::string anyObjectModelFor(const ObjectModel& object);

// hpn, fcn, densenet, ae, ohpn: the controllers that need a model file.
std::vector<std::string> neuralControllerNames();
bool isNeuralControllerName(const std::string& name);

}  // namespace hyperservo
