// Byte-level BPE encoding and decoding (bpe_tokenizer.h): the tables built from a BpeSpec, the added-token split,
// NFC (ICU), the pre-tokenizer steps (PCRE2 with JIT and match limits; Digits and the whitespace/word tests of
// `tokenizers` through ICU's character properties), the merge loop and the word cache. The loaders and the
// tokenizer.json writer are in bpe_tokenizer_load.cpp.
#include "model/bpe_tokenizer.h"

#define PCRE2_CODE_UNIT_WIDTH 8
#include <pcre2.h>
#include <unicode/bytestream.h>
#include <unicode/normalizer2.h>
#include <unicode/stringpiece.h>
#include <unicode/uchar.h>

#include <algorithm>
#include <cstring>
#include <mutex>
#include <shared_mutex>
#include <unordered_map>

#include "common/error.h"

namespace russ::model {
namespace {

// ---------------------------------------------------------------------------------------------------------------
// UTF-8

// Decodes the code point at s[i]; returns its length, or 0 when the bytes there are not valid UTF-8 (overlongs,
// surrogates and values above U+10FFFF are invalid, as in Rust's str).
int utf8_decode(const unsigned char* s, size_t n, size_t i, char32_t* cp) {
  const unsigned char c = s[i];
  if (c < 0x80) {
    *cp = c;
    return 1;
  }
  int len;
  char32_t v, min;
  if ((c & 0xE0) == 0xC0) len = 2, v = c & 0x1F, min = 0x80;
  else if ((c & 0xF0) == 0xE0) len = 3, v = c & 0x0F, min = 0x800;
  else if ((c & 0xF8) == 0xF0) len = 4, v = c & 0x07, min = 0x10000;
  else return 0;
  if (i + len > n) return 0;
  for (int k = 1; k < len; ++k) {
    if ((s[i + k] & 0xC0) != 0x80) return 0;
    v = (v << 6) | (s[i + k] & 0x3F);
  }
  if (v < min || v > 0x10FFFF || (v >= 0xD800 && v <= 0xDFFF)) return 0;
  *cp = v;
  return len;
}

// The code point that ends at s[end] (exclusive), or -1 when none / invalid bytes end there.
long utf8_last(const unsigned char* s, size_t end) {
  for (size_t back = 1; back <= 4 && back <= end; ++back) {
    const size_t at = end - back;
    if ((s[at] & 0xC0) == 0x80) continue;
    char32_t cp;
    const int len = utf8_decode(s, end, at, &cp);
    return len == static_cast<int>(back) ? static_cast<long>(cp) : -1;
  }
  return -1;
}

int utf8_length(char32_t cp) { return cp < 0x80 ? 1 : cp < 0x800 ? 2 : cp < 0x10000 ? 3 : 4; }

void utf8_append(std::string& out, char32_t cp) {
  if (cp < 0x80) {
    out += static_cast<char>(cp);
  } else if (cp < 0x800) {
    out += static_cast<char>(0xC0 | (cp >> 6));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  } else if (cp < 0x10000) {
    out += static_cast<char>(0xE0 | (cp >> 12));
    out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  } else {
    out += static_cast<char>(0xF0 | (cp >> 18));
    out += static_cast<char>(0x80 | ((cp >> 12) & 0x3F));
    out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  }
}

bool all_ascii(std::string_view s) {
  for (unsigned char c : s)
    if (c >= 0x80) return false;
  return true;
}

// ---------------------------------------------------------------------------------------------------------------
// GPT-2's byte-to-unicode alphabet: printable Latin-1 bytes stand for themselves, the other 68 bytes for U+0100….

struct ByteAlphabet {
  char32_t byte_cp[256];
  int cp_byte[324];  // code point -> byte, -1 when the code point is not in the alphabet
  std::string byte_str[256];
  ByteAlphabet() {
    std::fill(std::begin(cp_byte), std::end(cp_byte), -1);
    int extra = 0;
    for (int b = 0; b < 256; ++b) {
      const bool printable = (b >= '!' && b <= '~') || (b >= 0xA1 && b <= 0xAC) || (b >= 0xAE && b <= 0xFF);
      byte_cp[b] = printable ? static_cast<char32_t>(b) : static_cast<char32_t>(256 + extra++);
      cp_byte[byte_cp[b]] = b;
      utf8_append(byte_str[b], byte_cp[b]);
    }
  }
};
const ByteAlphabet& alphabet() {
  static const ByteAlphabet a;
  return a;
}

// What a token string contributes to decoded text, as `tokenizers`' ByteLevel decoder does it: every character
// mapped back to its byte when all of them are in the alphabet, else the string's own UTF-8 bytes.
std::string byte_level_decode(const std::string& token) {
  const ByteAlphabet& a = alphabet();
  std::string out;
  const auto* s = reinterpret_cast<const unsigned char*>(token.data());
  for (size_t i = 0; i < token.size();) {
    char32_t cp;
    const int len = utf8_decode(s, token.size(), i, &cp);
    if (len == 0 || cp >= 324 || a.cp_byte[cp] < 0) return token;
    out += static_cast<char>(a.cp_byte[cp]);
    i += len;
  }
  return out;
}

// ---------------------------------------------------------------------------------------------------------------
// Unicode properties, as Rust's char methods and regex crate see them (ICU carries the same Unicode data).

bool is_numeric_cp(char32_t c) {  // Rust char::is_numeric: Nd, Nl, No
  const int t = u_charType(static_cast<UChar32>(c));
  return t == U_DECIMAL_DIGIT_NUMBER || t == U_LETTER_NUMBER || t == U_OTHER_NUMBER;
}
bool is_space_cp(long c) { return c >= 0 && u_isUWhiteSpace(static_cast<UChar32>(c)); }  // regex \s: White_Space
bool is_word_cp(long c) {  // regex \w: Alphabetic, marks, decimal digits, connector punctuation, join controls
  if (c < 0) return false;
  const auto u = static_cast<UChar32>(c);
  if (u_hasBinaryProperty(u, UCHAR_ALPHABETIC) || u_hasBinaryProperty(u, UCHAR_JOIN_CONTROL)) return true;
  const int t = u_charType(u);
  return t == U_NON_SPACING_MARK || t == U_COMBINING_SPACING_MARK || t == U_ENCLOSING_MARK ||
         t == U_DECIMAL_DIGIT_NUMBER || t == U_CONNECTOR_PUNCTUATION;
}

const icu::Normalizer2& nfc_normalizer() {
  static const icu::Normalizer2* n = [] {
    UErrorCode st = U_ZERO_ERROR;
    const icu::Normalizer2* p = icu::Normalizer2::getNFCInstance(st);
    if (U_FAILURE(st) || !p) fail(Location{"ICU"}, std::string("cannot load ICU's NFC data: ") + u_errorName(st));
    return p;
  }();
  return *n;
}

// Appends NFC(s) to out; s is valid UTF-8.
void append_nfc(std::string_view s, std::string& out) {
  if (all_ascii(s)) {
    out.append(s);
    return;
  }
  const icu::Normalizer2& n = nfc_normalizer();
  const icu::StringPiece piece(s.data(), static_cast<int32_t>(s.size()));
  UErrorCode st = U_ZERO_ERROR;
  if (n.isNormalizedUTF8(piece, st) && U_SUCCESS(st)) {
    out.append(s);
    return;
  }
  st = U_ZERO_ERROR;
  icu::StringByteSink<std::string> sink(&out);
  n.normalizeUTF8(0, piece, sink, nullptr, st);
  if (U_FAILURE(st)) fail(Location{"NFC"}, std::string("ICU could not normalise the text: ") + u_errorName(st));
}

// ---------------------------------------------------------------------------------------------------------------
// Regexes: tokenizer.json's patterns are Oniguruma (Ruby syntax); PCRE2 with UTF + UCP reads them the same way
// once \s, \S, \h, \H and \w mean what they mean in Oniguruma (\s: White_Space without U+180E, which PCRE2 adds;
// \h: a hex digit; \w: letters, marks, numbers, connector punctuation) and ^/$ are line anchors (Ruby's).

constexpr const char* kOnigSpace = "\\t\\n\\x{0B}\\f\\r\\x{85}\\p{Z}";
constexpr const char* kOnigHex = "0-9A-Fa-f";
constexpr const char* kOnigWord = "\\p{L}\\p{M}\\p{N}\\p{Pc}";

std::string onig_to_pcre2(const std::string& p) {
  std::string out;
  bool in_class = false;
  for (size_t i = 0; i < p.size(); ++i) {
    const char c = p[i];
    if (c == '\\' && i + 1 < p.size()) {
      const char e = p[++i];
      const char* set = e == 's' || e == 'S' ? kOnigSpace : e == 'h' || e == 'H' ? kOnigHex
                        : e == 'w' || e == 'W' ? kOnigWord : nullptr;
      const bool negated = e == 'S' || e == 'H' || e == 'W';
      if (set && !in_class) {
        out += negated ? "[^" : "[";
        out += set;
        out += ']';
      } else if (set && !negated) {
        out += set;
      } else {  // any other escape, or a negated class escape inside a class (kept as PCRE2 reads it)
        out += '\\';
        out += e;
      }
      continue;
    }
    if (!in_class && c == '[') {
      in_class = true;
      out += c;
      if (i + 1 < p.size() && p[i + 1] == '^') out += p[++i];
      if (i + 1 < p.size() && p[i + 1] == ']') out += p[++i];  // a leading ']' is literal
      continue;
    }
    if (in_class && c == '[' && i + 1 < p.size() && p[i + 1] == ':') {  // [:alpha:]
      const size_t end = p.find(":]", i + 2);
      if (end != std::string::npos) {
        out.append(p, i, end + 2 - i);
        i = end + 1;
        continue;
      }
    }
    if (in_class && c == ']') in_class = false;
    out += c;
  }
  return out;
}

// Per-thread PCRE2 match state: match data for one ovector pair, a JIT stack and the limits that keep a
// pathological pattern or input from running away (a russ::Error instead of a hang or a stack overflow).
struct MatchScratch {
  pcre2_match_data* data = nullptr;
  pcre2_match_context* context = nullptr;
  pcre2_jit_stack* jit_stack = nullptr;
  MatchScratch() {
    data = pcre2_match_data_create(1, nullptr);
    context = pcre2_match_context_create(nullptr);
    jit_stack = pcre2_jit_stack_create(32 * 1024, 4 * 1024 * 1024, nullptr);
    if (!data || !context || !jit_stack) fail(Location{"PCRE2"}, "out of memory creating the regex match state");
    pcre2_jit_stack_assign(context, nullptr, jit_stack);
    pcre2_set_match_limit(context, 50'000'000);
    pcre2_set_depth_limit(context, 100'000);
    pcre2_set_heap_limit(context, 256 * 1024);  // KiB, interpreter only
  }
  ~MatchScratch() {
    pcre2_jit_stack_free(jit_stack);
    pcre2_match_context_free(context);
    pcre2_match_data_free(data);
  }
  MatchScratch(const MatchScratch&) = delete;
  MatchScratch& operator=(const MatchScratch&) = delete;
};
MatchScratch& match_scratch() {
  thread_local MatchScratch s;
  return s;
}

std::string pcre2_message(int code) {
  PCRE2_UCHAR buf[256];
  pcre2_get_error_message(code, buf, sizeof(buf));
  return reinterpret_cast<const char*>(buf);
}

class Regex {
 public:
  Regex() = default;
  Regex(const std::string& pattern, bool literal, const std::string& where, const std::string& field) {
    const std::string compiled = literal ? pattern : onig_to_pcre2(pattern);
    int err = 0;
    PCRE2_SIZE at = 0;
    const uint32_t opts = literal ? PCRE2_UTF | PCRE2_LITERAL : PCRE2_UTF | PCRE2_UCP | PCRE2_MULTILINE;
    code_ = pcre2_compile(reinterpret_cast<PCRE2_SPTR>(compiled.data()), compiled.size(), opts, &err, &at, nullptr);
    if (!code_)
      fail(Location{where, 0, 0, field}, "invalid regex '" + pattern + "' (offset " + std::to_string(at) + "): " +
                                             pcre2_message(err),
           "tokenizer.json patterns are Oniguruma regexes; PCRE2 reads the common subset");
    pcre2_jit_compile(code_, PCRE2_JIT_COMPLETE);  // when JIT is unavailable the interpreter runs, with the same limits
    pattern_ = pattern;
    where_ = where;
  }
  ~Regex() { pcre2_code_free(code_); }
  Regex(Regex&& o) noexcept : code_(o.code_), pattern_(std::move(o.pattern_)), where_(std::move(o.where_)) { o.code_ = nullptr; }
  Regex& operator=(Regex&& o) noexcept {
    std::swap(code_, o.code_);
    std::swap(pattern_, o.pattern_);
    std::swap(where_, o.where_);
    return *this;
  }

