// The fit: neutral mesh and action-unit meshes in, a FaceModel out (docs/method.md sections 2-3).
//
//   1. read and validate the meshes; pre-process into the model frame (metres, +z, nose tip at 0);
//   2. extract the curves on the neutral (fit/curve_extraction.h);
//   3. fit each curve's Fourier series; optionally refine all curves so the PDE surface fits
//      the source vertices in least squares (FitMethod::kSurface);
//   4. per action unit, read the same curves on the AU mesh (barycentric or closest point),
//      fit them, and keep the rows of D = M_AU - M_f whose largest |delta| exceeds
//      descriptor_threshold_mm;
//   5. texture: the same curves sampled in the source UVs, fitted as 2-D curves (FaceModel::uv);
//   6. smoothing a: the candidate with the smallest symmetric neutral RMS distance (FitDiagnostics).
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "core/model/face_model.h"
#include "core/base/status.h"
#include "fit/curve_extraction.h"
#include "fit/fit_config.h"
#include "fit/mesh_bvh.h"
#include "fit/triangle_mesh.h"

namespace pdeface::fit {

using ProgressFn = std::function<void(std::string_view)>;

// The source data in the model frame, shared by the fit and the report.
struct SourceData {
  TriangleMesh neutral;                  // vertices in the model frame (m)
  std::vector<int> surface_ids;          // face triangles of the neutral
  std::unique_ptr<MeshBvh> surface_bvh;  // over surface_ids
  CurveSet curves;
  std::vector<int> covered;              // covered_vertices() of the neutral
  struct Au {
    std::string name;
    TriangleMesh mesh;                   // model frame; topology of the neutral unless closest-point
    bool same_topology = true;
  };
  std::vector<Au> aus;                   // in descriptor order
  // report.expression_truth: expression name -> the whole-expression shape's vertices (model
  // frame, the neutral's topology); read by load_source when the config names them.
  std::map<std::string, Eigen::MatrixX3d> truth;
};

// Reads the meshes named by the config and extracts the curves. Shapes are read once each.
Expected<SourceData> load_source(const FitConfig& config, const ProgressFn& progress = {});

struct FitDiagnostics {
  struct Trial {
    double a = 0;
    double source_to_pde_rms_mm = 0, pde_to_source_rms_mm = 0, score_mm = 0;
  };
  // Per candidate a: both directions' neutral RMS and the score sqrt((s2p^2 + p2s^2) / 2)
  // the choice minimises (one direction alone rewards a surface that folds between curves).
  std::vector<Trial> smoothing_trials;
};

// The rounding of descriptor_rounding "smooth": each of x (values in steps, along a run of
// neighbouring curves) to the integer below or above it, chosen so that the rounding errors
// have the smallest sum of squared second differences (plus a small pull toward the nearest
// integer): errors within one step that bend smoothly from value to value.
std::vector<double> smooth_round(const std::vector<double>& x);

// Fits the model from loaded source data.
Expected<FaceModel> fit_face_model(const FitConfig& config, const SourceData& source, FitDiagnostics* diagnostics = nullptr,
                                   const ProgressFn& progress = {});

// The AU mesh's curve samples (S x 3 per curve), by the config's correspondence.
std::vector<Eigen::MatrixXd> au_curve_samples(const FitConfig& config, const SourceData& source, const SourceData::Au& au);

// Descriptor order: AU<n> by number, then L<n>, R<n>, then other names alphabetically.
bool descriptor_name_less(const std::string& a, const std::string& b);

}  // namespace pdeface::fit
