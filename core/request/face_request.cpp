#include "core/request/face_request.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/model/action_units.h"
#include "core/model/arkit.h"
#include "core/model/model_names.h"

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
  auto skip = [&out](const std::string& name) {
    if (std::find(out.skipped.begin(), out.skipped.end(), name) == out.skipped.end()) out.skipped.push_back(name);
  };
  for (const auto& [raw, w] : request.aus) {
    const std::string field = "aus." + raw.substr(0, 64);
    // The model's own table first (its config's arkit_names), ICT's for a model without one.
    if (const ArkitShape* shape = find_model_shape(model, raw)) {
      // ARKit trackers send all 52 coefficients every frame (and Live Link Face its head and
      // eye rotations, in radians, beside them), so a name this model cannot make is skipped
      // and listed, never an error, whatever its weight.
      if (shape->terms.empty() && is_tracker_channel(shape->name)) {
        if (!std::isfinite(w)) return invalid_argument("must be a finite number", field);
      } else {
        PDEFACE_RETURN_IF_ERROR(check_weight(w, field));
      }
      bool made = !shape->terms.empty();
      for (const AuTerm& term : shape->terms) made = made && model.descriptor_index(term.au) >= 0;
      if (!made) {
        skip(shape->name);
        continue;
      }
      if (w == 0.0) continue;
      for (const AuTerm& term : shape->terms) by_index[model.descriptor_index(term.au)] += term.weight * w;
      continue;
    }
    // A descriptor named exactly so (fitted models may use keys of their own), then FACS.
    int index = model.descriptor_index(raw);
    std::string name = raw;
    if (index < 0) {
      PDEFACE_ASSIGN_OR_RETURN(name, canonical_au_name(raw, field));
      index = model.descriptor_index(name);
    }
    PDEFACE_RETURN_IF_ERROR(check_weight(w, field));
    if (index < 0) {
      // An action unit of the FACS catalogue the model has no descriptor for is skipped and
      // listed, as ARKit shapes are; a number FACS does not have (AU99) is no name at all.
      if (!find_facs(au_number(name))) return not_found(model.no_such_descriptor(name), field);
      skip(name);
      continue;
    }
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
        skip(au.au);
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

Expected<ResolvedRequest> resolve_face(const FaceModel& model, const FaceRequest& request) {
  PDEFACE_ASSIGN_OR_RETURN(ResolvedRequest resolved, resolve_request(model, request));
  if (request.aus.size() > 1) {
    // Each weight is in [0, 1], so must their sum be (a sum of 128 made a face 1.9 m wide).
    FaceRequest explicit_only;
    explicit_only.aus = request.aus;
    PDEFACE_ASSIGN_OR_RETURN(const ResolvedRequest sums, resolve_request(model, explicit_only));
    for (const auto& [name, w] : sums.named) {
      if (w > kMaxWeight + 1e-9 || w < kMinWeight - 1e-9) {
        char total[32];
        std::snprintf(total, sizeof total, "%g", w);
        return out_of_range("the AUs given for " + name + " add up to " + total + "; the sum must be in [0, 1]",
                            "aus." + name);
      }
    }
  }
  return resolved;
}

Expected<FaceRequest> take_gaze(const FaceRequest& request, Gaze* gaze) {
  FaceRequest rest;
  rest.expression = request.expression;
  rest.expression_weight = request.expression_weight;
  Gaze sum;
  for (const auto& [raw, w] : request.aus) {
    const std::optional<Gaze> g = gaze_of_name(raw);
    if (!g) {
      rest.aus.emplace_back(raw, w);
      continue;
    }
    const std::string field = "aus." + raw.substr(0, 64);
    PDEFACE_RETURN_IF_ERROR(check_weight(w, field));
    sum.add(*g, w);
    for (const EyeGaze& e : sum.eyes) {
      for (double v : {e.left, e.right, e.up, e.down}) {
        if (v > kMaxWeight + 1e-9) return out_of_range("the gaze names of one eye and direction add up past 1", field);
      }
    }
  }
  *gaze = sum;
  return rest;
}

}  // namespace pdeface
