#include "observe/observer_rules.h"

#include "util/json_io.h"

#include <algorithm>
#include <set>

namespace hyperservo {

namespace {

// One table of (JSON name, field, upper bound) drives loading and saving alike.
template <typename Rules, typename Visitor>
void visitRules(Rules& rules, Visitor&& visit) {
  visit("minimum_peak", rules.minimumPeak, 1.0);
  visit("maximum_reprojection_px", rules.maximumReprojectionPx, 1e4);
  visit("search_peak", rules.searchPeak, 1.0);
  visit("tracking_radius_px", rules.trackingRadiusPx, 1e4);
  visit("maximum_planar_view_angle_deg", rules.maximumPlanarViewAngleDeg, 90.0);
  visit("beyond_training_views_deg", rules.beyondTrainingViewsDeg, 90.0);
  visit("completion_peak", rules.completionPeak, 1.0);
  visit("completion_radius_px", rules.completionRadiusPx, 1e4);
  visit("view_disagreement_px", rules.viewDisagreementPx, 1e4);
  visit("visible_peak", rules.visiblePeak, 1.0);
}

}  // namespace

ObserverRules ObserverRules::load(const std::string& file) {
  const JsonDocument doc = JsonDocument::load(file);
  const JsonField root = doc.root();
  root.requireObject();
  ObserverRules rules;
  std::set<std::string> known;
  visitRules(rules, [&](const char* name, double& field, double most) {
    known.insert(name);
    if (!root.has(name)) return;
    field = root.number(name);
    if (field < 0.0 || field > most) {
      root.member(name).fail("must be in [0, " + nlohmann::json(most).dump() + "], got " +
                             nlohmann::json(field).dump());
    }
  });
  for (const auto& item : root.raw().items()) {
    if (!known.count(item.key())) root.member(item.key()).fail("unknown observer rule");
  }
  return rules;
}

nlohmann::json ObserverRules::toJson() const {
  nlohmann::json document;
  ObserverRules copy = *this;
  visitRules(copy, [&](const char* name, double& field, double) { document[name] = field; });
  return document;
}

double ObserverRules::viewLimitDeg(bool planar) const {
  const double trained = trainedViewAngleDeg + beyondTrainingViewsDeg;
  return std::min(planar ? maximumPlanarViewAngleDeg : 90.0, trained);
}

}  // namespace hyperservo
