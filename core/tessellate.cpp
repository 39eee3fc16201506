#include "core/tessellate.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include <Eigen/Geometry>

namespace pdeface {

Status validate_resolution(const Resolution& r, int patch_count) {
  if (r.u_per_patch < 1 || r.u_per_patch > kMaxUPerPatch) {
    return out_of_range("u_per_patch must be an integer in 1.." + std::to_string(kMaxUPerPatch),
                        "resolution.u_per_patch");
  }
  if (r.v_samples < 3 || r.v_samples > kMaxVSamples) {
    return out_of_range("v_samples must be an integer in 3.." + std::to_string(kMaxVSamples),
                        "resolution.v_samples");
  }
  const int64_t rows = int64_t(patch_count) * r.u_per_patch + 1;
  if (rows * r.v_samples > kMaxGridVertices) {
    return out_of_range("the grid would have more than " + std::to_string(kMaxGridVertices) + " vertices",
                        "resolution");
  }
  return Status::ok();
}

int Mesh::patch_of_triangle(size_t t) const {
  const size_t quads_per_row = size_t(wraps ? cols : cols - 1);
  const int band = int(t / (2 * quads_per_row));
  return band / u_per_patch;
}

namespace {

using RowMajorK3 = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Basis tables over the grid's columns: value, d/dv, d2/dv2 (cols x K each).
struct VBasis {
  Eigen::MatrixXd b0, b1, b2;
};

VBasis make_v_basis(Closure closure, int modes, int cols) {
  const int k = coefficient_count(closure, modes);
  VBasis vb{Eigen::MatrixXd(cols, k), Eigen::MatrixXd(cols, k), Eigen::MatrixXd(cols, k)};
  Eigen::VectorXd tmp(k);
  for (int c = 0; c < cols; ++c) {
    const double v = closure == Closure::kReflect ? std::numbers::pi * c / (cols - 1)
                                                  : 2.0 * std::numbers::pi * c / cols;
    fourier_basis(closure, modes, v, 0, tmp);
    vb.b0.row(c) = tmp.transpose();
    fourier_basis(closure, modes, v, 1, tmp);
    vb.b1.row(c) = tmp.transpose();
    fourier_basis(closure, modes, v, 2, tmp);
    vb.b2.row(c) = tmp.transpose();
  }
  return vb;
}

// Evaluates one grid row from the patch's u-function coefficients (1 x D*K rows).
template <typename Block>
void fill_row(const VBasis& vb, const Eigen::RowVectorXd& coeffs, int dims, Block out, bool reflect_ends,
              int order) {
  const Eigen::Index k = vb.b0.cols();
  const Eigen::Map<const RowMajorK3> a(coeffs.data(), k, dims);  // K x D
  const Eigen::MatrixXd& b = order == 0 ? vb.b0 : vb.b1;
  out = b * a;
  if (reflect_ends && order == 1) {
    // X_v vanishes at v = 0 and v = pi on a cosine series; use the limit direction instead.
    const Eigen::Index last = b.rows() - 1;
    out.row(0) = vb.b2.row(0) * a;
    out.row(last) = -(vb.b2.row(last) * a);
  }
}

}  // namespace

Expected<SurfaceSamples> solve_surface(const FaceModel& model, const Eigen::MatrixXd& coefficients,
                                       const Resolution& resolution) {
  const int patches = model.patch_count();
  PDEFACE_RETURN_IF_ERROR(validate_resolution(resolution, patches));
  const int k = model.coefficient_count();
  if (coefficients.rows() != model.curve_count() || coefficients.cols() != 3 * k) {
    return invalid_argument("coefficient matrix must be curves x 3K", "coefficients");
  }
  auto solver = PatchSolver::create(model.smoothing, model.modes, model.closure);
  if (!solver) return solver.status();

  const int upp = resolution.u_per_patch;
  const int rows = patches * upp + 1;
  const int cols = resolution.v_samples;
  const bool reflect = model.closure == Closure::kReflect;
  const bool has_uv = model.uv.size() != 0;
  const VBasis vb = make_v_basis(model.closure, model.modes, cols);

  SurfaceSamples s;
  s.rows = rows;
  s.cols = cols;
  s.wraps = !reflect;
  s.position.resize(Eigen::Index(rows) * cols, 3);
  s.tangent_u.resize(s.position.rows(), 3);
  s.tangent_v.resize(s.position.rows(), 3);
  s.tangent_u_above.resize(Eigen::Index(patches - 1) * cols, 3);
  if (has_uv) s.uv.resize(s.position.rows(), 2);

  for (int r = 0; r < rows; ++r) {
    const int p = r == rows - 1 ? patches - 1 : r / upp;
    const double u = double(r - p * upp) / upp;
    const auto conds = coefficients.middleRows(3 * p, 4);
    const Eigen::Index first = Eigen::Index(r) * cols;
    fill_row(vb, solver->coefficients_at(conds, 3, u, 0), 3, s.position.middleRows(first, cols), reflect, 0);
    fill_row(vb, solver->coefficients_at(conds, 3, u, 1), 3, s.tangent_u.middleRows(first, cols), reflect, 0);
    fill_row(vb, solver->coefficients_at(conds, 3, u, 0), 3, s.tangent_v.middleRows(first, cols), reflect, 1);
    if (has_uv) {
      fill_row(vb, solver->coefficients_at(model.uv.middleRows(3 * p, 4), 2, u, 0), 2, s.uv.middleRows(first, cols),
               reflect, 0);
    }
    if (p > 0 && r == p * upp) {
      // Shared curve: the patch above meets it at u = 1 with its own X_u.
      const auto above = coefficients.middleRows(3 * (p - 1), 4);
      fill_row(vb, solver->coefficients_at(above, 3, 1.0, 1), 3,
               s.tangent_u_above.middleRows(Eigen::Index(p - 1) * cols, cols), reflect, 0);
    }
  }
  return s;
}

std::vector<double> seam_crease_degrees(const SurfaceSamples& s, int u_per_patch, int edge_cols) {
  std::vector<double> out;
  const int first = s.wraps ? 0 : edge_cols, last = s.wraps ? s.cols : s.cols - edge_cols;
  for (int r = u_per_patch; r < s.rows - 1; r += u_per_patch) {
    const Eigen::Index seam = r / u_per_patch - 1;
    for (int c = first; c < last; ++c) {
      const Eigen::Index i = Eigen::Index(r) * s.cols + c;
      const Eigen::Vector3d tv = s.tangent_v.row(i).transpose();
      const Eigen::Vector3d below = Eigen::Vector3d(s.tangent_u.row(i).transpose()).cross(tv).normalized();
      const Eigen::Vector3d above =
          Eigen::Vector3d(s.tangent_u_above.row(seam * s.cols + c).transpose()).cross(tv).normalized();
      out.push_back(std::acos(std::clamp(below.dot(above), -1.0, 1.0)) * 180.0 / std::numbers::pi);
    }
  }
  return out;
}

Mesh build_mesh(const SurfaceSamples& s, double metres_per_unit, int u_per_patch) {
  Mesh m;
  m.rows = s.rows;
  m.cols = s.cols;
  m.u_per_patch = u_per_patch;
  m.wraps = s.wraps;
  const Eigen::Index n = Eigen::Index(s.rows) * s.cols;
  m.positions.resize(size_t(n) * 3);
  m.normals.resize(size_t(n) * 3);
  m.uvs.resize(size_t(n) * 2);

  double z_sum = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const int r = int(i / s.cols);
    const Eigen::Vector3d tv = s.tangent_v.row(i).transpose();
    Eigen::Vector3d normal = Eigen::Vector3d(s.tangent_u.row(i).transpose()).cross(tv);
    if (r > 0 && r < s.rows - 1 && r % u_per_patch == 0) {
      // Seam: average the unit normals of the two patches that share this curve.
      const Eigen::Index j = Eigen::Index(r / u_per_patch - 1) * s.cols + (i % s.cols);
      const Eigen::Vector3d other = Eigen::Vector3d(s.tangent_u_above.row(j).transpose()).cross(tv);
      normal = normal.normalized() + other.normalized();
    }
    const double len = normal.norm();
    normal = (len > 0 && std::isfinite(len)) ? Eigen::Vector3d(normal / len) : Eigen::Vector3d(0, 0, 1);
    z_sum += normal.z();
    for (int d = 0; d < 3; ++d) {
      m.positions[size_t(i) * 3 + size_t(d)] = float(s.position(i, d) * metres_per_unit);
      m.normals[size_t(i) * 3 + size_t(d)] = float(normal(d));
    }
    if (s.uv.size() != 0) {
      m.uvs[size_t(i) * 2] = float(s.uv(i, 0));
      m.uvs[size_t(i) * 2 + 1] = float(s.uv(i, 1));
    } else {
      const int c = int(i % s.cols);
      m.uvs[size_t(i) * 2] = float(s.wraps ? double(c) / s.cols : double(c) / (s.cols - 1));
      m.uvs[size_t(i) * 2 + 1] = float(double(r) / (s.rows - 1));
    }
  }
  const bool flip = z_sum < 0;
  if (flip) {
    for (float& x : m.normals) x = -x;
  }

