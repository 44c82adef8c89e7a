// Implementation of russ::text helpers.
#include "common/text.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>

namespace russ::text {

std::string trim(const std::string& s) {
  size_t b = 0, e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) --e;
  return s.substr(b, e - b);
}

std::string lower(const std::string& s) {
  std::string r = s;
  for (auto& c : r) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return r;
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : s) {
    if (c == sep) {
      out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

std::string join(const std::vector<std::string>& parts, const std::string& sep) {
  std::string r;
  for (size_t i = 0; i < parts.size(); ++i) {
    if (i) r += sep;
    r += parts[i];
  }
  return r;
}

bool starts_with(const std::string& s, const std::string& p) { return s.compare(0, p.size(), p) == 0; }
bool ends_with(const std::string& s, const std::string& x) {
  return s.size() >= x.size() && s.compare(s.size() - x.size(), x.size(), x) == 0;
}

std::string squash_spaces(const std::string& s) {
  std::string r;
  bool space = false;
  for (char c : s) {
    if (std::isspace(static_cast<unsigned char>(c))) {
      space = true;
    } else {
      if (space && !r.empty()) r += ' ';
      space = false;
      r += c;
    }
  }
  return r;
}

int edit_distance(const std::string& a, const std::string& b) {
  // optimal string alignment distance: insertions, deletions, substitutions and adjacent transpositions;
  // three rolling rows (i-2, i-1, i) instead of the whole table
  const size_t m = b.size();
  std::vector<int> prev2(m + 1), prev(m + 1), cur(m + 1);
  for (size_t j = 0; j <= m; ++j) prev[j] = static_cast<int>(j);
  for (size_t i = 1; i <= a.size(); ++i) {
    cur[0] = static_cast<int>(i);
    for (size_t j = 1; j <= m; ++j) {
      const int cost = a[i - 1] == b[j - 1] ? 0 : 1;
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + cost});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) cur[j] = std::min(cur[j], prev2[j - 2] + 1);
    }
    std::swap(prev2, prev);
    std::swap(prev, cur);
  }
  return prev[m];
}

std::string closest(const std::string& word, const std::vector<std::string>& candidates) {
  if (word.size() > kMaxSuggestLength) return "";
  std::string best;
  int best_d = 1 << 30;
  const std::string w = lower(word);
  for (const auto& c : candidates) {
    if (c.size() > kMaxSuggestLength) continue;
    const std::string lc = lower(c);
    int d = edit_distance(w, lc);
    // also compare with the candidate's prefix of the same length, so "kidney_rght" finds "kidney_right_flank"
    if (w.size() >= 4 && lc.size() > w.size()) d = std::min(d, edit_distance(w, lc.substr(0, w.size())) + 1);
    if (d < best_d) {
      best_d = d;
      best = c;
    }
  }
  const int limit = std::max<int>(2, static_cast<int>(word.size()) / 3);
  return best_d <= limit ? best : "";
}

namespace {

// Length of the well-formed UTF-8 sequence at s[i], or 0 when the bytes there are ill-formed.
size_t utf8_sequence_length(const std::string& s, size_t i) {
  const auto b = [&](size_t k) { return static_cast<unsigned char>(s[k]); };
  const unsigned char c = b(i);
  if (c < 0x80) return 1;
  size_t n = 0;
  unsigned char lo = 0x80, hi = 0xBF;  // allowed range of the second byte
  if (c >= 0xC2 && c <= 0xDF) n = 2;
  else if (c == 0xE0) { n = 3; lo = 0xA0; }
  else if (c >= 0xE1 && c <= 0xEC) n = 3;
  else if (c == 0xED) { n = 3; hi = 0x9F; }  // no UTF-16 surrogates
  else if (c >= 0xEE && c <= 0xEF) n = 3;
  else if (c == 0xF0) { n = 4; lo = 0x90; }
  else if (c >= 0xF1 && c <= 0xF3) n = 4;
  else if (c == 0xF4) { n = 4; hi = 0x8F; }  // nothing above U+10FFFF
  else return 0;
  if (i + n > s.size()) return 0;
  if (b(i + 1) < lo || b(i + 1) > hi) return 0;
  for (size_t k = 2; k < n; ++k)
    if (b(i + k) < 0x80 || b(i + k) > 0xBF) return 0;
  return n;
}

}  // namespace

size_t utf8_invalid_at(const std::string& s) {
  for (size_t i = 0; i < s.size();) {
    const size_t n = utf8_sequence_length(s, i);
    if (n == 0) return i;
    i += n;
  }
  return std::string::npos;
}

std::string utf8_sanitize(const std::string& s) {
  if (utf8_invalid_at(s) == std::string::npos) return s;
  std::string out;
  out.reserve(s.size() + 8);
  for (size_t i = 0; i < s.size();) {
    const size_t n = utf8_sequence_length(s, i);
    if (n == 0) {
      out += "\xEF\xBF\xBD";
      ++i;
    } else {
      out.append(s, i, n);
      i += n;
    }
  }
  return out;
}

std::string clip(const std::string& s, size_t max_bytes) {
  if (s.size() <= max_bytes) return s;
  size_t cut = max_bytes;
  while (cut > 0 && (static_cast<unsigned char>(s[cut]) & 0xC0) == 0x80) --cut;  // not inside a sequence
  return s.substr(0, cut) + "\u2026";
}

std::string did_you_mean(const std::string& word, const std::vector<std::string>& candidates) {
  const std::string c = closest(word, candidates);
  return c.empty() ? "" : " (did you mean '" + c + "'?)";
}

std::vector<std::string> words(const std::string& s) {
  std::vector<std::string> out;
  std::string cur;
  for (char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (std::isalnum(c)) {
      cur += static_cast<char>(std::tolower(c));
    } else if (!cur.empty()) {
      out.push_back(cur);
      cur.clear();
    }
  }
  if (!cur.empty()) out.push_back(cur);
  return out;
}

std::string fmt_num(double v, int digits) {
  if (std::isfinite(v) && std::fabs(v) < 1e15 && v == std::floor(v)) {
    return std::to_string(static_cast<long long>(v));
  }
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

namespace {
bool word_char(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; }
}  // namespace

bool contains_whole_word(const std::string& hay, const std::string& needle, bool number) {
  size_t pos = 0;
  while (!needle.empty() && (pos = hay.find(needle, pos)) != std::string::npos) {
    const size_t e = pos + needle.size();
    bool left_ok = pos == 0 || !word_char(hay[pos - 1]);
    bool right_ok = e >= hay.size() || !word_char(hay[e]);
    if (number) {
      left_ok = left_ok && (pos == 0 || hay[pos - 1] != '.');
      right_ok = right_ok && !(e + 1 < hay.size() && hay[e] == '.' && std::isdigit(static_cast<unsigned char>(hay[e + 1])));
    }
    if (left_ok && right_ok) return true;
    pos = e;
  }
  return false;
}

bool names_identifier(const std::string& text, const std::string& value) {
  const std::string t = lower(text), v = lower(value);
  std::string spaced = v;
  for (auto& c : spaced)
    if (c == '_') c = ' ';
  return contains_whole_word(t, v) || contains_whole_word(t, spaced);
}

bool states_number(const std::string& text, double value) { return contains_whole_word(text, fmt_num(value), true); }

}  // namespace russ::text
