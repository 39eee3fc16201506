// New people of one topology (MakeHuman's way): a base mesh plus modifier targets (sparse
// vertex offsets, `.target` files) at weights in [0, 1]. A seed picks the modifiers and their
// weights, so a person is named by (seed, count, weight range) and made the same everywhere.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "core/base/status.h"

namespace pdeface::fit {

struct PersonRecipe {
  std::uint64_t seed = 0;
  std::vector<std::pair<std::string, double>> modifiers;  // target name (file stem), weight
};

// The opposing group of a modifier name: the name without its last '-' word ("nose-hump-incr"
// and "nose-hump-decr" are one group, "head-oval" its own). A person takes at most one of a group.
std::string modifier_group(const std::string& name);

// `count` modifiers of `names` (sorted here; at most one per modifier_group) with weights
// uniform in [lo, hi], from std::mt19937_64(seed) mapped by hand (the same on every platform).
PersonRecipe random_person(std::vector<std::string> names, std::uint64_t seed, int count, double lo, double hi);

// The person's OBJ text: base_text with every `v` line replaced by base + sum weight * offset
// (offsets from the `.target` files in modifier_dir, read with the fitting tool's parser);
// every other line (groups, texture coordinates, faces) verbatim. Errors name the file.
Expected<std::string> make_person(std::string_view base_text, const std::string& base_name,
                                  const std::string& modifier_dir, const PersonRecipe& recipe);

// The `.target` stems in a folder (sorted).
Expected<std::vector<std::string>> modifier_names(const std::string& modifier_dir);

}  // namespace pdeface::fit
