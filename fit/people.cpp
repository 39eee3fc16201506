#include "fit/people.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <random>
#include <set>

#include "fit/obj_reader.h"
#include "fit/triangle_mesh.h"

namespace pdeface::fit {

std::string modifier_group(const std::string& name) {
  const size_t dash = name.rfind('-');
  return dash == std::string::npos ? name : name.substr(0, dash);
}

PersonRecipe random_person(std::vector<std::string> names, std::uint64_t seed, int count, double lo, double hi) {
  std::sort(names.begin(), names.end());
  std::mt19937_64 rng(seed);
  const auto unit = [&rng] { return double(rng() >> 11) * 0x1.0p-53; };  // [0, 1)
  for (size_t i = names.size(); i > 1; --i) std::swap(names[i - 1], names[size_t(rng() % i)]);
  PersonRecipe r;
  r.seed = seed;
  std::set<std::string> groups;
  for (const std::string& n : names) {
    if (int(r.modifiers.size()) >= count) break;
    if (!groups.insert(modifier_group(n)).second) continue;
    r.modifiers.emplace_back(n, lo + (hi - lo) * unit());
  }
  std::sort(r.modifiers.begin(), r.modifiers.end());
  return r;
}

Expected<std::vector<std::string>> modifier_names(const std::string& modifier_dir) {
  std::error_code ec;
  std::vector<std::string> out;
  for (const auto& e : std::filesystem::directory_iterator(modifier_dir, ec)) {
    if (e.path().extension() == ".target") out.push_back(e.path().stem().string());
  }
  if (ec) return not_found("cannot list the folder: " + ec.message(), modifier_dir);
  if (out.empty()) return not_found("no .target files", modifier_dir);
  std::sort(out.begin(), out.end());
  return out;
}

Expected<std::string> make_person(std::string_view base_text, const std::string& base_name,
                                  const std::string& modifier_dir, const PersonRecipe& recipe) {
  PDEFACE_ASSIGN_OR_RETURN(const TriangleMesh base, parse_obj(base_text, base_name));
  Eigen::MatrixX3d v = base.vertices;
  for (const auto& [name, weight] : recipe.modifiers) {
    const std::string path = modifier_dir + "/" + name + ".target";
    PDEFACE_ASSIGN_OR_RETURN(const TriangleMesh m, read_target_file(path, base));
    v += weight * (m.vertices - base.vertices);
  }
  std::string out;
  out.reserve(base_text.size() + base_text.size() / 8);
  Eigen::Index next = 0;
  size_t pos = 0;
  while (pos < base_text.size()) {
    size_t end = base_text.find('\n', pos);
    if (end == std::string_view::npos) end = base_text.size();
    const std::string_view line = base_text.substr(pos, end - pos);
    if (line.size() > 2 && line[0] == 'v' && (line[1] == ' ' || line[1] == '\t') && next < v.rows()) {
      char b[96];
      std::snprintf(b, sizeof b, "v %.5f %.5f %.5f", v(next, 0), v(next, 1), v(next, 2));
      out += b;
      ++next;
    } else {
      out += line;
    }
    out += '\n';
    pos = end + 1;
  }
  if (next != v.rows()) return data_loss("the vertex lines do not match the parsed mesh", base_name);
  return out;
}

}  // namespace pdeface::fit
