// The engine in the browser: a C ABI over core's own loader, request resolution, fast-path
// solver and build_mesh, compiled to WebAssembly by Debian's emscripten (clients/web/engine/CMakeLists.txt)
// and driven by clients/web/js/local_engine.js. Nothing of the method is re-implemented here:
// a solve is exactly the server's (FaceBasis::evaluate then build_mesh), so the page's
// positions equal the server's mesh for the same weights and resolution.
//
// A handle owns one model, the basis of one resolution and the last mesh; with the model's
// avatar companion file opened (pdeface_open_avatar), the last solve's avatar too: the face
// joined to the head, eyes, teeth and mouth interior by core's assemble_avatar, exactly as the
// server's part=avatar reply holds them (one part per glTF node there). Errors are values:
// a call that fails returns nonzero and leaves its Status on the handle (code, message, field),
// and the handle keeps its last good mesh.
#include <emscripten/emscripten.h>

#include <cstdint>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "core/model/action_units.h"
#include "core/avatar/avatar.h"
#include "core/formats/avatar_io.h"
#include "core/model/face_model.h"
#include "core/request/face_request.h"
#include "core/formats/model_io.h"
#include "core/base/status.h"
#include "core/surface/tessellate.h"

namespace {

using namespace pdeface;

struct Handle {
  FaceModel model;
  bool loaded = false;
  std::optional<FaceBasis> basis;
  Mesh mesh;
  bool indices_changed = false;  // the last solve's triangles differ from the one before
  std::string skipped;           // '\n'-separated names the last solve skipped
  std::string openings;          // JSON array, the server's mesh.extras.pdeface.openings
  std::string info;              // JSON object describing the model
  Status error;
  // The avatar (pdeface_open_avatar) and the last pdeface_assemble_avatar's parts.
  std::optional<AvatarModel> avatar;
  DescriptorWeights weights;         // the last solve's
  std::vector<AvatarMeshPart> parts; // parts[0] is the face
  bool parts_indices_changed = false;
  std::string parts_info;            // JSON array: [{"name", "material"}] per part
};

// Minimal JSON string escaping for the names a model may hold ([A-Za-z0-9._-] ids and
// descriptor names, free text elsewhere).
std::string json_string(std::string_view s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned char>(c));
      out += buf;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

std::string model_info(const FaceModel& m) {
  std::string s = "{\"id\":" + json_string(m.id) + ",\"name\":" + json_string(m.name) +
                  ",\"units\":" + json_string(m.units) + ",\"patches\":" + std::to_string(m.patch_count()) +
                  ",\"curves\":" + std::to_string(m.curve_count()) + ",\"splits\":" + std::to_string(m.splits.size()) +
                  ",\"descriptors\":[";
  for (size_t i = 0; i < m.descriptors.size(); ++i) s += (i ? "," : "") + json_string(m.descriptors[i].name);
  return s + "]}";
}

std::string openings_json(const std::vector<MeshOpening>& openings) {
  std::string s = "[";
  for (size_t i = 0; i < openings.size(); ++i) {
    const MeshOpening& o = openings[i];
    s += std::string(i ? "," : "") + "{\"name\":" + json_string(o.name) + ",\"curve\":" + std::to_string(o.curve) +
         ",\"upper_row\":" + std::to_string(o.upper_row) + ",\"columns\":[" + std::to_string(o.first_column) + "," +
         std::to_string(o.last_column) + "]}";
  }
  return s + "]";
}

int fail(Handle* h, Status status) {
  h->error = std::move(status);
  return 1;
}

}  // namespace

