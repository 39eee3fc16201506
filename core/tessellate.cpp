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

Expected<SurfaceSolver> SurfaceSolver::create(const FaceModel& model, const Resolution& resolution) {
  PDEFACE_RETURN_IF_ERROR(validate_resolution(resolution, model.patch_count()));
  auto patch = PatchSolver::create(model.smoothing, model.modes, model.closure);
  if (!patch) return patch.status();
  SurfaceSolver s;
  s.resolution_ = resolution;
  s.patches_ = model.patch_count();
  s.curves_ = model.curve_count();
  s.modes_ = model.modes;
  s.k_ = model.coefficient_count();
  s.reflect_ = model.closure == Closure::kReflect;
  for (int k = 0; k < s.k_; ++k) s.mode_of_k_.push_back(mode_of_coefficient(model.closure, k));
  const int upp = resolution.u_per_patch;
  s.weights_.resize(size_t(2) * size_t(upp + 1) * size_t(s.modes_ + 1));
  for (int order = 0; order < 2; ++order) {
    for (int i = 0; i <= upp; ++i) {
      for (int n = 0; n <= s.modes_; ++n) {
        s.weights_[(size_t(order) * size_t(upp + 1) + size_t(i)) * size_t(s.modes_ + 1) + size_t(n)] =
            patch->weights(n, double(i) / upp, order);
      }
    }
  }
  const int cols = resolution.v_samples;
  s.b0_.resize(cols, s.k_);
  s.b1_.resize(cols, s.k_);
  s.b2_.resize(cols, s.k_);
  Eigen::VectorXd tmp(s.k_);
  for (int c = 0; c < cols; ++c) {
    const double v = s.reflect_ ? std::numbers::pi * c / (cols - 1) : 2.0 * std::numbers::pi * c / cols;
    fourier_basis(model.closure, model.modes, v, 0, tmp);
    s.b0_.row(c) = tmp.transpose();
    fourier_basis(model.closure, model.modes, v, 1, tmp);
    s.b1_.row(c) = tmp.transpose();
    fourier_basis(model.closure, model.modes, v, 2, tmp);
    s.b2_.row(c) = tmp.transpose();
  }
  return s;
}

size_t SurfaceSolver::bytes() const {
  return weights_.size() * sizeof(weights_[0]) + size_t(b0_.size() + b1_.size() + b2_.size()) * sizeof(double) +
         mode_of_k_.size() * sizeof(int);
}

Status SurfaceSolver::check(const Eigen::MatrixXd& m, int dims, const char* field) const {
  if (m.rows() != curves_ || m.cols() != Eigen::Index(dims) * k_) {
    return invalid_argument(std::string(field) + " matrix must be curves x " + std::to_string(dims) + "K", field);
  }
  return Status::ok();
}

void SurfaceSolver::row_coefficients(const Eigen::MatrixXd& m, int dims, int d, int order,
                                     Eigen::MatrixXd& out) const {
  // Row r lies in patch p at u = i / upp; its coefficient k of component d is
  // sum_j w_j(n_k, u) * (curve 3p + j's coefficient k of component d).
  const int upp = resolution_.u_per_patch;
  const int grid_rows = rows();
  out.resize(k_, grid_rows);
  for (int r = 0; r < grid_rows; ++r) {
    const int p = r == grid_rows - 1 ? patches_ - 1 : r / upp;
    const int i = r - p * upp;
    for (int k = 0; k < k_; ++k) {
      const std::array<double, 4>& w = weight(order, i, mode_of_k_[size_t(k)]);
      const Eigen::Index c = Eigen::Index(k) * dims + d;
      out(k, r) = w[0] * m(3 * p, c) + w[1] * m(3 * p + 1, c) + w[2] * m(3 * p + 2, c) + w[3] * m(3 * p + 3, c);
    }
  }
}

