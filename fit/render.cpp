#include "fit/render.h"

#include <algorithm>
#include <cmath>
#include <csetjmp>
#include <limits>

#include <Eigen/Geometry>
#include <png.h>

#include "fit/face_metrics.h"

namespace pdeface::fit {
namespace {

uint8_t to_byte(double c) { return uint8_t(std::clamp(c, 0.0, 1.0) * 255.0 + 0.5); }

void png_append(png_structp png, png_bytep data, png_size_t length) {
  auto* out = static_cast<std::string*>(png_get_io_ptr(png));
  out->append(reinterpret_cast<const char*>(data), length);
}

void png_error_jump(png_structp png, png_const_charp message) {
  auto* error = static_cast<std::string*>(png_get_error_ptr(png));
  *error = message ? message : "libpng error";
  png_longjmp(png, 1);
}

}  // namespace

RenderMesh render_mesh(const TriangleMesh& mesh, const std::vector<int>& triangle_ids) {
  RenderMesh r;
  r.positions = mesh.vertices;
  if (triangle_ids.empty()) {
    r.triangles = mesh.triangles;
  } else {
    r.triangles.resize(Eigen::Index(triangle_ids.size()), 3);
    for (size_t k = 0; k < triangle_ids.size(); ++k) r.triangles.row(Eigen::Index(k)) = mesh.triangles.row(triangle_ids[k]);
  }
  r.normals = area_weighted_normals(r.positions, r.triangles);
  return r;
}

RenderMesh render_mesh(const Mesh& mesh) {
  RenderMesh r;
  const Eigen::Index nv = Eigen::Index(mesh.vertex_count()), nt = Eigen::Index(mesh.triangle_count());
  r.positions.resize(nv, 3);
  r.normals.resize(nv, 3);
  r.triangles.resize(nt, 3);
  for (Eigen::Index i = 0; i < nv; ++i) {
    for (int d = 0; d < 3; ++d) {
      r.positions(i, d) = mesh.positions[size_t(3 * i + d)];
      r.normals(i, d) = mesh.normals[size_t(3 * i + d)];
    }
  }
  for (Eigen::Index t = 0; t < nt; ++t) {
    for (int d = 0; d < 3; ++d) r.triangles(t, d) = int(mesh.indices[size_t(3 * t + d)]);
  }
  return r;
}

Eigen::Vector3d heat_colour(double t) {
  t = std::isfinite(t) ? std::clamp(t, 0.0, 1.0) : 0.0;
  // Piecewise linear through blue, cyan, green, yellow, red.
  static const Eigen::Vector3d stops[5] = {{0.10, 0.25, 0.95}, {0.10, 0.80, 0.95}, {0.20, 0.85, 0.25},
                                           {0.98, 0.88, 0.15}, {0.92, 0.12, 0.10}};
  const double s = t * 4.0;
  const int i = std::min(3, int(s));
  return stops[i] + (s - i) * (stops[i + 1] - stops[i]);
}

Expected<Image> render(const RenderMesh& mesh, const View& view, const Light& light, double scalar_max) {
  if (view.width <= 0 || view.height <= 0 || view.width > 8192 || view.height > 8192) {
    return invalid_argument("image size must be 1..8192 pixels each way", "view");
  }
  if (view.supersample < 1 || view.supersample > 4) return invalid_argument("must be 1..4", "view.supersample");
  if (!(view.half_height_m > 0)) return invalid_argument("must be > 0", "view.half_height_m");
  if (!mesh.scalars.empty() && mesh.scalars.size() != size_t(mesh.positions.rows())) {
    return invalid_argument("need one scalar per vertex", "mesh.scalars");
  }
  if (mesh.normals.rows() != mesh.positions.rows()) return invalid_argument("need one normal per vertex", "mesh.normals");
  if (mesh.colours.rows() != 0 && mesh.colours.rows() != mesh.positions.rows()) {
    return invalid_argument("need one colour per vertex", "mesh.colours");
  }
  const int s = view.supersample;
  const int w = view.width * s, h = view.height * s;
  const double scale = 0.5 * h / view.half_height_m;  // pixels per metre
  const Eigen::Matrix3d rot = (Eigen::AngleAxisd(view.pitch_deg * M_PI / 180.0, Eigen::Vector3d::UnitX()) *
                               Eigen::AngleAxisd(-view.yaw_deg * M_PI / 180.0, Eigen::Vector3d::UnitY()))
                                  .toRotationMatrix();
  const Eigen::Vector3d to_light = light.direction.normalized();
  const Eigen::Vector3d halfway = (to_light + Eigen::Vector3d::UnitZ()).normalized();

  // Screen positions (x right, y down, z toward the viewer) and camera-frame normals.
  const Eigen::Index nv = mesh.positions.rows();
  Eigen::MatrixX3d screen(nv, 3), normal(nv, 3);
  for (Eigen::Index i = 0; i < nv; ++i) {
    const Eigen::Vector3d c = rot * (mesh.positions.row(i).transpose() - view.target);
    screen.row(i) << 0.5 * w + c.x() * scale, 0.5 * h - c.y() * scale, c.z();
    normal.row(i) = (rot * mesh.normals.row(i).transpose()).transpose();
  }

  std::vector<float> depth(size_t(w) * size_t(h), -std::numeric_limits<float>::infinity());
  std::vector<float> colour(size_t(w) * size_t(h) * 3);
  for (size_t p = 0; p < size_t(w) * size_t(h); ++p) {
    for (int k = 0; k < 3; ++k) colour[3 * p + k] = float(light.background[k]);
  }
  const bool heat = !mesh.scalars.empty(), tinted = mesh.colours.rows() != 0;
  for (Eigen::Index t = 0; t < mesh.triangles.rows(); ++t) {
    const int i0 = mesh.triangles(t, 0), i1 = mesh.triangles(t, 1), i2 = mesh.triangles(t, 2);
    const Eigen::Vector3d a = screen.row(i0).transpose(), b = screen.row(i1).transpose(), c = screen.row(i2).transpose();
    const double area = (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
    if (area == 0 || !std::isfinite(area)) continue;
    const int x0 = std::max(0, int(std::floor(std::min({a.x(), b.x(), c.x()}))));
    const int x1 = std::min(w - 1, int(std::ceil(std::max({a.x(), b.x(), c.x()}))));
    const int y0 = std::max(0, int(std::floor(std::min({a.y(), b.y(), c.y()}))));
    const int y1 = std::min(h - 1, int(std::ceil(std::max({a.y(), b.y(), c.y()}))));
    const bool scalar_ok = heat && std::isfinite(mesh.scalars[size_t(i0)]) && std::isfinite(mesh.scalars[size_t(i1)]) &&
                           std::isfinite(mesh.scalars[size_t(i2)]);
    const double s0 = scalar_ok ? mesh.scalars[size_t(i0)] : 0, s1 = scalar_ok ? mesh.scalars[size_t(i1)] : 0,
                 s2 = scalar_ok ? mesh.scalars[size_t(i2)] : 0;
    const Eigen::Vector3d n0 = normal.row(i0).transpose(), n1 = normal.row(i1).transpose(), n2 = normal.row(i2).transpose();
    const double inv_area = 1.0 / area;
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        const double px = x + 0.5, py = y + 0.5;
        // Barycentric weights from the edge functions; either winding is drawn (two-sided).
        const double w0 = ((b.x() - px) * (c.y() - py) - (b.y() - py) * (c.x() - px)) * inv_area;
        const double w1 = ((c.x() - px) * (a.y() - py) - (c.y() - py) * (a.x() - px)) * inv_area;
        const double w2 = 1.0 - w0 - w1;
        if (w0 < 0 || w1 < 0 || w2 < 0) continue;
        const double z = w0 * a.z() + w1 * b.z() + w2 * c.z();
        const size_t p = size_t(y) * size_t(w) + size_t(x);
        if (z <= depth[p]) continue;
        depth[p] = float(z);
        Eigen::Vector3d n = w0 * n0 + w1 * n1 + w2 * n2;
        const double len = n.norm();
        n = len > 0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::UnitZ();
        if (n.z() < 0) n = -n;  // two-sided: a surface seen from behind is lit as its front
        const double shade = light.ambient + light.diffuse * std::max(0.0, n.dot(to_light));
        Eigen::Vector3d base = light.base;
        if (scalar_ok) {
          base = heat_colour((w0 * s0 + w1 * s1 + w2 * s2) / scalar_max);
        } else if (tinted) {
          base = (w0 * mesh.colours.row(i0) + w1 * mesh.colours.row(i1) + w2 * mesh.colours.row(i2)).transpose();
        }
        const double highlight =
            light.specular > 0 ? light.specular * std::pow(std::max(0.0, n.dot(halfway)), light.shininess) : 0.0;
        for (int k = 0; k < 3; ++k) colour[3 * p + k] = float(base[k] * shade + highlight);
      }
    }
  }

