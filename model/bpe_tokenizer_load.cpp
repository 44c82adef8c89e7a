// Where a BpeSpec comes from and goes to: Hugging Face tokenizer.json (+ tokenizer_config.json) read with a nesting
// limit and every field type-checked, GGUF tokenizer.ggml.* metadata with llama.cpp's pre-tokenizer table, and the
// tokenizer.json / tokenizer_config.json writers. Every refusal is a russ::Error naming the file and the field.
#include <algorithm>
#include <map>
#include <unordered_map>

#include <nlohmann/json.hpp>

#include "common/error.h"
#include "common/files.h"
#include "common/json_util.h"
#include "model/bpe_tokenizer.h"
#include "model/gguf.h"

namespace russ::model {
namespace {

using nlohmann::json;

// ---------------------------------------------------------------------------------------------------------------
// JSON reading

Location location_at(const std::string& text, size_t byte, const std::string& where) {
  int line = 1, col = 1;
  for (size_t i = 0; i < byte && i < text.size(); ++i) {
    if (text[i] == '\n') ++line, col = 1;
    else ++col;
  }
  return Location{where, line, col, ""};
}

// Depth- and number-checked (json_try_parse) before nlohmann builds the document.
json parse_json(const std::string& text, const std::string& where) {
  json doc;
  std::string error;
  size_t offset = 0;
  if (!json_try_parse(text, doc, error, &offset))
    fail(location_at(text, offset, where), "invalid JSON: " + error, "the file is truncated, nested absurdly deep or not JSON");
  return doc;
}

// Typed access to a document with errors that name the file and the JSON pointer.
struct Reader {
  std::string where;

