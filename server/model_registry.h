// The models a server instance serves, loaded once at start-up and kept in memory: the
// coefficient matrices, where each came from, its file size and checksum. Nothing here is
// read from disk per request.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "core/avatar/avatar.h"
#include "core/model/face_model.h"
#include "core/base/status.h"

namespace pdeface::server {

struct LoadedModel {
  FaceModel model;
  std::string origin;      // the file it was loaded from, or "built-in synthetic model"
  bool synthetic = false;  // built in memory (no file)
  // Bytes of the model file; for a synthetic model, of the .pdef core would write for it
  // (save_pdef defaults: Q16, deflated), so storage figures stay comparable.
  size_t file_bytes = 0;
  std::string checksum;    // SHA-256 hex of those bytes: part of every ETag
  // The model as a .pdef file, served by GET /v1/models/{id}/file for the page's local solve:
  // the file's own bytes when it is a .pdef, else (a JSON file, a synthetic model) a lossless
  // one (float64 coefficients, deflated) that loads to the very numbers served. Its ETag is
  // the quoted SHA-256 of these bytes.
  std::string pdef;
  std::string pdef_etag;
  // The model's avatar companion (<model>.avatar beside a .pdef file), when there is one:
  // loaded whole with the model or the model is not added. Its bytes' size and SHA-256 (part
  // of the ETag of avatar replies).
  std::shared_ptr<const AvatarModel> avatar;
  size_t avatar_file_bytes = 0;
  std::string avatar_checksum;
};

// The bundled models, in serving order (the first is the default).
inline constexpr const char* kBundledModelFiles[] = {"ict-hifi.pdef", "ict-thesis.pdef"};

// The bundled model files present in the first of `dirs` that holds any of them (empty when
// none does). Used by main when no --model is given.
std::vector<std::string> find_bundled_models(const std::vector<std::string>& dirs);

class ModelRegistry {
 public:
  // Loads and validates a .pdef or JSON model file. A second model with the same id is an
  // invalid_argument error.
  Status add_file(const std::string& path);
  // Adds an in-memory model (validated; saved once with save_pdef to size and checksum it).
  Status add_model(FaceModel model, const std::string& origin = "built-in synthetic model");

  bool empty() const { return models_.empty(); }
  const std::vector<std::shared_ptr<const LoadedModel>>& models() const { return models_; }
  // The model requests without "model" get: the first one added.
  const LoadedModel& default_model() const { return *models_.front(); }
  // The one model lookup of the server: the model named `id` ("" = the default one), else a
  // not_found naming `field` ("model" in mesh and rig requests, "id" in /v1/models/{id}).
  Expected<std::shared_ptr<const LoadedModel>> find(const std::string& id, const std::string& field = "model") const;

 private:
  Status add(LoadedModel loaded);
  std::vector<std::shared_ptr<const LoadedModel>> models_;
};

}  // namespace pdeface::server
