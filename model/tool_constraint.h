// ToolCallGrammar: a character-level automaton for the response protocol
//   <think>free text</think><tool>{"name": "<tool>", "arguments": {...}}</tool>
// whose JSON part is constrained by the tool catalog's schemas (the OpenAI `tools` array: name, parameters with
// type / enum / minimum / maximum / maxLength / required / additionalProperties). The constrained decoder feeds it
// each candidate token's decoded text and masks the tokens it rejects. Torch-free.
//
// Deliberate restrictions (what it does not accept, though JSON would): separators are exactly ", " and ": " (the
// renderer's form), "name" comes before "arguments", numbers have no exponent (at most 10 integer and 6 fraction
// digits), free strings contain no '<', no properties beyond the schema's (additionalProperties is treated as
// false), and think text contains no '<' except in "</think>". Schema types: object, string, number, integer,
// boolean; any of them with enum. Arrays and $ref are rejected at construction with an error. The russ extension
// "x-distinct" (properties whose values must differ pairwise) is enforced for enum properties. The russ extension
// "x-stated-in" (beside an "enum": per value, the indices of the context groups — lines of the guideline — that
// state it; restrict_enums_to_context writes it) makes the values of an object's grouped properties come from one
// group together — a call takes all its grounded values from one step of the guideline — and its grouped numbers
// of one "x-unit" pairwise different (each force the step states fills one force argument; the guideline validator
// refuses a call that gives two arguments of one unit the same number).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

namespace russ::model {

struct ToolGrammarOptions {
  bool start_in_think = false;  // the prompt already ends with "<think>"
  int max_think_chars = 2000;   // after this many think characters only "</think>" may follow
  int default_max_string = 256;  // for free strings without maxLength
  // Object properties in sorted order only (the renderer's form, render_response): no key after a later one,
  // and no required key skipped. Off: any order, as JSON allows.
  bool sorted_keys = false;
};

class ToolCallGrammar {
 public:
  // `tools`: the catalog's "tools" array (entries {"type": "function", "function": {...}} or bare {...}).
  ToolCallGrammar(const nlohmann::json& tools, const ToolGrammarOptions& opt = {});

  struct Frame {
    uint8_t kind = 0;
    uint8_t phase = 0;
    uint8_t len = 0;  // number text length; free string: pending UTF-8 lead byte
    int16_t node = -1;
    int32_t pos = 0;  // literal position / string length
    int32_t lo = 0, hi = 0;  // surviving range of sorted candidates (enums, keys)
    uint64_t seen = 0;       // object: properties written
    int32_t key = -1;        // object: property being written; enum: chosen candidate
    uint64_t taken = 0;      // object: x-distinct values written (bits of Node::distinct_values); enum, number enum: those excluded
    uint64_t live = ~uint64_t(0);  // object: the groups ("x-stated-in") every grouped value written so far is stated in
    uint64_t used = 0;             // object: grouped numbers written (bits of Node::grouped_forms)
    int32_t utf8_left = 0;   // free string: continuation bytes still expected
    char num[20] = {};
  };
  struct State {
    uint8_t phase = 0;
    int32_t think_chars = 0;
    int32_t utf8_left = 0;  // think text: UTF-8 continuation bytes still expected
    uint8_t utf8_lead = 0;  // lead byte while its first continuation byte is pending
    int32_t tool = -1;  // index of the chosen tool
    int32_t depth = 0;
    std::array<Frame, 8> stack{};
  };

  State initial() const;
  // Feeds one byte; false (and `s` unspecified) when the byte cannot continue a valid response.
  bool feed(State& s, char c) const;
  bool feed(State& s, std::string_view text) const;
  // True when the response is complete (after "</tool>"): only end-of-sequence may follow.
  bool complete(const State& s) const;
  bool in_tool_block(const State& s) const;
  // Whole-text check, for tests and validation.
  bool accepts(std::string_view text) const;

  const std::vector<std::string>& tool_names() const { return tool_names_; }

