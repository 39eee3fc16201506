#include <cmath>
#include <map>
#include <numbers>
#include <set>
#include <tuple>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "core/model/synthetic_models.h"
#include "core/surface/tessellate.h"

namespace pdeface {
namespace {

std::vector<FaceModel> test_models() {
  return {make_analytic_head_model(), make_analytic_head_model(8, 41, 2.0), make_six_patch_model(), make_cylinder_model()};
}

double max_rel(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  const double scale = std::max(1e-300, b.cwiseAbs().maxCoeff());
  return (a - b).cwiseAbs().maxCoeff() / scale;
}

TEST(Tessellate, FastPathEqualsDirectSolve) {
  for (const FaceModel& m : test_models()) {
    if (m.descriptors.empty()) continue;
    const Resolution res{7, 33};
    auto basis = FaceBasis::create(m, res);
    ASSERT_TRUE(basis.has_value()) << basis.status().to_string();
    const DescriptorWeights weights = {{0, 0.8}, {2, 0.3}, {5, 1.0}, {int(m.descriptors.size()) - 1, 0.45}};
    const SurfaceSamples fast = basis->evaluate(weights);
    auto direct = solve_surface(m, compose(m, weights), res);
    ASSERT_TRUE(direct.has_value());
    EXPECT_LT(max_rel(fast.position, direct->position), 1e-9);
    EXPECT_LT(max_rel(fast.tangent_u, direct->tangent_u), 1e-9);
    EXPECT_LT(max_rel(fast.tangent_v, direct->tangent_v), 1e-9);
    EXPECT_LT(max_rel(fast.tangent_u_above, direct->tangent_u_above), 1e-9);
  }
}

// The grid solver (weight tables + matrix products) against PatchSolver::evaluate at every
// grid point, sample by sample: positions, X_u (both sides of shared curves), X_v, and the
// reflect-end limit direction X_vv, uv.
TEST(Tessellate, GridSolveEqualsPointwiseEvaluation) {
  for (const FaceModel& m : test_models()) {
    const Resolution res{5, 17};
    const Eigen::MatrixXd coeffs = m.descriptors.empty() ? m.neutral : compose(m, {{0, 0.7}});
    auto s = solve_surface(m, coeffs, res);
    ASSERT_TRUE(s.has_value()) << s.status().to_string();
    auto patch = PatchSolver::create(m.smoothing, m.modes, m.closure);
    ASSERT_TRUE(patch.has_value());
    const bool reflect = m.closure == Closure::kReflect;
    const int upp = res.u_per_patch, cols = res.v_samples, patches = m.patch_count();
    const double scale = coeffs.cwiseAbs().maxCoeff();
    double worst = 0;
    auto check = [&](const Eigen::VectorXd& want, auto got_row) {
      for (int d = 0; d < int(want.size()); ++d) worst = std::max(worst, std::abs(want(d) - got_row(d)) / scale);
    };
    for (int r = 0; r < s->rows; ++r) {
      const int p = r == s->rows - 1 ? patches - 1 : r / upp;
      const double u = double(r - p * upp) / upp;
      const auto conds = coeffs.middleRows(3 * p, 4);
      for (int c = 0; c < cols; ++c) {
        const double v = reflect ? std::numbers::pi * c / (cols - 1) : 2.0 * std::numbers::pi * c / cols;
        const Eigen::Index i = Eigen::Index(r) * cols + c;
        check(patch->evaluate(conds, 3, u, v, 0, 0), s->position.row(i));
        check(patch->evaluate(conds, 3, u, v, 1, 0), s->tangent_u.row(i));
        const bool end = reflect && (c == 0 || c == cols - 1);
        Eigen::VectorXd xv = patch->evaluate(conds, 3, u, v, 0, end ? 2 : 1);
        if (end && c == cols - 1) xv = -xv;
        check(xv, s->tangent_v.row(i));
        if (m.uv.size() != 0) check(patch->evaluate(m.uv.middleRows(3 * p, 4), 2, u, v, 0, 0), s->uv.row(i));
        if (p > 0 && r == p * upp) {
          check(patch->evaluate(coeffs.middleRows(3 * (p - 1), 4), 3, 1.0, v, 1, 0),
                s->tangent_u_above.row(Eigen::Index(p - 1) * cols + c));
        }
      }
    }
    EXPECT_LT(worst, 1e-11) << m.id;
  }
}

TEST(Tessellate, CompositionIsLinear) {
  const FaceModel m = make_analytic_head_model();
  const Resolution res{5, 21};
  auto base = solve_surface(m, m.neutral, res);
  auto one = solve_surface(m, compose(m, {{5, 1.0}}), res);
  auto half = solve_surface(m, compose(m, {{5, 0.5}}), res);
  auto mix = solve_surface(m, compose(m, {{5, 0.5}, {0, 0.25}}), res);
  auto other = solve_surface(m, compose(m, {{0, 1.0}}), res);
  const Eigen::MatrixXd d1 = one->position - base->position;
  EXPECT_LT(max_rel(half->position - base->position, 0.5 * d1), 1e-9);
  EXPECT_LT(max_rel(mix->position - base->position, 0.5 * d1 + 0.25 * (other->position - base->position)), 1e-9);
  EXPECT_GT(d1.cwiseAbs().maxCoeff(), 1e-4);  // AU12 moves the surface by millimetres
}

TEST(Tessellate, SeamsAreWeldedAndEdgesManifold) {
  for (const FaceModel& m : test_models()) {
    const Resolution res{6, 25};
    auto s = solve_surface(m, m.neutral, res);
    ASSERT_TRUE(s.has_value());
    const Mesh mesh = build_mesh(*s, 1.0, res.u_per_patch);
    ASSERT_EQ(mesh.vertex_count(), size_t(m.patch_count() * res.u_per_patch + 1) * size_t(res.v_samples));
    // No two vertices share a position (the shared curves are one row, not two).
    std::set<std::tuple<float, float, float>> seen;
    for (size_t i = 0; i < mesh.vertex_count(); ++i) {
      seen.insert({mesh.positions[3 * i], mesh.positions[3 * i + 1], mesh.positions[3 * i + 2]});
    }
    EXPECT_EQ(seen.size(), mesh.vertex_count()) << m.id;
    // Every edge is used by one triangle (border) or two (interior), never more; interior
    // edges are traversed once in each direction (consistent winding).
    std::map<std::pair<uint32_t, uint32_t>, int> directed;
    for (size_t t = 0; t < mesh.triangle_count(); ++t) {
      for (int e = 0; e < 3; ++e) {
        const uint32_t a = mesh.indices[3 * t + size_t(e)], b = mesh.indices[3 * t + size_t((e + 1) % 3)];
        ++directed[{a, b}];
      }
    }
    size_t border = 0;
    for (const auto& [edge, count] : directed) {
      EXPECT_EQ(count, 1) << "edge traversed twice in one direction";
      if (!directed.count({edge.second, edge.first})) ++border;
    }
    // A reflect grid is open on all four sides; a periodic one only at top and bottom.
    const size_t expected_border = m.closure == Closure::kReflect
                                       ? size_t(2 * (mesh.rows - 1) + 2 * (mesh.cols - 1))
                                       : size_t(2 * mesh.cols);
    EXPECT_EQ(border, expected_border) << m.id;
  }
}

TEST(Tessellate, NormalsAreUnitAndFaceTheViewer) {
  const FaceModel m = make_analytic_head_model();
  const Resolution res{8, 41};
  auto s = solve_surface(m, m.neutral, res);
  const Mesh mesh = build_mesh(*s, 1.0, res.u_per_patch);
  double z_sum = 0;
  for (size_t i = 0; i < mesh.vertex_count(); ++i) {
    const Eigen::Vector3f n(mesh.normals[3 * i], mesh.normals[3 * i + 1], mesh.normals[3 * i + 2]);
    EXPECT_NEAR(n.norm(), 1.0f, 1e-6f);
    z_sum += n.z();
  }
  EXPECT_GT(z_sum / double(mesh.vertex_count()), 0.5);
  // The winding agrees with the normals: each triangle's geometric normal points the way its
  // vertices' normals do.
  size_t agree = 0;
  for (size_t t = 0; t < mesh.triangle_count(); ++t) {
    Eigen::Vector3f p[3], nsum = Eigen::Vector3f::Zero();
    for (int k = 0; k < 3; ++k) {
      const size_t v = mesh.indices[3 * t + size_t(k)];
      p[k] = Eigen::Vector3f(mesh.positions[3 * v], mesh.positions[3 * v + 1], mesh.positions[3 * v + 2]);
      nsum += Eigen::Vector3f(mesh.normals[3 * v], mesh.normals[3 * v + 1], mesh.normals[3 * v + 2]);
    }
    if ((p[1] - p[0]).cross(p[2] - p[0]).dot(nsum) > 0) ++agree;
  }
  EXPECT_EQ(agree, mesh.triangle_count());
}

TEST(Tessellate, SeamNormalsAverageBothPatches) {
  // On a shared curve the vertex normal is the mean of the two patches' normals, so the
  // shading has no crease there: it matches neither side alone when the sides differ.
  const FaceModel m = make_analytic_head_model();
  const Resolution res{4, 17};
  auto s = solve_surface(m, m.neutral, res);
  const Mesh mesh = build_mesh(*s, 1.0, res.u_per_patch);
  const int r = res.u_per_patch * 3;  // a seam row
  const int c = 8;
  const Eigen::Index i = Eigen::Index(r) * res.v_samples + c;
  const Eigen::Vector3d tv = s->tangent_v.row(i).transpose();
  const Eigen::Vector3d below = Eigen::Vector3d(s->tangent_u.row(i).transpose()).cross(tv).normalized();
  const Eigen::Vector3d above =
      Eigen::Vector3d(s->tangent_u_above.row(Eigen::Index(2) * res.v_samples + c).transpose()).cross(tv).normalized();
  const Eigen::Vector3d want = (below + above).normalized();
  const Eigen::Vector3d got(mesh.normals[size_t(i) * 3], mesh.normals[size_t(i) * 3 + 1], mesh.normals[size_t(i) * 3 + 2]);
  EXPECT_LT((got - want).norm(), 1e-6);
}

TEST(Tessellate, ResolutionCapsAreEnforced) {
  const FaceModel m = make_analytic_head_model();
  EXPECT_FALSE(solve_surface(m, m.neutral, {0, 10}).has_value());
  EXPECT_FALSE(solve_surface(m, m.neutral, {kMaxUPerPatch + 1, 10}).has_value());
  EXPECT_FALSE(solve_surface(m, m.neutral, {10, 2}).has_value());
  auto r = solve_surface(m, m.neutral, {10, kMaxVSamples + 1});
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.status().field(), "resolution.v_samples");
}

}  // namespace
}  // namespace pdeface

