// Animations in AU space: parsing with errors that name the field, expression-to-expression
// transitions that never pass through neutral, monotone cubic curves (no overshoot), and the
// glTF tracks evaluating to the curve they were made from.
#include <cmath>

#include <gtest/gtest.h>

#include "core/rig/animation.h"
#include "core/model/synthetic_models.h"

namespace pdeface {
namespace {

using json = nlohmann::json;

const FaceModel& head() {
  static const FaceModel m = make_analytic_head_model();
  return m;
}

const char* kExample = R"({"keyframes": [{"t": 0, "expression": "neutral"}, {"t": 0.8, "expression": "happy"},
                                         {"t": 1.6, "aus": {"AU9": 1, "AU17": 0.7}}], "interpolation": "linear"})";

ResolvedAnimation resolved(const std::string& body) {
  auto r = parse_animation_json(json::parse(body));
  EXPECT_TRUE(r.has_value()) << r.status().to_string();
  auto a = resolve_animation(head(), *r);
  EXPECT_TRUE(a.has_value()) << a.status().to_string();
  return *a;
}

// What a glTF player computes from a written track at time t (spec formulas, independent of
// sample_weights).
std::vector<double> play(const WeightsAnimation& a, size_t targets, double t) {
  const size_t n = a.times.size();
  const size_t stride = a.cubic_spline ? 3 * targets : targets;
  const size_t value_at = a.cubic_spline ? targets : 0;
  std::vector<double> out(targets);
  auto value = [&](size_t k, size_t c) { return double(a.values[k * stride + value_at + c]); };
  if (t <= a.times.front() || n == 1) {
    for (size_t c = 0; c < targets; ++c) out[c] = value(0, c);
    return out;
  }
  if (t >= a.times.back()) {
    for (size_t c = 0; c < targets; ++c) out[c] = value(n - 1, c);
    return out;
  }
  size_t k = 0;
  while (a.times[k + 1] <= t) ++k;
  const double td = a.times[k + 1] - a.times[k], s = (t - a.times[k]) / td;
  for (size_t c = 0; c < targets; ++c) {
    if (!a.cubic_spline) {
      out[c] = (1 - s) * value(k, c) + s * value(k + 1, c);
    } else {
      const double b = a.values[k * stride + 2 * targets + c];   // out-tangent of k
      const double in = a.values[(k + 1) * stride + c];          // in-tangent of k+1
      const double s2 = s * s, s3 = s2 * s;
      out[c] = (2 * s3 - 3 * s2 + 1) * value(k, c) + td * (s3 - 2 * s2 + s) * b + (-2 * s3 + 3 * s2) * value(k + 1, c) +
               td * (s3 - s2) * in;
    }
  }
  return out;
}

TEST(AnimationParse, TheIssuesExampleResolves) {
  const ResolvedAnimation a = resolved(kExample);
  // Targets in order of first use: happy's AUs, then the third key's (a JSON object's names
  // come in name order).
  std::vector<std::string> names;
  for (const RigTargetPlan& t : a.targets) names.push_back(t.name);
  EXPECT_EQ(names, (std::vector<std::string>{"AU6", "AU12", "AU17", "AU9"}));
  for (const RigTargetPlan& t : a.targets) {
    ASSERT_EQ(t.recipe.size(), 1u);
    EXPECT_EQ(head().descriptors[size_t(t.recipe[0].first)].name, t.name);
  }
  EXPECT_EQ(a.times, (std::vector<double>{0, 0.8, 1.6}));
  EXPECT_EQ(a.weights.row(0).sum(), 0.0);
  EXPECT_EQ(a.weights(1, 0), 1.0);  // happy: AU6
  EXPECT_EQ(a.weights(1, 1), 1.0);  // happy: AU12
  EXPECT_EQ(a.weights(2, 3), 1.0);  // AU9
  EXPECT_EQ(a.weights(2, 2), 0.7);  // AU17
}

