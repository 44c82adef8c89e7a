// Implementation of numbers written with a unit.
#include "common/units.h"

#include <cctype>

#include "common/text.h"

namespace russ::text {

namespace {
bool word_byte(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; }
}  // namespace

size_t unit_follows(const std::string& text, size_t pos, const std::string& unit) {
  while (pos < text.size() && text[pos] == ' ') ++pos;
  if (unit.empty() || text.compare(pos, unit.size(), unit) != 0) return std::string::npos;
  const size_t e = pos + unit.size();
  if (e < text.size() && (word_byte(text[e]) || text[e] == '/')) return std::string::npos;
  return e;
}

bool states_number_with_unit(const std::string& text, double value, const std::string& unit) {
  const std::string num = fmt_num(value);
  for (size_t pos = text.find(num); pos != std::string::npos; pos = text.find(num, pos + 1)) {
    const size_t e = pos + num.size();
    const bool left_ok = pos == 0 || (!word_byte(text[pos - 1]) && text[pos - 1] != '.');
    const bool fraction_follows = e + 1 < text.size() && text[e] == '.' && std::isdigit(static_cast<unsigned char>(text[e + 1]));
    // the unit itself ends the number ("8N" and "8 N" both state 8 N); unit_follows checks what comes after it
    if (left_ok && !fraction_follows && unit_follows(text, e, unit) != std::string::npos) return true;
  }
  return false;
}

}  // namespace russ::text