extern "C" {

// Loads a model from the bytes of a .pdef file (`size` bytes at `bytes`, copied; the caller
// keeps ownership). Returns a handle whether or not the bytes load: check pdeface_error_code.
EMSCRIPTEN_KEEPALIVE Handle* pdeface_open(const uint8_t* bytes, uint32_t size) {
  auto* h = new Handle;
  const std::string_view data(reinterpret_cast<const char*>(bytes), size);
  // The page loads .pdef files only; load_pdef checks the magic and validates.
  auto model = load_pdef(data);
  if (!model) {
    fail(h, model.status());
    return h;
  }
  h->model = std::move(model).value();
  h->loaded = true;
  h->info = model_info(h->model);
  return h;
}

EMSCRIPTEN_KEEPALIVE void pdeface_close(Handle* h) { delete h; }

// The last error: its code name ("ok", "invalid_argument", "not_found", ...), message and
// field (NUL-terminated UTF-8, valid until the next call on the handle).
EMSCRIPTEN_KEEPALIVE const char* pdeface_error_code(Handle* h) { return status_code_name(h->error.code()); }
EMSCRIPTEN_KEEPALIVE const char* pdeface_error_message(Handle* h) { return h->error.message().c_str(); }
EMSCRIPTEN_KEEPALIVE const char* pdeface_error_field(Handle* h) { return h->error.field().c_str(); }

// {"id", "name", "units", "patches", "curves", "splits", "descriptors": [names]}.
EMSCRIPTEN_KEEPALIVE const char* pdeface_model_info(Handle* h) { return h->info.c_str(); }

// Builds the solver tables for a grid (the server's resolution caps apply). 0 on success.
EMSCRIPTEN_KEEPALIVE int pdeface_set_resolution(Handle* h, int u_per_patch, int v_samples) {
  if (!h->loaded) return fail(h, invalid_argument("no model is loaded", "model"));
  const Resolution r{u_per_patch, v_samples};
  if (Status s = validate_resolution(r, h->model); !s.is_ok()) return fail(h, s);
  auto basis = FaceBasis::create(h->model, r);
  if (!basis) return fail(h, basis.status());
  h->basis.emplace(std::move(basis).value());
  h->mesh = Mesh{};
  h->error = Status::ok();
  return 0;
}

// Solves a face: `count` AU names (FACS "AU12", "12", one-sided "L12"/"AU12L", ARKit or ICT
// shape names; `names` holds them '\n'-separated) with weights in [0, 1] (`weights`, count
// doubles), plus an optional expression (NUL-terminated, "" for none) at `expression_weight`.
// Resolved exactly as the service resolves a request, then FaceBasis::evaluate and
// build_mesh. 0 on success; the mesh is then read with the accessors below.
EMSCRIPTEN_KEEPALIVE int pdeface_solve(Handle* h, const char* names, const double* weights, int count,
                                       const char* expression, double expression_weight) {
  if (!h->basis) return fail(h, invalid_argument("no resolution is set", "resolution"));
  if (count < 0 || count > 128) return fail(h, out_of_range("at most 128 action units per request", "aus"));
  FaceRequest request;
  std::string_view rest(names ? names : "");
  for (int i = 0; i < count; ++i) {
    const size_t end = rest.find('\n');
    request.aus.emplace_back(std::string(rest.substr(0, end)), weights[i]);
    rest = end == std::string_view::npos ? std::string_view() : rest.substr(end + 1);
  }
  request.expression = expression ? expression : "";
  request.expression_weight = expression_weight;
  // The service's rule, in the one place it is written (explicit AUs on one descriptor add up).
  auto resolved = resolve_face(h->model, request);
  if (!resolved) return fail(h, resolved.status());
  const SurfaceSamples samples = h->basis->evaluate(resolved->weights);
  Mesh mesh = build_mesh(samples, h->model.metres_per_unit(), h->basis->resolution().u_per_patch);
  h->indices_changed = mesh.indices != h->mesh.indices;
  if (h->indices_changed || h->openings.empty()) {
    h->openings = h->model.splits.empty() ? "[]" : openings_json(mesh.openings);
  }
  h->mesh = std::move(mesh);
  h->weights = resolved->weights;
  h->skipped.clear();
  for (const std::string& s : resolved->skipped) h->skipped += (h->skipped.empty() ? "" : "\n") + s;
  h->error = Status::ok();
  return 0;
}

// The last mesh: vertex_count vertices of 3 floats (positions in metres, unit normals),
// index_count uint32 indices (3 per triangle, counter-clockwise). The pointers are into the
// module's memory and valid until the next pdeface_solve or pdeface_set_resolution.
EMSCRIPTEN_KEEPALIVE uint32_t pdeface_vertex_count(Handle* h) { return uint32_t(h->mesh.vertex_count()); }
EMSCRIPTEN_KEEPALIVE const float* pdeface_positions(Handle* h) { return h->mesh.positions.data(); }
EMSCRIPTEN_KEEPALIVE const float* pdeface_normals(Handle* h) { return h->mesh.normals.data(); }
EMSCRIPTEN_KEEPALIVE uint32_t pdeface_index_count(Handle* h) { return uint32_t(h->mesh.indices.size()); }
EMSCRIPTEN_KEEPALIVE const uint32_t* pdeface_indices(Handle* h) { return h->mesh.indices.data(); }
EMSCRIPTEN_KEEPALIVE int pdeface_indices_changed(Handle* h) { return h->indices_changed ? 1 : 0; }
// Rows and columns of the grid, rows per patch.
EMSCRIPTEN_KEEPALIVE int pdeface_grid_rows(Handle* h) { return h->mesh.rows; }
EMSCRIPTEN_KEEPALIVE int pdeface_grid_cols(Handle* h) { return h->mesh.cols; }
// '\n'-separated names the last solve skipped (expression AUs or ARKit shapes the model lacks).
EMSCRIPTEN_KEEPALIVE const char* pdeface_skipped(Handle* h) { return h->skipped.c_str(); }
// JSON array of the mesh's openings, as the service writes them in mesh.extras.pdeface.openings.
EMSCRIPTEN_KEEPALIVE const char* pdeface_openings(Handle* h) { return h->openings.c_str(); }

// Opens the model's avatar companion file (GET /v1/models/{id}/avatar; `size` bytes at
// `bytes`, copied): loaded whole and checked against the model, or refused with the handle's
// error (data_loss for damaged bytes, field "avatar"). 0 on success.
EMSCRIPTEN_KEEPALIVE int pdeface_open_avatar(Handle* h, const uint8_t* bytes, uint32_t size) {
  if (!h->loaded) return fail(h, invalid_argument("no model is loaded", "model"));
  auto avatar = load_avatar(std::string_view(reinterpret_cast<const char*>(bytes), size));
  if (!avatar) return fail(h, Status(avatar.status().code(), "avatar file: " + avatar.status().message(), "avatar"));
  if (Status s = check_avatar_matches(*avatar, h->model); !s.is_ok()) {
    return fail(h, Status(s.code(), "avatar file: " + s.message(), "avatar"));
  }
  h->avatar.emplace(std::move(avatar).value());
  h->parts.clear();
  h->parts_info.clear();
  h->error = Status::ok();
  return 0;
}

EMSCRIPTEN_KEEPALIVE int pdeface_has_avatar(Handle* h) { return h->avatar ? 1 : 0; }

// Assembles the avatar of the last solve (its face and weights): core's assemble_avatar, the
// server's part=avatar. 0 on success; the parts are then read with the accessors below.
EMSCRIPTEN_KEEPALIVE int pdeface_assemble_avatar(Handle* h) {
  if (!h->avatar) return fail(h, not_found("no avatar is open (pdeface_open_avatar)", "part"));
  if (h->mesh.vertex_count() == 0) return fail(h, invalid_argument("nothing is solved yet", "part"));
  auto parts = assemble_avatar(h->model, *h->avatar, h->mesh, h->weights);
  if (!parts) return fail(h, parts.status());
  bool changed = parts->size() != h->parts.size();
  for (size_t i = 0; !changed && i < parts->size(); ++i) changed = (*parts)[i].mesh.indices != h->parts[i].mesh.indices;
  h->parts_indices_changed = changed;
  h->parts = std::move(parts).value();
  if (changed || h->parts_info.empty()) {
    h->parts_info = "[";
    for (size_t i = 0; i < h->parts.size(); ++i) {
      h->parts_info += std::string(i ? "," : "") + "{\"name\":" + json_string(h->parts[i].name) +
                       ",\"material\":" + json_string(avatar_material_name(h->parts[i].material)) + "}";
    }
    h->parts_info += "]";
  }
  h->error = Status::ok();
  return 0;
}

// The last assembly: part_count parts (the face first), their names and materials as a JSON
// array; per part, vertex_count vertices (3 floats of position in metres, 3 of unit normal, 2
// of UV) and index_count uint32 indices. Valid until the next pdeface_assemble_avatar.
EMSCRIPTEN_KEEPALIVE uint32_t pdeface_avatar_part_count(Handle* h) { return uint32_t(h->parts.size()); }
EMSCRIPTEN_KEEPALIVE const char* pdeface_avatar_parts(Handle* h) { return h->parts_info.c_str(); }
EMSCRIPTEN_KEEPALIVE int pdeface_avatar_indices_changed(Handle* h) { return h->parts_indices_changed ? 1 : 0; }
EMSCRIPTEN_KEEPALIVE uint32_t pdeface_avatar_vertex_count(Handle* h, uint32_t i) {
  return i < h->parts.size() ? uint32_t(h->parts[i].mesh.vertex_count()) : 0;
}
EMSCRIPTEN_KEEPALIVE const float* pdeface_avatar_positions(Handle* h, uint32_t i) {
  return i < h->parts.size() ? h->parts[i].mesh.positions.data() : nullptr;
}
EMSCRIPTEN_KEEPALIVE const float* pdeface_avatar_normals(Handle* h, uint32_t i) {
  return i < h->parts.size() ? h->parts[i].mesh.normals.data() : nullptr;
}
EMSCRIPTEN_KEEPALIVE uint32_t pdeface_avatar_uv_count(Handle* h, uint32_t i) {
  return i < h->parts.size() ? uint32_t(h->parts[i].mesh.uvs.size() / 2) : 0;
}
EMSCRIPTEN_KEEPALIVE const float* pdeface_avatar_uvs(Handle* h, uint32_t i) {
  return i < h->parts.size() ? h->parts[i].mesh.uvs.data() : nullptr;
}
EMSCRIPTEN_KEEPALIVE uint32_t pdeface_avatar_index_count(Handle* h, uint32_t i) {
  return i < h->parts.size() ? uint32_t(h->parts[i].mesh.indices.size()) : 0;
}
EMSCRIPTEN_KEEPALIVE const uint32_t* pdeface_avatar_indices(Handle* h, uint32_t i) {
  return i < h->parts.size() ? h->parts[i].mesh.indices.data() : nullptr;
}

}  // extern "C"