TEST(AnimationParse, ErrorsNameTheField) {
  struct Case {
    std::string body, field;
  } cases[] = {
      {R"({"keyframes": [{"t": 0}, {"t": 0.5, "aus": {"AU99": 1}}]})", "keyframes[1].aus.AU99"},
      {R"({"keyframes": [{"t": 1}, {"t": 0.5}]})", "keyframes[1].t"},
      {R"({"keyframes": [{"t": 0}, {"t": 0.0001}]})", "keyframes[1].t"},
      {R"({"keyframes": [{"t": 0}, {"t": 61}]})", "keyframes[1].t"},
      {R"({"keyframes": [{"t": -1}]})", "keyframes[0].t"},
      {R"({"keyframes": [{"expression": "happy"}]})", "keyframes[0].t"},
      {R"({"keyframes": [{"t": 0, "smile": 1}]})", "keyframes[0].smile"},
      {R"({"keyframes": [{"t": 0, "aus": {"AU12": "Z"}}]})", "keyframes[0].aus.AU12"},
      {R"({"keyframes": [{"t": 0, "aus": {"AU12": 1.5}}]})", "keyframes[0].aus.AU12"},
      {R"({"keyframes": [{"t": 0, "expression": "bored"}]})", "keyframes[0].expression"},
      {R"({"keyframes": [{"t": 0, "expression": "happy"}], "interpolation": "spline"})", "interpolation"},
      {R"({"keyframes": [{"t": 0, "expression": "happy"}], "fps": 500})", "fps"},
      {R"({"keyframes": [{"t": 0, "expression": "happy"}], "speed": 2})", "speed"},
      {R"({"keyframes": [{"t": 0, "expression": "happy"}], "preset": "thesis"})", "preset"},
      {R"({"preset": "ballet"})", "preset"},
      {R"({"interpolation": "linear"})", "keyframes"},
      {R"({"keyframes": [{"t": 0}, {"t": 1, "expression": "neutral"}]})", "keyframes"},
      {R"([1, 2])", "body"},
  };
  for (const Case& c : cases) {
    auto r = parse_animation_json(json::parse(c.body));
    Status s = r.status();
    if (r) s = resolve_animation(head(), *r).status();
    EXPECT_FALSE(s.is_ok()) << c.body;
    EXPECT_EQ(s.field(), c.field) << c.body << " -> " << s.to_string();
  }
  json many = {{"keyframes", json::array()}};
  for (size_t i = 0; i <= kMaxKeyframes; ++i) many["keyframes"].push_back({{"t", double(i) * 0.01}});
  auto r = parse_animation_json(many);
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.status().code(), StatusCode::kOutOfRange);
  EXPECT_EQ(r.status().field(), "keyframes");
  // Keys the caller handles (model, names) may be allowed through.
  EXPECT_TRUE(parse_animation_json(json::parse(R"({"preset": "thesis", "model": "x"})"), {"model"}).has_value());
}

TEST(AnimationParse, EveryPrefixAndMutationFailsCleanly) {
  const std::string body = kExample;
  for (size_t n = 0; n < body.size(); ++n) {
    const json j = json::parse(body.substr(0, n), nullptr, false);
    if (j.is_discarded()) continue;
    auto r = parse_animation_json(j);  // must return, value or error
    (void)r;
  }
  // Every value replaced by every JSON type.
  const json base = json::parse(body);
  const json kinds[] = {json(nullptr), json(true), json(-1e308), json("x"), json::array(), json::object()};
  for (const json& k : kinds) {
    for (const char* top : {"keyframes", "interpolation", "fps"}) {
      json b = base;
      b[top] = k;
      (void)parse_animation_json(b);
    }
    for (const char* key : {"t", "expression", "expression_weight", "aus"}) {
      json b = base;
      b["keyframes"][1][key] = k;
      auto r = parse_animation_json(b);
      if (r) (void)resolve_animation(head(), *r);
    }
  }
}

