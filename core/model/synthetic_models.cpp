#include "core/model/synthetic_models.h"

#include <cmath>
#include <functional>
#include <numbers>
#include <string>

#include "core/math/fourier_curve.h"

namespace pdeface {

namespace {

constexpr double kPi = std::numbers::pi;

Eigen::RowVectorXd fit_or_die(const Eigen::MatrixXd& samples, Closure closure, int modes) {
  auto row = fit_fourier_curve(samples, closure, modes);
  assert(row.has_value());
  return *row;
}

FaceModel revolution_model(const std::string& id, int curves, int modes, double smoothing,
                           const std::function<double(double)>& radius, double height) {
  FaceModel m;
  m.id = id;
  m.name = id;
  m.source = "synthetic (pdeface core/model/synthetic_models.cpp)";
  m.licence = "MIT";
  m.modes = modes;
  m.closure = Closure::kPeriodic;
  m.smoothing = smoothing;
  const int k = coefficient_count(m.closure, modes);
  m.neutral.resize(curves, 3 * k);
  const int samples = 4 * modes + 8;
  for (int i = 0; i < curves; ++i) {
    const double t = double(i) / (curves - 1);
    Eigen::MatrixXd s(samples, 3);
    for (int j = 0; j < samples; ++j) {
      const double v = 2 * kPi * j / samples;
      // Clockwise seen from +y so that X_u x X_v points outwards with u running down.
      s.row(j) << radius(t) * std::cos(v), height * (1 - t), -radius(t) * std::sin(v);
    }
    m.neutral.row(i) = fit_or_die(s, m.closure, modes);
  }
  return m;
}

}  // namespace

FaceModel make_cylinder_model(double radius, double height, double smoothing) {
  return revolution_model("cylinder", 4, 1, smoothing, [radius](double) { return radius; }, height);
}

FaceModel make_six_patch_model(int modes, double smoothing) {
  return revolution_model(
      "six-patch", 19, modes, smoothing, [](double t) { return 0.04 + 0.02 * std::sin(kPi * t) + 0.01 * std::cos(5 * t); },
      0.2);
}

namespace {

// The head's front profile at height fraction t (0 forehead .. 1 chin) and v in [0, pi]
// (v = 0 at -x, pi at +x). Returns metres.
Eigen::Vector3d head_point(double t, double v) {
  const double y = 0.12 - 0.24 * t;
  const double width = 0.075 * std::sqrt(std::max(0.05, 1.0 - std::pow((t - 0.45) / 0.62, 2)));
  const double depth = 0.09 * std::sqrt(std::max(0.05, 1.0 - std::pow((t - 0.45) / 0.7, 2)));
  const double x = -width * std::cos(v);
  const double across = std::cos(v);  // -1 .. 1 from left to right
  double z = depth * std::sin(v) - 0.09;
  // Nose: a ridge in the middle third of the face, tip near the origin.
  const double nose = 0.028 * std::exp(-std::pow((t - 0.5) / 0.12, 2)) * std::exp(-across * across / 0.012);
  // Brows and cheeks: gentle bumps.
  const double brows = 0.006 * std::exp(-std::pow((t - 0.2) / 0.05, 2)) * std::exp(-std::pow(std::abs(across) - 0.45, 2) / 0.04);
  const double cheeks = 0.008 * std::exp(-std::pow((t - 0.55) / 0.1, 2)) * std::exp(-std::pow(std::abs(across) - 0.6, 2) / 0.03);
  const double lips = 0.006 * std::exp(-std::pow((t - 0.72) / 0.04, 2)) * std::exp(-across * across / 0.06);
  z += nose + brows + cheeks + lips;
  return {x, y, z};
}

struct SyntheticAu {
  const char* name;
  double t_centre, t_width;  // where on the face (0 forehead .. 1 chin)
  double across_centre;      // -1 left .. 1 right; use two entries for both sides
  double across_width;
  Eigen::Vector3d move;      // metres at the centre
  bool mirrored;             // apply at +-across_centre
};

}  // namespace

FaceModel make_analytic_head_model(int modes, int samples_per_curve, double smoothing) {
  FaceModel m;
  m.id = "analytic-head";
  m.name = "Analytic head (synthetic test model)";
  m.source = "synthetic (pdeface core/model/synthetic_models.cpp)";
  m.licence = "MIT";
  m.modes = modes;
  m.closure = Closure::kReflect;
  m.smoothing = smoothing;
  const int curves = 31;
  const int k = coefficient_count(m.closure, modes);
  auto sample_curve = [&](int i, const std::function<Eigen::Vector3d(double, double)>& move) {
    const double t = double(i) / (curves - 1);
    Eigen::MatrixXd s(samples_per_curve, 3);
    for (int j = 0; j < samples_per_curve; ++j) {
      const double v = kPi * j / (samples_per_curve - 1);
      s.row(j) = (head_point(t, v) + move(t, std::cos(v))).transpose();
    }
    return fit_or_die(s, m.closure, modes);
  };
  m.neutral.resize(curves, 3 * k);
  for (int i = 0; i < curves; ++i) m.neutral.row(i) = sample_curve(i, [](double, double) { return Eigen::Vector3d::Zero(); });

  // across = cos v runs from -1 (the subject's left, +x) to +1 (right, -x): x = -width * across.
  // Lip corners pulled outwards therefore move +x on the left (across < 0), -x on the right.
  const double up = 0.004, out = 0.004;
  const SyntheticAu aus[] = {
      {"AU1", 0.15, 0.06, 0.15, 0.2, {0, up, 0}, true},
      {"AU2", 0.15, 0.06, 0.6, 0.2, {0, up, 0}, true},
      {"AU4", 0.2, 0.05, 0.2, 0.25, {0, -0.6 * up, -0.002}, true},
      {"AU6", 0.5, 0.08, 0.55, 0.2, {0, 0.5 * up, 0.002}, true},
      {"AU9", 0.45, 0.07, 0.12, 0.15, {0, 0.5 * up, 0.001}, true},
      {"AU12", 0.7, 0.06, 0.4, 0.15, {-out, up, 0}, true},
      {"L12", 0.7, 0.06, -0.4, 0.15, {out, up, 0}, false},
      {"R12", 0.7, 0.06, 0.4, 0.15, {-out, up, 0}, false},
      {"AU15", 0.74, 0.06, 0.4, 0.15, {0, -up, 0}, true},
      {"AU17", 0.85, 0.06, 0.0, 0.3, {0, 0.6 * up, 0.002}, true},
  };
  for (const SyntheticAu& au : aus) {
    auto move = [&au](double t, double across) -> Eigen::Vector3d {
      const double ft = std::exp(-std::pow((t - au.t_centre) / au.t_width, 2));
      auto bump = [&](double centre, double sign) -> Eigen::Vector3d {
        Eigen::Vector3d d = au.move;
        d.x() *= sign;
        return d * std::exp(-std::pow(across - centre, 2) / (au.across_width * au.across_width));
      };
      Eigen::Vector3d d = bump(au.across_centre, 1.0);
      if (au.mirrored && au.across_centre != 0.0) d += bump(-au.across_centre, -1.0);
      return ft * d;
    };
    Descriptor d;
    d.name = au.name;
    std::vector<Eigen::RowVectorXd> rows;
    for (int i = 0; i < curves; ++i) {
      const Eigen::RowVectorXd delta = sample_curve(i, move) - m.neutral.row(i);
      if (delta.cwiseAbs().maxCoeff() > 1e-6) {  // 1 um: the sparsity threshold
        d.rows.push_back(i);
        rows.push_back(delta);
      }
    }
    d.delta.resize(Eigen::Index(rows.size()), 3 * k);
    for (size_t r = 0; r < rows.size(); ++r) d.delta.row(Eigen::Index(r)) = rows[r];
    m.descriptors.push_back(std::move(d));
  }
  return m;
}

FaceModel make_opening_model() {
  FaceModel m = make_analytic_head_model();
  m.id = "analytic-openings";
  m.name = "Analytic head with a mouth opening (split curve 15)";
  const int curve = 15;
  const Eigen::Index lower = m.neutral.rows();
  m.neutral.conservativeResize(lower + 1, Eigen::NoChange);
  m.neutral.row(lower) = m.neutral.row(curve);
  if (m.uv.size() != 0) {
    m.uv.conservativeResize(lower + 1, Eigen::NoChange);
    m.uv.row(lower) = m.uv.row(curve);
  }
  m.splits.push_back({curve, {{"mouth", 1.0, 2.1}}});
  // -a sin^2 v = -a/2 + (a/2) cos 2v in y (coordinate 1): coefficients 0 and 2.
  Descriptor open;
  open.name = "open";
  open.rows = {int(lower)};
  open.delta = Eigen::MatrixXd::Zero(1, m.neutral.cols());
  const double a = 0.003 / m.metres_per_unit();
  open.delta(0, 0 * 3 + 1) = -a / 2;
  if (m.modes >= 2) open.delta(0, 2 * 3 + 1) = a / 2;
  m.descriptors.push_back(std::move(open));
  return m;
}

}  // namespace pdeface
