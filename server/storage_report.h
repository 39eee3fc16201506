// The document of GET /v1/storage (shape: proto/openapi.yaml StorageReport): per model, the
// bytes it holds in memory and in its .pdef file, one face (happy at the default resolution)
// encoded as OBJ, plain glb and Draco glb, their ratios; the avatar companion's bytes beside
// the .pdef's (file, in memory, the happy avatar as plain and Draco glb; null without one); and the thesis's figures beside them
// (core/model/thesis_figures.h).
#pragma once

#include <cstddef>
#include <functional>
#include <string>

#include <nlohmann/json.hpp>

#include "core/request/face_mesh.h"
#include "core/base/status.h"
#include "server/model_registry.h"

namespace pdeface::server {

struct EncodedFaceSize {
  size_t bytes = 0, vertices = 0, triangles = 0;
};

// `encode(model id, format, draco, part)`: the happy face (or avatar) of that model at the default resolution,
// built as the service builds replies (a failure leaves that size 0). `basis_bytes(model id)`:
// the bytes of the model's default-resolution basis.
nlohmann::ordered_json storage_report(
    const ModelRegistry& registry, const std::function<size_t(const std::string&)>& basis_bytes,
    const std::function<Expected<EncodedFaceSize>(const std::string&, MeshFormat, bool, MeshPart)>& encode);

}  // namespace pdeface::server
