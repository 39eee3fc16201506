#include "fit/obj_reader.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <vector>

#include <zlib.h>

namespace pdeface::fit {
namespace {

std::string at_line(const std::string& name, size_t line) { return name + ":" + std::to_string(line); }

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }

// Splits a line into whitespace-separated tokens (at most max_tokens; returns false beyond).
bool tokenize(std::string_view line, std::vector<std::string_view>& out, size_t max_tokens) {
  out.clear();
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && is_space(line[i])) ++i;
    if (i >= line.size()) break;
    size_t j = i;
    while (j < line.size() && !is_space(line[j])) ++j;
    if (out.size() >= max_tokens) return false;
    out.push_back(line.substr(i, j - i));
    i = j;
  }
  return true;
}

bool parse_double(std::string_view s, double& out) {
  if (s.empty()) return false;
  if (s.front() == '+') s.remove_prefix(1);
  const char* end = s.data() + s.size();
  auto [ptr, ec] = std::from_chars(s.data(), end, out);
  return ec == std::errc() && ptr == end && std::isfinite(out);
}

bool parse_int(std::string_view s, long long& out) {
  if (s.empty()) return false;
  if (s.front() == '+') s.remove_prefix(1);
  const char* end = s.data() + s.size();
  auto [ptr, ec] = std::from_chars(s.data(), end, out);
  return ec == std::errc() && ptr == end;
}

// Resolves a 1-based or negative OBJ index against `count` elements; -1 when invalid.
int resolve_index(long long index, long long count) {
  if (index > 0 && index <= count) return int(index - 1);
  if (index < 0 && -index <= count) return int(count + index);
  return -1;
}

// Appends the numbers of a "v" line (3: x y z) or a "vt" line (2: u v) to `out`, which holds
// at most limits.max_vertices points; the errors name the line.
Status read_coordinates(const std::vector<std::string_view>& tokens, bool texcoord, const ObjLimits& limits,
                        const std::string& name, size_t line_number, std::vector<double>& out) {
  const size_t dims = texcoord ? 2 : 3;
  if (tokens.size() < dims + 1) {
    return invalid_argument(at_line(name, line_number) +
                                (texcoord ? ": texture coordinate needs 2 values" : ": vertex needs 3 coordinates"),
                            name);
  }
  if (out.size() / dims >= size_t(limits.max_vertices)) {
    return out_of_range(at_line(name, line_number) +
                            (texcoord ? std::string(": too many texture coordinates")
                                      : ": more than " + std::to_string(limits.max_vertices) + " vertices"),
                        name);
  }
  for (size_t d = 0; d < dims; ++d) {
    double x = 0;
    if (!parse_double(tokens[d + 1], x)) {
      return invalid_argument(at_line(name, line_number) + (texcoord ? ": texture coordinate '" : ": vertex coordinate '") +
                                  std::string(tokens[d + 1].substr(0, 32)) + "' is not a finite number",
                              name);
    }
    out.push_back(x);
  }
  return Status::ok();
}

// Calls `record(tokens, line_number)` for each line of `text` that holds tokens once its `#`
// comment is cut. A line longer than max_line_bytes is an error, and so is one of more than
// max_tokens tokens (`too_many` ends that message).
template <typename Record>
Status for_each_record(std::string_view text, const std::string& name, size_t max_line_bytes, size_t max_tokens,
                       const std::string& too_many, Record&& record) {
  std::vector<std::string_view> tokens;
  size_t line_number = 0, pos = 0;
  while (pos < text.size()) {
    size_t eol = text.find('\n', pos);
    if (eol == std::string_view::npos) eol = text.size();
    std::string_view line = text.substr(pos, eol - pos);
    pos = eol + 1;
    ++line_number;
    if (line.size() > max_line_bytes) {
      return invalid_argument(at_line(name, line_number) + ": line longer than " + std::to_string(max_line_bytes) +
                                  " bytes",
                              name);
    }
    const size_t hash = line.find('#');
    if (hash != std::string_view::npos) line = line.substr(0, hash);
    if (!tokenize(line, tokens, max_tokens)) return invalid_argument(at_line(name, line_number) + too_many, name);
    if (tokens.empty()) continue;
    PDEFACE_RETURN_IF_ERROR(record(tokens, line_number));
  }
  return Status::ok();
}

}  // namespace

