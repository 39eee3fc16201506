#include "core/model/model_names.h"

namespace pdeface {

const std::vector<ArkitShape>& model_name_table(const FaceModel& model) {
  return model.arkit_names.empty() ? ict_name_table() : model.arkit_names;
}

const ArkitShape* find_model_shape(const FaceModel& model, std::string_view name) {
  const ArkitShape* shape = find_arkit_shape(name);
  if (!shape || model.arkit_names.empty() || is_tracker_channel(shape->name)) return shape;
  for (const ArkitShape& s : model.arkit_names) {
    if (s.name == shape->name) return &s;
  }
  // Not in the model's table: the same shape without terms (static, as find_arkit_shape's).
  static const std::vector<ArkitShape> kUnmapped = [] {
    std::vector<ArkitShape> t;
    for (const auto* list : {&arkit_shapes(), &ict_extra_shapes()}) {
      for (const ArkitShape& s : *list) t.push_back({s.name, {}});
    }
    return t;
  }();
  for (const ArkitShape& s : kUnmapped) {
    if (s.name == shape->name) return &s;
  }
  return nullptr;  // unreachable: every shape find_arkit_shape returns is in the lists above
}

std::string model_arkit_name_for_au(const FaceModel& model, std::string_view descriptor) {
  return arkit_name_in_table(model_name_table(model), descriptor);
}

}  // namespace pdeface