void SurfaceSolver::above_coefficients(const Eigen::MatrixXd& m, int d, Eigen::MatrixXd& out) const {
  const int upp = resolution_.u_per_patch;
  out.resize(k_, patches_ - 1);
  for (int p = 1; p < patches_; ++p) {
    const int q = p - 1;  // the patch above the shared curve 3p, at its u = 1
    for (int k = 0; k < k_; ++k) {
      const std::array<double, 4>& w = weight(1, upp, mode_of_k_[size_t(k)]);
      const Eigen::Index c = Eigen::Index(k) * 3 + d;
      out(k, q) = w[0] * m(3 * q, c) + w[1] * m(3 * q + 1, c) + w[2] * m(3 * q + 2, c) + w[3] * m(3 * q + 3, c);
    }
  }
}

Expected<Eigen::MatrixX3d> SurfaceSolver::positions(const Eigen::MatrixXd& coefficients) const {
  PDEFACE_RETURN_IF_ERROR(check(coefficients, 3, "coefficients"));
  const Eigen::Index cols = resolution_.v_samples, grid_rows = rows();
  Eigen::MatrixX3d out(grid_rows * cols, 3);
  Eigen::MatrixXd a;
  for (int d = 0; d < 3; ++d) {
    row_coefficients(coefficients, 3, d, 0, a);
    // Column d of a rows*cols x 3 column-major matrix is a cols x rows grid (index r*cols + c).
    Eigen::Map<Eigen::MatrixXd>(out.col(d).data(), cols, grid_rows).noalias() = b0_ * a;
  }
  return out;
}

Expected<SurfaceSamples> SurfaceSolver::solve(const Eigen::MatrixXd& coefficients, const Eigen::MatrixXd* uv) const {
  PDEFACE_RETURN_IF_ERROR(check(coefficients, 3, "coefficients"));
  if (uv && uv->size() != 0) PDEFACE_RETURN_IF_ERROR(check(*uv, 2, "uv"));
  const Eigen::Index cols = resolution_.v_samples, grid_rows = rows();
  SurfaceSamples s;
  s.rows = int(grid_rows);
  s.cols = int(cols);
  s.wraps = !reflect_;
  s.position.resize(grid_rows * cols, 3);
  s.tangent_u.resize(grid_rows * cols, 3);
  s.tangent_v.resize(grid_rows * cols, 3);
  s.tangent_u_above.resize(Eigen::Index(patches_ - 1) * cols, 3);
  Eigen::MatrixXd a;
  for (int d = 0; d < 3; ++d) {
    row_coefficients(coefficients, 3, d, 0, a);
    Eigen::Map<Eigen::MatrixXd>(s.position.col(d).data(), cols, grid_rows).noalias() = b0_ * a;
    Eigen::Map<Eigen::MatrixXd> tv(s.tangent_v.col(d).data(), cols, grid_rows);
    tv.noalias() = b1_ * a;
    if (reflect_) {
      // X_v vanishes at v = 0 and v = pi on a cosine series; use the limit direction instead:
      // +X_vv at v = 0, -X_vv at v = pi.
      tv.row(0).noalias() = b2_.row(0) * a;
      tv.row(cols - 1).noalias() = -(b2_.row(cols - 1) * a);
    }
    row_coefficients(coefficients, 3, d, 1, a);
    Eigen::Map<Eigen::MatrixXd>(s.tangent_u.col(d).data(), cols, grid_rows).noalias() = b0_ * a;
    if (patches_ > 1) {
      // Shared curves: the patch above meets them at u = 1 with its own X_u.
      above_coefficients(coefficients, d, a);
      Eigen::Map<Eigen::MatrixXd>(s.tangent_u_above.col(d).data(), cols, patches_ - 1).noalias() = b0_ * a;
    }
  }
  if (uv && uv->size() != 0) {
    s.uv.resize(grid_rows * cols, 2);
    for (int d = 0; d < 2; ++d) {
      row_coefficients(*uv, 2, d, 0, a);
      Eigen::Map<Eigen::MatrixXd>(s.uv.col(d).data(), cols, grid_rows).noalias() = b0_ * a;
    }
  }
  return s;
}

