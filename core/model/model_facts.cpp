#include "core/model/model_facts.h"

#include "core/model/action_units.h"

namespace pdeface {

nlohmann::ordered_json model_facts(const FaceModel& m, size_t file_bytes) {
  using ojson = nlohmann::ordered_json;
  const size_t q16_per_row = size_t(m.neutral.cols()) * 2;
  ojson aus = ojson::array();
  size_t descriptor_q16 = 0;
  for (const Descriptor& d : m.descriptors) {
    ojson curves = ojson::array();
    for (int r : d.rows) curves.push_back(r + 1);
    ojson a{{"name", d.name}};
    const int number = d.name.size() > 1 && (d.name[0] == 'A' || d.name[0] == 'L' || d.name[0] == 'R')
                           ? std::atoi(d.name.c_str() + (d.name[0] == 'A' ? 2 : 1))
                           : 0;
    const FacsAu* facs = find_facs(number);
    a["facs_name"] = facs ? facs->name : "";
    a["side"] = d.name[0] == 'L' ? "left" : d.name[0] == 'R' ? "right" : "both";
    a["region"] = facs ? (facs->upper_face ? "upper" : "lower") : "";
    a["curves"] = curves;
    a["bytes_q16"] = d.rows.size() * q16_per_row;
    descriptor_q16 += d.rows.size() * q16_per_row;
    aus.push_back(std::move(a));
  }
  ojson facts;
  facts["id"] = m.id;
  facts["name"] = m.name;
  facts["curves"] = m.curve_count();
  facts["patches"] = m.patch_count();
  facts["modes"] = m.modes;
  facts["closure"] = closure_name(m.closure);
  facts["smoothing"] = m.smoothing;
  facts["units"] = m.units;
  facts["has_uv"] = m.uv.size() != 0;
  facts["source"] = m.source;
  facts["licence"] = m.licence;
  facts["aus"] = std::move(aus);
  facts["bytes"] = {{"file", file_bytes},
                    {"neutral_q16", size_t(m.neutral.size()) * 2},
                    {"uv_q16", size_t(m.uv.size()) * 2},
                    {"descriptors_q16", descriptor_q16},
                    {"in_memory_f64", in_memory_bytes(m)}};
  return facts;
}

}  // namespace pdeface
