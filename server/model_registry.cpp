#include "server/model_registry.h"

#include <filesystem>

#include "core/formats/avatar_io.h"
#include "core/formats/model_io.h"
#include "server/sha256.h"

namespace pdeface::server {

namespace {

// A .pdef that loads to exactly the model's numbers (float64, deflated).
Status set_lossless_pdef(LoadedModel& m) {
  PdefWriteOptions exact;
  exact.encoding = CoefficientEncoding::kFloat64;
  PDEFACE_ASSIGN_OR_RETURN(m.pdef, save_pdef(m.model, exact));
  return Status::ok();
}

}  // namespace

std::vector<std::string> find_bundled_models(const std::vector<std::string>& dirs) {
  namespace fs = std::filesystem;
  for (const std::string& dir : dirs) {
    std::vector<std::string> found;
    for (const char* name : kBundledModelFiles) {
      std::error_code ec;
      const fs::path p = fs::path(dir) / name;
      if (fs::is_regular_file(p, ec)) found.push_back(p.string());
    }
    if (!found.empty()) return found;
  }
  return {};
}

Status ModelRegistry::add_file(const std::string& path) {
  PDEFACE_ASSIGN_OR_RETURN(std::string bytes, read_file(path));
  const bool is_pdef = is_pdef_bytes(bytes);
  auto model = load_model(bytes);
  if (!model) return Status(model.status().code(), path + ": " + model.status().message(), model.status().field());
  LoadedModel m;
  m.model = std::move(model).value();
  m.origin = path;
  m.file_bytes = bytes.size();
  m.checksum = sha256_hex(bytes);
  if (is_pdef) {
    m.pdef = std::move(bytes);
  } else {
    PDEFACE_RETURN_IF_ERROR(set_lossless_pdef(m));
  }
  m.pdef_etag = "\"" + sha256_hex(m.pdef) + "\"";
  const std::string avatar_path = avatar_path_for(path);
  std::error_code ec;
  if (avatar_path != path && std::filesystem::exists(avatar_path, ec)) {
    PDEFACE_ASSIGN_OR_RETURN(const std::string avatar_bytes, read_file(avatar_path, kMaxAvatarFileBytes));
    auto avatar = load_avatar(avatar_bytes);
    if (!avatar) return Status(avatar.status().code(), avatar_path + ": " + avatar.status().message(), "avatar");
    if (Status st = check_avatar_matches(*avatar, m.model); !st.is_ok()) {
      return Status(st.code(), avatar_path + ": " + st.message(), "avatar");
    }
    m.avatar = std::make_shared<const AvatarModel>(std::move(avatar).value());
    m.avatar_file_bytes = avatar_bytes.size();
    m.avatar_checksum = sha256_hex(avatar_bytes);
  }
  return add(std::move(m));
}

Status ModelRegistry::add_model(FaceModel model, const std::string& origin) {
  PDEFACE_RETURN_IF_ERROR(validate_model(model));
  PDEFACE_ASSIGN_OR_RETURN(const std::string bytes, save_pdef(model));
  // The checksum covers the exact numbers served (float64, not the Q16 file): two synthetic
  // models that differ below Q16 resolution must not share ETags.
  PdefWriteOptions exact;
  exact.encoding = CoefficientEncoding::kFloat64;
  exact.deflate = false;
  PDEFACE_ASSIGN_OR_RETURN(const std::string exact_bytes, save_pdef(model, exact));
  LoadedModel m;
  m.model = std::move(model);
  m.origin = origin;
  m.synthetic = true;
  m.file_bytes = bytes.size();
  m.checksum = sha256_hex(exact_bytes);
  PDEFACE_RETURN_IF_ERROR(set_lossless_pdef(m));
  m.pdef_etag = "\"" + sha256_hex(m.pdef) + "\"";
  return add(std::move(m));
}

Status ModelRegistry::add(LoadedModel loaded) {
  if (find(loaded.model.id)) {
    return invalid_argument("two models have the id '" + loaded.model.id + "'", "--model");
  }
  models_.push_back(std::make_shared<const LoadedModel>(std::move(loaded)));
  return Status::ok();
}

Expected<std::shared_ptr<const LoadedModel>> ModelRegistry::find(const std::string& id, const std::string& field) const {
  if (id.empty() && !models_.empty()) return models_.front();
  for (const auto& m : models_) {
    if (m->model.id == id) return m;
  }
  return not_found("unknown model '" + id.substr(0, 64) + "' (see /v1/models)", field);
}

}  // namespace pdeface::server
