// resolve_layout (fit/fit_config.h): the config's lengths on one neutral mesh.
#include <cmath>
#include <cstdio>
#include <string>

#include "fit/fit_config.h"
#include "fit/obj_reader.h"
#include "fit/preprocess.h"

namespace pdeface::fit {
namespace {

constexpr const char* kAxis = "xyz";

std::string mm(double metres) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f", metres * 1000);
  return b;
}

// "1.8 mm below vertex 5296 (face scale 1.021)" for a landmark length.
std::string describe(const LandmarkLength& l, const Layout& layout) {
  const char* dir[3][2] = {{"left of", "right of"}, {"below", "above"}, {"behind", "in front of"}};
  const double d = l.offset * layout.scale[size_t(l.axis)];
  char b[64];
  std::snprintf(b, sizeof b, "%.3f", layout.scale[size_t(l.axis)]);
  return l.field + ": " + mm(std::abs(d)) + " mm " + dir[l.axis][d >= 0 ? 1 : 0] + " vertex " + std::to_string(l.vertex) +
         " (face scale " + b + " on " + kAxis[l.axis] + ")";
}

Status check_vertex(int v, int count, const std::string& field) {
  if (v < count) return Status::ok();
  return out_of_range("vertex " + std::to_string(v) + " is beyond the neutral's " + std::to_string(count) + " vertices",
                      field);
}

// The face's scale on x and y from the layout's landmark pairs (z: their mean).
Status layout_scales(const Eigen::MatrixX3d& V, Layout& layout) {
  if (!layout.scaled) return Status::ok();
  const int count = int(V.rows());
  for (int k = 0; k < 2; ++k) {
    PDEFACE_RETURN_IF_ERROR(check_vertex(layout.width[size_t(k)], count, "layout.width"));
    PDEFACE_RETURN_IF_ERROR(check_vertex(layout.height[size_t(k)], count, "layout.height"));
  }
  const double w = std::abs(V(layout.width[1], 0) - V(layout.width[0], 0));
  const double h = std::abs(V(layout.height[0], 1) - V(layout.height[1], 1));
  if (!(w > 1e-4)) {
    return invalid_argument("vertices " + std::to_string(layout.width[0]) + " and " + std::to_string(layout.width[1]) +
                                " are " + mm(w) + " mm apart across the face: the width needs two vertices left and right",
                            "layout.width");
  }
  if (!(h > 1e-4)) {
    return invalid_argument("vertices " + std::to_string(layout.height[0]) + " and " + std::to_string(layout.height[1]) +
                                " are " + mm(h) + " mm apart vertically: the height needs a vertex above and one below",
                            "layout.height");
  }
  layout.scale[0] = w / layout.reference_width;
  layout.scale[1] = h / layout.reference_height;
  layout.scale[2] = 0.5 * (layout.scale[0] + layout.scale[1]);
  return Status::ok();
}

// Scales every length given in metres from the nose tip (landmark lengths are set afterwards).
void scale_metres(FitConfig& c) {
  const std::array<double, 3>& s = c.layout.scale;
  const bool planar = c.projection == Projection::kPlanar;
  c.top *= s[1];
  c.bottom *= s[1];
  for (int k = 0; k < 3; ++k) {
    c.surface.box_min[size_t(k)] *= s[size_t(k)];
    c.surface.box_max[size_t(k)] *= s[size_t(k)];
  }
  c.axis_depth *= s[2];
  if (planar) {
    if (c.half_width_max < 1e8) c.half_width_max *= s[0];
    c.width_margin *= s[0];
  }
  for (CutPlane& p : c.cut_planes) {
    p.x0 *= s[0];
    p.x1 *= s[0];
    p.y0 *= s[1];
    p.y1 *= s[1];
  }
}

double* length_target(FitConfig& c, const std::string& field) {
  if (field == "curves.top") return &c.top;
  if (field == "curves.bottom") return &c.bottom;
  for (int k = 0; k < 3; ++k) {
    const std::string suffix = "[" + std::to_string(k) + "]";
    if (field == "surface_box.min" + suffix) return &c.surface.box_min[size_t(k)];
    if (field == "surface_box.max" + suffix) return &c.surface.box_max[size_t(k)];
  }
  return nullptr;
}

}  // namespace

Status resolve_layout(FitConfig& c) {
  Layout& layout = c.layout;
  if (layout.resolved || (!layout.scaled && layout.lengths.empty())) return Status::ok();
  Expected<TriangleMesh> neutral = read_obj_file(c.neutral);
  if (!neutral) return neutral.status();
  PDEFACE_RETURN_IF_ERROR(validate_mesh(*neutral));
  Expected<ModelFrame> frame = neutral_frame(*neutral, c);
  if (!frame) return frame.status();
  const Eigen::MatrixX3d V = frame->apply(neutral->vertices);
  PDEFACE_RETURN_IF_ERROR(layout_scales(V, layout));
  if (layout.scaled) scale_metres(c);
  for (const LandmarkLength& l : layout.lengths) {
    PDEFACE_RETURN_IF_ERROR(check_vertex(l.vertex, int(V.rows()), l.field + ".vertex"));
    double* out = length_target(c, l.field);
    if (!out) return internal_error("no such length", l.field);
    *out = V(l.vertex, l.axis) + l.offset * layout.scale[size_t(l.axis)];
    if (l.field == "curves.top") c.top_origin = describe(l, layout);
    if (l.field == "curves.bottom") c.bottom_origin = describe(l, layout);
  }
  if (!(c.top > c.bottom)) {
    return invalid_argument("on this mesh the top curve (" + c.top_origin + ", y " + mm(c.top) +
                                " mm) is not above the bottom curve (" + c.bottom_origin + ", y " + mm(c.bottom) + " mm)",
                            "curves.top");
  }
  if (c.surface.has_box) {
    for (int k = 0; k < 3; ++k) {
      if (!(c.surface.box_min[size_t(k)] < c.surface.box_max[size_t(k)])) {
        return invalid_argument(std::string("on this mesh min is not below max on ") + kAxis[k] + " (" +
                                    mm(c.surface.box_min[size_t(k)]) + " and " + mm(c.surface.box_max[size_t(k)]) + " mm)",
                                "surface_box");
      }
    }
  }
  layout.resolved = true;
  return Status::ok();
}

}  // namespace pdeface::fit
