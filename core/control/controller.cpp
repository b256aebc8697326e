#include "control/controller.h"

#include "control/ibvs.h"
#include "control/pbvs.h"
#include "control/pbvs_pnp.h"
#include "util/errors.h"

namespace hyperservo {

std::vector<std::string> classicalControllerNames() {
  return {"pbvs", "pbvs-centroid", "ibvs-current", "ibvs-desired", "ibvs-mean", "pbvs-pnp"};
}

namespace {
class ScaledController : public Controller {
 public:
  ScaledController(std::unique_ptr<Controller> law, double limit) : law_(std::move(law)), limit_(limit) {}
  std::string name() const override { return law_->name() + kScaledSuffix; }
  void setDesired(const DesiredObservation& desired) override { law_->setDesired(desired); }
  Twist velocity(const ServoState& state) override { return scaleTwist(law_->velocity(state), limit_); }

 private:
  std::unique_ptr<Controller> law_;
  double limit_;
};
// The law's name without the "-scaled" suffix; empty when there is none.
std::string scaledLaw(const std::string& name) {
  const std::string suffix = kScaledSuffix;
  const bool scaled =
      name.size() > suffix.size() && name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0;
  return scaled ? name.substr(0, name.size() - suffix.size()) : std::string();
}
}  // namespace

bool isClassicalControllerName(const std::string& name) {
  const std::string scaled = scaledLaw(name);
  const std::string& law = scaled.empty() ? name : scaled;
  for (const std::string& known : classicalControllerNames())
    if (known == law) return true;
  return false;
}

void checkTeacherName(const std::string& name, const std::string& field) {
  if (isClassicalControllerName(name)) return;
  std::string known;
  for (const std::string& law : classicalControllerNames()) known += (known.empty() ? "" : ", ") + law;
  throw InputError::ofField(field, ": expected a classical controller (" + known + ", each also with " + kScaledSuffix +
                                       "), got \"" + name + "\"");
}

std::unique_ptr<Controller> makeController(const std::string& name, const ControllerContext& context) {
  if (const std::string law = scaledLaw(name); !law.empty()) {
    if (!(context.velocityLimit > 0.0)) throw InputError("velocity limit: must be positive for " + name);
    return std::make_unique<ScaledController>(makeController(law, context), context.velocityLimit);
  }
  const double lambda = context.lambda;
  if (name == "pbvs") return std::make_unique<PbvsController>(lambda);
  if (name == "pbvs-centroid") return std::make_unique<PbvsCentroidController>(context.object, lambda);
  if (name == "ibvs-current")
    return std::make_unique<IbvsController>(context.camera, InteractionDepth::Current, lambda);
  if (name == "ibvs-desired")
    return std::make_unique<IbvsController>(context.camera, InteractionDepth::Desired, lambda);
  if (name == "ibvs-mean") return std::make_unique<IbvsController>(context.camera, InteractionDepth::Mean, lambda);
  if (name == "pbvs-pnp") return std::make_unique<PbvsPnpController>(context.camera, context.object, lambda);
  std::string known;
  for (const auto& n : classicalControllerNames()) known += (known.empty() ? "" : ", ") + n;
  throw InputError::ofField("controller", ": unknown controller \"" + name + "\" (known: " + known +
                                              ", each also with the suffix " + kScaledSuffix + ")");
}

Twist clipTwist(const Twist& twist, double limit) { return twist.cwiseMax(-limit).cwiseMin(limit); }

Twist scaleTwist(const Twist& twist, double limit) {
  const double largest = twist.cwiseAbs().maxCoeff();
  return largest > limit ? Twist(twist * (limit / largest)) : twist;
}

}  // namespace hyperservo
