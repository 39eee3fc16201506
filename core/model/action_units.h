// FACS action-unit names: parsing of "AU12" / "12" / "L12" / "R12", intensity letters, the
// FACS catalogue (names, upper/lower face), and named expressions (thesis tables 5-1..5-3).
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "core/base/status.h"

namespace pdeface {

// "AU12", "au12", "12" -> "AU12" (both sides); "L12", "R12" (also "AU12L", "AU12R") -> "L12" /
// "R12". Anything else is an invalid_argument naming `field`.
Expected<std::string> canonical_au_name(std::string_view name, const std::string& field);

// The AU number of a canonical name ("L12" -> 12).
int au_number(std::string_view canonical);

// FACS intensity letters map onto weights A = 0.2 (trace), B = 0.4 (slight), C = 0.6 (marked),
// D = 0.8 (severe), E = 1.0 (maximum). Returns false for anything else.
bool intensity_letter_weight(std::string_view letter, double* weight);

// Per-entry weight range accepted from users; an expression plus explicit AUs may sum to 2.
inline constexpr double kMinWeight = 0.0;
inline constexpr double kMaxWeight = 1.0;

struct FacsAu {
  int number;
  const char* name;  // FACS name, "Lip Corner Puller"
  bool upper_face;   // brows, lids, cheeks (true) or nose, lips, jaw (false)
};
const std::vector<FacsAu>& facs_catalogue();
const FacsAu* find_facs(int number);

struct ExpressionAu {
  std::string au;  // canonical
  double weight;   // at expression weight 1
  bool main;       // main (weight 1) or supplementary (weight 0.5) in Table 5-3
};
struct Expression {
  std::string name;    // "happy", "surprise", ...
  std::string source;  // "thesis 5.5" or "thesis table 5-3"
  std::vector<ExpressionAu> aus;
};
// The thesis's four generated recipes (section 5.5: happy, sad, fear, disgust) and Table 5-3's
// six with their supplementary AUs (happy-full, sad-full, disgust-full, surprise, angry,
// fear-full); main AUs at weight 1, supplementary at 0.5.
const std::vector<Expression>& expressions();
const Expression* find_expression(std::string_view name);

}  // namespace pdeface
