#include "core/model/face_model.h"

#include <cmath>
#include <numbers>
#include <set>

#include "core/math/pde_patch.h"

namespace pdeface {

double FaceModel::metres_per_unit() const {
  if (units == "cm") return 0.01;
  if (units == "mm") return 0.001;
  return 1.0;
}

const char* surface_form_name(SurfaceForm form) {
  return form == SurfaceForm::kSpline ? "spline" : "patches";
}

int FaceModel::patch_curve(int p, int j) const {
  if (j == 0 && p > 0) {
    for (size_t s = 0; s < splits.size(); ++s) {
      if (splits[s].curve == 3 * p) return lower_row(s);
    }
  }
  return 3 * p + j;
}

const Descriptor* FaceModel::find_descriptor(std::string_view descriptor_name) const {
  const int i = descriptor_index(descriptor_name);
  return i < 0 ? nullptr : &descriptors[size_t(i)];
}

int FaceModel::descriptor_index(std::string_view descriptor_name) const {
  for (size_t i = 0; i < descriptors.size(); ++i) {
    if (descriptors[i].name == descriptor_name) return int(i);
  }
  return -1;
}

std::string FaceModel::no_such_descriptor(std::string_view descriptor_name) const {
  constexpr size_t kListed = 64;  // bounds the message for models with many descriptors
  std::string have;
  for (size_t i = 0; i < descriptors.size() && i < kListed; ++i) have += (i ? ", " : "") + descriptors[i].name;
  if (descriptors.size() > kListed) have += " and " + std::to_string(descriptors.size() - kListed) + " more";
  return "model '" + id + "' has no action unit " + std::string(descriptor_name.substr(0, 64)) +
         (have.empty() ? " (it has none)" : " (it has " + have + ")");
}

namespace {

bool valid_key(const std::string& s) {
  if (s.empty() || s.size() > kMaxNameBytes) return false;
  for (char c : s) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' ||
                    c == '_' || c == '-';
    if (!ok) return false;
  }
  return true;
}

// Finite and within kMaxCoefficientMagnitude (an empty matrix passes).
bool bounded(const Eigen::MatrixXd& m) {
  return m.allFinite() && (m.size() == 0 || m.cwiseAbs().maxCoeff() <= kMaxCoefficientMagnitude);
}

}  // namespace

namespace {

// The model's own ARKit/ICT name table (FaceModel::arkit_names).
Status validate_name_table(const FaceModel& m) {
  if (m.arkit_names.size() > kMaxNamedShapes) {
    return out_of_range("at most " + std::to_string(kMaxNamedShapes) + " shapes", "arkit_names");
  }
  for (size_t i = 0; i < m.arkit_names.size(); ++i) {
    const ArkitShape& s = m.arkit_names[i];
    const std::string field = "arkit_names." + s.name.substr(0, 64);
    const ArkitShape* known = find_arkit_shape(s.name);
    if (!known || is_tracker_channel(s.name)) {
      return invalid_argument("not an ARKit-52 or ICT shape name", field);
    }
    if (known->name != s.name) return invalid_argument("must be spelled " + known->name, field);
    if (i > 0 && !(m.arkit_names[i - 1].name < s.name)) {
      return invalid_argument("shapes must be unique and ascending by name", field);
    }
    if (s.terms.empty() || s.terms.size() > kMaxNameTerms) {
      return invalid_argument("needs 1.." + std::to_string(kMaxNameTerms) + " descriptors", field);
    }
    for (size_t t = 0; t < s.terms.size(); ++t) {
      const AuTerm& term = s.terms[t];
      const std::string tf = field + "." + term.au.substr(0, 64);
      if (m.descriptor_index(term.au) < 0) return not_found(m.no_such_descriptor(term.au), tf);
      if (t > 0 && !(s.terms[t - 1].au < term.au)) {
        return invalid_argument("descriptors must be unique and ascending by name", tf);
      }
      if (!std::isfinite(term.weight) || !(term.weight > 0) || term.weight > 1) {
        return out_of_range("weight must be in (0, 1]", tf);
      }
    }
  }
  return Status::ok();
}

}  // namespace

