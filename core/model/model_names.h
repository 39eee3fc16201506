// A model's own ARKit name table (FaceModel::arkit_names, or ICT's table for a model without
// one) and the lookups over it that the request and the rigs share.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "core/model/arkit.h"
#include "core/model/face_model.h"

namespace pdeface {

// A model's own names: the table it was fitted with (its config's "arkit_names", stored in
// the .pdef, format v3), or ICT's table for a model without one. In a model's table each
// term's `au` is one of its descriptors.
const std::vector<ArkitShape>& model_name_table(const FaceModel& model);

// find_arkit_shape, then that shape as the model's table has it: its terms there, or no terms
// when the table lacks it (skipped like eyeLookUpLeft). Tracker channels come back as they are.
const ArkitShape* find_model_shape(const FaceModel& model, std::string_view name);

// arkit_name_for_au over the model's table: the ARKit-52 shape that is exactly `descriptor`
// at weight 1, when exactly one is ("AU26" -> "jawOpen" in makehuman-facs); ICT's extra
// spellings (browInnerUp_L) are not ARKit names and are never returned.
std::string model_arkit_name_for_au(const FaceModel& model, std::string_view descriptor);

}  // namespace pdeface
