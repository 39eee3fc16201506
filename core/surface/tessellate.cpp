#include "core/surface/tessellate.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include <Eigen/Geometry>

#include "core/surface/surface_stencil.h"

namespace pdeface {

GridSize grid_size(const FaceModel& model, const Resolution& resolution) {
  const int rows = model.patch_count() * resolution.u_per_patch + 1 + int(model.splits.size());
  return {size_t(std::max(rows, 0)), size_t(std::max(resolution.v_samples, 0))};
}

Status validate_resolution(const Resolution& r, const FaceModel& model) {
  if (r.u_per_patch < 1 || r.u_per_patch > kMaxUPerPatch) {
    return out_of_range("u_per_patch must be an integer in 1.." + std::to_string(kMaxUPerPatch),
                        "resolution.u_per_patch");
  }
  if (r.v_samples < 3 || r.v_samples > kMaxVSamples) {
    return out_of_range("v_samples must be an integer in 3.." + std::to_string(kMaxVSamples),
                        "resolution.v_samples");
  }
  if (grid_size(model, r).vertices() > size_t(kMaxGridVertices)) {
    return out_of_range("the grid would have more than " + std::to_string(kMaxGridVertices) + " vertices",
                        "resolution");
  }
  return Status::ok();
}

GridRows grid_rows(const FaceModel& model, int u_per_patch) {
  GridRows g;
  const int patches = model.patch_count();
  auto split_at = [&](int curve) {
    for (size_t s = 0; s < model.splits.size(); ++s) {
      if (model.splits[s].curve == curve) return int(s);
    }
    return -1;
  };
  g.split_upper_rows.assign(model.splits.size(), -1);
  for (int p = 0; p < patches; ++p) {
    for (int i = 0; i < u_per_patch; ++i) {
      g.patch.push_back(p);
      g.step.push_back(i);
    }
    // The patch's last curve: its own row when it is split (or the last curve of the face),
    // otherwise the next patch's first row stands for it.
    const int s = p + 1 < patches ? split_at(3 * (p + 1)) : -1;
    if (p + 1 == patches || s >= 0) {
      if (s >= 0) g.split_upper_rows[size_t(s)] = g.rows();
      g.patch.push_back(p);
      g.step.push_back(u_per_patch);
    }
  }
  return g;
}

Expected<SurfaceSolver> SurfaceSolver::create(const FaceModel& model, const Resolution& resolution) {
  PDEFACE_RETURN_IF_ERROR(validate_resolution(resolution, model));
  PDEFACE_ASSIGN_OR_RETURN(const SurfaceStencil stencil, SurfaceStencil::create(model));
  SurfaceSolver s;
  s.resolution_ = resolution;
  s.grid_ = grid_rows(model, resolution.u_per_patch);
  s.patches_ = model.patch_count();
  s.curves_ = model.curve_count();
  s.modes_ = model.modes;
  s.k_ = model.coefficient_count();
  s.reflect_ = model.closure == Closure::kReflect;
  for (int k = 0; k < s.k_; ++k) s.mode_of_k_.push_back(mode_of_coefficient(model.closure, k));
  const int upp = resolution.u_per_patch;
  s.step_rows_.resize(size_t(s.patches_) * size_t(upp + 1));
  s.patch_shape_.resize(size_t(s.patches_));
  std::array<int, SurfaceStencil::kShapes> example;
  example.fill(-1);
  for (int p = 0; p < s.patches_; ++p) {
    for (int i = 0; i <= upp; ++i) s.step_rows_[size_t(p) * size_t(upp + 1) + size_t(i)] = stencil.rows(p, double(i) / upp);
    s.patch_shape_[size_t(p)] = stencil.shape(p);
    if (example[size_t(stencil.shape(p))] < 0) example[size_t(stencil.shape(p))] = p;
  }
  const size_t per_shape = size_t(2) * size_t(upp + 1) * size_t(s.modes_ + 1);
  const int shapes = 1 + *std::max_element(s.patch_shape_.begin(), s.patch_shape_.end());
  s.weights_.resize(per_shape * size_t(shapes));
  for (int shape = 0; shape < shapes; ++shape) {
    if (example[size_t(shape)] < 0) continue;
    for (int order = 0; order < 2; ++order) {
      for (int i = 0; i <= upp; ++i) {
        for (int n = 0; n <= s.modes_; ++n) {
          s.weights_[per_shape * size_t(shape) +
                     (size_t(order) * size_t(upp + 1) + size_t(i)) * size_t(s.modes_ + 1) + size_t(n)] =
              stencil.weights(example[size_t(shape)], n, double(i) / upp, order);
        }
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
  for (size_t k = 0; k < model.splits.size(); ++k) {
    SurfaceSamples::Split sp;
    sp.upper_row = s.grid_.split_upper_rows[k];
    sp.parted.assign(size_t(cols), 0);
    for (int c = 0; c < cols; ++c) {
      const double v = s.reflect_ ? std::numbers::pi * c / (cols - 1) : 2.0 * std::numbers::pi * c / cols;
      for (const Opening& o : model.splits[k].openings) {
        if (v > o.v_begin && v < o.v_end) sp.parted[size_t(c)] = 1;
      }
    }
    for (const Opening& o : model.splits[k].openings) {
      MeshOpening m;
      m.name = o.name;
      m.curve = model.splits[k].curve;
      m.upper_row = sp.upper_row;
      m.first_column = cols;
      for (int c = 0; c < cols; ++c) {
        const double v = s.reflect_ ? std::numbers::pi * c / (cols - 1) : 2.0 * std::numbers::pi * c / cols;
        if (!(v > o.v_begin && v < o.v_end)) continue;
        m.first_column = std::min(m.first_column, c);
        m.last_column = std::max(m.last_column, c);
      }
      s.openings_.push_back(std::move(m));
    }
    s.splits_.push_back(std::move(sp));
  }
  // The openings at rest, from the model's neutral.
  if (!s.splits_.empty() && model.neutral.rows() == s.curves_ && model.neutral.cols() == 3 * s.k_) {
    PDEFACE_ASSIGN_OR_RETURN(const SurfaceSamples rest, s.solve(model.neutral));
    const Eigen::Vector3d up = -rest.tangent_u.colwise().sum().transpose().normalized();
    const double closed = kClosedAtRestMm * 1e-3 / model.metres_per_unit();
    for (SurfaceSamples::Split& sp : s.splits_) {
      sp.rest_height.assign(size_t(cols), 0.0);
      sp.rest_gap = Eigen::MatrixX3d::Zero(cols, 3);
      const size_t top = size_t(sp.upper_row) * size_t(cols);
      for (int c0 = 0; c0 < cols;) {
        if (!sp.parted[size_t(c0)]) {
          ++c0;
          continue;
        }
        int c1 = c0;
        double h = 0;
        for (; c1 < cols && sp.parted[size_t(c1)]; ++c1) {
          const Eigen::Vector3d gap = rest.position.row(Eigen::Index(top + size_t(cols) + size_t(c1))) -
                                      rest.position.row(Eigen::Index(top + size_t(c1)));
          h = std::max(h, -gap.dot(up));
          sp.rest_gap.row(c1) = gap.transpose();
        }
        for (int c = c0; c < c1; ++c) {
          sp.rest_height[size_t(c)] = h;
          if (h >= closed) sp.rest_gap.row(c).setZero();
        }
        c0 = c1;
      }
    }
  }
  return s;
}

size_t SurfaceSolver::bytes() const {
  return weights_.size() * sizeof(weights_[0]) + step_rows_.size() * sizeof(step_rows_[0]) +
         patch_shape_.size() * sizeof(int) + size_t(b0_.size() + b1_.size() + b2_.size()) * sizeof(double) +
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
  const int grid_rows = rows();
  out.resize(k_, grid_rows);
  for (int r = 0; r < grid_rows; ++r) {
    const int p = grid_.patch[size_t(r)], i = grid_.step[size_t(r)];
    const std::array<int, 4>& q = step_rows(p, i);
    for (int k = 0; k < k_; ++k) {
      const std::array<double, 4>& w = weight(p, order, i, mode_of_k_[size_t(k)]);
      const Eigen::Index c = Eigen::Index(k) * dims + d;
      out(k, r) = w[0] * m(q[0], c) + w[1] * m(q[1], c) + w[2] * m(q[2], c) + w[3] * m(q[3], c);
    }
  }
}

void SurfaceSolver::above_coefficients(const Eigen::MatrixXd& m, int d, Eigen::MatrixXd& out) const {
  const int upp = resolution_.u_per_patch;
  out.resize(k_, patches_ - 1);
  for (int p = 1; p < patches_; ++p) {
    const int q = p - 1;  // the patch above the shared curve 3p, at its u = 1
    const std::array<int, 4>& t = step_rows(q, upp);
    for (int k = 0; k < k_; ++k) {
      const std::array<double, 4>& w = weight(q, 1, upp, mode_of_k_[size_t(k)]);
      const Eigen::Index c = Eigen::Index(k) * 3 + d;
      out(k, q) = w[0] * m(t[0], c) + w[1] * m(t[1], c) + w[2] * m(t[2], c) + w[3] * m(t[3], c);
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
  s.row_patch = grid_.patch;
  s.row_step = grid_.step;
  s.row_seam.assign(size_t(grid_rows), -1);
  for (Eigen::Index r = 0; r < grid_rows; ++r) {
    const int p = grid_.patch[size_t(r)];
    if (p > 0 && grid_.step[size_t(r)] == 0 && (r == 0 || grid_.step[size_t(r - 1)] != resolution_.u_per_patch)) {
      s.row_seam[size_t(r)] = p - 1;
    }
  }
  s.splits = splits_;
  s.openings = openings_;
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
  PDEFACE_ASSIGN_OR_RETURN(const SurfaceSolver solver, SurfaceSolver::create(model, resolution));
  return solver.solve(coefficients, &model.uv);
}

namespace {

// Seam index (into tangent_u_above) of grid row r, or -1; samples made without row tables
// (v1 layouts built by hand) follow the plain rule: every u_per_patch-th inner row.
int seam_of_row(const SurfaceSamples& s, int r, int u_per_patch) {
  if (!s.row_seam.empty()) return s.row_seam[size_t(r)];
  return r > 0 && r < s.rows - 1 && r % u_per_patch == 0 ? r / u_per_patch - 1 : -1;
}

Eigen::Vector3d unit_normal(const SurfaceSamples& s, Eigen::Index i) {
  const Eigen::Vector3d tu = s.tangent_u.row(i).transpose(), tv = s.tangent_v.row(i).transpose();
  return tu.cross(tv).normalized();
}

}  // namespace

std::vector<double> seam_crease_degrees(const SurfaceSamples& s, int u_per_patch, int edge_cols) {
  std::vector<double> out;
  const int first = s.wraps ? 0 : edge_cols, last = s.wraps ? s.cols : s.cols - edge_cols;
  auto angle = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    return std::acos(std::clamp(a.dot(b), -1.0, 1.0)) * 180.0 / std::numbers::pi;
  };
  for (int r = 0; r < s.rows; ++r) {
    const int seam = seam_of_row(s, r, u_per_patch);
    if (seam < 0) continue;
    for (int c = first; c < last; ++c) {
      const Eigen::Index i = Eigen::Index(r) * s.cols + c;
      const Eigen::Vector3d tv = s.tangent_v.row(i).transpose();
      const Eigen::Vector3d above =
          Eigen::Vector3d(s.tangent_u_above.row(Eigen::Index(seam) * s.cols + c).transpose()).cross(tv).normalized();
      out.push_back(angle(unit_normal(s, i), above));
    }
  }
  return out;
}

std::vector<double> weld_crease_degrees(const SurfaceSamples& s, int edge_cols) {
  std::vector<double> out;
  const int first = s.wraps ? 0 : edge_cols, last = s.wraps ? s.cols : s.cols - edge_cols;
  for (const SurfaceSamples::Split& sp : s.splits) {
    for (int c = first; c < last; ++c) {
      if (sp.parted[size_t(c)]) continue;
      const Eigen::Index up = Eigen::Index(sp.upper_row) * s.cols + c, lo = up + s.cols;
      out.push_back(std::acos(std::clamp(unit_normal(s, up).dot(unit_normal(s, lo)), -1.0, 1.0)) * 180.0 /
                    std::numbers::pi);
    }
  }
  return out;
}

namespace {

// Margins that meet (tessellate.h, build_mesh): per opening, its closure from its widest
// separation along "up"; each column's margins toward their midpoint, the rows behind them
// following; then the normals of every vertex on a moved triangle, area-weighted.
void meet_margins(const SurfaceSamples& s, double metres_per_unit, int u_per_patch, Mesh& m,
                  std::vector<float>* closure) {
  const size_t cols = size_t(s.cols), nv = m.vertex_count();
  if (closure) closure->assign(3 * nv, 0.0f);
  if (s.splits.empty()) return;
  const Eigen::Vector3d up = -s.tangent_u.colwise().sum().transpose().normalized();
  auto pos = [&](size_t g) {
    const size_t v = m.grid_vertex[g];
    return Eigen::Vector3d(m.positions[3 * v], m.positions[3 * v + 1], m.positions[3 * v + 2]);
  };
  const int reach = std::max(1, u_per_patch / 3);
  std::vector<double> off(3 * nv, 0.0);
  std::vector<char> moved(nv, 0);
  auto push = [&](size_t g, const Eigen::Vector3d& d) {
    const size_t v = m.grid_vertex[g];
    for (int k = 0; k < 3; ++k) off[3 * v + size_t(k)] += d(k);
    moved[v] = 1;
  };
  for (const SurfaceSamples::Split& sp : s.splits) {
    const size_t top = size_t(sp.upper_row);
    const bool has_rest = sp.rest_height.size() == cols && size_t(sp.rest_gap.rows()) == cols;
    for (size_t c0 = 0; c0 < cols;) {
      if (!sp.parted[c0]) {
        ++c0;
        continue;
      }
      size_t c1 = c0;
      while (c1 < cols && sp.parted[c1]) ++c1;
      // Per column: the upper margin's offset (the lower's is its opposite).
      std::vector<Eigen::Vector3d> half(c1 - c0, Eigen::Vector3d::Zero());
      const double rest_h = has_rest ? sp.rest_height[c0] * metres_per_unit : 0.0;
      const bool closed_at_rest = has_rest && rest_h < kClosedAtRestMm * 1e-3;
      double h = -std::numeric_limits<double>::infinity();
      for (size_t c = c0; c < c1; ++c) {
        if (closed_at_rest) half[c - c0] = 0.5 * metres_per_unit * sp.rest_gap.row(Eigen::Index(c)).transpose();
        h = std::max(h, (pos(top * cols + c) - pos((top + 1) * cols + c) + 2 * half[c - c0]).dot(up));
      }
      double shut = 0;
      if (!closed_at_rest && rest_h > 0) {
        const double x = std::clamp((h / rest_h - kShutRatio) / (kOpenRatio - kShutRatio), 0.0, 1.0);
        shut = 1.0 - x * x * (3.0 - 2.0 * x);
      }
      bool any = closed_at_rest;
      for (size_t c = c0; c < c1; ++c) {
        const Eigen::Vector3d a = pos(top * cols + c) + half[c - c0], b = pos((top + 1) * cols + c) - half[c - c0];
        const double w = (a - b).dot(up) < 0 ? 1.0 : shut;
        if (w > 0) half[c - c0] += 0.5 * w * (b - a), any = true;
      }
      if (any) {
        for (size_t c = c0; c < c1; ++c) {
          for (int k = 0; k < reach; ++k) {
            const double f = (1.0 - double(k) / reach) * (1.0 - double(k) / reach);
            if (top >= size_t(k)) push((top - size_t(k)) * cols + c, f * half[c - c0]);
            if (top + 1 + size_t(k) < size_t(s.rows)) push((top + 1 + size_t(k)) * cols + c, -f * half[c - c0]);
          }
        }
      }
      c0 = c1;
    }
  }
  size_t count = 0;
  for (size_t v = 0; v < nv; ++v) {
    if (!moved[v]) continue;
    ++count;
    for (int k = 0; k < 3; ++k) m.positions[3 * v + size_t(k)] = float(m.positions[3 * v + size_t(k)] + off[3 * v + size_t(k)]);
  }
  if (count == 0) return;
  if (closure) {
    for (size_t i = 0; i < 3 * nv; ++i) (*closure)[i] = float(off[i]);
  }
  std::vector<char> renormal(nv, 0);
  const std::vector<uint32_t>& ix = m.indices;
  for (size_t t = 0; t + 2 < ix.size(); t += 3) {
    if (moved[ix[t]] || moved[ix[t + 1]] || moved[ix[t + 2]]) renormal[ix[t]] = renormal[ix[t + 1]] = renormal[ix[t + 2]] = 1;
  }
  std::vector<double> acc(3 * nv, 0.0);
  auto p3 = [&](uint32_t v) { return Eigen::Vector3d(m.positions[3 * v], m.positions[3 * v + 1], m.positions[3 * v + 2]); };
  for (size_t t = 0; t + 2 < ix.size(); t += 3) {
    if (!renormal[ix[t]] && !renormal[ix[t + 1]] && !renormal[ix[t + 2]]) continue;
    const Eigen::Vector3d a = p3(ix[t]), f = (p3(ix[t + 1]) - a).cross(p3(ix[t + 2]) - a);
    for (int j = 0; j < 3; ++j) {
      for (int k = 0; k < 3; ++k) acc[3 * ix[t + size_t(j)] + size_t(k)] += f(k);
    }
  }
  for (size_t v = 0; v < nv; ++v) {
    if (!renormal[v]) continue;
    const Eigen::Vector3d n(acc[3 * v], acc[3 * v + 1], acc[3 * v + 2]);
    const double l = n.norm();
    if (!(l > 0)) continue;
    for (int k = 0; k < 3; ++k) m.normals[3 * v + size_t(k)] = float(n(k) / l);
  }
}

}  // namespace

Mesh build_mesh(const SurfaceSamples& s, double metres_per_unit, int u_per_patch, std::vector<float>* closure) {
  Mesh m;
  m.rows = s.rows;
  m.cols = s.cols;
  m.u_per_patch = u_per_patch;
  m.wraps = s.wraps;
  m.openings = s.openings;
  const size_t cols = size_t(s.cols), n = size_t(s.rows) * cols;

  // Vertices: every grid sample but the welded columns of upper margins, which take the lower
  // margin's vertex (the next row). upper_of[r]: split index when row r is an upper margin.
  std::vector<int> upper_of(size_t(s.rows), -1);
  for (size_t k = 0; k < s.splits.size(); ++k) upper_of[size_t(s.splits[k].upper_row)] = int(k);
  auto welded = [&](size_t g) {
    const int k = upper_of[g / cols];
    return k >= 0 && !s.splits[size_t(k)].parted[g % cols];
  };
  m.grid_vertex.assign(n, 0);
  m.vertex_grid.clear();
  m.vertex_grid.reserve(n);
  for (size_t g = 0; g < n; ++g) {
    if (welded(g)) continue;
    m.grid_vertex[g] = uint32_t(m.vertex_grid.size());
    m.vertex_grid.push_back(uint32_t(g));
  }
  for (size_t g = 0; g < n; ++g) {
    if (welded(g)) m.grid_vertex[g] = m.grid_vertex[g + cols];
  }
  const size_t nv = m.vertex_grid.size();
  m.positions.resize(nv * 3);
  m.normals.resize(nv * 3);
  m.uvs.resize(nv * 2);

  // Per grid sample, in double precision: position and unit normal (averaged across seams).
  // The sample matrices are column-major (n x 3), read through raw column pointers.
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
  auto sample_normal = [&](size_t i, int seam, double out[3]) {
    const double tvx = vx[i], tvy = vy[i], tvz = vz[i];
    double nx = uy[i] * tvz - uz[i] * tvy;
    double ny = uz[i] * tvx - ux[i] * tvz;
    double nz = ux[i] * tvy - uy[i] * tvx;
    if (seam >= 0 && has_above) {
      // Seam: average the unit normals of the two patches that share this curve.
      const size_t j = size_t(seam) * cols + i % cols;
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
      out[0] = nx / len, out[1] = ny / len, out[2] = nz / len;
    } else {
      out[0] = 0, out[1] = 0, out[2] = 1;
    }
  };

  double z_sum = 0;
  for (size_t v = 0; v < nv; ++v) {
    const size_t g = m.vertex_grid[v];
    const int r = int(g / cols);
    const size_t c = g % cols;
    double p[3] = {px[g], py[g], pz[g]}, nrm[3];
    sample_normal(g, seam_of_row(s, r, u_per_patch), nrm);
    double tu = has_uv ? su[g] : (s.wraps ? double(c) / s.cols : double(c) / (s.cols - 1));
    double tt = has_uv ? sv[g] : double(r) / (s.rows - 1);
    // A lower margin: welded to the upper margin above it (mean of the two), or parted and
    // kept from passing through it.
    const int k = r > 0 ? upper_of[size_t(r - 1)] : -1;
    if (k >= 0) {
      const size_t up = g - cols;
      if (!s.splits[size_t(k)].parted[c]) {
        double o[3];
        sample_normal(up, -1, o);
        p[0] = 0.5 * (p[0] + px[up]), p[1] = 0.5 * (p[1] + py[up]), p[2] = 0.5 * (p[2] + pz[up]);
        const double sx = nrm[0] + o[0], sy = nrm[1] + o[1], sz = nrm[2] + o[2];
        const double len = std::sqrt(sx * sx + sy * sy + sz * sz);
        if (len > 0) nrm[0] = sx / len, nrm[1] = sy / len, nrm[2] = sz / len;
        if (has_uv) tu = 0.5 * (tu + su[up]), tt = 0.5 * (tt + sv[up]);
      }
    }
    z_sum += nrm[2];
    for (int d = 0; d < 3; ++d) {
      m.positions[3 * v + size_t(d)] = float(p[d] * metres_per_unit);
      m.normals[3 * v + size_t(d)] = float(nrm[d]);
    }
    m.uvs[2 * v] = float(tu);
    m.uvs[2 * v + 1] = float(tt);
  }
  const bool flip = z_sum < 0;
  if (flip) {
    for (float& x : m.normals) x = -x;
  }

  // The index buffer depends only on (rows, cols, wraps, splits, flip): no band between the two
  // margins of a split.
  const size_t quads = s.wraps ? cols : cols - 1;
  size_t bands = 0;
  for (int r = 0; r + 1 < s.rows; ++r) bands += upper_of[size_t(r)] < 0 ? 1 : 0;
  m.indices.resize(bands * quads * 6);
  uint32_t* out = m.indices.data();
  const uint32_t* gv = m.grid_vertex.data();
  for (int r = 0; r + 1 < s.rows; ++r) {
    if (upper_of[size_t(r)] >= 0) continue;
    const size_t row = size_t(r) * cols, next = size_t(r + 1) * cols;
    for (size_t c = 0; c < quads; ++c) {
      const size_t c1 = c + 1 == cols ? 0 : c + 1;
      const uint32_t a = gv[row + c], b = gv[row + c1], d = gv[next + c], e = gv[next + c1];
      // X_u x X_v is the front: (r,c) -> (r+1,c) -> (r,c+1) is counter-clockwise seen from it.
      if (!flip) {
        out[0] = a, out[1] = d, out[2] = b, out[3] = b, out[4] = d, out[5] = e;
      } else {
        out[0] = a, out[1] = b, out[2] = d, out[3] = b, out[4] = e, out[5] = d;
      }
      out += 6;
    }
  }
  meet_margins(s, metres_per_unit, u_per_patch, m, closure);
  return m;
}

std::vector<OpeningGap> opening_gaps(const std::vector<MeshOpening>& openings, const Mesh& mesh) {
  std::vector<OpeningGap> out;
  const size_t cols = size_t(mesh.cols), n = mesh.grid_vertex.size();
  for (const MeshOpening& o : openings) {
    OpeningGap g;
    g.name = o.name;
    for (int c = o.first_column; c <= o.last_column; ++c) {
      const size_t a = size_t(o.upper_row) * cols + size_t(c), b = a + cols;
      if (b >= n) break;
      const uint32_t va = mesh.grid_vertex[a], vb = mesh.grid_vertex[b];
      double d2 = 0;
      for (int k = 0; k < 3; ++k) {
        const double d = double(mesh.positions[3 * size_t(va) + size_t(k)]) - mesh.positions[3 * size_t(vb) + size_t(k)];
        d2 += d * d;
      }
      const double mm = 1e3 * std::sqrt(d2);
      if (g.column < 0 || mm > g.widest_mm) g.widest_mm = mm, g.column = c;
    }
    out.push_back(std::move(g));
  }
  return out;
}

Eigen::MatrixX3d vertex_field(const Mesh& mesh, const Eigen::MatrixX3d& grid_field) {
  const size_t nv = mesh.vertex_count(), cols = size_t(mesh.cols);
  Eigen::MatrixX3d out(Eigen::Index(nv), 3);
  for (size_t v = 0; v < nv; ++v) {
    const size_t g = mesh.vertex_grid[v];
    out.row(Eigen::Index(v)) = grid_field.row(Eigen::Index(g));
    if (g >= cols && mesh.grid_vertex[g - cols] == v) {
      out.row(Eigen::Index(v)) = 0.5 * (grid_field.row(Eigen::Index(g)) + grid_field.row(Eigen::Index(g - cols)));
    }
  }
  return out;
}

Expected<FaceBasis> FaceBasis::create(const FaceModel& model, const Resolution& resolution) {
  FaceBasis fb;
  PDEFACE_ASSIGN_OR_RETURN(fb.solver_, SurfaceSolver::create(model, resolution));
  fb.neutral_ = model.neutral;
  fb.descriptors_ = model.descriptors;
  // One solve checks the shapes before anything is served; texture coordinates do not move
  // with expressions, so the neutral's are kept and shared by every evaluation.
  PDEFACE_ASSIGN_OR_RETURN(SurfaceSamples neutral, fb.solver_.solve(model.neutral, &model.uv));
  fb.uv_ = std::move(neutral.uv);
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
