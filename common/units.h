// Numbers written with a unit in guideline prose ("19 mm/s", "13 N", "15 s"): the catalog's "x-unit" says which
// unit an argument's value is written with (guidelines/handbook/tools.json).
#pragma once

#include <string>

namespace russ::text {

// The offset just past `unit` when `text` writes it at `pos` (after optional spaces) as a whole word — the unit
// case-sensitive and not followed by a letter, digit, '_' or '/' ("mm" does not follow "10" in "10 mm/s") — else npos.
size_t unit_follows(const std::string& text, size_t pos, const std::string& unit);
// Does `text` state `value` (fmt_num's form, a whole number: 5 is not stated by "1.5" or "L5") with `unit` after it?
bool states_number_with_unit(const std::string& text, double value, const std::string& unit);

}  // namespace russ::text
