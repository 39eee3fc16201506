// A model's facts as JSON (CLI `inspect`, server /v1/models): curves, modes, smoothing,
// closure, units, provenance, every descriptor with its FACS name and the curves it touches
// (1-based, the thesis's numbering), and byte counts.
#pragma once

#include <nlohmann/json.hpp>

#include "core/model/face_model.h"

namespace pdeface {

// file_bytes: size of the model file it was loaded from (0 when unknown).
nlohmann::ordered_json model_facts(const FaceModel& model, size_t file_bytes);

}  // namespace pdeface
