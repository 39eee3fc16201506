// The small values of every wire form, parsed one way: the CLI's options, the GET query
// strings (/v1/face, /v1/rig) and the JSON bodies (/v1/synthesize, /v1/animate) take the
// same weights, integers and names, with the same messages naming the field.
//
// The weight grammar (README "Command line", proto/openapi.yaml): in text, a decimal number
// (an optional sign, digits with an optional point, an optional exponent: 0.8, .5, 5e-1) or
// a FACS intensity letter A..E (either case; 0.2, 0.4, 0.6, 0.8, 1.0), at most 64 bytes,
// finite; no hexadecimal (0x1p-1), inf, nan or white space. In JSON, a finite number or a
// string holding a letter. Ranges ([0, 1] per entry) are checked by resolve_request.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/model/action_units.h"
#include "core/base/status.h"

namespace pdeface {

// The first 64 bytes of a name the user wrote, for messages and field names.
inline std::string clip_name(std::string_view s) { return std::string(s.substr(0, 64)); }

// A whole decimal integer within int ("12"; not "", "+", "1.0", " 1", "0x10").
Expected<int> parse_int(std::string_view text, const std::string& field);

// A weight in text (the grammar above).
Expected<double> parse_weight(std::string_view text, const std::string& field);

// "NAME" or "NAME<separator>WEIGHT" (weight 1 when omitted): the CLI's --au AU12=0.8
// (separator '=') and the query's aus=AU12:0.8 (':'). A bad weight names
// field_prefix + NAME ("aus.AU12", "--au AU12"). The name is not checked here.
Expected<std::pair<std::string, double>> parse_weighted_name(std::string_view item, char separator,
                                                             const std::string& field_prefix);

// The entries of a comma-separated list ("AU12:0.8,L6:0.4"); an empty list gives none. An
// empty entry is an invalid_argument naming `field`, with `example` in its message.
Expected<std::vector<std::string>> split_entries(std::string_view list, const std::string& example,
                                                 const std::string& field);

// A weight in a canonical key or a file header: "%.17g", which reads back to the same double.
std::string format_weight(double w);

// The one writer of a request's named weights as text: for each, in name order,
// `before` NAME `assign` format_weight(W) `after`. The reply cache's key and ETag use
// ("", ':', ";"), the OBJ header (" ", '=', ""); the glTF extras carry them as JSON numbers
// (weights_json). Every form reads back to the same doubles.
std::string weights_text(const std::map<std::string, double>& named, std::string_view before, char assign,
                         std::string_view after);
nlohmann::ordered_json weights_json(const std::map<std::string, double>& named);

// JSON values (nlohmann::json or ordered_json: any type with its is_* / get interface).
template <typename Json>
Expected<double> json_weight(const Json& j, const std::string& field) {
  if (j.is_number()) {
    const double d = j.template get<double>();
    if (!std::isfinite(d)) return invalid_argument("weight must be a finite number", field);
    return d;
  }
  if (j.is_string()) {
    double w = 0;
    if (intensity_letter_weight(j.template get_ref<const std::string&>(), &w)) return w;
  }
  return invalid_argument("weight must be a number or a FACS intensity letter A..E", field);
}

// An integer within int; a float with an integral value (12.0) counts.
template <typename Json>
Expected<int> json_int(const Json& j, const std::string& field) {
  if (j.is_number_integer()) {
    if (j.is_number_unsigned() ? j.template get<uint64_t>() > uint64_t(std::numeric_limits<int>::max())
                               : (j.template get<int64_t>() > std::numeric_limits<int>::max() ||
                                  j.template get<int64_t>() < std::numeric_limits<int>::min())) {
      return out_of_range("integer out of range", field);
    }
    return int(j.template get<int64_t>());
  }
  if (j.is_number_float()) {
    const double d = j.template get<double>();
    if (std::isfinite(d) && d == std::floor(d) && std::abs(d) < 2e9) return int(d);
  }
  return invalid_argument("must be an integer", field);
}

// A string of at most max_bytes bytes.
template <typename Json>
Expected<std::string> json_string(const Json& j, const std::string& field, size_t max_bytes) {
  if (!j.is_string()) return invalid_argument("must be a string", field);
  const std::string& s = j.template get_ref<const std::string&>();
  if (s.size() > max_bytes) return invalid_argument("longer than " + std::to_string(max_bytes) + " bytes", field);
  return s;
}

}  // namespace pdeface