 private:
  struct Node {
    enum Type : uint8_t { Object, String, Number, Integer, Enum } type = String;
    std::vector<std::string> keys;        // object: JSON-quoted property names, sorted
    std::vector<int> key_nodes;           // object: value node per key (same order)
    uint64_t required = 0;                // object: bitmask over keys
    std::vector<std::string> literals;    // enum: JSON dumps of the allowed values, sorted
    int max_length = -1, min_length = 0;  // string
    double minimum = -1e300, maximum = 1e300;  // number / integer
    bool exclusive_min = false, exclusive_max = false;
    std::vector<std::string> number_forms;  // number / integer with an enum: the allowed texts (empty = any)
    uint64_t distinct = 0;                     // object: bitmask over keys of its "x-distinct" properties
    std::vector<std::string> distinct_values;  // object: the union of their enum literals (at most 64)
    std::vector<int> distinct_index;           // enum under x-distinct: each literal's index in distinct_values
    std::vector<uint64_t> groups;  // enum (per sorted literal) / number enum (per number_forms): "x-stated-in" bits
    uint64_t grouped = 0;          // object: keys whose value node has groups
    uint64_t eligible = ~uint64_t(0);  // object: groups that state a value for each required grouped key
    std::vector<std::string> grouped_forms;  // object: "unit form" of its grouped number enums (at most 64)
    std::vector<int> form_index;             // grouped number enum with a unit: each form's index in grouped_forms
    std::string unit;                        // number enum: the catalog's "x-unit" (numbers of one unit differ)
  };
  int compile(const nlohmann::json& schema, const std::string& where);
  bool feed_json(State& s, char c) const;
  void push(State& s, uint8_t kind, int node) const;
  bool finish_child(State& s) const;  // pops the top frame and notifies the parent
  bool number_feasible(const Frame& f, const Node& n) const;
  bool number_complete(const Frame& f, const Node& n) const;
  uint64_t unavailable_keys(const Frame& f, const Node& n) const;  // object frame: keys that may not come next
  uint64_t excluded_by_groups(const Node& value, uint64_t live) const;  // literals / forms stated in none of `live`
  uint64_t excluded_as_used(const Node& value, uint64_t used) const;    // forms another grouped number took

  ToolGrammarOptions opt_;
  std::vector<Node> nodes_;
  std::vector<std::string> tool_names_;
  std::vector<int> tool_params_;  // object node per tool, indexed like the sorted tool-name enum
  int names_node_ = -1;
};

// Context-restricted enums: a copy of `tools` (the catalog's OpenAI tools array) in which every string enum of a
// top-level argument named in `keys` keeps only the values that `context` names — the value itself
// ("right_asis") or its words ("portal vein" for portal_vein), case-insensitively, between non-identifier
// characters. A number or integer argument named in `keys` becomes an enum of the numbers the context states
// (within its minimum and maximum; whole numbers for integers) — with the catalog's "x-unit", the numbers the
// context writes with that unit, so a force takes one of the forces the guideline states, not its speeds. An
// argument the context names no value for is left whole, and so is every other argument.
// The agent follows the retrieved guideline, which names its organ, landmarks and instructions; restricting the
// decoder to them turns "which of 27 landmarks" into "which of the two the guideline names".
// With `group_by_line`, each restricted value also lists the lines of `context` that state it ("x-stated-in"), so
// the decoder takes a call's grounded values from one line together: the guideline validator requires every value
// of a step's call to be stated in that step's text (one line of the rendered guideline), so the reference call
// is always allowed, and a sweep's force then comes with the sweep's speed, not with the capture's.
nlohmann::json restrict_enums_to_context(const nlohmann::json& tools, std::string_view context,
                                         const std::vector<std::string>& keys, bool group_by_line = false);
// The numbers `context` states, in order, each once: digit runs (with an optional fraction) that do not start
// inside a word ("t12", "rib8") — integers as JSON integers, the rest as doubles. With a `unit`, only those the
// text writes with it ("19 mm/s" for "mm/s", not "10 mm/s" for "mm"; common/text.h unit_follows).
std::vector<nlohmann::json> context_numbers(std::string_view context, const std::string& unit = "");
// The arguments of the handbook catalog that decoding grounds in the retrieved guideline by default: the names
// (organ, side, landmarks, orientation, pose, instruction) and the numbers (speeds, forces, thresholds,
// durations). The guideline validator requires every call value to be stated in its step's text
// (guidelines/guideline.cpp), so grounding never excludes a guideline's own value.
std::vector<std::string> default_context_keys();
std::vector<std::string> name_context_keys();  // the string ones only
// The keys that are no argument of any tool in `tools` (a typo would otherwise ground nothing, silently).
std::vector<std::string> unknown_argument_keys(const nlohmann::json& tools, const std::vector<std::string>& keys);
// Whether `context` names `value` in the sense above.
bool context_names_value(std::string_view context, std::string_view value);
// A string: context_names_value; a number: one of context_numbers (equal as numbers); anything else: false.
bool context_states_value(std::string_view context, const nlohmann::json& value);

}  // namespace russ::model
