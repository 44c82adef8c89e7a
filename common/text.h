// Small string utilities shared by every module: trimming, case, splitting, edit distance, suggestions.
#pragma once

#include <string>
#include <vector>

namespace russ::text {

std::string trim(const std::string& s);
std::string lower(const std::string& s);
std::vector<std::string> split(const std::string& s, char sep);
std::string join(const std::vector<std::string>& parts, const std::string& sep);
bool starts_with(const std::string& s, const std::string& prefix);
bool ends_with(const std::string& s, const std::string& suffix);
// Collapses runs of whitespace to one space and trims.
std::string squash_spaces(const std::string& s);
// Edit distance (bytes) counting an adjacent transposition as one edit. O(|a|·|b|) time, O(|b|) memory.
int edit_distance(const std::string& a, const std::string& b);
// Names longer than this get no "did you mean" (the edit distance is quadratic; no typo is that long).
inline constexpr size_t kMaxSuggestLength = 256;
// The candidate closest to `word` if it is close enough to be a plausible typo, else "" (always "" when `word`
// is longer than kMaxSuggestLength; candidates that long are skipped).
std::string closest(const std::string& word, const std::vector<std::string>& candidates);
// " (did you mean 'x'?)" or "".
std::string did_you_mean(const std::string& word, const std::vector<std::string>& candidates);
// Byte offset of the first byte that is not part of well-formed UTF-8 (RFC 3629: no overlong forms, no
// surrogates, nothing above U+10FFFF), or std::string::npos when all of `s` is valid.
size_t utf8_invalid_at(const std::string& s);
// `s` with every ill-formed byte sequence replaced by U+FFFD, so it can go into JSON output.
std::string utf8_sanitize(const std::string& s);
// At most `max_bytes` of `s` (cut at a UTF-8 boundary) followed by "…" when something was cut; for echoing
// user input in messages.
std::string clip(const std::string& s, size_t max_bytes = 80);
// Lower-cased alphanumeric word tokens ("T12-L5 level" -> "t12", "l5", "level").
std::vector<std::string> words(const std::string& s);
// Is `needle` in `hay` with no word character (letter, digit, '_') touching either end? With `number`, a number
// inside a decimal does not count either ("5" is not in "2.5" or "5.5").
bool contains_whole_word(const std::string& hay, const std::string& needle, bool number = false);
// Does `text` name the identifier `value`, as itself or as its words ("portal_vein" / "Portal vein"),
// case-insensitively and as whole words ("right" is not named by "right_12th_rib_tip")?
bool names_identifier(const std::string& text, const std::string& value);
// Does `text` state the number `value` (fmt_num's form, as a whole word: 5 is not stated by "L5")?
bool states_number(const std::string& text, double value);
// Formats a double compactly: integers without a fraction, others with up to `digits` significant digits.
std::string fmt_num(double v, int digits = 6);

}  // namespace russ::text