  const int quads = s.wraps ? s.cols : s.cols - 1;
  m.indices.reserve(size_t(s.rows - 1) * size_t(quads) * 6);
  for (int r = 0; r + 1 < s.rows; ++r) {
    for (int c = 0; c < quads; ++c) {
      const int c1 = (c + 1) % s.cols;
      const uint32_t a = uint32_t(r * s.cols + c), b = uint32_t(r * s.cols + c1);
      const uint32_t d = uint32_t((r + 1) * s.cols + c), e = uint32_t((r + 1) * s.cols + c1);
      // X_u x X_v is the front: (r,c) -> (r+1,c) -> (r,c+1) is counter-clockwise seen from it.
      if (!flip) {
        m.indices.insert(m.indices.end(), {a, d, b, b, d, e});
      } else {
        m.indices.insert(m.indices.end(), {a, b, d, b, e, d});
      }
    }
  }
  return m;
}

Expected<FaceBasis> FaceBasis::create(const FaceModel& model, const Resolution& resolution) {
  FaceBasis fb;
  fb.resolution_ = resolution;
  fb.patch_count_ = model.patch_count();
  auto neutral = solve_surface(model, model.neutral, resolution);
  if (!neutral) return neutral.status();
  fb.neutral_ = std::move(neutral).value();

  // The surface is linear in the coefficients, so a descriptor's field is the surface of its
  // delta alone (zero elsewhere, and no uv: texture coordinates do not move with expressions).
  FaceModel delta_model = model;
  delta_model.uv.resize(0, 0);
  delta_model.descriptors.clear();
  const int upp = resolution.u_per_patch;
  const int cols = resolution.v_samples;
  for (const Descriptor& d : model.descriptors) {
    Eigen::MatrixXd coeffs = Eigen::MatrixXd::Zero(model.neutral.rows(), model.neutral.cols());
    for (size_t r = 0; r < d.rows.size(); ++r) coeffs.row(d.rows[r]) = d.delta.row(Eigen::Index(r));
    auto full = solve_surface(delta_model, coeffs, resolution);
    if (!full) return full.status();
    DescriptorField f;
    if (d.rows.empty()) {
      f.row_begin = f.row_end = 0;
    } else {
      // Curve c is a boundary of patches (c-3)/3 .. c/3 (clamped); their grid rows are affected.
      const int p_lo = std::max(0, (d.rows.front() - 1) / 3);
      const int p_hi = std::min(fb.patch_count_ - 1, d.rows.back() / 3);
      f.row_begin = p_lo * upp;
      f.row_end = (p_hi + 1) * upp + 1;
    }
    const Eigen::Index first = Eigen::Index(f.row_begin) * cols;
    const Eigen::Index count = Eigen::Index(f.row_end - f.row_begin) * cols;
    f.delta.rows = f.row_end - f.row_begin;
    f.delta.cols = cols;
    f.delta.wraps = full->wraps;
    f.delta.position = full->position.middleRows(first, count);
    f.delta.tangent_u = full->tangent_u.middleRows(first, count);
    f.delta.tangent_v = full->tangent_v.middleRows(first, count);
    f.delta.tangent_u_above = full->tangent_u_above;
    fb.fields_.push_back(std::move(f));
  }
  return fb;
}