  Image img;
  img.width = view.width;
  img.height = view.height;
  img.rgb.resize(size_t(img.width) * size_t(img.height) * 3);
  const double inv = 1.0 / double(s * s);
  for (int y = 0; y < img.height; ++y) {
    for (int x = 0; x < img.width; ++x) {
      for (int k = 0; k < 3; ++k) {
        double sum = 0;
        for (int dy = 0; dy < s; ++dy) {
          for (int dx = 0; dx < s; ++dx) sum += colour[3 * (size_t(y * s + dy) * size_t(w) + size_t(x * s + dx)) + k];
        }
        img.rgb[3 * (size_t(y) * size_t(img.width) + size_t(x)) + k] = to_byte(sum * inv);
      }
    }
  }
  return img;
}

namespace {

// `first` and `second` joined side by side (`across`) or one above the other, `gap` pixels of
// `background` between them; their heights (widths) are checked equal by the callers.
Image join(const Image& first, const Image& second, bool across, int gap, const Eigen::Vector3d& background) {
  gap = std::max(0, gap);
  Image out;
  out.width = across ? first.width + gap + second.width : first.width;
  out.height = across ? first.height : first.height + gap + second.height;
  out.rgb.resize(size_t(out.width) * size_t(out.height) * 3);
  uint8_t fill[3];
  for (int k = 0; k < 3; ++k) fill[k] = to_byte(background[k]);
  for (size_t i = 0; i < size_t(out.width) * size_t(out.height); ++i) std::copy_n(fill, 3, &out.rgb[3 * i]);
  auto place = [&](const Image& im, int x0, int y0) {
    for (int y = 0; y < im.height; ++y) {
      std::copy_n(&im.rgb[size_t(y) * size_t(im.width) * 3], size_t(im.width) * 3,
                  &out.rgb[3 * ((size_t(y0 + y)) * size_t(out.width) + size_t(x0))]);
    }
  };
  place(first, 0, 0);
  place(second, across ? first.width + gap : 0, across ? 0 : first.height + gap);
  return out;
}

}  // namespace