Status validate_model(const FaceModel& m) {
  if (!valid_key(m.id)) return invalid_argument("id must be 1..64 characters of [A-Za-z0-9._-]", "id");
  if (m.name.size() > kMaxTextBytes) return out_of_range("name is longer than 4096 bytes", "name");
  if (m.source.size() > kMaxTextBytes) return out_of_range("source is longer than 4096 bytes", "source");
  if (m.licence.size() > kMaxTextBytes) return out_of_range("licence is longer than 4096 bytes", "licence");
  if (m.units != "m" && m.units != "cm" && m.units != "mm") {
    return invalid_argument("units must be m, cm or mm", "units");
  }
  if (m.modes < 0 || m.modes > kMaxModes) return out_of_range("modes must be in 0..64", "modes");
  if (m.form != SurfaceForm::kPatches && m.form != SurfaceForm::kSpline) {
    return invalid_argument("unknown surface form (expected patches or spline)", "form");
  }
  if (!std::isfinite(m.smoothing) || m.smoothing < kMinSmoothing || m.smoothing > kMaxSmoothing) {
    return out_of_range("smoothing must be in [0.05, 8]", "smoothing");
  }
  const int curves = m.curve_count();
  if (m.splits.size() > size_t(kMaxSplits)) return out_of_range("at most 16 split curves", "splits");
  const int patch_curves = curves - int(m.splits.size());
  if (patch_curves < 4 || curves > kMaxCurves || (patch_curves - 1) % 3 != 0) {
    return invalid_argument("the number of curves must be 3P+1 plus one per split (4.." + std::to_string(kMaxCurves) + ")",
                            "neutral");
  }
  const double v_max = m.closure == Closure::kReflect ? std::numbers::pi : 2 * std::numbers::pi;
  for (size_t s = 0; s < m.splits.size(); ++s) {
    const CurveSplit& sp = m.splits[s];
    const std::string field = "splits[" + std::to_string(s) + "]";
    if (sp.curve <= 0 || sp.curve >= patch_curves - 1 || sp.curve % 3 != 0) {
      return invalid_argument("curve must be a shared curve 3p (0 < p < P)", field + ".curve");
    }
    if (s > 0 && sp.curve <= m.splits[s - 1].curve) return invalid_argument("splits must be ascending", field + ".curve");
    if (sp.openings.empty() || sp.openings.size() > size_t(kMaxOpeningsPerSplit)) {
      return invalid_argument("a split needs 1..8 openings", field + ".openings");
    }
    for (size_t o = 0; o < sp.openings.size(); ++o) {
      const Opening& op = sp.openings[o];
      const std::string of = field + ".openings[" + std::to_string(o) + "]";
      if (!valid_key(op.name)) return invalid_argument("name must be 1..64 characters of [A-Za-z0-9._-]", of + ".name");
      if (!std::isfinite(op.v_begin) || !std::isfinite(op.v_end) || !(op.v_begin > 0) || !(op.v_begin < op.v_end) ||
          !(op.v_end < v_max)) {
        return out_of_range("needs 0 < v_begin < v_end < " + std::string(m.closure == Closure::kReflect ? "pi" : "2pi"),
                            of);
      }
      if (o > 0 && !(op.v_begin > sp.openings[o - 1].v_end)) {
        return invalid_argument("openings must be ascending and disjoint", of);
      }
    }
  }
  const int k = m.coefficient_count();
  if (m.neutral.cols() != 3 * k) {
    return invalid_argument("neutral needs 3*K = " + std::to_string(3 * k) + " columns", "neutral");
  }
  if (!bounded(m.neutral)) return invalid_argument("a neutral coefficient is not finite or over 1e6", "neutral");
  if (m.uv.size() != 0) {
    if (m.uv.rows() != curves || m.uv.cols() != 2 * k) {
      return invalid_argument("uv must be curves x 2K", "uv");
    }
    if (!bounded(m.uv)) return invalid_argument("a uv coefficient is not finite or over 1e6", "uv");
  }
  if (m.descriptors.size() > size_t(kMaxDescriptors)) return out_of_range("too many descriptors", "descriptors");
  std::set<std::string> names;
  for (size_t i = 0; i < m.descriptors.size(); ++i) {
    const Descriptor& d = m.descriptors[i];
    const std::string field = "descriptors[" + std::to_string(i) + "]";
    if (!valid_key(d.name)) return invalid_argument("name must be 1..64 characters of [A-Za-z0-9._-]", field);
    if (!names.insert(d.name).second) return invalid_argument("duplicate descriptor name " + d.name, field);
    if (d.delta.rows() != Eigen::Index(d.rows.size()) || d.delta.cols() != 3 * k) {
      return invalid_argument("delta must be rows x 3K", field + "." + d.name);
    }
    for (size_t r = 0; r < d.rows.size(); ++r) {
      if (d.rows[r] < 0 || d.rows[r] >= curves) return out_of_range("row index out of range", field + "." + d.name);
      if (r > 0 && d.rows[r] <= d.rows[r - 1]) {
        return invalid_argument("rows must be strictly ascending", field + "." + d.name);
      }
    }
    if (!bounded(d.delta)) return invalid_argument("a coefficient is not finite or over 1e6", field + "." + d.name);
  }
  return validate_name_table(m);
}

Eigen::MatrixXd compose(const FaceModel& model, const DescriptorWeights& weights) {
  Eigen::MatrixXd m = model.neutral;
  for (const auto& [index, w] : weights) {
    const Descriptor& d = model.descriptors[size_t(index)];
    for (size_t r = 0; r < d.rows.size(); ++r) m.row(d.rows[r]) += w * d.delta.row(Eigen::Index(r));
  }
  return m;
}

size_t in_memory_bytes(const FaceModel& model) {
  size_t n = size_t(model.neutral.size() + model.uv.size()) * sizeof(double);
  for (const Descriptor& d : model.descriptors) n += size_t(d.delta.size()) * sizeof(double) + d.rows.size() * sizeof(int);
  return n;
}

}  // namespace pdeface