Expected<TriangleMesh> parse_obj(std::string_view text, const std::string& name, const ObjLimits& limits) {
  if (text.size() > limits.max_bytes) {
    return out_of_range("file larger than " + std::to_string(limits.max_bytes) + " bytes", name);
  }
  std::vector<double> positions, texcoords;
  std::vector<int> tris, tex_tris;
  std::vector<int> corner_v, corner_t;
  bool any_texcoord_missing = false;
  std::vector<int> tri_group;
  std::vector<std::string> group_names;
  int group = -1;
  const std::string too_many = ": more than " + std::to_string(limits.max_polygon_corners) + " polygon corners";
  auto record = [&](const std::vector<std::string_view>& tokens, size_t line_number) -> Status {
    const std::string_view kind = tokens[0];
    if (kind == "v" || kind == "vt") {
      const bool texcoord = kind == "vt";
      PDEFACE_RETURN_IF_ERROR(read_coordinates(tokens, texcoord, limits, name, line_number,
                                               texcoord ? texcoords : positions));
    } else if (kind == "g") {
      // The first name is the group ("g" alone returns to no group).
      if (tokens.size() < 2) {
        group = -1;
      } else {
        const std::string gname(tokens[1].substr(0, 256));
        auto it = std::find(group_names.begin(), group_names.end(), gname);
        if (it == group_names.end()) {
          if (group_names.size() >= 100000) {
            return out_of_range(at_line(name, line_number) + ": more than 100000 groups", name);
          }
          group_names.push_back(gname);
          it = group_names.end() - 1;
        }
        group = int(it - group_names.begin());
      }
    } else if (kind == "f") {
      if (tokens.size() < 4) {
        return invalid_argument(at_line(name, line_number) + ": face needs at least 3 corners", name);
      }
      corner_v.clear();
      corner_t.clear();
      const long long v_count = (long long)(positions.size() / 3);
      const long long t_count = (long long)(texcoords.size() / 2);
      for (size_t c = 1; c < tokens.size(); ++c) {
        std::string_view tok = tokens[c];
        const size_t slash = tok.find('/');
        std::string_view vs = tok.substr(0, slash);
        std::string_view ts;
        if (slash != std::string_view::npos) {
          std::string_view rest = tok.substr(slash + 1);
          ts = rest.substr(0, rest.find('/'));
        }
        long long vi = 0;
        if (!parse_int(vs, vi)) {
          return invalid_argument(at_line(name, line_number) + ": bad face corner '" +
                                      std::string(tok.substr(0, 32)) + "'",
                                  name);
        }
        const int v = resolve_index(vi, v_count);
        if (v < 0) {
          return invalid_argument(at_line(name, line_number) + ": vertex index " + std::to_string(vi) +
                                      " out of range 1.." + std::to_string(v_count),
                                  name);
        }
        int t = -1;
        if (!ts.empty()) {
          long long ti = 0;
          if (!parse_int(ts, ti) || (t = resolve_index(ti, t_count)) < 0) {
            return invalid_argument(at_line(name, line_number) + ": texture index '" +
                                        std::string(ts.substr(0, 32)) + "' out of range 1.." +
                                        std::to_string(t_count),
                                    name);
          }
        } else {
          any_texcoord_missing = true;
        }
        corner_v.push_back(v);
        corner_t.push_back(t);
      }
      for (size_t c = 2; c < corner_v.size(); ++c) {
        if (tris.size() / 3 >= size_t(limits.max_triangles)) {
          return out_of_range(at_line(name, line_number) + ": more than " +
                                  std::to_string(limits.max_triangles) + " triangles",
                              name);
        }
        tris.insert(tris.end(), {corner_v[0], corner_v[c - 1], corner_v[c]});
        tex_tris.insert(tex_tris.end(), {corner_t[0], corner_t[c - 1], corner_t[c]});
        tri_group.push_back(group);
      }
    }
    return Status::ok();
  };
  PDEFACE_RETURN_IF_ERROR(for_each_record(text, name, limits.max_line_bytes, size_t(limits.max_polygon_corners) + 1,
                                          too_many, record));
  if (positions.empty()) return invalid_argument("mesh has no vertices", name);
  if (tris.empty()) return invalid_argument("mesh has no faces", name);

  TriangleMesh mesh;
  mesh.name = name;
  const Eigen::Index vn = Eigen::Index(positions.size() / 3), tn = Eigen::Index(tris.size() / 3);
  mesh.vertices = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>(positions.data(), vn, 3);
  mesh.triangles = Eigen::Map<const Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>>(tris.data(), tn, 3);
  if (!group_names.empty()) {
    mesh.triangle_group = std::move(tri_group);
    mesh.group_names = std::move(group_names);
  }
  if (!texcoords.empty() && !any_texcoord_missing) {
    mesh.texcoords = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>>(
        texcoords.data(), Eigen::Index(texcoords.size() / 2), 2);
    mesh.tex_triangles = Eigen::Map<const Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>>(tex_tris.data(), tn, 3);
  }
  return mesh;
}

