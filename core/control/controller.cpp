#include "control/controller.h"

#include "control/ibvs.h"
#include "control/pbvs.h"
#include "control/pbvs_pnp.h"
#include "util/errors.h"

namespace hyperservo {

std::vector<std::string> classicalControllerNames() {
  return {"pbvs", "pbvs-centroid", "ibvs-current", "ibvs-desired", "ibvs-mean", "pbvs-pnp"};
}

std::unique_ptr<Controller> makeController(const std::string& name,
                                           const ControllerContext& context) {
  const double lambda = context.lambda;
  if (name == "pbvs") return std::make_unique<PbvsController>(lambda);
  if (name == "pbvs-centroid") return std::make_unique<PbvsCentroidController>(context.object, lambda);
  if (name == "ibvs-current")
    return std::make_unique<IbvsController>(context.camera, InteractionDepth::Current, lambda);
  if (name == "ibvs-desired")
    return std::make_unique<IbvsController>(context.camera, InteractionDepth::Desired, lambda);
  if (name == "ibvs-mean")
    return std::make_unique<IbvsController>(context.camera, InteractionDepth::Mean, lambda);
  if (name == "pbvs-pnp")
    return std::make_unique<PbvsPnpController>(context.camera, context.object, lambda);
  std::string known;
  for (const auto& n : classicalControllerNames()) known += (known.empty() ? "" : ", ") + n;
  throw InputError("--controller: unknown controller \"" + name + "\" (known: " + known + ")");
}

Twist clipTwist(const Twist& v, double limit) { return v.cwiseMax(-limit).cwiseMin(limit); }

}  // namespace hyperservo
