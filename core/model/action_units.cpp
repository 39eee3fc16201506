#include "core/model/action_units.h"

#include <cctype>

namespace pdeface {

namespace {

bool all_digits(std::string_view s) {
  if (s.empty() || s.size() > 3) return false;
  for (char c : s) {
    if (!std::isdigit(static_cast<unsigned char>(c))) return false;
  }
  return true;
}

std::string upper(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = char(std::toupper(static_cast<unsigned char>(c)));
  return out;
}

}  // namespace

Expected<std::string> canonical_au_name(std::string_view raw, const std::string& field) {
  const std::string s = upper(raw);
  auto bad = [&] {
    return invalid_argument("'" + std::string(raw.substr(0, 64)) +
                                "' is not an action unit (expected AU12, 12, L12 or R12)",
                            field);
  };
  std::string_view v = s;
  char side = 0;
  if (!v.empty() && (v.front() == 'L' || v.front() == 'R')) {
    side = v.front();
    v.remove_prefix(1);
  } else if (v.size() > 2 && v.substr(0, 2) == "AU") {
    v.remove_prefix(2);
    if (!v.empty() && (v.back() == 'L' || v.back() == 'R')) {
      side = v.back();
      v.remove_suffix(1);
    }
  }
  if (!all_digits(v)) return bad();
  const int number = std::stoi(std::string(v));
  if (number <= 0) return bad();
  const std::string digits = std::to_string(number);
  if (side) return std::string(1, side) + digits;
  return "AU" + digits;
}

int au_number(std::string_view c) {
  const size_t skip = c.size() > 1 && c[0] == 'A' ? 2 : 1;
  return std::stoi(std::string(c.substr(skip)));
}

bool intensity_letter_weight(std::string_view letter, double* weight) {
  if (letter.size() != 1) return false;
  const char c = char(std::toupper(static_cast<unsigned char>(letter[0])));
  if (c < 'A' || c > 'E') return false;
  *weight = 0.2 * (c - 'A' + 1);
  return true;
}

const std::vector<FacsAu>& facs_catalogue() {
  static const std::vector<FacsAu> kAus = {
      {1, "Inner Brow Raiser", true},     {2, "Outer Brow Raiser", true},   {4, "Brow Lowerer", true},
      {5, "Upper Lid Raiser", true},      {6, "Cheek Raiser", true},        {7, "Lid Tightener", true},
      {9, "Nose Wrinkler", false},        {10, "Upper Lip Raiser", false},  {11, "Nasolabial Deepener", false},
      {12, "Lip Corner Puller", false},   {13, "Sharp Lip Puller", false},  {14, "Dimpler", false},
      {15, "Lip Corner Depressor", false}, {16, "Lower Lip Depressor", false}, {17, "Chin Raiser", false},
      {18, "Lip Pucker", false},          {20, "Lip Stretcher", false},     {22, "Lip Funneler", false},
      {23, "Lip Tightener", false},       {24, "Lip Pressor", false},       {25, "Lips Part", false},
      {26, "Jaw Drop", false},            {27, "Mouth Stretch", false},     {28, "Lip Suck", false},
      {29, "Jaw Thrust", false},          {30, "Jaw Sideways", false},      {33, "Cheek Blow", false},
      {43, "Eyes Closed", true},          {45, "Blink", true},              {46, "Wink", true},
  };
  return kAus;
}

const FacsAu* find_facs(int number) {
  for (const FacsAu& a : facs_catalogue()) {
    if (a.number == number) return &a;
  }
  return nullptr;
}

const std::vector<Expression>& expressions() {
  auto main = [](int n) { return ExpressionAu{"AU" + std::to_string(n), 1.0, true}; };
  auto supp = [](int n) { return ExpressionAu{"AU" + std::to_string(n), 0.5, false}; };
  static const std::vector<Expression> kExpressions = {
      {"happy", "thesis 5.5", {main(6), main(12)}},
      {"sad", "thesis 5.5", {main(1), main(4), main(15)}},
      {"fear", "thesis 5.5", {main(1), main(2), main(4)}},
      {"disgust", "thesis 5.5", {main(9), main(17)}},
      {"happy-full", "thesis table 5-3", {main(12), supp(6), supp(16), supp(25), supp(26)}},
      {"sad-full", "thesis table 5-3", {main(1), main(15), supp(4), supp(17), supp(7), supp(25), supp(26)}},
      {"disgust-full", "thesis table 5-3", {main(9), supp(10), supp(17), supp(25), supp(26)}},
      {"surprise", "thesis table 5-3", {main(1), main(2), supp(5), supp(26), supp(27)}},
      {"angry", "thesis table 5-3",
       {main(23), main(24), supp(2), supp(4), supp(9), supp(16), supp(17), supp(25), supp(26)}},
      {"fear-full", "thesis table 5-3", {main(1), main(2), main(4), supp(5), supp(7), supp(20), supp(25), supp(26)}},
  };
  return kExpressions;
}

const Expression* find_expression(std::string_view name) {
  for (const Expression& e : expressions()) {
    if (e.name == name) return &e;
  }
  return nullptr;
}

}  // namespace pdeface