  // Every match in s[0, n) as Oniguruma's find_iter reports them (an empty match right where the previous match
  // ended is skipped by advancing one character); s is valid UTF-8.
  template <class F>
  void for_each_match(const char* s, size_t n, F&& emit) const {
    MatchScratch& m = match_scratch();
    size_t from = 0;
    bool have_last = false;
    size_t last_end = 0;
    while (from <= n) {
      const int rc = pcre2_match(code_, reinterpret_cast<PCRE2_SPTR>(s), n, from, PCRE2_NO_UTF_CHECK, m.data, m.context);
      if (rc == PCRE2_ERROR_NOMATCH) return;
      if (rc < 0)
        fail(Location{where_}, "the pre-tokenizer regex '" + pattern_ + "' failed on a piece of " + std::to_string(n) +
                                   " bytes: " + pcre2_message(rc),
             "the pattern backtracks too much for this input");
      const PCRE2_SIZE* ov = pcre2_get_ovector_pointer(m.data);
      const size_t b = ov[0], e = ov[1];
      if (b == e && have_last && last_end == e) {
        size_t step = 1;
        if (from < n) {
          char32_t cp;
          step = std::max(1, utf8_decode(reinterpret_cast<const unsigned char*>(s), n, from, &cp));
        }
        from += step;
        continue;
      }
      from = e;
      have_last = true;
      last_end = e;
      emit(b, e);
    }
  }

