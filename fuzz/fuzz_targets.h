// Fuzz entry points, one per parser of untrusted bytes. Each takes any bytes, must return
// without crashing, leaking or tripping a sanitizer, and aborts (a finding) when a property
// the parser promises is broken. They are plain functions so that libFuzzer mains
// (fuzz_main.cpp) and the GoogleTest replay of the corpora (tests/hardening/) share them.
#pragma once

#include <cstddef>
#include <cstdint>

namespace pdeface::fuzz {

// core/formats/model_io.h load_pdef. Input starting with "PDEF" is a whole file; anything else is
// taken as an uncompressed payload and wrapped in a valid header and checksum first, so that
// mutations reach the payload parser instead of dying at the CRC check. A model that loads
// must re-save (float64, exact) and load back equal, and its neutral surface must be finite.
int model_pdef(const uint8_t* data, size_t size);

// core/formats/model_io.h load_model_json. A model that loads must round-trip through save_model_json
// exactly and solve to a finite surface.
int model_json(const uint8_t* data, size_t size);

// core/formats/avatar_io.h load_avatar (the .avatar companion file). Input starting with "PDAV" is a
// whole file; anything else is taken as the inflated payload and wrapped in a valid header,
// deflate stream and checksum first. An avatar that loads is valid (validate_avatar), re-saves,
// and loads back with the same structure (names, counts, indices, seam, eyes and deltas
// exactly; positions and UVs within one quantum of their part's extent).
int avatar(const uint8_t* data, size_t size);

// fit/obj_reader.h parse_obj (built when fit/ is in the tree). A mesh that parses has
// vertices and triangles, finite positions and every index in range; an error names the
// file and is never empty.
int obj(const uint8_t* data, size_t size);

// server/synthesis_request.h (built when server/ is in the tree): input starting with '{' or
// whitespace is a POST /v1/synthesize body, anything else a GET /v1/face query string
// ("aus=AU12:0.8&format=obj", percent-decoded as the HTTP layer would). A request that
// parses is prepared against a small analytic head; one that prepares has its resolution
// within the caps, and (when small) renders to a non-empty mesh of the promised size.
int request(const uint8_t* data, size_t size);

// server/speech.h: a POST /v1/speak body. One that parses has 1..500 bytes of text without
// control characters but tab and newline, a voice name of [A-Za-z0-9_+-] (no path) and a
// rate within 80..450; an error names its field.
int speech(const uint8_t* data, size_t size);

}  // namespace pdeface::fuzz