// The point of animating in AU space: from happy to disgust the face never passes through
// neutral (some weight stays at least half way up at every instant), with either curve.
TEST(Animation, ExpressionToExpressionNeverReturnsToNeutral) {
  const ResolvedAnimation a = resolved(kExample);
  for (Interpolation in : {Interpolation::kLinear, Interpolation::kCubic}) {
    for (int i = 0; i <= 200; ++i) {
      const double t = 0.8 + 0.8 * i / 200.0;
      EXPECT_GE(sample_weights(a, in, t).maxCoeff(), 0.5 - 1e-12) << "t " << t;
    }
  }
}

TEST(Animation, CubicIsMonotoneBetweenKeysAndSmooth) {
  const ResolvedAnimation a = resolved(R"({"keyframes": [{"t": 0, "expression": "neutral"},
      {"t": 0.3, "aus": {"AU12": 0.2}}, {"t": 0.5, "aus": {"AU12": 1, "AU1": 0.4}}, {"t": 1.7, "aus": {"AU12": 0.9}},
      {"t": 2, "expression": "sad"}], "interpolation": "cubic"})");
  const Eigen::MatrixXd m = monotone_tangents(a.times, a.weights);
  EXPECT_EQ(m.row(0).norm(), 0.0);
  EXPECT_EQ(m.row(m.rows() - 1).norm(), 0.0);
  for (size_t k = 0; k + 1 < a.times.size(); ++k) {
    const Eigen::VectorXd lo = a.weights.row(Eigen::Index(k)).cwiseMin(a.weights.row(Eigen::Index(k + 1))).transpose();
    const Eigen::VectorXd hi = a.weights.row(Eigen::Index(k)).cwiseMax(a.weights.row(Eigen::Index(k + 1))).transpose();
    for (int i = 0; i <= 100; ++i) {
      const double t = a.times[k] + (a.times[k + 1] - a.times[k]) * i / 100.0;
      const Eigen::VectorXd w = sample_weights(a, Interpolation::kCubic, t);
      EXPECT_TRUE(((w - lo).array() >= -1e-12).all() && ((hi - w).array() >= -1e-12).all()) << "t " << t;
    }
  }
  // C1 at every key: one-sided difference quotients agree.
  for (size_t k = 1; k + 1 < a.times.size(); ++k) {
    const double t = a.times[k], h = 1e-6;
    const Eigen::VectorXd left = (sample_weights(a, Interpolation::kCubic, t) -
                                  sample_weights(a, Interpolation::kCubic, t - h)) / h;
    const Eigen::VectorXd right = (sample_weights(a, Interpolation::kCubic, t + h) -
                                   sample_weights(a, Interpolation::kCubic, t)) / h;
    EXPECT_LT((left - right).cwiseAbs().maxCoeff(), 1e-3) << "key " << k;
  }
}

TEST(Animation, WrittenTracksPlayBackTheCurve) {
  const ResolvedAnimation a = resolved(kExample);
  const size_t targets = a.targets.size();
  for (Interpolation in : {Interpolation::kLinear, Interpolation::kCubic}) {
    for (double fps : {0.0, 30.0}) {
      const WeightsAnimation w = weights_animation(a, in, fps);
      EXPECT_EQ(w.cubic_spline, in == Interpolation::kCubic && fps == 0);
      EXPECT_EQ(w.values.size(), w.times.size() * targets * (w.cubic_spline ? 3 : 1));
      EXPECT_FLOAT_EQ(w.times.front(), 0.0f);
      EXPECT_FLOAT_EQ(w.times.back(), 1.6f);
      if (fps > 0) {
        EXPECT_EQ(w.times.size(), 49u);  // 0, 1/30, ..., 47/30, then 1.6
        EXPECT_NEAR(w.times[1] - w.times[0], 1.0 / 30, 1e-6);
      }
      // Sampled tracks are LINEAR between samples, so they match the cubic curve only at the
      // samples; keys-only tracks match it everywhere.
      for (int i = 0; i <= 160; ++i) {
        const double t = 1.6 * i / 160.0;
        if (fps > 0 && in == Interpolation::kCubic && std::abs(t * 30 - std::round(t * 30)) > 1e-9) continue;
        const std::vector<double> got = play(w, targets, t);
        const Eigen::VectorXd expect = sample_weights(a, in, t);
        for (size_t c = 0; c < targets; ++c) EXPECT_NEAR(got[c], expect(Eigen::Index(c)), 1e-5) << "t " << t;
      }
    }
  }
}