SurfaceSamples FaceBasis::evaluate(const DescriptorWeights& weights) const {
  SurfaceSamples s = neutral_;
  const int cols = resolution_.v_samples;
  for (const auto& [index, w] : weights) {
    const DescriptorField& f = fields_[size_t(index)];
    if (f.row_end == f.row_begin) continue;
    const Eigen::Index first = Eigen::Index(f.row_begin) * cols;
    const Eigen::Index count = f.delta.position.rows();
    s.position.middleRows(first, count) += w * f.delta.position;
    s.tangent_u.middleRows(first, count) += w * f.delta.tangent_u;
    s.tangent_v.middleRows(first, count) += w * f.delta.tangent_v;
    s.tangent_u_above += w * f.delta.tangent_u_above;
  }
  return s;
}

Eigen::MatrixX3d FaceBasis::position_delta(int descriptor) const {
  const DescriptorField& f = fields_[size_t(descriptor)];
  Eigen::MatrixX3d out = Eigen::MatrixX3d::Zero(neutral_.position.rows(), 3);
  if (f.row_end > f.row_begin) {
    out.middleRows(Eigen::Index(f.row_begin) * resolution_.v_samples, f.delta.position.rows()) = f.delta.position;
  }
  return out;
}

size_t FaceBasis::bytes() const {
  auto samples_bytes = [](const SurfaceSamples& s) {
    return size_t(s.position.size() + s.tangent_u.size() + s.tangent_v.size() + s.tangent_u_above.size() +
                  s.uv.size()) *
           sizeof(double);
  };
  size_t n = samples_bytes(neutral_);
  for (const DescriptorField& f : fields_) n += samples_bytes(f.delta);
  return n;
}

}  // namespace pdeface
