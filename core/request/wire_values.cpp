#include "core/request/wire_values.h"

#include <charconv>
#include <cstdio>
#include <cstdlib>

namespace pdeface {

std::string format_weight(double w) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", w);
  return buf;
}

std::string weights_text(const std::map<std::string, double>& named, std::string_view before, char assign,
                         std::string_view after) {
  std::string out;
  for (const auto& [name, w] : named) {
    out += before;
    out += name;
    out += assign;
    out += format_weight(w);
    out += after;
  }
  return out;
}

nlohmann::ordered_json weights_json(const std::map<std::string, double>& named) {
  nlohmann::ordered_json o = nlohmann::ordered_json::object();
  for (const auto& [k, v] : named) o[k] = v;
  return o;
}

Expected<int> parse_int(std::string_view s, const std::string& field) {
  int v = 0;
  const char* end = s.data() + s.size();
  auto [p, ec] = std::from_chars(s.data(), end, v);
  if (s.empty() || ec != std::errc() || p != end) return invalid_argument("must be an integer", field);
  return v;
}

Expected<double> parse_weight(std::string_view text, const std::string& field) {
  double w = 0;
  if (intensity_letter_weight(text, &w)) return w;
  if (text.empty() || text.size() > 64) {
    return invalid_argument("weight must be a number or a FACS intensity letter A..E", field);
  }
  // Decimal only (strtod alone would take "0x1", "nan" and leading spaces).
  if (text.find_first_not_of("0123456789+-.eE") != std::string_view::npos) {
    return invalid_argument("weight must be a decimal number or a FACS intensity letter A..E", field);
  }
  const std::string s(text);
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size()) {
    return invalid_argument("weight must be a number or a FACS intensity letter A..E", field);
  }
  if (!std::isfinite(v)) return invalid_argument("weight must be a finite number", field);
  return v;
}

Expected<std::pair<std::string, double>> parse_weighted_name(std::string_view item, char separator,
                                                             const std::string& field_prefix) {
  const size_t at = item.find(separator);
  std::pair<std::string, double> out(std::string(item.substr(0, at)), 1.0);
  if (at != std::string_view::npos) {
    PDEFACE_ASSIGN_OR_RETURN(out.second, parse_weight(item.substr(at + 1), field_prefix + clip_name(out.first)));
  }
  return out;
}

Expected<std::vector<std::string>> split_entries(std::string_view list, const std::string& example,
                                                 const std::string& field) {
  std::vector<std::string> out;
  size_t start = 0;
  while (!list.empty() && start <= list.size()) {
    const size_t comma = list.find(',', start);
    std::string_view item = list.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start);
    start = comma == std::string_view::npos ? list.size() + 1 : comma + 1;
    if (item.empty()) return invalid_argument("empty entry (expected " + example + ")", field);
    out.emplace_back(item);
  }
  return out;
}

}  // namespace pdeface