  [[noreturn]] void bad(const std::string& ptr, const std::string& what, const std::string& hint = "") const {
    fail(Location{where, 0, 0, ptr}, what, hint);
  }
  void want(const json& v, bool ok, const std::string& ptr, const char* type) const {
    if (!ok) bad(ptr, std::string("expected ") + type + ", found " + json_type_name(v));
  }
  const json& object(const json& v, const std::string& ptr) const {
    want(v, v.is_object(), ptr, "an object");
    return v;
  }
  const json& array(const json& v, const std::string& ptr) const {
    want(v, v.is_array(), ptr, "an array");
    return v;
  }
  std::string string(const json& v, const std::string& ptr) const {
    want(v, v.is_string(), ptr, "a string");
    return v.get<std::string>();
  }
  // A member, or null when absent.
  const json& member(const json& obj, const char* key) const {
    static const json null;
    const auto it = obj.find(key);
    return it == obj.end() ? null : *it;
  }
  bool flag(const json& obj, const std::string& ptr, const char* key, bool fallback) const {
    const json& v = member(obj, key);
    if (v.is_null()) return fallback;
    want(v, v.is_boolean(), ptr + "/" + key, "a boolean");
    return v.get<bool>();
  }
  int64_t integer(const json& v, const std::string& ptr) const {
    want(v, v.is_number_integer(), ptr, "an integer");
    return v.is_number_unsigned() ? static_cast<int64_t>(std::min<uint64_t>(v.get<uint64_t>(), INT64_MAX)) : v.get<int64_t>();
  }
  std::string type_of(const json& obj, const std::string& ptr) const {
    object(obj, ptr);
    const json& t = member(obj, "type");
    if (t.is_null()) bad(ptr, "has no \"type\"");
    return string(t, ptr + "/type");
  }
};

// Valid UTF-8 as Rust's str requires (no overlongs, surrogates or values above U+10FFFF).
bool valid_utf8(const std::string& s) {
  const auto* u = reinterpret_cast<const unsigned char*>(s.data());
  for (size_t i = 0; i < s.size();) {
    const unsigned char c = u[i];
    int len;
    uint32_t v;
    if (c < 0x80) len = 1, v = c;
    else if ((c & 0xE0) == 0xC0) len = 2, v = c & 0x1F;
    else if ((c & 0xF0) == 0xE0) len = 3, v = c & 0x0F;
    else if ((c & 0xF8) == 0xF0) len = 4, v = c & 0x07;
    else return false;
    if (i + len > s.size()) return false;
    for (int k = 1; k < len; ++k) {
      if ((u[i + k] & 0xC0) != 0x80) return false;
      v = (v << 6) | (u[i + k] & 0x3F);
    }
    static const uint32_t min[] = {0, 0, 0x80, 0x800, 0x10000};
    if (v < min[len] || v > 0x10FFFF || (v >= 0xD800 && v <= 0xDFFF)) return false;
    i += len;
  }
  return true;
}

std::string ptr_at(const std::string& ptr, size_t i) { return ptr + "/" + std::to_string(i); }

const std::map<std::string, SplitBehavior>& behaviors() {
  static const std::map<std::string, SplitBehavior> m = {{"Removed", SplitBehavior::Removed},
                                                          {"Isolated", SplitBehavior::Isolated},
                                                          {"MergedWithPrevious", SplitBehavior::MergedWithPrevious},
                                                          {"MergedWithNext", SplitBehavior::MergedWithNext},
                                                          {"Contiguous", SplitBehavior::Contiguous}};
  return m;
}
std::string behavior_name(SplitBehavior b) {
  for (const auto& [name, v] : behaviors())
    if (v == b) return name;
  return "Isolated";
}

void read_normalizer(const Reader& r, const json& n, const std::string& ptr, BpeSpec& spec) {
  if (n.is_null()) return;
  const std::string type = r.type_of(n, ptr);
  if (type == "NFC") {
    spec.nfc = true;
  } else if (type == "Sequence") {
    const json& list = r.array(r.member(n, "normalizers"), ptr + "/normalizers");
    for (size_t i = 0; i < list.size(); ++i) read_normalizer(r, list[i], ptr_at(ptr + "/normalizers", i), spec);
  } else {
    r.bad(ptr + "/type", "normalizer type '" + type + "' is not supported",
          "byte-level BPE tokenizers use NFC or no normalizer");
  }
}

void read_pre_tokenizer(const Reader& r, const json& p, const std::string& ptr, BpeSpec& spec) {
  if (p.is_null()) return;
  const std::string type = r.type_of(p, ptr);
  BpePreTokenizer step;
  if (type == "Sequence") {
    const json& list = r.array(r.member(p, "pretokenizers"), ptr + "/pretokenizers");
    for (size_t i = 0; i < list.size(); ++i) read_pre_tokenizer(r, list[i], ptr_at(ptr + "/pretokenizers", i), spec);
    return;
  }
  if (type == "ByteLevel") {
    step.kind = BpePreTokenizer::Kind::ByteLevel;
    step.add_prefix_space = r.flag(p, ptr, "add_prefix_space", true);
    step.trim_offsets = r.flag(p, ptr, "trim_offsets", true);
    step.use_regex = r.flag(p, ptr, "use_regex", true);
  } else if (type == "Split") {
    step.kind = BpePreTokenizer::Kind::Split;
    const json& pattern = r.object(r.member(p, "pattern"), ptr + "/pattern");
    if (pattern.size() != 1 || !(pattern.contains("Regex") || pattern.contains("String")))
      r.bad(ptr + "/pattern", "a Split pattern is {\"Regex\": …} or {\"String\": …}");
    step.pattern_is_regex = pattern.contains("Regex");
    step.pattern = r.string(pattern.begin().value(), ptr + "/pattern/" + pattern.begin().key());
    const std::string behavior = r.string(r.member(p, "behavior"), ptr + "/behavior");
    const auto it = behaviors().find(behavior);
    if (it == behaviors().end())
      r.bad(ptr + "/behavior", "unknown Split behavior '" + behavior + "'",
            "one of Removed, Isolated, MergedWithPrevious, MergedWithNext, Contiguous");
    step.behavior = it->second;
    step.invert = r.flag(p, ptr, "invert", false);
  } else if (type == "Digits") {
    step.kind = BpePreTokenizer::Kind::Digits;
    step.individual_digits = r.flag(p, ptr, "individual_digits", false);
  } else {
    r.bad(ptr + "/type", "pre-tokenizer type '" + type + "' is not supported",
          "byte-level BPE tokenizers use Split, Digits and ByteLevel");
  }
  spec.pre.push_back(step);
}

// What `add_special_tokens=True` adds: a special token before and/or after the text.
struct SpecialFrame {
  int bos = -1, eos = -1;
};

int template_special(const Reader& r, const json& processor, const std::string& name, const std::string& ptr) {
  const json& specials = r.object(r.member(processor, "special_tokens"), ptr + "/special_tokens");
  const json& entry = r.member(specials, name.c_str());
  if (entry.is_null()) r.bad(ptr + "/special_tokens", "the template names '" + name + "', which special_tokens lacks");
  const json& ids = r.array(r.member(r.object(entry, ptr + "/special_tokens/" + name), "ids"),
                            ptr + "/special_tokens/" + name + "/ids");
  if (ids.size() != 1) r.bad(ptr + "/special_tokens/" + name + "/ids", "a template token with several ids is not supported");
  return static_cast<int>(r.integer(ids[0], ptr + "/special_tokens/" + name + "/ids/0"));
}

void read_post_processor(const Reader& r, const json& p, const std::string& ptr, SpecialFrame& frame) {
  if (p.is_null()) return;
  const std::string type = r.type_of(p, ptr);
  if (type == "ByteLevel") return;
  if (type == "Sequence") {
    const json& list = r.array(r.member(p, "processors"), ptr + "/processors");
    for (size_t i = 0; i < list.size(); ++i) read_post_processor(r, list[i], ptr_at(ptr + "/processors", i), frame);
    return;
  }
  if (type == "TemplateProcessing") {
    const json& single = r.array(r.member(p, "single"), ptr + "/single");
    bool seen_sequence = false;
    for (size_t i = 0; i < single.size(); ++i) {
      const std::string at = ptr_at(ptr + "/single", i);
      const json& item = r.object(single[i], at);
      if (item.contains("Sequence")) {
        if (seen_sequence) r.bad(at, "the template holds the sequence twice");
        seen_sequence = true;
        continue;
      }
      const json& special = r.object(r.member(item, "SpecialToken"), at + "/SpecialToken");
      const int id = template_special(r, p, r.string(r.member(special, "id"), at + "/SpecialToken/id"), ptr);
      int& slot = seen_sequence ? frame.eos : frame.bos;
      if (slot >= 0) r.bad(at, "a template with several special tokens on one side of the text is not supported");
      slot = id;
    }
    return;
  }
  if (type == "RobertaProcessing" || type == "BertProcessing") {
    auto token_id = [&](const char* key) {
      const json& pair = r.array(r.member(p, key), ptr + "/" + key);
      if (pair.size() != 2) r.bad(ptr + "/" + key, "expected [token, id]");
      return static_cast<int>(r.integer(pair[1], ptr + "/" + key + "/1"));
    };
    frame.bos = token_id("cls");
    frame.eos = token_id("sep");
    return;
  }
  r.bad(ptr + "/type", "post-processor type '" + type + "' is not supported",
        "ByteLevel, TemplateProcessing, RobertaProcessing, BertProcessing or a Sequence of them");
}

void read_decoder(const Reader& r, const json& d, const std::string& ptr) {
  if (d.is_null())
    r.bad(ptr, "the tokenizer has no decoder", "byte-level BPE needs the ByteLevel decoder to map tokens back to bytes");
  const std::string type = r.type_of(d, ptr);
  if (type == "ByteLevel") return;
  if (type == "Sequence") {
    const json& list = r.array(r.member(d, "decoders"), ptr + "/decoders");
    if (list.size() == 1) return read_decoder(r, list[0], ptr_at(ptr + "/decoders", 0));
  }
  r.bad(ptr + "/type", "decoder type '" + type + "' is not supported", "byte-level BPE decodes with ByteLevel alone");
}

void read_model(const Reader& r, const json& m, BpeSpec& spec) {
  const std::string ptr = "/model";
  r.object(m, ptr);
  const json& type = r.member(m, "type");
  if (!type.is_null() && r.string(type, ptr + "/type") != "BPE")
    r.bad(ptr + "/type", "model type '" + type.get<std::string>() + "' is not BPE",
          "russ reads byte-level BPE tokenizer.json files (WordPiece, Unigram and WordLevel are not supported)");
  const json& dropout = r.member(m, "dropout");
  if (!dropout.is_null()) {
    r.want(dropout, dropout.is_number(), ptr + "/dropout", "a number");
    if (dropout.get<double>() != 0.0) r.bad(ptr + "/dropout", "BPE dropout is not supported", "set it to null");
  }
  for (const char* key : {"continuing_subword_prefix", "end_of_word_suffix"}) {
    const json& v = r.member(m, key);
    if (!v.is_null() && !r.string(v, ptr + "/" + key).empty())
      r.bad(ptr + "/" + key, std::string(key) + " is not supported by byte-level BPE", "set it to null");
  }
  const json& unk = r.member(m, "unk_token");
  if (!unk.is_null()) spec.unk_token = r.string(unk, ptr + "/unk_token");
  spec.fuse_unk = r.flag(m, ptr, "fuse_unk", false);
  spec.byte_fallback = r.flag(m, ptr, "byte_fallback", false);
  spec.ignore_merges = r.flag(m, ptr, "ignore_merges", false);

  const json& vocab = r.object(r.member(m, "vocab"), ptr + "/vocab");
  const size_t n = vocab.size();
  spec.vocab.assign(n, "");
  std::vector<char> seen(n, 0);
  for (auto it = vocab.begin(); it != vocab.end(); ++it) {
    const std::string at = ptr + "/vocab/" + it.key();
    const int64_t id = r.integer(it.value(), at);
    if (id < 0 || static_cast<size_t>(id) >= n)
      r.bad(at, "vocabulary id " + std::to_string(id) + " is outside 0.." + std::to_string(n - 1),
            "the vocabulary's ids must be 0..N-1");
    if (seen[id]) r.bad(at, "vocabulary id " + std::to_string(id) + " is given to two tokens");
    seen[id] = 1;
    spec.vocab[id] = it.key();
  }
  const json& merges = r.array(r.member(m, "merges"), ptr + "/merges");
  spec.merges.reserve(merges.size());
  for (size_t i = 0; i < merges.size(); ++i) {
    const std::string at = ptr_at(ptr + "/merges", i);
    const json& item = merges[i];
    if (item.is_string()) {
      const std::string s = item.get<std::string>();
      const size_t sp = s.find(' ');
      if (sp == std::string::npos || s.find(' ', sp + 1) != std::string::npos)
        r.bad(at, "merge '" + s + "' is not two tokens separated by one space");
      spec.merges.emplace_back(s.substr(0, sp), s.substr(sp + 1));
    } else {
      r.want(item, item.is_array() && item.size() == 2, at, "a merge (\"a b\" or [\"a\", \"b\"])");
      spec.merges.emplace_back(r.string(item[0], at + "/0"), r.string(item[1], at + "/1"));
    }
  }
}

// tokenizers gives each added token (in file order) its vocabulary id when its content is a vocabulary entry,
// else the next id after the vocabulary and the added tokens so far; a file whose ids say otherwise would make
// `tokenizers` and russ disagree, so it is refused.
void read_added_tokens(const Reader& r, const json& list, BpeSpec& spec) {
  if (list.is_null()) return;
  r.array(list, "/added_tokens");
  std::unordered_map<std::string, int> vocab_ids;  // only the added contents' entries
  for (const json& t : list)
    if (t.is_object() && t.contains("content") && t["content"].is_string()) vocab_ids.emplace(t["content"].get<std::string>(), -1);
  for (size_t i = 0; i < spec.vocab.size(); ++i)
    if (const auto it = vocab_ids.find(spec.vocab[i]); it != vocab_ids.end()) it->second = static_cast<int>(i);
  std::unordered_map<std::string, int> given;
  int64_t max_added = -1;
  for (size_t i = 0; i < list.size(); ++i) {
    const std::string at = ptr_at("/added_tokens", i);
    const json& t = r.object(list[i], at);
    BpeAddedToken a;
    a.content = r.string(r.member(t, "content"), at + "/content");
    const int64_t id = r.integer(r.member(t, "id"), at + "/id");
    a.special = r.flag(t, at, "special", false);
    a.lstrip = r.flag(t, at, "lstrip", false);
    a.rstrip = r.flag(t, at, "rstrip", false);
    a.normalized = r.flag(t, at, "normalized", !a.special);
    a.single_word = r.flag(t, at, "single_word", false);
    if (a.content.empty()) r.bad(at + "/content", "an added token has empty content");
    if (given.count(a.content)) r.bad(at + "/content", "added token '" + a.content + "' appears twice");
    int64_t expected;
    if (const auto v = vocab_ids.find(a.content); v != vocab_ids.end() && v->second >= 0) {
      expected = v->second;
    } else {
      const int64_t n = static_cast<int64_t>(spec.vocab.size());
      expected = max_added < 0 ? n : (max_added >= n ? max_added + 1 : n);
    }
    if (id != expected)
      r.bad(at + "/id", "added token '" + a.content + "' has id " + std::to_string(id) + ", but tokenizers gives it " +
                            std::to_string(expected),
            "added tokens take their vocabulary id, or the ids right after the vocabulary in file order");
    a.id = static_cast<int>(expected);
    max_added = std::max(max_added, expected);
    given.emplace(a.content, a.id);
    spec.added.push_back(a);
  }
}

// The id tokenizers' token_to_id gives a content: an added token's first, else the vocabulary's; -1 when absent.
int spec_piece_id(const BpeSpec& spec, const std::string& content) {
  for (const auto& a : spec.added)
    if (a.content == content) return a.id;
  const auto it = std::find(spec.vocab.begin(), spec.vocab.end(), content);
  return it == spec.vocab.end() ? -1 : static_cast<int>(it - spec.vocab.begin());
}

// tokenizer_config.json: bos/eos/pad/unk tokens (a string, an AddedToken object or null).
void read_config(const std::string& text, const std::string& where, BpeSpec& spec) {
  const Reader r{where};
  const json cfg = parse_json(text, where);
  r.object(cfg, "");
  auto token = [&](const char* key, int* id) {
    const json& v = r.member(cfg, key);
    if (v.is_null()) return false;
    const std::string at = std::string("/") + key;
    const std::string content = v.is_object() ? r.string(r.member(v, "content"), at + "/content") : r.string(v, at);
    *id = spec_piece_id(spec, content);
    if (*id < 0) r.bad(at, "'" + content + "' is not a token of the tokenizer");
    return true;
  };
  token("bos_token", &spec.bos_id);
  token("eos_token", &spec.eos_id);
  token("pad_token", &spec.pad_id);
  token("unk_token", &spec.unk_id);
}

// ---------------------------------------------------------------------------------------------------------------
// Writing

json step_json(const BpePreTokenizer& p) {
  switch (p.kind) {
    case BpePreTokenizer::Kind::Split:
      return {{"type", "Split"},
              {"pattern", {{p.pattern_is_regex ? "Regex" : "String", p.pattern}}},
              {"behavior", behavior_name(p.behavior)},
              {"invert", p.invert}};
    case BpePreTokenizer::Kind::Digits:
      return {{"type", "Digits"}, {"individual_digits", p.individual_digits}};
    case BpePreTokenizer::Kind::ByteLevel:
      break;
  }
  return {{"type", "ByteLevel"}, {"add_prefix_space", p.add_prefix_space}, {"trim_offsets", p.trim_offsets},
          {"use_regex", p.use_regex}};
}

json added_json(const BpeAddedToken& t) {
  return {{"content", t.content}, {"single_word", t.single_word}, {"lstrip", t.lstrip},
          {"rstrip", t.rstrip},   {"normalized", t.normalized},   {"special", t.special}};
}

std::string dump(const json& v) { return v.dump(-1, ' ', false, json::error_handler_t::strict); }

}  // namespace

std::string BpeTokenizer::to_tokenizer_json() const {
  const BpeSpec& s = spec();
  std::vector<BpeAddedToken> added = s.added;
  std::sort(added.begin(), added.end(), [](const auto& a, const auto& b) { return a.id < b.id; });
  std::string out = "{\"version\":\"1.0\",\"truncation\":null,\"padding\":null,\"added_tokens\":[";
  for (size_t i = 0; i < added.size(); ++i) {
    json t = added_json(added[i]);
    out += (i ? ",{\"id\":" : "{\"id\":") + std::to_string(added[i].id) + "," + dump(t).substr(1);
  }
  out += "],\"normalizer\":";
  out += s.nfc ? "{\"type\":\"NFC\"}" : "null";
  json pre;
  if (s.pre.size() == 1) {
    pre = step_json(s.pre[0]);
  } else {
    pre = {{"type", "Sequence"}, {"pretokenizers", json::array()}};
    for (const auto& p : s.pre) pre["pretokenizers"].push_back(step_json(p));
  }
  out += ",\"pre_tokenizer\":" + dump(pre);
  json post = {{"type", "ByteLevel"}, {"add_prefix_space", false}, {"trim_offsets", false}, {"use_regex", false}};
  if (s.add_bos || s.add_eos) {
    json single = json::array(), pair = json::array(), specials = json::object();
    auto special = [&](int id, int type_id) {
      const std::string& piece = id_to_piece(id);
      specials[piece] = {{"id", piece}, {"ids", {id}}, {"tokens", {piece}}};
      return json{{"SpecialToken", {{"id", piece}, {"type_id", type_id}}}};
    };
    auto sequence = [](const char* name, int type_id) { return json{{"Sequence", {{"id", name}, {"type_id", type_id}}}}; };
    if (s.add_bos) single.push_back(special(s.bos_id, 0)), pair.push_back(special(s.bos_id, 0));
    single.push_back(sequence("A", 0));
    pair.push_back(sequence("A", 0));
    if (s.add_eos) single.push_back(special(s.eos_id, 0)), pair.push_back(special(s.eos_id, 0));
    if (s.add_bos) pair.push_back(special(s.bos_id, 1));
    pair.push_back(sequence("B", 1));
    if (s.add_eos) pair.push_back(special(s.eos_id, 1));
    post = {{"type", "TemplateProcessing"}, {"single", single}, {"pair", pair}, {"special_tokens", specials}};
  }
  out += ",\"post_processor\":" + dump(post);
  out += ",\"decoder\":{\"type\":\"ByteLevel\",\"add_prefix_space\":true,\"trim_offsets\":true,\"use_regex\":true}";
  out += ",\"model\":{\"type\":\"BPE\",\"dropout\":null,\"unk_token\":";
  out += s.unk_token.empty() ? "null" : dump(json(s.unk_token));
  out += ",\"continuing_subword_prefix\":null,\"end_of_word_suffix\":null,\"fuse_unk\":";
  out += s.fuse_unk ? "true" : "false";
  out += ",\"byte_fallback\":";
  out += s.byte_fallback ? "true" : "false";
  out += ",\"ignore_merges\":";
  out += s.ignore_merges ? "true" : "false";
  out += ",\"vocab\":{";
  for (size_t i = 0; i < s.vocab.size(); ++i) out += (i ? "," : "") + dump(json(s.vocab[i])) + ":" + std::to_string(i);
  out += "},\"merges\":[";
  for (size_t i = 0; i < s.merges.size(); ++i)
    out += (i ? ",[" : "[") + dump(json(s.merges[i].first)) + "," + dump(json(s.merges[i].second)) + "]";
  out += "]}}";
  return out;
}

std::string BpeTokenizer::tokenizer_config_json() const {
  const BpeSpec& s = spec();
  auto token = [&](int id) { return id < 0 ? json() : json(id_to_piece(id)); };
  json decoder = json::object();
  for (const auto& t : s.added) decoder[std::to_string(t.id)] = added_json(t);
  const json cfg = {{"add_bos_token", s.add_bos},
                    {"add_eos_token", s.add_eos},
                    {"added_tokens_decoder", decoder},
                    {"bos_token", token(s.bos_id)},
                    {"eos_token", token(s.eos_id)},
                    {"pad_token", token(s.pad_id)},
                    {"unk_token", token(s.unk_id)},
                    {"clean_up_tokenization_spaces", false},
                    {"tokenizer_class", "PreTrainedTokenizerFast"}};
  return cfg.dump(2) + "\n";
}

BpeTokenizer bpe_from_tokenizer_json(const std::string& json_text, const std::string& where,
                                     const std::string& config_text, const std::string& config_where) {
  const Reader r{where};
  const json doc = parse_json(json_text, where);
  r.object(doc, "");
  const json& version = r.member(doc, "version");
  if (!version.is_null() && r.string(version, "/version") != "1.0")
    r.bad("/version", "tokenizer.json version '" + version.get<std::string>() + "' is not 1.0");
  BpeSpec spec;
  spec.where = where;
  read_model(r, r.member(doc, "model"), spec);
  read_added_tokens(r, r.member(doc, "added_tokens"), spec);
  read_normalizer(r, r.member(doc, "normalizer"), "/normalizer", spec);
  read_pre_tokenizer(r, r.member(doc, "pre_tokenizer"), "/pre_tokenizer", spec);
  if (spec.pre.empty() || spec.pre.back().kind != BpePreTokenizer::Kind::ByteLevel)
    r.bad("/pre_tokenizer", "the pre-tokenizer does not end with ByteLevel, so this is not a byte-level BPE",
          "russ reads byte-level BPE tokenizers (GPT-2, Llama 3, Qwen2/3, SmolLM2)");
  SpecialFrame frame;
  read_post_processor(r, r.member(doc, "post_processor"), "/post_processor", frame);
  read_decoder(r, r.member(doc, "decoder"), "/decoder");
  spec.add_bos = frame.bos >= 0;
  spec.add_eos = frame.eos >= 0;
  spec.bos_id = frame.bos;
  spec.eos_id = frame.eos;
  if (!spec.unk_token.empty()) {
    spec.unk_id = spec_piece_id(spec, spec.unk_token);
    if (spec.unk_id < 0) r.bad("/model/unk_token", "the unknown token '" + spec.unk_token + "' is not in the vocabulary");
  }
  if (config_text.empty()) return BpeTokenizer(std::move(spec));
  read_config(config_text, config_where.empty() ? "tokenizer_config.json" : config_where, spec);
  return BpeTokenizer(std::move(spec));
}

BpeTokenizer load_bpe_tokenizer_json(const std::string& path) {
  const std::string text = read_file(path);
  const size_t slash = path.rfind('/');
  const std::string config = (slash == std::string::npos ? std::string() : path.substr(0, slash + 1)) + "tokenizer_config.json";
  if (file_exists(config)) return bpe_from_tokenizer_json(text, path, read_file(config), config);
  return bpe_from_tokenizer_json(text, path);
}

// ---------------------------------------------------------------------------------------------------------------
// GGUF

GgufPreTokenizer gguf_pre_tokenizer(const std::string& pre, const std::string& where) {
  // The patterns of llama.cpp's llm_tokenizer_bpe (src/llama-vocab.cpp); for qwen2 and llama3 the Hugging Face
  // originals, whose (?i:…) llama.cpp spells out case by case.
  static const std::string gpt2 = R"('s|'t|'re|'ve|'m|'ll|'d| ?\p{L}+| ?\p{N}+| ?[^\s\p{L}\p{N}]+|\s+(?!\S))";
  static const std::string qwen2 =
      R"((?i:'s|'t|'re|'ve|'m|'ll|'d)|[^\r\n\p{L}\p{N}]?\p{L}+|\p{N}| ?[^\s\p{L}\p{N}]+[\r\n]*|\s*[\r\n]+|\s+(?!\S)|\s+)";
  static const std::string llama3 =
      R"((?i:'s|'t|'re|'ve|'m|'ll|'d)|[^\r\n\p{L}\p{N}]?\p{L}+|\p{N}{1,3}| ?[^\s\p{L}\p{N}]+[\r\n]*|\s*[\r\n]+|\s+(?!\S)|\s+)";
  auto split = [](const std::string& pattern) {
    BpePreTokenizer s;
    s.kind = BpePreTokenizer::Kind::Split;
    s.pattern = pattern;
    s.behavior = SplitBehavior::Isolated;
    return s;
  };
  GgufPreTokenizer out;
  auto one_of = [&](std::initializer_list<const char*> names) {
    return std::any_of(names.begin(), names.end(), [&](const char* n) { return pre == n; });
  };
  if (one_of({"smollm", "starcoder", "refact", "command-r", "codeshell", "exaone"})) {
    out.steps = {split(R"(\p{N})"), split(gpt2)};
  } else if (one_of({"qwen2", "deepseek-r1-qwen"})) {
    out.steps = {split(qwen2)};
    out.nfc = true;  // Qwen2/Qwen3's tokenizer.json normalises to NFC (llama.cpp itself does not)
  } else if (one_of({"stablelm2"})) {
    out.steps = {split(qwen2)};
  } else if (one_of({"llama3", "llama-v3", "llama-bpe", "falcon3"})) {
    out.steps = {split(llama3)};
    out.ignore_merges = true;
    out.add_bos = true;
  } else if (one_of({"gpt-2", "gpt2", "phi-2", "mpt", "olmo", "jais"})) {
    out.steps = {split(gpt2)};
  } else if (one_of({"default"})) {
    out.steps = {split(R"([\p{P}\$\+<=>\^~\|]+)"), split(gpt2), split(R"(\p{N}+)"), split("[0-9][0-9][0-9]")};
  } else {
    fail(Location{where, 0, 0, "tokenizer.ggml.pre"}, "pre-tokenizer '" + pre + "' is not one russ knows",
         "known: smollm, starcoder, refact, command-r, codeshell, exaone, qwen2, deepseek-r1-qwen, stablelm2, llama3, "
         "llama-v3, llama-bpe, falcon3, gpt-2, gpt2, phi-2, mpt, olmo, jais, default");
  }
  BpePreTokenizer byte_level;
  byte_level.kind = BpePreTokenizer::Kind::ByteLevel;
  byte_level.add_prefix_space = false;
  byte_level.trim_offsets = false;
  byte_level.use_regex = false;
  out.steps.push_back(byte_level);
  return out;
}

BpeTokenizer bpe_from_gguf(const GgufFile& f) {
  const std::string& where = f.path();
  auto bad = [&](const std::string& key, const std::string& what, const std::string& hint = "") {
    fail(Location{where, 0, 0, key}, what, hint);
  };
  const std::string model = f.get_string_or("tokenizer.ggml.model", "");
  if (model != "gpt2")
    bad("tokenizer.ggml.model",
        model.empty() ? "the GGUF has no tokenizer (tokenizer.ggml.model)" : "tokenizer model '" + model + "' is not byte-level BPE",
        "russ reads GGUF tokenizers of model \"gpt2\" (byte-level BPE: GPT-2, Llama 3, Qwen2/3, SmolLM2)");
  BpeSpec spec;
  spec.where = where;
  spec.vocab = f.get_strings("tokenizer.ggml.tokens");
  for (size_t i = 0; i < spec.vocab.size(); ++i)
    if (!valid_utf8(spec.vocab[i])) bad("tokenizer.ggml.tokens", "token " + std::to_string(i) + " is not valid UTF-8");
  std::vector<int64_t> types;
  if (f.has("tokenizer.ggml.token_type")) {
    types = f.get_ints("tokenizer.ggml.token_type");
    if (types.size() != spec.vocab.size())
      bad("tokenizer.ggml.token_type", "has " + std::to_string(types.size()) + " entries for " +
                                            std::to_string(spec.vocab.size()) + " tokens");
  }
  for (size_t i = 0; i < types.size(); ++i) {
    // llama.cpp's token types: 1 normal, 2 unknown, 3 control, 4 user-defined, 5 unused, 6 byte.
    if (types[i] == 2 || types[i] == 3 || types[i] == 4) {
      BpeAddedToken a;
      a.id = static_cast<int>(i);
      a.content = spec.vocab[i];
      a.special = types[i] != 4;
      spec.added.push_back(a);
    }
  }
  if (!f.has("tokenizer.ggml.merges")) bad("tokenizer.ggml.merges", "the GGUF's BPE tokenizer has no merges");
  const std::vector<std::string>& merges = f.get_strings("tokenizer.ggml.merges");
  spec.merges.reserve(merges.size());
  for (size_t i = 0; i < merges.size(); ++i) {
    const std::string& m = merges[i];
    const size_t sp = m.find(' ');
    if (sp == std::string::npos || m.find(' ', sp + 1) != std::string::npos)
      bad("tokenizer.ggml.merges", "merge " + std::to_string(i) + " ('" + m + "') is not two tokens separated by one space");
    spec.merges.emplace_back(m.substr(0, sp), m.substr(sp + 1));
  }
  const std::string pre = f.get_string_or("tokenizer.ggml.pre", "default");
  GgufPreTokenizer p = gguf_pre_tokenizer(pre, where);
  spec.pre = std::move(p.steps);
  spec.nfc = p.nfc;
  spec.ignore_merges = p.ignore_merges;
  auto id = [&](const char* key) {
    const int64_t v = f.get_int_or(key, -1);
    if (v < -1 || v >= static_cast<int64_t>(spec.vocab.size()))
      bad(key, "token id " + std::to_string(v) + " is outside the vocabulary (" + std::to_string(spec.vocab.size()) + " tokens)");
    return static_cast<int>(v);
  };
  spec.bos_id = id("tokenizer.ggml.bos_token_id");
  spec.eos_id = id("tokenizer.ggml.eos_token_id");
  spec.pad_id = id("tokenizer.ggml.padding_token_id");
  spec.unk_id = id("tokenizer.ggml.unknown_token_id");
  spec.add_bos = f.get_bool_or("tokenizer.ggml.add_bos_token", p.add_bos) && spec.bos_id >= 0;
  spec.add_eos = f.get_bool_or("tokenizer.ggml.add_eos_token", false) && spec.eos_id >= 0;
  return BpeTokenizer(std::move(spec));
}

}  // namespace russ::model