 private:
  pcre2_code* code_ = nullptr;
  std::string pattern_, where_;
};

const char* kGpt2Pattern = "'s|'t|'re|'ve|'m|'ll|'d| ?\\p{L}+| ?\\p{N}+| ?[^\\s\\p{L}\\p{N}]+|\\s+(?!\\S)|\\s+";

// ---------------------------------------------------------------------------------------------------------------
// Splitting a piece into matches and gaps, then into pieces by a SplitDelimiterBehavior (tokenizers' semantics).

struct Span {
  uint32_t b, e;
};
struct Segment {
  uint32_t b, e;
  bool match;
};

void pieces_by_behavior(const std::vector<Segment>& segs, SplitBehavior behavior, std::vector<Span>& out) {
  // As tokenizers' NormalizedString::split: fold the segments, then drop the removed and the empty ones.
  std::vector<Segment> acc;
  acc.reserve(segs.size());
  switch (behavior) {
    case SplitBehavior::Isolated:
      for (const Segment& s : segs) acc.push_back({s.b, s.e, false});
      break;
    case SplitBehavior::Removed:
      acc = segs;
      break;
    case SplitBehavior::Contiguous: {
      bool prev = false;
      for (const Segment& s : segs) {
        if (s.match == prev && !acc.empty()) acc.back().e = s.e;
        else acc.push_back({s.b, s.e, false});
        prev = s.match;
      }
      break;
    }
    case SplitBehavior::MergedWithPrevious: {
      bool prev = false;
      for (const Segment& s : segs) {
        if (s.match && !prev && !acc.empty()) acc.back().e = s.e;
        else acc.push_back({s.b, s.e, false});
        prev = s.match;
      }
      break;
    }
    case SplitBehavior::MergedWithNext: {
      bool prev = false;
      for (auto it = segs.rbegin(); it != segs.rend(); ++it) {
        if (it->match && !prev && !acc.empty()) acc.back().b = it->b;
        else acc.push_back({it->b, it->e, false});
        prev = it->match;
      }
      std::reverse(acc.begin(), acc.end());
      break;
    }
  }
  for (const Segment& s : acc)
    if (!s.match && s.e > s.b) out.push_back({s.b, s.e});
}

// Matches and gaps covering [b, e) of buf from a list of match ranges (relative to b).
void segments_from_matches(uint32_t b, uint32_t e, const std::vector<std::pair<size_t, size_t>>& matches, bool invert,
                           std::vector<Segment>& segs) {
  segs.clear();
  uint32_t prev = b;
  for (const auto& [mb, me] : matches) {
    const auto s = static_cast<uint32_t>(b + mb), t = static_cast<uint32_t>(b + me);
    if (prev != s) segs.push_back({prev, s, invert});
    segs.push_back({s, t, !invert});
    prev = t;
  }
  if (prev != e) segs.push_back({prev, e, invert});
}

// ---------------------------------------------------------------------------------------------------------------
// Added tokens: a byte trie matched leftmost-longest, non-overlapping (aho-corasick's MatchKind::LeftmostLongest).

class AddedMatcher {
 public:
  void add(const std::string& content, int index) {
    int node = 0;
    for (unsigned char c : content) {
      auto& edges = nodes_[node].edges;
      auto it = std::lower_bound(edges.begin(), edges.end(), c, [](const auto& e, unsigned char k) { return e.first < k; });
      if (it == edges.end() || it->first != c) {
        const int child = static_cast<int>(nodes_.size());
        it = edges.insert(it, {c, child});
        nodes_.push_back({});
      }
      node = it->second;
    }
    nodes_[node].token = index;
    first_[static_cast<unsigned char>(content[0])] = true;
    empty_ = false;
  }
  bool empty() const { return empty_; }
  // Calls emit(begin, end, index) for each match in s.
  template <class F>
  void for_each_match(std::string_view s, F&& emit) const {
    if (empty_) return;
    for (size_t i = 0; i < s.size();) {
      if (!first_[static_cast<unsigned char>(s[i])]) {
        ++i;
        continue;
      }
      int node = 0, best = -1;
      size_t best_end = i;
      for (size_t j = i; j < s.size(); ++j) {
        const auto& edges = nodes_[node].edges;
        const unsigned char c = static_cast<unsigned char>(s[j]);
        auto it = std::lower_bound(edges.begin(), edges.end(), c, [](const auto& e, unsigned char k) { return e.first < k; });
        if (it == edges.end() || it->first != c) break;
        node = it->second;
        if (nodes_[node].token >= 0) best = nodes_[node].token, best_end = j + 1;
      }
      if (best < 0) {
        ++i;
        continue;
      }
      emit(i, best_end, best);
      i = best_end;
    }
  }

