// Shared model-test fixtures (see test_util.h).
#include "tests/model/test_util.h"

#include <random>

#include "common/json_util.h"

namespace russ::model::testing {

namespace {

nlohmann::json random_value(const nlohmann::json& schema, std::mt19937& rng) {
  if (schema.contains("enum")) {
    const auto& e = schema["enum"];
    return e[std::uniform_int_distribution<size_t>(0, e.size() - 1)(rng)];
  }
  const std::string type = schema.value("type", "string");
  if (type == "number") {
    const double lo = schema.value("minimum", 0.0), hi = schema.value("maximum", 100.0);
    const double v = std::round(std::uniform_real_distribution<double>(lo, hi)(rng) * 100) / 100;
    return v;
  }
  static const char* words[] = {"please", "hold", "your", "breath", "relax", "scan", "done", "now", "slowly", "good"};
  std::string s;
  for (int i = 0; i < 4; ++i) s += std::string(i ? " " : "") + words[rng() % 10];
  return s;
}

}  // namespace

std::string render_call(const std::string& name, const nlohmann::json& args) {
  return "{\"name\": " + nlohmann::json(name).dump() + ", \"arguments\": " + russ::json_spaced(args) + "}";
}

const Tokenizer& protocol_tokenizer() {
  static const Tokenizer tok = [] {
    const nlohmann::json tools = handbook_tools();
    std::mt19937 rng(7);
    std::vector<std::string> corpus;
    for (int i = 0; i < 400; ++i) {
      const auto& f = tools[i % tools.size()]["function"];
      nlohmann::json args = nlohmann::json::object();
      for (auto it = f["parameters"]["properties"].begin(); it != f["parameters"]["properties"].end(); ++it)
        if (rng() % 3) args[it.key()] = random_value(it.value(), rng);
      corpus.push_back("<|im_start|>assistant\n<think>The guideline says step " + std::to_string(i % 9 + 1) +
                       " is next.</think><tool>" + render_call(f["name"], args) + "</tool><|im_end|>");
    }
    TokenizerTrainOptions opt;
    opt.vocab_size = 700;
    return Tokenizer::train(corpus, opt);
  }();
  return tok;
}

std::string schema_violation(const nlohmann::json& tools, const nlohmann::json& call) {
  if (!call.is_object() || call.size() != 2 || !call.contains("name") || !call.contains("arguments"))
    return "call is not {name, arguments}";
  const nlohmann::json* fn = nullptr;
  for (const auto& t : tools)
    if (t["function"]["name"] == call["name"]) fn = &t["function"];
  if (!fn) return "unknown tool " + call["name"].dump();
  const auto& params = (*fn)["parameters"];
  const auto& args = call["arguments"];
  if (!args.is_object()) return "arguments is not an object";
  for (const auto& r : params["required"])
    if (!args.contains(r.get<std::string>())) return "missing required " + r.dump();
  for (auto it = args.begin(); it != args.end(); ++it) {
    if (!params["properties"].contains(it.key())) return "unknown argument " + it.key();
    const auto& s = params["properties"][it.key()];
    const auto& v = it.value();
    if (s.contains("enum")) {
      if (std::find(s["enum"].begin(), s["enum"].end(), v) == s["enum"].end()) return it.key() + " not in enum";
    } else if (s["type"] == "string") {
      if (!v.is_string()) return it.key() + " is not a string";
      if (s.contains("maxLength") && v.get<std::string>().size() > s["maxLength"].get<size_t>() * 4)
        return it.key() + " too long";
    } else if (s["type"] == "number") {
      if (!v.is_number()) return it.key() + " is not a number";
      if (s.contains("minimum") && v.get<double>() < s["minimum"].get<double>()) return it.key() + " below minimum";
      if (s.contains("maximum") && v.get<double>() > s["maximum"].get<double>()) return it.key() + " above maximum";
    }
  }
  return "";
}

}  // namespace russ::model::testing
