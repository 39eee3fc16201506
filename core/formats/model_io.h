// The model file formats (specified in proto/model-format.md): the binary .pdef and an
// equivalent JSON form. Loaders treat their input as hostile: every size, count, version and
// number is checked before use, and a model is returned whole or not at all.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "core/model/face_model.h"
#include "core/base/status.h"

namespace pdeface {

// Files with split curves (eye and mouth openings) are version 2; models without are still
// written as version 1, the lowest version that holds them. A model with a name table of its own
// (FaceModel::arkit_names) is version 3: version 2's layout plus the table after the last
// descriptor. A model of the spline surface form (FaceModel::form) is version 4: version 3's
// layout with the header's reserved byte holding the form (0 patches, 1 spline; 0 in versions
// 1 to 3). Loaders read all four.
inline constexpr uint16_t kPdefVersion = 2;
inline constexpr uint16_t kPdefVersion1 = 1;
inline constexpr uint16_t kPdefVersion3 = 3;
inline constexpr uint16_t kPdefVersion4 = 4;
// Largest .pdef file accepted (and largest inflated payload): far above any real model.
inline constexpr size_t kMaxModelFileBytes = 64u << 20;

enum class CoefficientEncoding : uint8_t {
  kFloat64 = 0,  // exact
  kQ16 = 1,      // int16 times a power-of-two step per matrix: round trip is bit-exact
};

struct PdefWriteOptions {
  CoefficientEncoding encoding = CoefficientEncoding::kQ16;
  bool deflate = true;  // zlib-compress the payload after the header
};

// Serialises a valid model (validate_model first; invalid models return the error).
// With kQ16 the numbers are quantized: load(save(m)) == m only after one quantization, and
// save(load(save(m))) == save(m) byte for byte.
Expected<std::string> save_pdef(const FaceModel& model, const PdefWriteOptions& options = {});
Expected<FaceModel> load_pdef(std::string_view bytes);

// JSON form: same content, numbers as JSON numbers (shortest round-trip form).
Expected<std::string> save_model_json(const FaceModel& model);
Expected<FaceModel> load_model_json(std::string_view text);

// A name table in JSON, as the fit config's "arkit_names" and the model JSON's have it:
// {"jawOpen": {"AU26": 1}, "mouthRollLower": {"AU28": 0.5}, ...}, each key an ARKit-52 or ICT
// shape name in any spelling find_arkit_shape takes (stored canonical), each value 1..8
// descriptor -> weight in (0, 1]. Returns the table ascending by name; errors name the field
// (`field`.shape.descriptor). Whether the descriptors exist is validate_model's check.
Expected<std::vector<ArkitShape>> parse_name_table(const nlohmann::json& j, const std::string& field);

// File helpers. read_file caps the size at kMaxModelFileBytes. write_file_atomic writes a
// temporary file beside `path`, flushes it and renames it over `path`, so readers see the
// old file or the new one, never half of one.
Expected<std::string> read_file(const std::string& path, size_t max_bytes = kMaxModelFileBytes);
Status write_file_atomic(const std::string& path, std::string_view bytes);

// True when `bytes` start with the .pdef magic "PDEF" (anything else is read as JSON).
bool is_pdef_bytes(std::string_view bytes);

// The one loader of a model's bytes: .pdef or JSON by content (is_pdef_bytes), checked and
// validated once (load_pdef and load_model_json end in validate_model). The server, the CLI,
// the fitter's report and the page's engine all load through it.
Expected<FaceModel> load_model(std::string_view bytes);

// read_file, then load_model; errors carry the path.
Expected<FaceModel> load_model_file(const std::string& path);

}  // namespace pdeface
