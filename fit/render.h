// A small software renderer for the report's pictures: z-buffered triangles, per-vertex
// normals interpolated across each triangle (Gouraud normals, per-pixel Lambert shading), one
// directional light plus ambient and an optional specular highlight, an orthographic camera, optional per-vertex scalar colours
// (heat map), PNG out (libpng). The same View and Light draw the scan and the PDE face, so
// the two pictures of a pair have one scale, one place and one light.
//
// Frames and units: meshes in the model frame, metres (face toward +z, y up). The camera
// looks at `target` from the +z side, turned by `yaw_deg` about the vertical axis through the
// target; the light is fixed to the camera, so every view is lit alike.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/base/status.h"
#include "core/surface/tessellate.h"
#include "fit/triangle_mesh.h"

namespace pdeface::fit {

// An RGB image, 8 bits per channel, row 0 at the top: rgb holds width * height * 3 bytes.
struct Image {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;
  Eigen::Vector3i pixel(int x, int y) const {
    const size_t i = (size_t(y) * size_t(width) + size_t(x)) * 3;
    return {rgb[i], rgb[i + 1], rgb[i + 2]};
  }
};

// What the renderer draws: positions and unit normals (V x 3, m), triangles (T x 3 indices,
// counter-clockwise seen from outside), and optionally one scalar per vertex (V values,
// NaN = no value: drawn in the base colour) mapped through heat_colour.
struct RenderMesh {
  Eigen::MatrixX3d positions;
  Eigen::MatrixX3d normals;
  Eigen::MatrixX3i triangles;
  std::vector<double> scalars;  // empty, or one per vertex
  // Empty, or one RGB base colour per vertex (0..1, as written to the image), drawn in place
  // of Light::base where the vertex has no scalar.
  Eigen::MatrixX3d colours;
};

// A scan: the triangles listed in `triangle_ids` (all when empty) of `mesh`, with
// area-weighted vertex normals computed from those triangles.
RenderMesh render_mesh(const TriangleMesh& mesh, const std::vector<int>& triangle_ids = {});
// A PDE face mesh as built by build_mesh: its positions, normals and indices.
RenderMesh render_mesh(const Mesh& mesh);

struct View {
  Eigen::Vector3d target = Eigen::Vector3d::Zero();  // model point at the image centre (m)
  double half_height_m = 0.12;                       // half the visible height (m); width from the aspect
  double yaw_deg = 0;                                // 0 = front; > 0 turns the camera toward +x (the face's left)
  double pitch_deg = 0;                              // > 0 looks from above
  int width = 512, height = 512;                     // output pixels
  int supersample = 2;                               // s x s samples per pixel (anti-aliasing), 1..4
};

struct Light {
  Eigen::Vector3d direction = Eigen::Vector3d(-0.35, 0.45, 1.0);  // toward the light, camera frame (x right, y up, z to the viewer)
  double ambient = 0.22, diffuse = 0.78;
  // Blinn-Phong highlight (white, added to the shaded colour): specular * max(0, n.h)^shininess,
  // h halfway between the light and the viewer (+z). 0: none (matte).
  double specular = 0, shininess = 32;
  // Surface and background colours, 0..1; neutral greys, so a picture without a heat map is
  // grey and encode_png writes it at a third of the size.
  Eigen::Vector3d base = Eigen::Vector3d::Constant(0.84);
  Eigen::Vector3d background = Eigen::Vector3d::Constant(0.12);
};

// Heat-map colour of t in [0, 1] (clamped): blue (0) -> cyan -> green -> yellow -> red (1).
Eigen::Vector3d heat_colour(double t);

// Draws `mesh` (scalars, when given, are divided by `scalar_max` and drawn through
// heat_colour, shaded by the same light). Faces turned away from the camera are lit as if
// facing it (two-sided), so the inside of a lip is not black. Invalid argument for an empty
// image size, a supersample outside 1..4 or scalars or colours of the wrong count.
Expected<Image> render(const RenderMesh& mesh, const View& view, const Light& light = {}, double scalar_max = 30.0);

// Left and right images of one height, joined with a `gap` pixel column of the background
// colour between them.
Expected<Image> side_by_side(const Image& left, const Image& right, int gap = 4,
                             const Eigen::Vector3d& background = Light{}.background);

// Top and bottom images of one width, stacked with a `gap` pixel row of the background colour.
Expected<Image> above_below(const Image& top, const Image& bottom, int gap = 4,
                            const Eigen::Vector3d& background = Light{}.background);

// Appends a horizontal colour bar (heat_colour from 0 at the left to 1 at the right) of
// `bar_height` pixels under the image, inset by a margin.
Image with_colour_bar(const Image& image, int bar_height = 14);

// PNG bytes of an image: 8-bit RGB, or 8-bit grey when every pixel has r = g = b; no
// interlace. Errors from libpng come back as Status.
Expected<std::string> encode_png(const Image& image);

// A view that frames the axis-aligned box [lo, hi] (m) with `margin` (fraction of the box's
// larger side) around it, its centre at the image centre.
View framing_view(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, double yaw_deg = 0, double margin = 0.06,
                  int width = 512, int height = 512);

}  // namespace pdeface::fit
