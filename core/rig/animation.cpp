#include "core/rig/animation.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "core/model/action_units.h"
#include "core/model/arkit.h"
#include "core/request/wire_values.h"

namespace pdeface {

using json = nlohmann::json;

Status validate_animation(const AnimationRequest& r) {
  if (r.keyframes.empty()) return invalid_argument("at least one keyframe is needed", "keyframes");
  if (r.keyframes.size() > kMaxKeyframes) {
    return out_of_range("at most " + std::to_string(kMaxKeyframes) + " keyframes", "keyframes");
  }
  for (size_t i = 0; i < r.keyframes.size(); ++i) {
    const double t = r.keyframes[i].t;
    const std::string field = "keyframes[" + std::to_string(i) + "].t";
    if (!std::isfinite(t)) return invalid_argument("must be a finite number of seconds", field);
    if (t < 0) return out_of_range("must be >= 0", field);
    if (t > kMaxAnimationSeconds) {
      return out_of_range("animations last at most " + std::to_string(int(kMaxAnimationSeconds)) + " s", field);
    }
    if (i > 0 && t < r.keyframes[i - 1].t + kMinKeyGapSeconds) {
      return invalid_argument("must be at least 0.001 s after the previous keyframe's t", field);
    }
  }
  if (!std::isfinite(r.fps) || (r.fps != 0 && (r.fps < 1 || r.fps > kMaxFps))) {
    return out_of_range("must be 0 (keys only) or in [1, " + std::to_string(int(kMaxFps)) + "]", "fps");
  }
  return Status::ok();
}

namespace {

Expected<Keyframe> parse_keyframe(const json& k, const std::string& at) {
  if (!k.is_object()) return invalid_argument("must be an object", at);
  Keyframe out;
  bool has_t = false;
  for (const auto& [key, v] : k.items()) {
    const std::string field = at + "." + key.substr(0, 64);
    if (key == "t") {
      if (!v.is_number()) return invalid_argument("must be a number of seconds", field);
      out.t = v.get<double>();
      has_t = true;
    } else if (key == "expression") {
      if (!v.is_string()) return invalid_argument("must be a string", field);
      out.face.expression = v.get<std::string>().substr(0, 64);
    } else if (key == "expression_weight") {
      PDEFACE_ASSIGN_OR_RETURN(out.face.expression_weight, json_weight(v, field));
    } else if (key == "aus") {
      if (!v.is_object()) return invalid_argument("must be an object of name: weight", field);
      if (v.size() > 128) return out_of_range("at most 128 entries", field);
      for (const auto& [name, wv] : v.items()) {
        PDEFACE_ASSIGN_OR_RETURN(const double w, json_weight(wv, field + "." + name.substr(0, 64)));
        out.face.aus.emplace_back(name, w);
      }
    } else {
      return invalid_argument("unknown key (expected t, expression, expression_weight, aus)", field);
    }
  }
  if (!has_t) return invalid_argument("is required", at + ".t");
  return out;
}

}  // namespace

Expected<AnimationRequest> parse_animation_json(const json& body, const std::vector<std::string>& allowed_extra) {
  if (!body.is_object()) return invalid_argument("the request body must be a JSON object", "body");
  AnimationRequest out;
  bool has_keys = false, has_preset = false;
  for (const auto& [key, v] : body.items()) {
    if (key == "keyframes") {
      if (!v.is_array()) return invalid_argument("must be an array", "keyframes");
      if (v.size() > kMaxKeyframes) {
        return out_of_range("at most " + std::to_string(kMaxKeyframes) + " keyframes", "keyframes");
      }
      for (size_t i = 0; i < v.size(); ++i) {
        PDEFACE_ASSIGN_OR_RETURN(Keyframe k, parse_keyframe(v[i], "keyframes[" + std::to_string(i) + "]"));
        out.keyframes.push_back(std::move(k));
      }
      has_keys = true;
    } else if (key == "preset") {
      if (!v.is_string()) return invalid_argument("must be a string", "preset");
      PDEFACE_ASSIGN_OR_RETURN(out.keyframes, animation_preset(v.get<std::string>()));
      has_preset = true;
    } else if (key == "interpolation") {
      const std::string s = v.is_string() ? v.get<std::string>() : "";
      if (s == "linear") {
        out.interpolation = Interpolation::kLinear;
      } else if (s == "cubic") {
        out.interpolation = Interpolation::kCubic;
      } else {
        return invalid_argument("must be \"linear\" or \"cubic\"", "interpolation");
      }
    } else if (key == "fps") {
      if (!v.is_number()) return invalid_argument("must be a number", "fps");
      out.fps = v.get<double>();
    } else if (std::find(allowed_extra.begin(), allowed_extra.end(), key) == allowed_extra.end()) {
      std::string expected = "keyframes, preset, interpolation, fps";
      for (const std::string& k : allowed_extra) expected += ", " + k;
      return invalid_argument("unknown key '" + key.substr(0, 64) + "' (expected " + expected + ")", key.substr(0, 64));
    }
  }
  if (has_keys && has_preset) return invalid_argument("give keyframes or a preset, not both", "preset");
  if (!has_keys && !has_preset) return invalid_argument("is required (or give a preset)", "keyframes");
  PDEFACE_RETURN_IF_ERROR(validate_animation(out));
  return out;
}

const std::vector<std::string>& animation_preset_names() {
  static const std::vector<std::string> kNames = {"thesis", "happy-disgust"};
  return kNames;
}

Expected<std::vector<Keyframe>> animation_preset(std::string_view name) {
  auto key = [](double t, const std::string& expression) {
    Keyframe k;
    k.t = t;
    k.face.expression = expression;
    return k;
  };
  if (name == "thesis") {
    return std::vector<Keyframe>{key(0, "neutral"), key(1, "happy"),   key(2, "sad"),
                                 key(3, "fear"),    key(4, "disgust"), key(5, "neutral")};
  }
  if (name == "happy-disgust") {
    Keyframe disgust = key(1.6, "");
    disgust.face.aus = {{"AU9", 1.0}, {"AU17", 0.7}};
    return std::vector<Keyframe>{key(0, "neutral"), key(0.8, "happy"), disgust};
  }
  return not_found("unknown preset '" + std::string(name.substr(0, 64)) + "' (presets: thesis, happy-disgust)",
                   "preset");
}

Expected<ResolvedAnimation> resolve_animation(const FaceModel& model, const AnimationRequest& request,
                                              TargetNaming naming, bool gaze) {
  PDEFACE_RETURN_IF_ERROR(validate_animation(request));
  ResolvedAnimation out;
  std::map<std::string, size_t> column;               // target name -> index in out.targets
  std::vector<std::map<size_t, double>> per_key;      // keyframe -> target -> weight
  std::set<std::string> skipped;
  auto add = [&](std::map<size_t, double>& key, const RigTargetPlan& t, double w) {
    auto [it, fresh] = column.emplace(t.name, out.targets.size());
    if (fresh) out.targets.push_back(t);
    key[it->second] += w;
  };
  for (size_t i = 0; i < request.keyframes.size(); ++i) {
    const std::string at = "keyframes[" + std::to_string(i) + "].";
    FaceRequest face = request.keyframes[i].face;
    std::map<size_t, double> key;
    if (gaze) {
      Gaze unused;
      auto rest = take_gaze(face, &unused);  // checks the gaze names' weights
      if (!rest) return Status(rest.status().code(), rest.status().message(), at + rest.status().field());
      for (const auto& [raw, w] : face.aus) {
        for (auto& [name, g] : gaze_targets(raw, naming == TargetNaming::kArkit)) {
          RigTargetPlan t;
          t.name = name;
          t.gaze = g;
          add(key, t, w);
        }
      }
      face = std::move(rest).value();
    }
    // Checks names and weights, and lists what the model lacks.
    auto r = resolve_request(model, face);
    if (!r) return Status(r.status().code(), r.status().message(), at + r.status().field());
    for (const std::string& s : r->skipped) {
      if (skipped.insert(s).second) out.skipped.push_back(s);
    }
    for (const auto& [raw, w] : face.aus) {
      auto plan = plan_name(model, raw, naming);
      if (!plan) return Status(plan.status().code(), plan.status().message(), at + plan.status().field());
      for (const RigTargetPlan& t : plan->targets) add(key, t, w);
    }
    if (!face.expression.empty() && face.expression != "neutral") {
      const Expression* e = find_expression(face.expression);  // known: resolve_request checked it
      for (const ExpressionAu& au : e->aus) {
        const int index = model.descriptor_index(au.au);
        if (index < 0) continue;
        for (const RigTargetPlan& t : descriptor_targets(model, index, naming)) {
          add(key, t, au.weight * face.expression_weight);
        }
      }
    }
    per_key.push_back(std::move(key));
    out.times.push_back(request.keyframes[i].t);
  }
  if (out.targets.empty()) {
    return invalid_argument("every keyframe is neutral: there is nothing to animate", "keyframes");
  }
  out.weights = Eigen::MatrixXd::Zero(Eigen::Index(per_key.size()), Eigen::Index(out.targets.size()));
  for (size_t k = 0; k < per_key.size(); ++k) {
    for (const auto& [c, w] : per_key[k]) out.weights(Eigen::Index(k), Eigen::Index(c)) = w;
  }
  return out;
}

RigPlan animation_rig_plan(const ResolvedAnimation& a) {
  RigPlan plan;
  plan.targets = a.targets;
  plan.skipped = a.skipped;
  return plan;
}

Eigen::MatrixXd monotone_tangents(const std::vector<double>& t, const Eigen::MatrixXd& y) {
  const Eigen::Index n = y.rows();
  Eigen::MatrixXd m = Eigen::MatrixXd::Zero(n, y.cols());
  for (Eigen::Index k = 1; k + 1 < n; ++k) {
    const double h0 = t[size_t(k)] - t[size_t(k - 1)], h1 = t[size_t(k + 1)] - t[size_t(k)];
    for (Eigen::Index c = 0; c < y.cols(); ++c) {
      const double d0 = (y(k, c) - y(k - 1, c)) / h0, d1 = (y(k + 1, c) - y(k, c)) / h1;
      if (d0 * d1 <= 0) continue;  // a local extremum or a flat side: the curve stops there
      // Weighted harmonic mean (Fritsch-Butland, as PCHIP does): monotone on both sides.
      const double w0 = 2 * h1 + h0, w1 = h1 + 2 * h0;
      m(k, c) = (w0 + w1) / (w0 / d0 + w1 / d1);
    }
  }
  return m;
}

Eigen::VectorXd sample_weights(const ResolvedAnimation& a, Interpolation interpolation, double t) {
  const size_t n = a.times.size();
  if (n == 1 || t <= a.times.front()) return a.weights.row(0).transpose();
  if (t >= a.times.back()) return a.weights.row(Eigen::Index(n - 1)).transpose();
  const size_t k = size_t(std::upper_bound(a.times.begin(), a.times.end(), t) - a.times.begin()) - 1;
  const double h = a.times[k + 1] - a.times[k];
  const double s = (t - a.times[k]) / h;
  const Eigen::VectorXd y0 = a.weights.row(Eigen::Index(k)).transpose();
  const Eigen::VectorXd y1 = a.weights.row(Eigen::Index(k + 1)).transpose();
  if (interpolation == Interpolation::kLinear) return (1 - s) * y0 + s * y1;
  const Eigen::MatrixXd m = monotone_tangents(a.times, a.weights);
  const double s2 = s * s, s3 = s2 * s;
  // glTF's CUBICSPLINE: tangents are in value per second, hence the factor h.
  return (2 * s3 - 3 * s2 + 1) * y0 + h * (s3 - 2 * s2 + s) * m.row(Eigen::Index(k)).transpose() +
         (-2 * s3 + 3 * s2) * y1 + h * (s3 - s2) * m.row(Eigen::Index(k + 1)).transpose();
}

WeightsAnimation weights_animation(const ResolvedAnimation& a, Interpolation interpolation, double fps) {
  WeightsAnimation out;
  const Eigen::Index targets = Eigen::Index(a.targets.size());
  if (fps > 0 && a.times.size() > 1) {
    // Sampled: every 1/fps from the first key, and the last key exactly (dropping a sample
    // that would fall within half a frame of it).
    std::vector<double> times;
    const double t0 = a.times.front(), t1 = a.times.back();
    for (long i = 0;; ++i) {
      const double t = t0 + double(i) / fps;
      if (t > t1 - 0.5 / fps) break;
      times.push_back(t);
    }
    times.push_back(t1);
    for (double t : times) {
      out.times.push_back(float(t));
      const Eigen::VectorXd w = sample_weights(a, interpolation, t);
      for (Eigen::Index c = 0; c < targets; ++c) out.values.push_back(float(w(c)));
    }
    return out;
  }
  for (double t : a.times) out.times.push_back(float(t));
  if (interpolation == Interpolation::kLinear || a.times.size() == 1) {
    for (Eigen::Index k = 0; k < a.weights.rows(); ++k) {
      for (Eigen::Index c = 0; c < targets; ++c) out.values.push_back(float(a.weights(k, c)));
    }
    return out;
  }
  out.cubic_spline = true;
  const Eigen::MatrixXd m = monotone_tangents(a.times, a.weights);
  for (Eigen::Index k = 0; k < a.weights.rows(); ++k) {
    for (Eigen::Index c = 0; c < targets; ++c) out.values.push_back(float(m(k, c)));  // in-tangent
    for (Eigen::Index c = 0; c < targets; ++c) out.values.push_back(float(a.weights(k, c)));
    for (Eigen::Index c = 0; c < targets; ++c) out.values.push_back(float(m(k, c)));  // out-tangent
  }
  return out;
}

}  // namespace pdeface
