// The avatar companion file (<model>.avatar beside <model>.pdef; proto/avatar-format.md):
// versioned little-endian, magic "PDAV", a CRC-32 over the whole file, a deflated payload of
// 16-bit quantized positions and UVs (per part and axis over the part's bounding box),
// delta-coded varint indices and sparse 16-bit per-descriptor deltas (0.05 mm steps).
// A companion file and not a .pdef section: the PDE face stays within its 16 KB goal and
// readers of .pdef (the page's wasm engine, older builds) are unaffected by the avatar.
// The loader treats its input as hostile and returns a whole avatar or an error.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "core/avatar/avatar.h"
#include "core/base/status.h"

namespace pdeface {

inline constexpr uint16_t kAvatarVersion = 1;
inline constexpr size_t kMaxAvatarFileBytes = 64u << 20;  // file and inflated payload
// Quantum of the stored deltas (m): 0.05 mm (an error of at most 0.025 mm), |delta| up to 1.6 m.
inline constexpr double kAvatarDeltaStep = 5e-5;

// Serialises a valid avatar (validate_avatar first). Positions, UVs and deltas are quantized:
// load(save(a)) equals a within half a step (positions: the part's extent / 65535 per axis).
Expected<std::string> save_avatar(const AvatarModel& avatar);
Expected<AvatarModel> load_avatar(std::string_view bytes);

// The companion file of a model file: "x/ict-hifi.pdef" -> "x/ict-hifi.avatar" (the
// extension replaced, or appended when there is none).
std::string avatar_path_for(const std::string& model_path);

}  // namespace pdeface
