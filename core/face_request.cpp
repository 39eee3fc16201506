#include "core/face_request.h"

#include <cmath>

#include "core/action_units.h"
#include "core/arkit.h"

namespace pdeface {

namespace {

Status check_weight(double w, const std::string& field) {
  if (!std::isfinite(w)) return invalid_argument("weight must be a finite number", field);
  if (w < kMinWeight || w > kMaxWeight) return out_of_range("weight must be in [0, 1]", field);
  return Status::ok();
}

}  // namespace

Expected<ResolvedRequest> resolve_request(const FaceModel& model, const FaceRequest& request) {
  ResolvedRequest out;
  std::map<int, double> by_index;
  for (const auto& [raw, w] : request.aus) {
    const std::string field = "aus." + raw.substr(0, 64);
    if (const ArkitShape* shape = find_arkit_shape(raw)) {
      // ARKit trackers send all 52 coefficients every frame, so a shape this model cannot
      // make is skipped (and listed), never an error.
      PDEFACE_RETURN_IF_ERROR(check_weight(w, field));
      if (w == 0.0) continue;
      bool made = !shape->terms.empty();
      for (const AuTerm& term : shape->terms) made = made && model.descriptor_index(term.au) >= 0;
      if (!made) {
        out.skipped.push_back(shape->name);
        continue;
      }
      for (const AuTerm& term : shape->terms) by_index[model.descriptor_index(term.au)] += term.weight * w;
      continue;
    }
    auto name = canonical_au_name(raw, field);
    if (!name) return name.status();
    PDEFACE_RETURN_IF_ERROR(check_weight(w, field));
    const int index = model.descriptor_index(*name);
    if (index < 0) return not_found(model.no_such_descriptor(*name), field);
    by_index[index] += w;
  }
  if (!request.expression.empty() && request.expression != "neutral") {
    const Expression* e = find_expression(request.expression);
    if (!e) {
      std::string known = "neutral";
      for (const Expression& x : expressions()) known += ", " + x.name;
      return not_found("unknown expression '" + request.expression.substr(0, 64) + "' (expected " + known + ")",
                       "expression");
    }
    PDEFACE_RETURN_IF_ERROR(check_weight(request.expression_weight, "expression_weight"));
    for (const ExpressionAu& au : e->aus) {
      const int index = model.descriptor_index(au.au);
      if (index < 0) {
        out.skipped.push_back(au.au);
        continue;
      }
      by_index[index] += au.weight * request.expression_weight;
    }
  }
  for (const auto& [index, w] : by_index) {
    if (w == 0.0) continue;
    out.weights.emplace_back(index, w);
    out.named[model.descriptors[size_t(index)].name] = w;
  }
  return out;
}

}  // namespace pdeface
