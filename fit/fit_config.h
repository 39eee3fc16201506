// The fit configuration: which meshes to read, how to bring them into the model frame, where
// the curves go, and which options the fit uses. Everything data-set specific lives in this
// JSON file (models/ict.config.json for ICT-FaceKit); nothing is compiled in.
//
// Paths are relative to `data_dir`, which is itself relative to the config file's folder
// unless `--data-dir` overrides it. Lengths in the "curves" block are metres in the
// pre-processed frame (nose tip at the origin, face toward +z, y up). See fit/README.md.
#pragma once

#include <array>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/model/arkit.h"
#include "core/model/face_model.h"
#include "core/math/fourier_curve.h"
#include "core/base/status.h"

namespace pdeface::fit {

enum class Projection { kPlanar, kCylindrical };
// How the samples are spread along a curve (v uniform in [0, pi], mapped to the curve by):
//   kUniform: the projection parameter s linear in v;  kChebyshev: s ~ (1 - cos v) / 2;
//   kArclength: 3-D arc length linear in v;  kArclengthChebyshev: arc length ~ (1 - cos v) / 2.
enum class SampleSpacing { kUniform, kChebyshev, kArclength, kArclengthChebyshev };
enum class VerticalSpacing { kUniform, kArclength };
enum class Correspondence { kBarycentric, kClosestPoint };
// kCurves: every curve is the least-squares Fourier fit of its own samples (the thesis).
// kSurface: after the curve fit, all curves are refined together so the PDE surface itself
// fits the source vertices in least squares (the surface is linear in the coefficients).
enum class FitMethod { kCurves, kSurface };

struct ShapeTerm {
  std::string shape;  // shape name, expanded into a file name by shape_file
  double weight = 1;  // AU = neutral + sum weight * (shape - neutral)
};

struct AuSpec {
  std::string name;  // descriptor name: "AU12", "L12", ...
  std::vector<ShapeTerm> terms;
};

struct CutPlane {
  std::string name;
  double x0, y0, x1, y1;  // end points of the cut line in the front view (m, model frame)
};

// An opening of the face (eye, mouth): a hole of the source surface whose boundary loop holds
// `vertex` (the loop nearest to it). The loop's upper chain becomes the upper margin curve of
// split curve `curve` (a shared curve, 3p), its lower chain the lower margin (method: split
// curves, proto/model-format.md). Openings on one curve (two eyes) share the split.
//
// On a closed mesh (no hole where the eye or the mouth is, as MakeHuman's), `rim` names the
// opening by landmarks: vertices on its margin (the lid margin, the lips' contact line) in order
// around it. The tool joins consecutive ones (and the last to the first) by the shortest path
// along mesh edges, and cuts away the surface that loop encloses (only the largest part of the
// face surface stays: the eye-socket pit and the mouth cavity go), so the
// opening becomes a hole like an open mesh's. `vertex` defaults to the first rim vertex.
struct OpeningSpec {
  std::string name;
  int curve = 0;
  int vertex = -1;
  std::vector<int> rim;
};

// Which triangles of the neutral form the face surface (all of the rules given must hold):
// every corner in one of `ranges` (none = any vertex), the triangle in one of `groups` (OBJ `g`
// names; none = any), no corner in `exclude`, every corner inside the box (model frame, m).
struct SurfaceSelection {
  std::vector<std::array<int, 2>> ranges;   // inclusive [first, last] vertex ranges
  std::vector<std::string> groups;
  std::vector<std::array<int, 2>> exclude;  // inclusive vertex ranges left out
  bool has_box = false;
  std::array<double, 3> box_min = {0, 0, 0}, box_max = {0, 0, 0};
};

// A length of the layout given by a landmark instead of metres from the nose tip
// ({"vertex": 251, "offset": -0.0001}): the vertex's coordinate on `axis` in the model frame
// plus `offset` (metres on the reference face) times the face's scale on that axis.
struct LandmarkLength {
  std::string field;  // the config key it sets: "curves.top", "surface_box.min[1]"
  int axis = 1;       // 0 x, 1 y, 2 z
  int vertex = -1;
  double offset = 0;
};

// "layout": the config's lengths follow the person. `width` and `height` name two vertices each
// whose x and y distances are the face's width and height; `reference` [width, height] (m) are
// those distances on the face the config's metres were written for. Every length in metres from
// the nose tip (curves.top / bottom, surface_box, axis_depth, a planar half width, the report's
// cut planes) is then scaled by the face's size: x by width / reference width, y by height /
// reference height, z by their mean. Lengths given by landmarks (LandmarkLength) follow their
// vertex. resolve_layout() turns all of them into metres for one neutral mesh.
struct Layout {
  bool scaled = false;                                     // "layout" given
  std::array<int, 2> width = {-1, -1}, height = {-1, -1};
  double reference_width = 0, reference_height = 0;
  std::vector<LandmarkLength> lengths;
  std::array<double, 3> scale = {1, 1, 1};                 // set by resolve_layout
  bool resolved = false;
};

// Which faces a curve's ray may stop on: kBoth = the first hit either way (open scans);
// kFront = the first triangle facing the ray (closed meshes: the ray that passes an opening
// goes on through the back faces inside the head and misses, so the hole is bridged).
enum class RayFaces { kBoth, kFront };

struct FitConfig {
  std::string config_path;  // file it was read from ("" for in-memory configs)
  std::string data_dir;     // resolved folder for mesh paths

