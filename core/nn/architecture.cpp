#include "nn/architecture.h"

#include "util/errors.h"

namespace hyperservo {

std::string architectureName(Architecture a) {
  switch (a) {
    case Architecture::Fcn:
      return "fcn";
    case Architecture::Hpn:
      return "hpn";
    case Architecture::DenseNet:
      return "densenet";
    case Architecture::Ae:
      return "ae";
  }
  return "?";
}

std::string architectureLongName(Architecture a) {
  switch (a) {
    case Architecture::Fcn:
      return "FCN-NC";
    case Architecture::Hpn:
      return "HPN-NC";
    case Architecture::DenseNet:
      return "DenseNet-NC";
    case Architecture::Ae:
      return "AE-NC";
  }
  return "?";
}

Architecture parseArchitecture(const std::string& name) {
  for (Architecture a : {Architecture::Fcn, Architecture::Hpn, Architecture::DenseNet, Architecture::Ae}) {
    if (architectureName(a) == name) return a;
  }
  throw InputError("unknown architecture \"" + name + "\" (known: hpn, fcn, densenet, ae)");
}

namespace {
void linear(std::vector<std::pair<std::string, std::vector<std::int64_t>>>& out, const std::string& name,
            std::int64_t in, std::int64_t outSize) {
  out.push_back({name + ".weight", {outSize, in}});
  out.push_back({name + ".bias", {outSize}});
}
}  // namespace

std::vector<std::pair<std::string, std::vector<std::int64_t>>> parameterLayout(const ArchitectureSpec& s) {
  std::vector<std::pair<std::string, std::vector<std::int64_t>>> out;
  const std::int64_t in = s.inputSize(), h = s.hidden;
  switch (s.architecture) {
    case Architecture::Fcn:
      linear(out, "nc.0", in, h);
      linear(out, "nc.1", h, h);
      linear(out, "nc.2", h, 6);
      break;
    case Architecture::Hpn:
      linear(out, "nc.0", in, h);
      linear(out, "nc.1", h, h);
      linear(out, "hyper.0", in, h);
      linear(out, "hyper.1", h, h);
      linear(out, "hyper.2", h, s.generatedSize());
      break;
    case Architecture::DenseNet: {
      std::int64_t width = 2 * in;  // concat(s*, s)
      for (int i = 0; i < s.denseLayers; ++i) {
        linear(out, "dense." + std::to_string(i), width, s.denseGrowth);
        width += s.denseGrowth;
      }
      linear(out, "out", width, 6);
      break;
    }
    case Architecture::Ae:
      linear(out, "encoder.0", in, s.aeHidden);
      linear(out, "encoder.1", s.aeHidden, s.latent);
      linear(out, "decoder.0", s.latent, s.aeHidden);
      linear(out, "decoder.1", s.aeHidden, in);
      linear(out, "nc.0", in + s.latent, h);
      linear(out, "nc.1", h, h);
      linear(out, "nc.2", h, 6);
      break;
  }
  return out;
}

ParameterCounts countParameters(const ArchitectureSpec& spec) {
  ParameterCounts c;
  for (const auto& [name, shape] : parameterLayout(spec)) {
    std::int64_t n = 1;
    for (std::int64_t d : shape) n *= d;
    const bool autoEncoder = name.rfind("encoder.", 0) == 0 || name.rfind("decoder.", 0) == 0;
    const bool hyper = name.rfind("hyper.", 0) == 0;
    if (autoEncoder)
      c.frozen += n;
    else
      c.trainable += n;
    if (!autoEncoder && !hyper) c.inLoop += n;
  }
  // HPN's loop runs the generated last layer instead of the hyper net.
  if (spec.architecture == Architecture::Hpn) c.inLoop += spec.generatedSize();
  return c;
}

}  // namespace hyperservo