Expected<std::string> read_maybe_gzip(const std::string& path, size_t max_bytes) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return not_found("cannot open file", path);
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size < 0) return io_error("cannot read file", path);
  if (size_t(size) > max_bytes) {
    return out_of_range("file larger than " + std::to_string(max_bytes) + " bytes", path);
  }
  in.seekg(0);
  std::string raw(size_t(size), '\0');
  if (size > 0 && !in.read(raw.data(), size)) return io_error("cannot read file", path);
  if (raw.size() < 2 || uint8_t(raw[0]) != 0x1f || uint8_t(raw[1]) != 0x8b) return raw;

  z_stream zs{};
  if (inflateInit2(&zs, 15 + 16) != Z_OK) return internal_error("zlib init failed", path);
  std::string out;
  out.resize(std::min(max_bytes, std::max<size_t>(raw.size() * 4, 1 << 16)));
  zs.next_in = reinterpret_cast<Bytef*>(raw.data());
  zs.avail_in = uInt(raw.size());
  size_t produced = 0;
  int rc = Z_OK;
  while (true) {
    if (produced == out.size()) {
      if (out.size() >= max_bytes) {
        inflateEnd(&zs);
        return out_of_range("inflated content larger than " + std::to_string(max_bytes) + " bytes", path);
      }
      out.resize(std::min(max_bytes, out.size() * 2));
    }
    zs.next_out = reinterpret_cast<Bytef*>(out.data() + produced);
    zs.avail_out = uInt(std::min<size_t>(out.size() - produced, 1u << 30));
    const uInt before = zs.avail_out;
    rc = inflate(&zs, Z_NO_FLUSH);
    produced += before - zs.avail_out;
    if (rc == Z_STREAM_END) {
      // Concatenated gzip members: continue with the next one.
      if (zs.avail_in > 0) {
        if (inflateReset(&zs) != Z_OK) break;
        continue;
      }
      break;
    }
    if (rc != Z_OK && rc != Z_BUF_ERROR) break;
    if (rc == Z_BUF_ERROR && zs.avail_in == 0) break;
  }
  inflateEnd(&zs);
  if (rc != Z_STREAM_END) return data_loss("gzip stream is truncated or corrupt", path);
  out.resize(produced);
  return out;
}

Expected<TriangleMesh> parse_target(std::string_view text, const std::string& name, const TriangleMesh& base,
                                    const ObjLimits& limits) {
  TriangleMesh mesh = base;
  mesh.name = name;
  auto record = [&](const std::vector<std::string_view>& tokens, size_t line_number) -> Status {
    if (tokens.size() != 4) {
      return invalid_argument(at_line(name, line_number) + ": expected 'vertex_index dx dy dz'", name);
    }
    long long index = 0;
    if (!parse_int(tokens[0], index) || index < 0 || index >= base.vertex_count()) {
      return invalid_argument(at_line(name, line_number) + ": vertex index '" + std::string(tokens[0].substr(0, 32)) +
                                  "' out of range 0.." + std::to_string(base.vertex_count() - 1),
                              name);
    }
    for (int d = 0; d < 3; ++d) {
      double x = 0;
      if (!parse_double(tokens[size_t(d) + 1], x)) {
        return invalid_argument(at_line(name, line_number) + ": delta '" +
                                    std::string(tokens[size_t(d) + 1].substr(0, 32)) + "' is not a finite number",
                                name);
      }
      mesh.vertices(Eigen::Index(index), d) += x;
    }
    return Status::ok();
  };
  PDEFACE_RETURN_IF_ERROR(for_each_record(text, name, limits.max_line_bytes, 8, ": too many values", record));
  return mesh;
}

Expected<TriangleMesh> read_target_file(const std::string& path, const TriangleMesh& base, const ObjLimits& limits) {
  Expected<std::string> text = read_maybe_gzip(path, limits.max_bytes);
  if (!text) return text.status();
  return parse_target(*text, path, base, limits);
}

Expected<TriangleMesh> read_obj_file(const std::string& path, const ObjLimits& limits) {
  Expected<std::string> text = read_maybe_gzip(path, limits.max_bytes);
  if (!text) return text.status();
  return parse_obj(*text, path, limits);
}

}  // namespace pdeface::fit