 private:
  struct Node {
    std::vector<std::pair<unsigned char, int>> edges;
    int token = -1;
  };
  std::vector<Node> nodes_ = std::vector<Node>(1);
  bool first_[256] = {};
  bool empty_ = true;
};

// ---------------------------------------------------------------------------------------------------------------
// Merge ranks: an open-addressing table from a pair of symbol ids to (rank, merged id).

class PairMap {
 public:
  void reserve(size_t n) {
    size_t cap = 16;
    while (cap < 2 * n + 16) cap <<= 1;
    keys_.assign(cap, kEmpty);
    vals_.assign(cap, {});
    mask_ = cap - 1;
  }
  // False when the pair is already present (its index in *existing).
  bool insert(int a, int b, int rank, int id, int* existing) {
    const uint64_t k = key(a, b);
    for (size_t i = slot(k);; i = (i + 1) & mask_) {
      if (keys_[i] == kEmpty) {
        keys_[i] = k;
        vals_[i] = {rank, id};
        return true;
      }
      if (keys_[i] == k) {
        *existing = vals_[i].rank;
        return false;
      }
    }
  }
  bool find(int a, int b, int* rank, int* id) const {
    const uint64_t k = key(a, b);
    for (size_t i = slot(k);; i = (i + 1) & mask_) {
      if (keys_[i] == kEmpty) return false;
      if (keys_[i] == k) {
        *rank = vals_[i].rank;
        *id = vals_[i].id;
        return true;
      }
    }
  }

 private:
  static constexpr uint64_t kEmpty = ~uint64_t{0};
  struct Val {
    int rank = 0, id = 0;
  };
  static uint64_t key(int a, int b) { return (static_cast<uint64_t>(static_cast<uint32_t>(a)) << 32) | static_cast<uint32_t>(b); }
  size_t slot(uint64_t k) const { return static_cast<size_t>((k * 0x9E3779B97F4A7C15ull) >> 29) & mask_; }
  std::vector<uint64_t> keys_;
  std::vector<Val> vals_;
  size_t mask_ = 0;
};

}  // namespace

// ---------------------------------------------------------------------------------------------------------------

struct BpeTokenizer::Impl {
  BpeSpec spec;
  int n_vocab = 0;
  int n_ids = 0;
  std::vector<std::string> pieces;  // id -> vocab string or added content ("" for an unassigned id)
  std::vector<std::string> bytes;   // id -> decoded bytes
  std::vector<uint8_t> flags;       // id -> kAdded | kSpecial
  static constexpr uint8_t kAdded = 1, kSpecial = 2;
  std::unordered_map<std::string, int> vocab_ids;     // vocab string -> id
  std::unordered_map<std::string, int> added_ids;     // added content -> id
  std::unordered_map<std::string, int> vocab_by_bytes;  // raw bytes -> id, for ignore_merges
  int byte_id[256];                                   // vocab id of each byte's alphabet character (-1: absent)
  std::vector<int> byte_fallback_ids[256];            // <0xNN> ids of the character's UTF-8 bytes (empty: none)
  int unk_model_id = -1;
  PairMap merges;
  std::vector<BpeAddedToken> added_sorted;  // matcher indices refer to this
  AddedMatcher raw_matcher, normalized_matcher;
  struct Step {
    BpePreTokenizer::Kind kind;
    Regex regex;  // Split; ByteLevel with use_regex (GPT-2's pattern)
    bool has_regex = false;
    SplitBehavior behavior = SplitBehavior::Isolated;
    bool invert = false, individual_digits = false, add_prefix_space = false;
  };
  std::vector<Step> steps;