  std::string id = "face", name, source, licence;
  std::string neutral;                    // path of the neutral mesh
  std::string shape_file = "{name}.obj";  // pattern: {name} is replaced by the shape name
  std::vector<std::string> shape_dirs;    // folders of data_dir searched in order for shapes (none: data_dir)
  std::vector<AuSpec> aus;
  // "arkit_names": the model's ARKit and ICT names, shape -> {descriptor: weight}, ascending by
  // shape (core/formats/model_io.h parse_name_table). Absent: ICT's table (core/model/arkit.h). A table equal
  // to ICT's is stored as none, so ICT's models stay version 1 and 2 files.
  std::vector<ArkitShape> arkit_names;

  // Pre-processing (thesis 4.3.1).
  double metres_per_unit = 1;                 // from "units": "m", "cm", "mm" or a number
  std::array<int, 3> axis_source = {0, 1, 2}; // source axis of model x, y, z
  std::array<double, 3> axis_sign = {1, 1, 1};
  int nose_tip = -1;                          // vertex index moved to the origin
  std::vector<int> level_vertices;            // optional [right, left, bottom, top]: removes roll/yaw/pitch
  SurfaceSelection surface;                   // "surface_vertices", "surface_groups", "surface_exclude", "surface_box"
  std::vector<int> inner_face;                // vertices whose front-view hull is the "inner face"
  Correspondence correspondence = Correspondence::kBarycentric;

  // Curves (docs/method.md section 2).
  int curves = 31;
  double top = 0.1, bottom = -0.1;            // heights of the first and last curve (m)
  VerticalSpacing vertical_spacing = VerticalSpacing::kUniform;
  Projection projection = Projection::kCylindrical;
  double axis_depth = 0.1;                    // cylindrical: axis this far behind the nose tip (m)
  double half_width_max = 1e9;                // cap on each side's extent (rad or m, per projection)
  double width_margin = 0;                    // trimmed from each end of a curve (same unit)
  int width_smoothing = 2;                    // half window (curves) of the extent smoothing
  int samples = 37;
  SampleSpacing spacing = SampleSpacing::kChebyshev;
  double spacing_smoothing = 0;               // Gaussian width (curves) sharing sample spacing; 0 = per curve
  std::vector<OpeningSpec> openings;          // "curves.openings": none = a closed sheet (v1 models)
  RayFaces ray_faces = RayFaces::kBoth;       // "curves.ray_faces": "both" or "front"

  // Where top and bottom come from, for messages ("curves.bottom: 1.8 mm below vertex 5296").
  std::string top_origin = "curves.top", bottom_origin = "curves.bottom";
  Layout layout;                              // "layout" and landmark lengths (resolve_layout)