Expected<SurfaceSamples> solve_surface(const FaceModel& model, const Eigen::MatrixXd& coefficients,
                                       const Resolution& resolution) {
  auto solver = SurfaceSolver::create(model, resolution);
  if (!solver) return solver.status();
  return solver->solve(coefficients, &model.uv);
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
  const size_t cols = size_t(s.cols), n = size_t(s.rows) * cols;
  m.positions.resize(n * 3);
  m.normals.resize(n * 3);
  m.uvs.resize(n * 2);

  // One pass over the grid with raw column pointers (the sample matrices are column-major,
  // n x 3): the arithmetic is Eigen's cross / normalized / norm written out in the same
  // order, so the floats are the ones a per-vertex Vector3d loop gives, without its cost.
  const double* const px = s.position.col(0).data();
  const double* const py = s.position.col(1).data();
  const double* const pz = s.position.col(2).data();
  const double* const ux = s.tangent_u.col(0).data();
  const double* const uy = s.tangent_u.col(1).data();
  const double* const uz = s.tangent_u.col(2).data();
  const double* const vx = s.tangent_v.col(0).data();
  const double* const vy = s.tangent_v.col(1).data();
  const double* const vz = s.tangent_v.col(2).data();
  const bool has_above = s.tangent_u_above.size() != 0;
  const double* const ax = has_above ? s.tangent_u_above.col(0).data() : nullptr;
  const double* const ay = has_above ? s.tangent_u_above.col(1).data() : nullptr;
  const double* const az = has_above ? s.tangent_u_above.col(2).data() : nullptr;
  const bool has_uv = s.uv.size() != 0;
  const double* const su = has_uv ? s.uv.col(0).data() : nullptr;
  const double* const sv = has_uv ? s.uv.col(1).data() : nullptr;
  float* pos = m.positions.data();
  float* nrm = m.normals.data();
  float* tex = m.uvs.data();

  double z_sum = 0;
  for (int r = 0; r < s.rows; ++r) {
    const bool seam = r > 0 && r < s.rows - 1 && r % u_per_patch == 0;
    const size_t row0 = size_t(r) * cols;
    const size_t above0 = seam ? size_t(r / u_per_patch - 1) * cols : 0;
    const float t = float(double(r) / (s.rows - 1));
    for (size_t c = 0; c < cols; ++c) {
      const size_t i = row0 + c;
      const double tvx = vx[i], tvy = vy[i], tvz = vz[i];
      double nx = uy[i] * tvz - uz[i] * tvy;
      double ny = uz[i] * tvx - ux[i] * tvz;
      double nz = ux[i] * tvy - uy[i] * tvx;
      if (seam) {
        // Seam: average the unit normals of the two patches that share this curve.
        const size_t j = above0 + c;
        const double ox = ay[j] * tvz - az[j] * tvy;
        const double oy = az[j] * tvx - ax[j] * tvz;
        const double oz = ax[j] * tvy - ay[j] * tvx;
        const double n2 = nx * nx + ny * ny + nz * nz;
        const double o2 = ox * ox + oy * oy + oz * oz;
        const double nl = n2 > 0 ? std::sqrt(n2) : 1.0, ol = o2 > 0 ? std::sqrt(o2) : 1.0;
        nx = nx / nl + ox / ol;
        ny = ny / nl + oy / ol;
        nz = nz / nl + oz / ol;
      }
      const double len = std::sqrt(nx * nx + ny * ny + nz * nz);
      if (len > 0 && std::isfinite(len)) {
        nx /= len, ny /= len, nz /= len;
      } else {
        nx = 0, ny = 0, nz = 1;
      }
      z_sum += nz;
      pos[3 * i] = float(px[i] * metres_per_unit);
      pos[3 * i + 1] = float(py[i] * metres_per_unit);
      pos[3 * i + 2] = float(pz[i] * metres_per_unit);
      nrm[3 * i] = float(nx);
      nrm[3 * i + 1] = float(ny);
      nrm[3 * i + 2] = float(nz);
      if (has_uv) {
        tex[2 * i] = float(su[i]);
        tex[2 * i + 1] = float(sv[i]);
      } else {
        tex[2 * i] = float(s.wraps ? double(c) / s.cols : double(c) / (s.cols - 1));
        tex[2 * i + 1] = t;
      }
    }
  }
  const bool flip = z_sum < 0;
  if (flip) {
    for (float& x : m.normals) x = -x;
  }

  // The index buffer depends only on (rows, cols, wraps, flip): written in place, no growth.
  const size_t quads = s.wraps ? cols : cols - 1;
  m.indices.resize(size_t(s.rows - 1) * quads * 6);
  uint32_t* out = m.indices.data();
  for (int r = 0; r + 1 < s.rows; ++r) {
    const uint32_t row = uint32_t(size_t(r) * cols), next = uint32_t(size_t(r + 1) * cols);
    for (size_t c = 0; c < quads; ++c) {
      const uint32_t c0 = uint32_t(c), c1 = c + 1 == cols ? 0u : uint32_t(c + 1);
      const uint32_t a = row + c0, b = row + c1, d = next + c0, e = next + c1;
      // X_u x X_v is the front: (r,c) -> (r+1,c) -> (r,c+1) is counter-clockwise seen from it.
      if (!flip) {
        out[0] = a, out[1] = d, out[2] = b, out[3] = b, out[4] = d, out[5] = e;
      } else {
        out[0] = a, out[1] = b, out[2] = d, out[3] = b, out[4] = e, out[5] = d;
      }
      out += 6;
    }
  }
  return m;
}