namespace pdeface {
namespace {

// Openings (split curves, format v2): the two margins are one row of vertices outside the
// opening and two inside; no triangle bridges the opening; the edges stay manifold and the
// opening's rim is a border; at weight 0 the margins coincide, and "open" parts them.
TEST(Openings, MarginsWeldOutsideAndPartInside) {
  const FaceModel m = make_opening_model();
  ASSERT_TRUE(validate_model(m).is_ok()) << validate_model(m).to_string();
  const Resolution res{6, 41};
  const int open = m.descriptor_index("open");
  ASSERT_GE(open, 0);
  for (double w : {0.0, 1.0}) {
    auto s = solve_surface(m, compose(m, {{open, w}}), res);
    ASSERT_TRUE(s.has_value()) << s.status().to_string();
    ASSERT_EQ(s->rows, m.patch_count() * res.u_per_patch + 2);
    ASSERT_EQ(s->splits.size(), 1u);
    const auto& sp = s->splits[0];
    int parted = 0;
    for (int c = 0; c < s->cols; ++c) {
      const double v = std::numbers::pi * c / (s->cols - 1);
      EXPECT_EQ(sp.parted[size_t(c)] != 0, v > 1.0 && v < 2.1) << c;
      parted += sp.parted[size_t(c)];
    }
    ASSERT_GT(parted, 3);
    const Mesh mesh = build_mesh(*s, 1.0, res.u_per_patch);
    EXPECT_EQ(mesh.vertex_count(), size_t(s->rows) * size_t(s->cols) - size_t(s->cols - parted));
    // Inside the opening: upper and lower margin are distinct vertices, apart by the descriptor.
    const int up = sp.upper_row;
    double max_gap = 0;
    for (int c = 0; c < s->cols; ++c) {
      const uint32_t a = mesh.grid_vertex[size_t(up * s->cols + c)], b = mesh.grid_vertex[size_t((up + 1) * s->cols + c)];
      if (!sp.parted[size_t(c)]) {
        EXPECT_EQ(a, b);
        continue;
      }
      EXPECT_NE(a, b);
      double gap = 0;
      for (int d = 0; d < 3; ++d) gap += std::pow(mesh.positions[3 * a + size_t(d)] - mesh.positions[3 * b + size_t(d)], 2);
      max_gap = std::max(max_gap, std::sqrt(gap));
    }
    if (w == 0) EXPECT_LT(max_gap, 1e-9);
    else EXPECT_GT(max_gap, 0.002);
    // Manifold, consistently wound; the border is the grid's rim plus the opening's two margins.
    std::map<std::pair<uint32_t, uint32_t>, int> directed;
    for (size_t t = 0; t < mesh.triangle_count(); ++t) {
      for (int e = 0; e < 3; ++e) {
        const uint32_t a = mesh.indices[3 * t + size_t(e)], b = mesh.indices[3 * t + size_t((e + 1) % 3)];
        ++directed[{a, b}];
        // No triangle has an upper-margin vertex and a lower-margin vertex of the opening.
      }
      int upper = 0, lower = 0;
      for (int e = 0; e < 3; ++e) {
        const uint32_t g = mesh.vertex_grid[mesh.indices[3 * t + size_t(e)]];
        const int r = int(g / uint32_t(s->cols)), c = int(g % uint32_t(s->cols));
        if (!sp.parted[size_t(c)]) continue;
        upper += r == up;
        lower += r == up + 1;
      }
      EXPECT_FALSE(upper > 0 && lower > 0) << "triangle " << t << " bridges the opening";
    }
    size_t border = 0;
    for (const auto& [edge, count] : directed) {
      EXPECT_EQ(count, 1);
      if (!directed.count({edge.second, edge.first})) ++border;
    }
    // Rows of the welded mesh: rows - 1 (the two margins are one row at the rim).
    const size_t rim = size_t(2 * (s->rows - 2) + 2 * (s->cols - 1));
    EXPECT_EQ(border, rim + 2 * size_t(parted + 1)) << "w = " << w;
  }
}

TEST(Openings, MarginsThatCrossMeetAtTheirMidpoint) {
  FaceModel m = make_opening_model();
  const int open = m.descriptor_index("open");
  const Resolution res{6, 41};
  // Negative weight raises the lower margin through the upper one.
  auto s = solve_surface(m, compose(m, {{open, -1.0}}), res);
  ASSERT_TRUE(s.has_value());
  const Mesh mesh = build_mesh(*s, 1.0, res.u_per_patch);
  const auto& sp = s->splits[0];
  for (int c = 0; c < s->cols; ++c) {
    if (!sp.parted[size_t(c)]) continue;
    const uint32_t a = mesh.grid_vertex[size_t(sp.upper_row * s->cols + c)];
    const uint32_t b = mesh.grid_vertex[size_t((sp.upper_row + 1) * s->cols + c)];
    for (int d = 0; d < 3; ++d) EXPECT_EQ(mesh.positions[3 * a + size_t(d)], mesh.positions[3 * b + size_t(d)]) << c;
  }
}

TEST(Openings, FastPathRigAndCreasesHandleSplits) {
  const FaceModel m = make_opening_model();
  const Resolution res{5, 33};
  auto basis = FaceBasis::create(m, res);
  ASSERT_TRUE(basis.has_value()) << basis.status().to_string();
  const DescriptorWeights weights = {{0, 0.5}, {m.descriptor_index("open"), 0.8}};
  const SurfaceSamples fast = basis->evaluate(weights);
  auto direct = solve_surface(m, compose(m, weights), res);
  ASSERT_TRUE(direct.has_value());
  EXPECT_LT(max_rel(fast.position, direct->position), 1e-9);
  EXPECT_LT(max_rel(fast.tangent_u, direct->tangent_u), 1e-9);
  // The surface passes through the lower margin curve at the lower row, the split curve at the
  // upper row (u = 1 of the patch above).
  const auto& sp = direct->splits[0];
  const Eigen::MatrixXd coeffs = compose(m, weights);
  Eigen::VectorXd basis_v(m.coefficient_count());
  for (int c = 0; c < direct->cols; c += 4) {
    const double v = std::numbers::pi * c / (direct->cols - 1);
    fourier_basis(m.closure, m.modes, v, 0, basis_v);
    for (int d = 0; d < 3; ++d) {
      double up = 0, lo = 0;
      for (int k = 0; k < m.coefficient_count(); ++k) {
        up += basis_v[k] * coeffs(15, k * 3 + d);
        lo += basis_v[k] * coeffs(m.lower_row(0), k * 3 + d);
      }
      EXPECT_NEAR(direct->position(sp.upper_row * direct->cols + c, d), up, 1e-9);
      EXPECT_NEAR(direct->position((sp.upper_row + 1) * direct->cols + c, d), lo, 1e-9);
    }
  }
  // Creases across shared curves and across the welded columns are finite; every welded
  // column (all but the parted ones and the 3 side columns each side) is measured.
  const std::vector<double> creases = seam_crease_degrees(*direct, res.u_per_patch);
  const std::vector<double> welds = weld_crease_degrees(*direct);
  EXPECT_EQ(creases.size(), size_t(m.patch_count() - 2) * size_t(direct->cols - 6));
  int parted = 0;
  for (uint8_t p : sp.parted) parted += p;
  EXPECT_EQ(welds.size(), size_t(direct->cols - 6 - parted));
  for (double a : creases) EXPECT_TRUE(std::isfinite(a));
  for (double a : welds) EXPECT_TRUE(std::isfinite(a) && a >= 0 && a <= 180);
}

TEST(SyntheticHead, OneSidedSmilePullsTheSubjectsLeftCornerOutwards) {
  // FACS L12 is the subject's left, +x for a face looking down +z; "outwards" is away from
  // the midline. The vertex L12 moves most must lie at +x and move further to +x.
  const FaceModel m = make_analytic_head_model();
  auto basis = FaceBasis::create(m, {8, 41});
  ASSERT_TRUE(basis.has_value());
  const SurfaceSamples neutral = basis->neutral();
  for (const char* name : {"L12", "R12"}) {
    const Eigen::MatrixX3d d = basis->position_delta(m.descriptor_index(name));
    Eigen::Index i;
    d.rowwise().norm().maxCoeff(&i);
    const double x = neutral.position(i, 0);
    EXPECT_GT(x * d(i, 0), 0) << name << " moves its lip corner towards the midline";
    EXPECT_EQ(x > 0, name[0] == 'L') << name;
  }
}

}  // namespace
}  // namespace pdeface