  int modes = 5;
  Closure closure = Closure::kReflect;
  SurfaceForm surface_form = SurfaceForm::kPatches;  // "surface_form": "patches" (thesis) or "spline"
  std::optional<double> smoothing;            // fixed a, or chosen from smoothing_candidates
  std::vector<double> smoothing_candidates = {0.05, 0.1, 0.2, 0.35, 0.5, 0.75, 1.0, 1.5, 2.0};
  double descriptor_threshold_mm = 0.1;       // a descriptor keeps rows whose max |delta| exceeds this
  double coefficient_floor_mm = 0;            // descriptor entries below this are set to zero
  double quantum_mm = 0;                      // >0: neutral coefficients rounded to 2^k m <= quantum (smaller files)
  double descriptor_quantum_mm = 0;           // >0: the same for descriptor deltas
  int descriptor_modes = -1;                  // >=0: descriptor coefficients of higher modes are set to zero
  // Descriptor rounding: false rounds each coefficient to the nearest step; true picks, per
  // coefficient, the step below or above on every run of neighbouring curves so that the
  // rounding error varies smoothly from curve to curve (no row-to-row steps, i.e. bands).
  bool descriptor_smooth_rounding = false;
  int uv_modes = -1;                          // >=0: UV coefficients of higher modes are set to zero
  double uv_quantum = 0;                      // >0: UV coefficients rounded to 2^k <= uv_quantum (UV units)
  FitMethod method = FitMethod::kCurves;
  double surface_regularization = 1e-6;       // kSurface: ridge pulling coefficients toward the curve fit
  double surface_curve_weight = 1;            // kSurface: weight of the curve samples against the vertices
  double surface_seam_weight = 0;             // kSurface: weight of slope continuity across patch seams
  double surface_fairness_weight = 0;         // kSurface: weight of the bending energy down the face (surface_fit.h)
  // kSurface: > 0 makes the fit robust (Huber): after the first round, data points farther than
  // this from the fitted surface weigh surface_robust_mm / distance (nostril interiors, the
  // lips' inner faces, lid folds: what a sheet seen from the front cannot reach).
  double surface_robust_mm = 0;
  // kSurface: > 0 adds this bending energy down the face at the data points where the scan is
  // smooth (its roughness at 3 mm, point_roughness_deg, at most its median: weight 1, falling to
  // 0 at twice the median), on top of surface_fairness_weight: smooth skin stays smooth and the
  // features keep their shape (surface_fit.h's point_fairness).
  double surface_smooth_fairness_weight = 0;
  // kSurface: > 0 rounds of the fit along the data's normals (SurfaceFitter::solve_along_normals),
  // the tangential residuals weighed surface_tangential_weight of the normal ones.
  int surface_normal_rounds = 0;
  // kSurface: each AU is the fitted neutral plus the fit of the scan's motion (AU minus neutral
  // vertices) at the neutral's parameters, instead of a fit of its own (no AU rounds then).
  bool surface_au_motion = false;
  double surface_tangential_weight = 1;
  double surface_across_fairness_weight = 0;  // kSurface: weight of the curves' bending along v (surface_fit.h)
  double surface_descriptor_fairness_weight = -1;  // kSurface: the same for the AUs' changes from the neutral (< 0: fit whole AUs)
  double surface_weld_weight = 1;             // kSurface: weight of the two margins' agreement outside openings
  int surface_iterations = 2;
  // kSurface: extra rounds per AU that re-parameterise the AU's vertices on its own PDE surface
  // (closer surface, less exact material motion).
  int surface_au_iterations = 0;
  bool fit_uv = true;

  // Report and measurement.
  int eval_u_per_patch = 16, eval_v_samples = 129;
  double coverage_mm = 4;
  double motion_min_mm = 1;
  std::vector<CutPlane> cut_planes;
  // name -> descriptors summed, each at its weight (a name alone is weight 1; {"shape": AU, "weight": w})
  std::map<std::string, std::vector<ShapeTerm>> report_expressions;
  // name (of a report expression) -> a shape of the data set that is that whole expression
  // (FACSHuman's "00 Emotions"): the ground truth the AU sum is measured against.
  std::map<std::string, std::string> expression_truth;
  std::vector<std::string> cut_plane_subjects = {"neutral"};           // "neutral", descriptors, expressions
  // Goals the report checks: neutral_rms_mm, neutral_p95_mm, coverage, au_rms_ratio,
  // motion_median, file_bytes (absent keys are not checked).
  std::map<std::string, double> goals;
  // Why a goal is missed, by goal key (report.miss_notes): printed beside the miss, and only
  // when the goal is missed; every key must name a goal.
  std::map<std::string, std::string> miss_notes;
};

// Parses JSON text. `config_path` locates relative paths; data_dir_override (if not empty)
// replaces "data_dir".
Expected<FitConfig> parse_fit_config(const std::string& text, const std::string& config_path,
                                     const std::string& data_dir_override = {});
Expected<FitConfig> load_fit_config(const std::string& path, const std::string& data_dir_override = {});

// Resolves config.layout on the neutral mesh (read from config.neutral): the scales from the
// width and height landmarks, each landmark length from its vertex; then checks top > bottom
// and the box. Does nothing for a config without layout or landmark lengths (its metres stay
// as written, bit for bit). load_fit_config calls it; errors name the field and the landmark.
Status resolve_layout(FitConfig& config);

// Path of a shape's mesh file.
std::string shape_path(const FitConfig& config, const std::string& shape);

}  // namespace pdeface::fit