Expected<FaceBasis> FaceBasis::create(const FaceModel& model, const Resolution& resolution) {
  auto solver = SurfaceSolver::create(model, resolution);
  if (!solver) return solver.status();
  FaceBasis fb;
  fb.solver_ = std::move(solver).value();
  fb.neutral_ = model.neutral;
  fb.descriptors_ = model.descriptors;
  // One solve checks the shapes before anything is served; texture coordinates do not move
  // with expressions, so the neutral's are kept and shared by every evaluation.
  auto neutral = fb.solver_.solve(model.neutral, &model.uv);
  if (!neutral) return neutral.status();
  fb.uv_ = std::move(neutral->uv);
  return fb;
}

SurfaceSamples FaceBasis::evaluate(const DescriptorWeights& weights) const {
  Eigen::MatrixXd m = neutral_;
  for (const auto& [index, w] : weights) {
    const Descriptor& d = descriptors_[size_t(index)];
    for (size_t r = 0; r < d.rows.size(); ++r) m.row(d.rows[r]) += w * d.delta.row(Eigen::Index(r));
  }
  // The shapes were checked in create(); solve cannot fail on them.
  SurfaceSamples s = std::move(solver_.solve(m)).value();
  s.uv = uv_;
  return s;
}

Eigen::MatrixX3d FaceBasis::position_delta(int descriptor) const {
  const Descriptor& d = descriptors_[size_t(descriptor)];
  Eigen::MatrixXd m = Eigen::MatrixXd::Zero(neutral_.rows(), neutral_.cols());
  for (size_t r = 0; r < d.rows.size(); ++r) m.row(d.rows[r]) = d.delta.row(Eigen::Index(r));
  return std::move(solver_.positions(m)).value();
}

size_t FaceBasis::bytes() const {
  size_t n = solver_.bytes() + size_t(neutral_.size() + uv_.size()) * sizeof(double);
  for (const Descriptor& d : descriptors_) n += size_t(d.delta.size()) * sizeof(double) + d.rows.size() * sizeof(int);
  return n;
}

}  // namespace pdeface