TEST(Animation, ThesisPresetIsTheFourExpressionsInSequence) {
  auto keys = animation_preset("thesis");
  ASSERT_TRUE(keys.has_value());
  std::vector<std::string> seq;
  for (const Keyframe& k : *keys) seq.push_back(k.face.expression);
  EXPECT_EQ(seq, (std::vector<std::string>{"neutral", "happy", "sad", "fear", "disgust", "neutral"}));
  const ResolvedAnimation a = resolved(R"({"preset": "thesis"})");
  EXPECT_EQ(a.targets.size(), 8u);  // AU1, AU2, AU4, AU6, AU9, AU12, AU15, AU17
  EXPECT_TRUE(a.skipped.empty());
  // Between two expressions (happy at 1 s, sad at 2 s) some AU is always at least half on.
  for (int i = 0; i <= 100; ++i) EXPECT_GE(sample_weights(a, Interpolation::kLinear, 1 + i / 100.0).maxCoeff(), 0.5);
  for (const std::string& name : animation_preset_names()) EXPECT_TRUE(animation_preset(name).has_value());
}

TEST(Animation, TargetsAreTheNamesGivenUnderEachNaming) {
  auto request = parse_animation_json(nlohmann::json::parse(R"({"keyframes": [{"t": 0, "aus": {"mouthSmileLeft": 1}},
      {"t": 1, "aus": {"browInnerUp": 1, "AU12": 0.5, "mouthRollLower": 0.4, "mouthRollUpper": 0.2}}]})"));
  ASSERT_TRUE(request.has_value());
  auto names = [](const RigPlan& p) {
    std::vector<std::string> out;
    for (const auto& t : p.targets) out.push_back(t.name);
    return out;
  };
  auto facs = resolve_animation(head(), *request, TargetNaming::kFacs);
  ASSERT_TRUE(facs.has_value()) << facs.status().to_string();
  // The head has no AU28: the rolls are skipped.
  EXPECT_EQ(names(animation_rig_plan(*facs)), (std::vector<std::string>{"L12", "AU12", "AU1"}));
  EXPECT_EQ(facs->skipped, (std::vector<std::string>{"mouthRollLower", "mouthRollUpper"}));
  auto arkit = resolve_animation(head(), *request, TargetNaming::kArkit);
  ASSERT_TRUE(arkit.has_value()) << arkit.status().to_string();
  // AU12 is played by its two ARKit halves (the head has L12 and R12). (The rolls staying two
  // targets on a model with AU28: tests/contract/names_test.py, on ict-hifi.)
  EXPECT_EQ(names(animation_rig_plan(*arkit)), (std::vector<std::string>{"mouthSmileLeft", "mouthSmileRight", "browInnerUp"}));
  // mouthSmileLeft at 0.5 from AU12 in the second key; AU12's right half likewise.
  EXPECT_EQ(arkit->weights(0, 0), 1.0);
  EXPECT_EQ(arkit->weights(1, 0), 0.5);
  EXPECT_EQ(arkit->weights(1, 1), 0.5);
  EXPECT_EQ(arkit->weights(1, 2), 1.0);
}

}  // namespace
}  // namespace pdeface
