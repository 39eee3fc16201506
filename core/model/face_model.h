// A PDE face: the neutral face's boundary-curve coefficients plus sparse action-unit
// descriptors (docs/method.md sections 2-3). Composition: M = M_f + sum_i w_i D_i.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "core/model/arkit.h"
#include "core/math/fourier_curve.h"
#include "core/base/status.h"

namespace pdeface {

// Caps every model must respect (the loader enforces them before allocating).
inline constexpr int kMaxCurves = 301;        // 3 * 100 patches + 1
inline constexpr int kMaxDescriptors = 1024;
inline constexpr size_t kMaxNameBytes = 64;    // descriptor names, ids, units
inline constexpr size_t kMaxTextBytes = 4096;  // free text: name, source, licence
// Largest |coefficient| accepted, in model units (1 km in metres, 1 m in mm): far above any face,
// and small enough that every surface point, even with 1024 descriptors at weight 2 on one
// curve, stays finite in the writers' single-precision floats.
inline constexpr double kMaxCoefficientMagnitude = 1e6;

// A sparse coefficient change: only the curves an action unit moves carry values.
struct Descriptor {
  std::string name;        // "AU12" (both sides), "L12" / "R12" (one side), or any other key
  std::vector<int> rows;   // 0-based curve indices, strictly ascending
  Eigen::MatrixXd delta;   // rows.size() x (3 K): the change of those curves' coefficients, model units
};

// An opening (format v2): an interval of v, strictly inside the closure's range, where the two
// curves of a split part; elsewhere they are one row of vertices.
struct Opening {
  std::string name;  // "eyes", "mouth", "eye_left": [A-Za-z0-9._-], 1..64 bytes
  double v_begin = 0, v_end = 0;  // radians, 0 < v_begin < v_end < pi (reflect) or 2pi (periodic)
};

// A split shared curve (format v2): the patch above shared curve `curve` (= 3p, 1 <= p < P)
// ends on that curve (an upper margin: upper lids, upper lip), the patch below starts on a
// second curve, the coefficient row `lower_row()` (the lower margin). Outside the openings
// the two are welded into one row of vertices (at their mean), inside they part: the eye and
// mouth openings are holes of the surface, and the lips or lids meet when the two coincide.
struct CurveSplit {
  int curve = 0;
  std::vector<Opening> openings;  // ascending, disjoint
};
inline constexpr int kMaxSplits = 16;
// A model's name table (format v3): at most this many shapes, each of 1..kMaxNameTerms terms.
inline constexpr size_t kMaxNamedShapes = 128;
inline constexpr size_t kMaxNameTerms = 8;
inline constexpr int kMaxOpeningsPerSplit = 8;

// How the surface between the curves is made (format v4 names it; earlier files are kPatches).
//   kPatches: the thesis's patches, each the PDE solution through four positional curves
//     (u = 0, 1/3, 2/3, 1), patches sharing their end curves: position-continuous at the seams.
//   kSpline: each third of a patch, between two neighbouring curves, is a PDE patch of the
//     position-and-derivative form (thesis 3.13-3.16) whose derivative conditions are the
//     central differences of the neighbouring curves (at a split's two margins, of the curves
//     beside the split; one-sided, second order, at the first and the last curve). Neighbouring
//     segments share position and slope at every curve, so the surface is slope-continuous
//     everywhere, across welded margins too; a point still depends on four curves
//     (core/surface/surface_stencil.h).
enum class SurfaceForm : uint8_t { kPatches = 0, kSpline = 1 };
const char* surface_form_name(SurfaceForm form);  // "patches", "spline"

struct FaceModel {
  std::string id;        // short key ("ict-hifi"); [A-Za-z0-9._-], 1..64 bytes
  std::string name;      // human-readable title
  std::string units = "m";  // unit of the position coefficients: "m", "cm" or "mm"
  std::string source;    // where the data came from
  std::string licence;   // the source data's licence note
  int modes = 5;         // N
  Closure closure = Closure::kReflect;
  double smoothing = 1.0;  // the PDE's a
  SurfaceForm form = SurfaceForm::kPatches;
  // curve_count x (3 K): position coefficients, layout of fourier_curve.h. curve_count = 3P + 1
  // + S: rows 0..3P are the patch curves (v1), then one lower margin per split, in order.
  Eigen::MatrixXd neutral;
  // Empty, or curve_count x (2 K): texture-coordinate curves (solved by the same PDE).
  Eigen::MatrixXd uv;
  std::vector<Descriptor> descriptors;
  std::vector<CurveSplit> splits;  // ascending curve; empty in version 1 files
  // The model's ARKit and ICT names (format v3, the fit config's "arkit_names"): each shape an
  // ARKit-52 or ICT-extra name in its canonical spelling, ascending by name, with its terms
  // (descriptor names, ascending, weight in (0, 1]). Empty: ICT's table (core/model/arkit.h),
  // which is what version 1 and 2 files mean.
  std::vector<ArkitShape> arkit_names;

  int curve_count() const { return int(neutral.rows()); }
  int patch_count() const { return (curve_count() - int(splits.size()) - 1) / 3; }
  // Coefficient row of the lower margin of split s.
  int lower_row(size_t s) const { return 3 * patch_count() + 1 + int(s); }
  // Coefficient row of curve j (0..3) of patch p: curve 3p + j, or the lower margin of a split
  // where patch p starts on one.
  int patch_curve(int p, int j) const;
  int coefficient_count() const { return pdeface::coefficient_count(closure, modes); }
  // Metres per model unit.
  double metres_per_unit() const;
  // nullptr when absent. Names compare exactly (use canonical_au_name first).
  const Descriptor* find_descriptor(std::string_view descriptor_name) const;
  int descriptor_index(std::string_view descriptor_name) const;  // -1 when absent
  // "model 'id' has no action unit NAME (it has AU1, AU2, ...)": the error for an absent one.
  std::string no_such_descriptor(std::string_view descriptor_name) const;
};

// Checks every invariant: sizes, caps, finite numbers, ascending rows, unique names,
// smoothing range, units. Returns the first violation, naming the field.
Status validate_model(const FaceModel& model);

// A request's weights, already resolved to descriptor indices of one model.
using DescriptorWeights = std::vector<std::pair<int, double>>;

// M = M_f + sum w_i D_i: a curve_count x 3K matrix.
Eigen::MatrixXd compose(const FaceModel& model, const DescriptorWeights& weights);

// Number of bytes of the model's numbers held in memory as doubles (neutral, uv, descriptors).
size_t in_memory_bytes(const FaceModel& model);

}  // namespace pdeface