Expected<Image> side_by_side(const Image& left, const Image& right, int gap, const Eigen::Vector3d& background) {
  if (left.height != right.height) {
    return invalid_argument("heights differ: " + std::to_string(left.height) + " and " + std::to_string(right.height),
                            "right");
  }
  return join(left, right, true, gap, background);
}

Expected<Image> above_below(const Image& top, const Image& bottom, int gap, const Eigen::Vector3d& background) {
  if (top.width != bottom.width) {
    return invalid_argument("widths differ: " + std::to_string(top.width) + " and " + std::to_string(bottom.width),
                            "bottom");
  }
  return join(top, bottom, false, gap, background);
}

Image with_colour_bar(const Image& image, int bar_height) {
  Image out = image;
  const int margin = std::max(2, image.width / 16);
  const int rows = std::max(1, bar_height) + 6;
  out.height = image.height + rows;
  out.rgb.resize(size_t(out.width) * size_t(out.height) * 3);
  // The new rows take the colour of the image's top-left pixel (the background).
  const uint8_t bg[3] = {image.rgb.empty() ? uint8_t(0) : image.rgb[0], image.rgb.empty() ? uint8_t(0) : image.rgb[1],
                         image.rgb.empty() ? uint8_t(0) : image.rgb[2]};
  for (int y = image.height; y < out.height; ++y) {
    for (int x = 0; x < out.width; ++x) {
      uint8_t* p = &out.rgb[3 * (size_t(y) * size_t(out.width) + size_t(x))];
      const bool in_bar = y >= image.height + 3 && y < out.height - 3 && x >= margin && x < out.width - margin;
      if (in_bar) {
        const Eigen::Vector3d c = heat_colour(double(x - margin) / std::max(1, out.width - 2 * margin - 1));
        for (int k = 0; k < 3; ++k) p[k] = to_byte(c[k]);
      } else {
        for (int k = 0; k < 3; ++k) p[k] = bg[k];
      }
    }
  }
  return out;
}