  // The word cache: raw bytes of a pre-token -> its ids (words up to kCacheWordBytes, kCacheEntries at most, so
  // it never holds more than a few MB).
  static constexpr size_t kCacheWordBytes = 128, kCacheEntries = 1 << 16;
  mutable std::shared_mutex cache_mu;
  mutable std::unordered_map<std::string, std::vector<int>> cache;

  void build();
  void encode(std::string_view text, std::vector<int>& out) const;
  void encode_plain(std::string_view raw, std::vector<int>& out) const;
  void encode_normalized(std::string& buf, std::vector<int>& out) const;
  void bpe_word(std::string_view word, std::vector<int>& out) const;
  void merge_word(std::string_view word, std::vector<int>& out) const;
  // tokenizers' AddedVocabulary::find_matches: (begin, end, added index or -1) covering s.
  struct Cut {
    size_t b, e;
    int added;
  };
  void find_added(std::string_view s, const AddedMatcher& m, std::vector<Cut>& cuts) const;
  [[noreturn]] void bad(const std::string& what, const std::string& hint = "") const { fail(Location{spec.where}, what, hint); }
};

void BpeTokenizer::Impl::build() {
  const ByteAlphabet& a = alphabet();
  if (spec.vocab.empty()) bad("the vocabulary is empty");
  if (spec.vocab.size() >= (1u << 30)) bad("the vocabulary has " + std::to_string(spec.vocab.size()) + " entries");
  n_vocab = static_cast<int>(spec.vocab.size());
  vocab_ids.reserve(spec.vocab.size());
  for (int id = 0; id < n_vocab; ++id) {
    const auto [it, fresh] = vocab_ids.emplace(spec.vocab[id], id);
    if (!fresh)
      bad("vocabulary entry " + std::to_string(id) + " ('" + spec.vocab[id] + "') repeats entry " + std::to_string(it->second),
          "every token string may appear once");
  }

  // Added tokens: ids in the vocabulary (same string) or after it, each id and content once.
  const size_t id_limit = spec.vocab.size() + spec.added.size();
  n_ids = n_vocab;
  for (const BpeAddedToken& t : spec.added) {
    if (t.content.empty()) bad("an added token (id " + std::to_string(t.id) + ") has empty content");
    if (t.id < 0 || static_cast<size_t>(t.id) >= id_limit)
      bad("added token '" + t.content + "' has id " + std::to_string(t.id) + ", outside 0.." + std::to_string(id_limit - 1),
          "added tokens take vocabulary ids or the ids right after the vocabulary");
    if (t.id < n_vocab && spec.vocab[t.id] != t.content)
      bad("added token '" + t.content + "' has id " + std::to_string(t.id) + ", which is the vocabulary's '" +
          spec.vocab[t.id] + "'");
    if (t.id >= n_vocab) {
      if (const auto it = vocab_ids.find(t.content); it != vocab_ids.end())
        bad("added token '" + t.content + "' has id " + std::to_string(t.id) + " but is the vocabulary's entry " +
            std::to_string(it->second));
    }
    n_ids = std::max(n_ids, t.id + 1);
  }
  pieces.assign(n_ids, "");
  bytes.assign(n_ids, "");
  flags.assign(n_ids, 0);
  for (int id = 0; id < n_vocab; ++id) pieces[id] = spec.vocab[id];
  added_sorted = spec.added;
  std::sort(added_sorted.begin(), added_sorted.end(), [](const auto& x, const auto& y) { return x.id < y.id; });
  for (size_t i = 0; i < added_sorted.size(); ++i) {
    const BpeAddedToken& t = added_sorted[i];
    if (flags[t.id] & kAdded) bad("two added tokens have id " + std::to_string(t.id));
    if (!added_ids.emplace(t.content, t.id).second) bad("added token '" + t.content + "' appears twice");
    flags[t.id] = kAdded | (t.special ? kSpecial : 0);
    pieces[t.id] = t.content;
    if (t.normalized) {
      std::string pattern;
      if (spec.nfc) {
        const auto* s = reinterpret_cast<const unsigned char*>(t.content.data());
        bool valid = true;
        for (size_t k = 0; k < t.content.size() && valid;) {
          char32_t cp;
          const int len = utf8_decode(s, t.content.size(), k, &cp);
          valid = len > 0;
          k += std::max(len, 1);
        }
        if (!valid) bad("added token '" + t.content + "' is not valid UTF-8");
        append_nfc(t.content, pattern);
      } else {
        pattern = t.content;
      }
      if (!pattern.empty()) normalized_matcher.add(pattern, static_cast<int>(i));
    } else {
      raw_matcher.add(t.content, static_cast<int>(i));
    }
  }
  for (int id = 0; id < n_ids; ++id) bytes[id] = byte_level_decode(pieces[id]);

  // The initial symbols: each byte's alphabet character, or the byte fallback / unknown token.
  for (int b = 0; b < 256; ++b) {
    const auto it = vocab_ids.find(a.byte_str[b]);
    byte_id[b] = it == vocab_ids.end() ? -1 : it->second;
    if (spec.byte_fallback) {
      std::vector<int> ids;
      for (unsigned char u : a.byte_str[b]) {
        char name[8];
        std::snprintf(name, sizeof(name), "<0x%02X>", u);
        const auto f = vocab_ids.find(name);
        if (f == vocab_ids.end()) {
          ids.clear();
          break;
        }
        ids.push_back(f->second);
      }
      byte_fallback_ids[b] = ids;
    }
  }
  if (!spec.unk_token.empty()) {
    const auto it = vocab_ids.find(spec.unk_token);
    if (it == vocab_ids.end()) bad("the unknown token '" + spec.unk_token + "' is not in the vocabulary");
    unk_model_id = it->second;
  }
  if (spec.ignore_merges) {
    for (int id = 0; id < n_vocab; ++id) {
      bool in_alphabet = true;
      const auto* s = reinterpret_cast<const unsigned char*>(spec.vocab[id].data());
      for (size_t k = 0; k < spec.vocab[id].size() && in_alphabet;) {
        char32_t cp;
        const int len = utf8_decode(s, spec.vocab[id].size(), k, &cp);
        in_alphabet = len > 0 && cp < 324 && a.cp_byte[cp] >= 0;
        k += std::max(len, 1);
      }
      if (in_alphabet) vocab_by_bytes.emplace(bytes[id], id);
    }
  }

  // Merges: both halves and their concatenation are vocabulary entries; each pair once.
  merges.reserve(spec.merges.size());
  for (size_t r = 0; r < spec.merges.size(); ++r) {
    const auto& [x, y] = spec.merges[r];
    const std::string name = "merge " + std::to_string(r) + " ('" + x + " " + y + "')";
    if (x.empty() || y.empty()) bad(name + " has an empty half");
    const auto ix = vocab_ids.find(x), iy = vocab_ids.find(y), ixy = vocab_ids.find(x + y);
    if (ix == vocab_ids.end()) bad(name + " names '" + x + "', which is not in the vocabulary");
    if (iy == vocab_ids.end()) bad(name + " names '" + y + "', which is not in the vocabulary");
    if (ixy == vocab_ids.end()) bad(name + " makes '" + x + y + "', which is not in the vocabulary");
    int earlier = 0;
    if (!merges.insert(ix->second, iy->second, static_cast<int>(r), ixy->second, &earlier))
      bad(name + " repeats merge " + std::to_string(earlier), "each pair may be merged once");
  }

  // Pre-tokenizer steps.
  if (spec.pre.empty() || spec.pre.back().kind != BpePreTokenizer::Kind::ByteLevel)
    bad("the pre-tokenizer does not end with ByteLevel, so this is not a byte-level BPE",
        "russ reads byte-level BPE tokenizers (GPT-2, Llama 3, Qwen2/3, SmolLM2)");
  for (size_t i = 0; i < spec.pre.size(); ++i) {
    const BpePreTokenizer& p = spec.pre[i];
    const std::string field = "/pre_tokenizer/" + std::to_string(i);
    if (p.kind == BpePreTokenizer::Kind::ByteLevel && i + 1 != spec.pre.size())
      bad("a ByteLevel pre-tokenizer step is not the last one", "ByteLevel must come after every Split/Digits step");
    Step s;
    s.kind = p.kind;
    s.behavior = p.behavior;
    s.invert = p.invert;
    s.individual_digits = p.individual_digits;
    s.add_prefix_space = p.add_prefix_space;
    if (p.kind == BpePreTokenizer::Kind::Split) {
      s.regex = Regex(p.pattern, !p.pattern_is_regex, spec.where, field);
      s.has_regex = true;
    } else if (p.kind == BpePreTokenizer::Kind::ByteLevel && p.use_regex) {
      s.regex = Regex(kGpt2Pattern, false, spec.where, field);
      s.has_regex = true;
    }
    steps.push_back(std::move(s));
  }

  for (const auto& [name, id] : {std::pair<const char*, int>{"bos", spec.bos_id}, {"eos", spec.eos_id},
                                 {"pad", spec.pad_id}, {"unk", spec.unk_id}})
    if (id < -1 || id >= n_ids)
      bad(std::string(name) + " token id " + std::to_string(id) + " is outside the vocabulary (size " +
          std::to_string(n_ids) + ")");
  if (spec.add_bos && spec.bos_id < 0) bad("add_bos is set but there is no bos token");
  if (spec.add_eos && spec.eos_id < 0) bad("add_eos is set but there is no eos token");
}

void BpeTokenizer::Impl::find_added(std::string_view s, const AddedMatcher& m, std::vector<Cut>& cuts) const {
  cuts.clear();
  const auto* u = reinterpret_cast<const unsigned char*>(s.data());
  size_t start_offset = 0;
  m.for_each_match(s, [&](size_t b, size_t e, int index) {
    const BpeAddedToken& t = added_sorted[index];
    size_t start = b, stop = e;
    if (t.single_word) {
      const bool start_space = start == 0 || !is_word_cp(utf8_last(u, start));
      char32_t cp = 0;
      const bool stop_space = stop == s.size() || utf8_decode(u, s.size(), stop, &cp) == 0 || !is_word_cp(cp);
      if (!start_space || !stop_space) return;
    }
    if (t.lstrip) {  // the whitespace before it, unless an earlier match took it
      size_t p = start;
      for (long c; p > 0 && is_space_cp(c = utf8_last(u, p));) p -= utf8_length(static_cast<char32_t>(c));
      start = std::max(p, start_offset);
    }
    if (t.rstrip) {
      while (stop < s.size()) {
        char32_t cp;
        const int len = utf8_decode(u, s.size(), stop, &cp);
        if (len == 0 || !is_space_cp(cp)) break;
        stop += len;
      }
    }
    if (start_offset < start) cuts.push_back({start_offset, start, -1});
    cuts.push_back({start, stop, index});
    start_offset = stop;
  });
  if (start_offset < s.size()) cuts.push_back({start_offset, s.size(), -1});
}

void BpeTokenizer::Impl::encode(std::string_view text, std::vector<int>& out) const {
  std::vector<Cut> cuts;
  find_added(text, raw_matcher, cuts);
  for (const Cut& c : cuts) {
    if (c.e <= c.b) continue;
    if (c.added >= 0) out.push_back(added_sorted[c.added].id);
    else encode_plain(text.substr(c.b, c.e - c.b), out);
  }
}

// A piece between raw added tokens: valid UTF-8 runs are normalised, split on normalised added tokens and
// pre-tokenized; each run of invalid bytes is a word of its own.
void BpeTokenizer::Impl::encode_plain(std::string_view raw, std::vector<int>& out) const {
  const auto* u = reinterpret_cast<const unsigned char*>(raw.data());
  std::string buf;
  std::vector<Cut> cuts;
  size_t i = 0;
  while (i < raw.size()) {
    size_t j = i;
    char32_t cp;
    while (j < raw.size()) {
      const int len = utf8_decode(u, raw.size(), j, &cp);
      if (len == 0) break;
      j += len;
    }
    if (j > i) {
      const std::string_view valid = raw.substr(i, j - i);
      buf.clear();
      if (spec.nfc) append_nfc(valid, buf);
      else buf.assign(valid);
      if (normalized_matcher.empty()) {
        encode_normalized(buf, out);
      } else {
        const std::string normalized = buf;
        find_added(normalized, normalized_matcher, cuts);
        for (const Cut& c : cuts) {
          if (c.e <= c.b) continue;
          if (c.added >= 0) {
            out.push_back(added_sorted[c.added].id);
          } else {
            buf.assign(normalized, c.b, c.e - c.b);
            encode_normalized(buf, out);
          }
        }
      }
    }
    size_t k = j;
    while (k < raw.size() && utf8_decode(u, raw.size(), k, &cp) == 0) ++k;
    if (k > j) bpe_word(raw.substr(j, k - j), out);
    i = k;
  }
}

// The pre-tokenizer steps over a normalised, valid UTF-8 piece, then BPE on every resulting word. Pieces are
// spans of buf; ByteLevel's prefix space appends the spaced copy to buf.
void BpeTokenizer::Impl::encode_normalized(std::string& buf, std::vector<int>& out) const {
  if (buf.empty()) return;
  std::vector<Span> spans{{0, static_cast<uint32_t>(buf.size())}}, next;
  std::vector<Segment> segs;
  std::vector<std::pair<size_t, size_t>> matches;
  for (const Step& step : steps) {
    next.clear();
    for (Span sp : spans) {
      if (step.kind == BpePreTokenizer::Kind::ByteLevel) {
        if (step.add_prefix_space && buf[sp.b] != ' ') {
          const std::string spaced = " " + buf.substr(sp.b, sp.e - sp.b);
          const auto b = static_cast<uint32_t>(buf.size());
          buf += spaced;
          sp = {b, static_cast<uint32_t>(buf.size())};
        }
        if (!step.has_regex) {
          next.push_back(sp);
          continue;
        }
      }
      matches.clear();
      if (step.kind == BpePreTokenizer::Kind::Digits) {
        const auto* u = reinterpret_cast<const unsigned char*>(buf.data() + sp.b);
        const size_t n = sp.e - sp.b;
        for (size_t k = 0; k < n;) {
          char32_t cp;
          const int len = std::max(1, utf8_decode(u, n, k, &cp));
          if (is_numeric_cp(cp)) matches.push_back({k, k + len});
          k += len;
        }
      } else {
        step.regex.for_each_match(buf.data() + sp.b, sp.e - sp.b, [&](size_t b, size_t e) { matches.push_back({b, e}); });
      }
      segments_from_matches(sp.b, sp.e, matches, step.invert, segs);
      const SplitBehavior behavior = step.kind == BpePreTokenizer::Kind::Digits
                                         ? (step.individual_digits ? SplitBehavior::Isolated : SplitBehavior::Contiguous)
                                         : step.kind == BpePreTokenizer::Kind::ByteLevel ? SplitBehavior::Isolated
                                                                                         : step.behavior;
      pieces_by_behavior(segs, behavior, next);
    }
    spans.swap(next);
  }
  for (const Span& sp : spans) bpe_word(std::string_view(buf.data() + sp.b, sp.e - sp.b), out);
}

void BpeTokenizer::Impl::bpe_word(std::string_view word, std::vector<int>& out) const {
  if (word.empty()) return;
  if (spec.ignore_merges) {
    if (const auto it = vocab_by_bytes.find(std::string(word)); it != vocab_by_bytes.end()) {
      out.push_back(it->second);
      return;
    }
  }
  if (word.size() == 1 && byte_id[static_cast<unsigned char>(word[0])] >= 0) {
    out.push_back(byte_id[static_cast<unsigned char>(word[0])]);
    return;
  }
  const bool cacheable = word.size() <= kCacheWordBytes;
  std::string key;
  if (cacheable) {
    key.assign(word);
    std::shared_lock<std::shared_mutex> lock(cache_mu);
    if (const auto it = cache.find(key); it != cache.end()) {
      out.insert(out.end(), it->second.begin(), it->second.end());
      return;
    }
  }
  const size_t before = out.size();
  merge_word(word, out);
  if (cacheable) {
    std::unique_lock<std::shared_mutex> lock(cache_mu);
    if (cache.size() < kCacheEntries) cache.emplace(std::move(key), std::vector<int>(out.begin() + before, out.end()));
  }
}

// tokenizers' BPE::merge_word + Word::merge_all: the characters' ids (byte fallback / unknown token for the
// missing ones), then repeatedly the lowest-ranked adjacent pair, leftmost first, through a heap of candidates.
void BpeTokenizer::Impl::merge_word(std::string_view word, std::vector<int>& out) const {
  struct Symbol {
    int id, prev, next;
    bool alive;
  };
  std::vector<Symbol> sym;
  sym.reserve(word.size());
  auto add = [&](int id) {
    const int n = static_cast<int>(sym.size());
    if (n > 0) sym[n - 1].next = n;
    sym.push_back({id, n - 1, -1, true});
  };
  int pending_unk = -1;  // an unknown token not yet added (fuse_unk folds a run of them into one)
  for (unsigned char b : word) {
    if (byte_id[b] >= 0) {
      if (pending_unk >= 0) add(pending_unk), pending_unk = -1;
      add(byte_id[b]);
      continue;
    }
    if (!byte_fallback_ids[b].empty()) {  // as tokenizers: the fallback bytes go in without flushing a pending unk
      for (int id : byte_fallback_ids[b]) add(id);
      continue;
    }
    if (unk_model_id >= 0) {
      if (pending_unk >= 0 && !spec.fuse_unk) add(pending_unk);
      pending_unk = unk_model_id;
    }
  }
  if (pending_unk >= 0) add(pending_unk);

  struct Candidate {
    int rank, pos, left, right;  // the pair (left, right) of ids starting at symbol `pos`
    bool operator<(const Candidate& o) const { return rank != o.rank ? rank > o.rank : pos > o.pos; }
  };
  std::vector<Candidate> heap;
  auto push = [&](int pos) {
    const int nx = sym[pos].next;
    if (nx < 0) return;
    int rank = 0, merged = 0;
    if (merges.find(sym[pos].id, sym[nx].id, &rank, &merged)) {
      heap.push_back({rank, pos, sym[pos].id, sym[nx].id});
      std::push_heap(heap.begin(), heap.end());
    }
  };
  for (int i = 0; i + 1 < static_cast<int>(sym.size()); ++i) push(i);
  while (!heap.empty()) {
    std::pop_heap(heap.begin(), heap.end());
    const Candidate top = heap.back();
    heap.pop_back();
    Symbol& s = sym[top.pos];
    if (!s.alive || s.next < 0) continue;
    Symbol& r = sym[s.next];
    if (s.id != top.left || r.id != top.right) continue;  // stale: one side has merged since
    int rank = 0, merged = 0;
    merges.find(s.id, r.id, &rank, &merged);
    s.id = merged;
    r.alive = false;
    s.next = r.next;
    if (r.next >= 0) sym[r.next].prev = top.pos;
    if (s.prev >= 0) push(s.prev);
    push(top.pos);
  }
  for (const Symbol& s : sym)
    if (s.alive) out.push_back(s.id);
}

// ---------------------------------------------------------------------------------------------------------------

BpeTokenizer::BpeTokenizer(BpeSpec spec) : impl_(std::make_unique<Impl>()) {
  impl_->spec = std::move(spec);
  if (impl_->spec.where.empty()) impl_->spec.where = "<byte-level BPE>";
  impl_->build();
}
BpeTokenizer::~BpeTokenizer() = default;
BpeTokenizer::BpeTokenizer(BpeTokenizer&&) noexcept = default;
BpeTokenizer& BpeTokenizer::operator=(BpeTokenizer&&) noexcept = default;

std::vector<int> BpeTokenizer::encode(std::string_view text, bool add_special) const {
  std::vector<int> ids;
  ids.reserve(text.size() / 3 + 4);
  if (add_special && impl_->spec.add_bos) ids.push_back(impl_->spec.bos_id);
  impl_->encode(text, ids);
  if (add_special && impl_->spec.add_eos) ids.push_back(impl_->spec.eos_id);
  return ids;
}

std::vector<std::string> BpeTokenizer::encode_pieces(std::string_view text) const {
  std::vector<std::string> out;
  for (int id : encode(text)) out.push_back(impl_->pieces[id]);
  return out;
}

std::string BpeTokenizer::decode(const std::vector<int>& ids) const {
  std::string out;
  for (int id : ids) {
    if (id < 0 || id >= impl_->n_ids)
      fail(Location{impl_->spec.where}, "token id " + std::to_string(id) + " is outside the vocabulary (size " +
                                            std::to_string(impl_->n_ids) + ")");
    out += impl_->bytes[id];
  }
  return out;
}

int BpeTokenizer::vocab_size() const { return impl_->n_ids; }
int BpeTokenizer::piece_to_id(const std::string& piece) const {
  if (const auto it = impl_->added_ids.find(piece); it != impl_->added_ids.end()) return it->second;
  if (const auto it = impl_->vocab_ids.find(piece); it != impl_->vocab_ids.end()) return it->second;
  return -1;
}
const std::string& BpeTokenizer::id_to_piece(int id) const {
  static const std::string none;
  return id >= 0 && id < impl_->n_ids ? impl_->pieces[id] : none;
}
const std::string& BpeTokenizer::token_bytes(int id) const {
  static const std::string none;
  return id >= 0 && id < impl_->n_ids ? impl_->bytes[id] : none;
}
bool BpeTokenizer::is_special(int id) const { return id >= 0 && id < impl_->n_ids && (impl_->flags[id] & Impl::kSpecial); }
bool BpeTokenizer::is_added(int id) const { return id >= 0 && id < impl_->n_ids && (impl_->flags[id] & Impl::kAdded); }
int BpeTokenizer::bos_id() const { return impl_->spec.bos_id; }
int BpeTokenizer::eos_id() const { return impl_->spec.eos_id; }
int BpeTokenizer::pad_id() const { return impl_->spec.pad_id; }
int BpeTokenizer::unk_id() const { return impl_->spec.unk_id; }
const BpeSpec& BpeTokenizer::spec() const { return impl_->spec; }

}  // namespace russ::model