Expected<std::string> encode_png(const Image& image) {
  if (image.width <= 0 || image.height <= 0 || image.rgb.size() != size_t(image.width) * size_t(image.height) * 3) {
    return invalid_argument("image must hold width * height * 3 bytes", "image");
  }
  // Everything with a destructor lives outside the setjmp scope: libpng reports errors by
  // longjmp, which must not skip destructors.
  std::string out, error;
  // A picture with no colour (r = g = b everywhere) is written as 8-bit grey: a third of the
  // pixel data, the same pixels.
  bool grey = true;
  for (size_t i = 0; grey && i < image.rgb.size(); i += 3) grey = image.rgb[i] == image.rgb[i + 1] && image.rgb[i] == image.rgb[i + 2];
  std::vector<uint8_t> grey_pixels;
  if (grey) {
    grey_pixels.resize(image.rgb.size() / 3);
    for (size_t i = 0; i < grey_pixels.size(); ++i) grey_pixels[i] = image.rgb[3 * i];
  }
  const size_t stride = size_t(image.width) * (grey ? 1 : 3);
  std::vector<png_bytep> rows(size_t(image.height));
  for (int y = 0; y < image.height; ++y) {
    rows[size_t(y)] = grey ? &grey_pixels[size_t(y) * stride] : const_cast<png_bytep>(&image.rgb[size_t(y) * stride]);
  }
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &error, png_error_jump, nullptr);
  if (!png) return internal_error("cannot create a libpng writer", "png");
  png_infop info = png_create_info_struct(png);
  if (!info) {
    png_destroy_write_struct(&png, nullptr);
    return internal_error("cannot create libpng info", "png");
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return internal_error("libpng: " + error, "png");
  }
  png_set_write_fn(png, &out, png_append, nullptr);
  png_set_IHDR(png, info, png_uint_32(image.width), png_uint_32(image.height), 8, grey ? PNG_COLOR_TYPE_GRAY : PNG_COLOR_TYPE_RGB,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_set_compression_level(png, 6);
  png_write_info(png, info);
  png_write_image(png, rows.data());
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return out;
}

View framing_view(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, double yaw_deg, double margin, int width,
                  int height) {
  View v;
  v.target = 0.5 * (lo + hi);
  v.width = width;
  v.height = height;
  v.yaw_deg = yaw_deg;
  const Eigen::Vector3d size = hi - lo;
  const double aspect = double(width) / double(height);
  const double half = 0.5 * std::max(size.y(), size.x() / aspect);
  v.half_height_m = half + margin * std::max(size.x(), size.y());
  return v;
}

}  // namespace pdeface::fit
