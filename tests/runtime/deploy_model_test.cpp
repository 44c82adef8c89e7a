// The deployed runtime with a real (tiny) model from an exported bundle: `russ run`'s episode on the
// simulator has exactly `russ eval`'s closed-loop outcome for the same seed; the OpenAI-compatible server,
// driven by a real HTTP client, round-trips tool calls, serves concurrent clients, answers malformed,
// unauthorised and oversized requests with 4xx (and keeps serving), and streams.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <sstream>
#include <thread>

#include "common/files.h"
#include "common/text.h"
#include "eval/evaluate.h"
#include "guidelines/handbook.h"
#include "model/checkpoint.h"
#include "model/runtime.h"
#include "model/tool_constraint.h"
#include "reward/protocol.h"
#include "runtime/bundle.h"
#include "runtime/bundle_model.h"
#include "runtime/deploy.h"
#include "runtime/openai_server.h"
#include "tests/model/test_util.h"

#include <httplib.h>  // after Eigen (via runtime/): its macros break Eigen's product kernels otherwise

using namespace russ;
using namespace russ::rt;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

const Handbook& handbook() {
  static const Handbook hb = Handbook::load(RUSS_DEFAULT_HANDBOOK);
  return hb;
}

std::string temp_dir(const std::string& name) {
  const auto p = fs::temp_directory_path() / ("russ_deploy_model_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}

// Two bundles exported from SFT-style run directories with tiny Qwen3 models over one tokenizer trained on
// the handbook's prompts: `random` (random weights) and `zero` (all weights zero: every logit ties, so
// constrained greedy decoding emits the lowest-id token the grammar allows — a short, always valid call).
struct Fixture {
  std::string random_bundle, zero_bundle;
};

std::string make_bundle(const std::string& root, const std::string& name, const model::Tokenizer& tok, bool zero) {
  model::ModelConfig mc = model::testing::tiny_config("qwen3", tok.vocab_size());
  mc.max_position_embeddings = 8192;
  model::CausalLM net(mc);
  net->init_weights(11);
  if (zero) {
    torch::NoGradGuard ng;
    for (auto& p : net->parameters()) p.zero_();
  }
  model::SaveOptions so;
  so.tokenizer = &tok;
  const std::string run = root + "/" + name + "_run";
  model::save_pretrained(net, run + "/model", so);
  write_file_atomic(run + "/config.json", json{{"chat_template", {{"form", "compact"}, {"max_history_turns", 0}}}}.dump());
  ExportOptions eo;
  eo.run_dir = run;
  eo.out_dir = root + "/" + name + "_bundle";
  eo.handbook_dir = RUSS_DEFAULT_HANDBOOK;
  export_bundle(eo);
  return eo.out_dir;
}

const Fixture& fixture() {
  static const Fixture f = [] {
    model::configure_runtime();
    const std::string root = temp_dir("fixture");
    const ChatTemplate tmpl({"compact", 0}, handbook().catalog.openai_tools());
    std::vector<std::string> corpus;
    for (const Guideline* g : handbook().split("all")) {
      std::string text = tmpl.render_prompt({g->queries.front(), g->render(), {}});
      for (const GuidelineStep& s : g->steps) text += tmpl.render_target(render_response("The guideline says " + s.id + ".", s.call));
      corpus.push_back(text);
    }
    model::TokenizerTrainOptions to;
    to.vocab_size = 600;
    const model::Tokenizer tok = model::Tokenizer::train(corpus, to);
    Fixture f;
    f.random_bundle = make_bundle(root, "random", tok, false);
    f.zero_bundle = make_bundle(root, "zero", tok, true);
    return f;
  }();
  return f;
}

DeployOptions sim_run(const std::string& query, uint64_t seed, int max_steps, const std::string& out) {
  DeployOptions d;
  d.query = query;
  d.split = "heldout";
  d.seed = seed;
  d.max_steps = max_steps;
  d.voice = "off";
  d.out_dir = out;
  return d;
}

}  // namespace

TEST(DeployModel, RunOnTheSimulatorHasEvalsClosedLoopOutcomeForTheSameSeed) {
  const Bundle b = open_bundle(fixture().random_bundle);
  const Handbook hb = Handbook::load(b.handbook_dir());
  const std::string dir = temp_dir("same");
  for (const std::string& bundle_dir : {fixture().random_bundle, fixture().zero_bundle}) {
    const Bundle bundle = open_bundle(bundle_dir);
    auto policy = bundle_policy(bundle, hb.catalog, true, 160);
    for (const Guideline* g : std::vector<const Guideline*>{hb.split("heldout")[0], hb.split("heldout")[1]}) {
      EvalOptions eo;
      eo.guidelines = {g->id};
      eo.step_seeds = 0;
      eo.success_seeds = 1;
      eo.first_seed = 700;
      eo.max_episode_steps = 3;
      const EvalRun er = evaluate_policy(hb, *policy, eo);
      ASSERT_EQ(er.episodes.size(), 1u);
      std::istringstream in;
      std::ostringstream out;
      // The query is the guideline's first example (what eval's closed loop asks); retrieval must find it.
      const DeployResult r = run_deployed(hb, *policy, sim_run(g->queries.front(), 1700, 3, dir + "/" + g->id), in, out);
      ASSERT_EQ(r.guideline->id, g->id) << out.str();
      EXPECT_EQ(r.summary["success"], er.episodes[0].success) << g->id;
      EXPECT_EQ(r.summary["steps"], er.episodes[0].steps) << g->id;
      EXPECT_EQ(r.summary["failure"].is_null() ? std::string() : r.summary["failure"].get<std::string>(), er.episodes[0].failure) << g->id;
      EXPECT_TRUE(file_exists(dir + "/" + g->id + "/report.md"));
      EXPECT_TRUE(file_exists(dir + "/" + g->id + "/audit.jsonl"));
    }
  }
}

// A random model's rationale runs on until the token budget ends the step with no call; with the think cap only
// "</think>" may follow after max_think_chars characters, so every response is a complete, valid call.
TEST(DeployModel, TheThinkCapLeavesTheCallRoomInTheTokenBudget) {
  const Bundle b = open_bundle(fixture().random_bundle);
  const Handbook hb = Handbook::load(b.handbook_dir());
  std::vector<PromptInput> prompts;
  for (const Guideline* g : hb.split("heldout")) prompts.push_back({g->queries.front(), g->render(), {}});
  auto respond = [&](int think_chars) {
    ModelPolicyOptions mo;
    mo.chat_template = b.chat_template;
    mo.max_new_tokens = 160;
    mo.max_think_chars = think_chars;
    return ModelPolicy(b.model_dir(), hb.catalog.openai_tools(), mo).respond_batch(prompts);
  };
  int uncapped_valid = 0;
  for (const std::string& r : respond(4000)) uncapped_valid += parse_response(r, &hb.catalog).valid();
  EXPECT_LT(uncapped_valid, int(prompts.size()));  // the premise: without the cap the budget runs out
  for (const std::string& r : respond(12)) {
    const ParsedResponse p = parse_response(r, &hb.catalog);
    EXPECT_TRUE(p.valid()) << r;
    EXPECT_LE(r.find("</think>"), std::string("<think>").size() + 12) << r;
  }
}

// Context-restricted arguments: every organ, side, landmark and contact threshold a random model's calls use is
// one the guideline states, over many held-out prompts (with the restriction off, some are not: the test can
// fail). The policy gets plan_trajectory and adjust_contact alone, so every valid call carries such arguments.
TEST(DeployModel, ContextRestrictedEnumsKeepEveryNamedArgumentToTheGuidelinesNames) {
  const Bundle b = open_bundle(fixture().random_bundle);
  const Handbook hb = Handbook::load(b.handbook_dir());
  json plan_only = json::array();
  for (const auto& t : hb.catalog.openai_tools())
    if (t["function"]["name"] == "plan_trajectory" || t["function"]["name"] == "adjust_contact") plan_only.push_back(t);
  std::vector<PromptInput> prompts;
  for (const Guideline* g : hb.split("heldout"))
    for (const std::string& q : g->queries) prompts.push_back({q, g->render(), {}});
  auto count = [&](const std::vector<std::string>& keys, int* named, int* checked) {
    ModelPolicyOptions mo;
    mo.chat_template = b.chat_template;
    mo.max_new_tokens = 160;
    mo.max_think_chars = 8;
    mo.context_enum_keys = keys;
    const std::vector<std::string> out = ModelPolicy(b.model_dir(), plan_only, mo).respond_batch(prompts);
    for (size_t i = 0; i < out.size(); ++i) {
      const ParsedResponse p = parse_response(out[i], &hb.catalog);
      if (!p.valid()) continue;
      for (const std::string& k : ModelPolicyOptions::default_context_enum_keys())
        if (p.call->arguments.contains(k)) {
          ++*checked;
          *named += model::context_states_value(prompts[i].guideline, p.call->arguments[k]);
        }
    }
  };
  int named = 0, checked = 0;
  count(ModelPolicyOptions::default_context_enum_keys(), &named, &checked);
  EXPECT_GE(checked, 3 * int(prompts.size()));  // every valid call has at least three
  EXPECT_EQ(named, checked);
  int free_named = 0, free_checked = 0;
  count({}, &free_named, &free_checked);
  EXPECT_GE(free_checked, 20);
  EXPECT_LT(free_named, free_checked);  // the premise: unrestricted, a random model names other values
}

// The restriction is only sound if the guideline states every value its own calls use for those arguments.
TEST(DeployModel, EveryGuidelineStatesTheValuesOfItsContextRestrictedArguments) {
  for (const Guideline* gp : handbook().split("all")) {
    const Guideline& g = *gp;
    const std::string text = g.render();
    for (const GuidelineStep& s : g.steps)
      for (const std::string& k : ModelPolicyOptions::default_context_enum_keys())
        if (s.call.arguments.contains(k))
          EXPECT_TRUE(model::context_states_value(text, s.call.arguments[k]))
              << g.id << " step " << s.id << ": " << k << " = " << s.call.arguments[k];
  }
}

// One-step values are sound on the handbook: every step's reference call, in the renderer's form, passes the
// grammar grounded in its own guideline with values grouped by line — and the grouping is not vacuous: a sweep
// whose force comes from another step's line is refused where the ungrouped grammar takes it.
TEST(DeployModel, EveryReferenceCallPassesItsGuidelinesOneStepGrammar) {
  model::ToolGrammarOptions o;
  o.sorted_keys = true;
  int refused_elsewhere = 0;
  for (const Guideline* gp : handbook().split("all")) {
    const Guideline& g = *gp;
    const json tools = handbook().catalog.openai_tools();
    const auto keys = ModelPolicyOptions::default_context_enum_keys();
    const model::ToolCallGrammar grouped(model::restrict_enums_to_context(tools, g.render(), keys, true), o);
    const model::ToolCallGrammar loose(model::restrict_enums_to_context(tools, g.render(), keys, false), o);
    json sweep_speed, other_force;  // as the guideline writes them (14, not 14.0)
    for (const GuidelineStep& s : g.steps) {
      EXPECT_TRUE(grouped.accepts(render_response("Next is the step.", s.call))) << g.id << " step " << s.id;
      if (s.id == "sweep" && s.call.arguments.contains("speed_mm_s")) sweep_speed = s.call.arguments["speed_mm_s"];
      if (s.call.name == "adjust_contact" && s.call.arguments.contains("max_force_n")) other_force = s.call.arguments["max_force_n"];
    }
    if (sweep_speed.is_null() || other_force.is_null()) continue;
    ToolCall mixed{"execute_robot", {{"target", "trajectory"}, {"purpose", "scan"}, {"speed_mm_s", sweep_speed}, {"force_n", other_force}}};
    const std::string r = render_response("Scan.", mixed);
    EXPECT_TRUE(loose.accepts(r)) << g.id;
    if (!grouped.accepts(r)) ++refused_elsewhere;
  }
  EXPECT_GE(refused_elsewhere, 15);  // nearly every guideline: the contact step's force limit is not the sweep's force
}

namespace {

int run_russ(const std::string& args, std::string* output) {
  const std::string cmd = std::string(RUSS_BINARY) + " " + args + " < /dev/null 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) output->append(buf, n);
  const int status = pclose(p);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// An SFT-style run directory under `root` (the random bundle's model as RUN/sft/model, RUN/config.json with this
// "eval" block) and the options that export it to root/bundle.
ExportOptions sft_run_export(const std::string& root, const json& eval) {
  const std::string run = root + "/run";
  fs::create_directories(run + "/sft");
  fs::copy(open_bundle(fixture().random_bundle).model_dir(), run + "/sft/model", fs::copy_options::recursive);
  write_file_atomic(run + "/sft/config.json", json{{"chat_template", {{"form", "compact"}, {"max_history_turns", 0}}}}.dump());
  write_file_atomic(run + "/config.json", json{{"eval", eval}}.dump());
  ExportOptions xo;
  xo.run_dir = run;
  xo.out_dir = root + "/bundle";
  xo.handbook_dir = RUSS_DEFAULT_HANDBOOK;
  return xo;
}

}  // namespace

// The grounded-decoding settings of the run's evaluation travel in the bundle and come back as policy options; a
// bundle without them keeps the defaults.
TEST(DeployModel, BundlesCarryTheRunsGroundedDecodingSettings) {
  const ExportOptions xo = sft_run_export(temp_dir("decoding"), {{"context_enums", {"organ", "start"}}, {"sorted_keys", false}});
  export_bundle(xo);
  ModelPolicyOptions mo;
  apply_decoding_settings(open_bundle(xo.out_dir), mo);
  EXPECT_EQ(mo.context_enum_keys, (std::vector<std::string>{"organ", "start"}));
  EXPECT_FALSE(mo.sorted_keys);
  ModelPolicyOptions defaults;
  apply_decoding_settings(open_bundle(fixture().random_bundle), defaults);  // exported without eval settings
  EXPECT_EQ(defaults.context_enum_keys, ModelPolicyOptions::default_context_enum_keys());
  EXPECT_TRUE(defaults.sorted_keys);
}

// The commands themselves: a bundle exported from the pipeline layout whose eval used 4 steps and 48 new
// tokens; `russ eval --bundle` and `russ run --bundle --guideline` (no limits given: both take the run's eval
// settings from the manifest, not their own defaults of 40 steps / 320 tokens) give the same episode per
// guideline and seed: success, steps, failure and the sequence of tools.
TEST(DeployModel, RussRunWithABundleReproducesRussEvalEpisodeForEpisode) {
  const std::string root = temp_dir("cli");
  const ExportOptions xo = sft_run_export(root, {{"max_episode_steps", 4}, {"max_new_tokens", 48}, {"first_seed", 700}});
  const json m = export_bundle(xo);
  ASSERT_EQ(m["model"]["eval"]["status"], "missing");
  const std::vector<const Guideline*> gs = {handbook().split("heldout")[0], handbook().split("heldout")[1]};
  std::string log;
  ASSERT_EQ(run_russ("eval --bundle " + xo.out_dir + " --guideline " + gs[0]->id + " --guideline " + gs[1]->id +
                         " --success-seeds 1 --step-seeds 0 --first-seed 700 --out " + root + "/eval", &log), 0) << log;
  const json ej = json::parse(read_file(root + "/eval/eval.json"));
  EXPECT_EQ(ej["max_episode_steps"], 4);
  EXPECT_EQ(ej["max_new_tokens"], 48);
  std::vector<json> episodes;
  for (const std::string& line : text::split(read_file(root + "/eval/episodes.jsonl"), '\n'))
    if (!line.empty()) episodes.push_back(json::parse(line));
  ASSERT_EQ(episodes.size(), 2u);
  for (const json& e : episodes) {
    const std::string g = e["guideline"], out = root + "/run_" + g;
    log.clear();
    run_russ("run --bundle " + xo.out_dir + " --guideline " + g + " --seed " + std::to_string(e["seed"].get<uint64_t>()) +
             " --voice off --out " + out, &log);
    ASSERT_TRUE(file_exists(out + "/summary.json")) << log;
    EXPECT_NE(log.find("Limits: 4 steps, 48 new tokens"), std::string::npos) << log;
    const json r = json::parse(read_file(out + "/summary.json"));
    EXPECT_EQ(r["guideline"], g);
    EXPECT_EQ(r["success"], e["success"]) << g;
    EXPECT_EQ(r["steps"], e["steps"]) << g;
    EXPECT_LE(r["steps"].get<int>(), 4) << g;
    EXPECT_EQ(r.value("failure", json(nullptr)).is_null() ? "" : r["failure"].get<std::string>(), e["failure"].get<std::string>()) << g;
    ASSERT_FALSE(e["tools"].empty()) << g;
    EXPECT_EQ(r["tools"], e["tools"]) << g;
  }
}

// A server on a free port, serving in a thread.
struct LiveServer {
  Bundle bundle;
  Handbook hb;
  std::unique_ptr<ModelEngine> engine;
  std::unique_ptr<OpenAIServer> server;
  std::thread thread;
  int port = 0;
  explicit LiveServer(ServerOptions opt = {}) : bundle(open_bundle(fixture().zero_bundle)), hb(Handbook::load(bundle.handbook_dir())) {
    engine = std::make_unique<ModelEngine>(bundle, hb.catalog, "russ-test");
    opt.port = 0;
    server = std::make_unique<OpenAIServer>(*engine, hb.catalog, opt);
    port = server->bind();
    thread = std::thread([this] { server->serve(); });
  }
  ~LiveServer() {
    server->stop();
    thread.join();
  }
  httplib::Client client() const {
    httplib::Client c("127.0.0.1", port);
    c.set_read_timeout(60, 0);
    return c;
  }
  json first_request() const {
    const Guideline& g = *hb.split("heldout")[0];
    return {{"model", "russ-test"},
            {"messages", {{{"role", "system"}, {"content", "You are a helpful assistant."}},
                          {{"role", "user"}, {"content", "Task: " + g.queries.front() + "\n\n" + g.render()}}}},
            {"tools", hb.catalog.openai_tools()},
            {"max_tokens", 200}};
  }
};

json post(const httplib::Client& cc, const json& body, int* status = nullptr) {
  auto& c = const_cast<httplib::Client&>(cc);
  auto res = c.Post("/v1/chat/completions", body.dump(), "application/json");
  if (!res) {
    ADD_FAILURE() << "no HTTP response: " << httplib::to_string(res.error());
    return json();
  }
  if (status) *status = res->status;
  return json::parse(res->body);
}

TEST(Serve, ModelsAndToolCallsRoundTrip) {
  LiveServer s;
  auto c = s.client();
  auto models = c.Get("/v1/models");
  ASSERT_TRUE(models);
  EXPECT_EQ(json::parse(models->body)["data"][0]["id"], "russ-test");

  int status = 0;
  json req = s.first_request();
  const json r1 = post(c, req, &status);
  ASSERT_EQ(status, 200) << r1.dump();
  const json& choice = r1["choices"][0];
  EXPECT_EQ(choice["finish_reason"], "tool_calls");
  const json& call = choice["message"]["tool_calls"][0];
  EXPECT_EQ(call["type"], "function");
  const ToolCall tc{call["function"]["name"].get<std::string>(), json::parse(call["function"]["arguments"].get<std::string>())};
  ASSERT_NE(s.hb.catalog.find(tc.name), nullptr) << tc.name;
  EXPECT_TRUE(parse_response(render_response("x", tc), &s.hb.catalog).valid());  // schema-valid arguments
  EXPECT_GT(r1["usage"]["prompt_tokens"].get<int>(), 100);

  // The client appends the assistant's tool call and the tool's result and asks again.
  req["messages"].push_back(choice["message"]);
  req["messages"].push_back({{"role", "tool"}, {"tool_call_id", call["id"]}, {"content", "Contact quality is good."}});
  const json r2 = post(c, req, &status);
  ASSERT_EQ(status, 200) << r2.dump();
  EXPECT_EQ(r2["choices"][0]["finish_reason"], "tool_calls");
  EXPECT_GT(r2["usage"]["prompt_tokens"].get<int>(), r1["usage"]["prompt_tokens"].get<int>());

  // Streaming: the same answer as server-sent events.
  req["stream"] = true;
  auto sse = c.Post("/v1/chat/completions", req.dump(), "application/json");
  ASSERT_TRUE(sse);
  EXPECT_EQ(sse->status, 200);
  EXPECT_NE(sse->get_header_value("Content-Type").find("text/event-stream"), std::string::npos);
  EXPECT_NE(sse->body.find("\"tool_calls\""), std::string::npos);
  EXPECT_NE(sse->body.find("data: [DONE]"), std::string::npos);
}

TEST(Serve, ConcurrentClientsAllGetValidToolCalls) {
  LiveServer s;
  const json req = s.first_request();
  std::vector<int> ok(6, 0);
  std::vector<std::thread> threads;
  for (int t = 0; t < 6; ++t)
    threads.emplace_back([&, t] {
      auto c = s.client();
      for (int k = 0; k < 2; ++k) {
        auto res = c.Post("/v1/chat/completions", req.dump(), "application/json");
        if (res && res->status == 200 && json::parse(res->body)["choices"][0]["finish_reason"] == "tool_calls") ++ok[t];
      }
    });
  for (auto& th : threads) th.join();
  for (int t = 0; t < 6; ++t) EXPECT_EQ(ok[t], 2) << "client " << t;
  EXPECT_EQ(s.server->latencies_ms().size(), 12u);
}

TEST(Serve, MalformedRequestsGet4xxAndTheServerKeepsServing) {
  ServerOptions opt;
  opt.max_tokens_limit = 512;
  LiveServer s(opt);
  auto c = s.client();
  const json good = s.first_request();
  auto with = [&](const char* key, json v) {
    json j = good;
    j[key] = std::move(v);
    return j.dump();
  };
  const std::vector<std::pair<std::string, int>> cases = {
      {"not json at all", 400},
      {"[1, 2]", 400},
      {"{}", 400},
      {with("messages", "hello"), 400},
      {with("messages", json::array()), 400},
      {with("messages", {{{"role", "robot"}, {"content", "x"}}}), 400},
      {with("messages", {{{"content", "x"}}}), 400},
      {with("messages", {{{"role", "system"}, {"content", "only a system prompt"}}}), 400},
      {with("messages", {{{"role", "user"}, {"content", 5}}}), 400},
      {with("messages", {{{"role", "user"}, {"content", "hi"}},
                         {{"role", "assistant"}, {"tool_calls", {{{"id", "a"}, {"type", "function"},
                                                                  {"function", {{"name", "finish"}, {"arguments", "{not json"}}}}}}}}),
       400},
      {with("max_tokens", 0), 400},
      {with("max_tokens", 100000), 400},
      {with("max_tokens", "ten"), 400},
      {with("temperature", -1), 400},
      {with("n", 2), 400},
      {with("stream", "yes"), 400},
      {with("tools", "all"), 400},
      {with("tools", {{{"type", "function"}, {"function", {{"name", "launch_missiles"}}}}}), 400},
      {with("tool_choice", {{"type", "function"}, {"function", {{"name", "finish"}}}}), 400},
      {with("model", "gpt-4"), 404},
      {with("messages", {{{"role", "user"}, {"content", std::string(60000, 'q') + " " + std::string(60000, 'z')}}}), 400},
  };
  for (const auto& [body, want] : cases) {
    auto res = c.Post("/v1/chat/completions", body, "application/json");
    ASSERT_TRUE(res) << body.substr(0, 80);
    EXPECT_EQ(res->status, want) << body.substr(0, 120) << " -> " << res->body;
    const json e = json::parse(res->body, nullptr, false);
    ASSERT_TRUE(e.is_object() && e.contains("error")) << res->body;
    EXPECT_FALSE(e["error"]["message"].get<std::string>().empty());
  }
  auto missing = c.Get("/v1/nothing");
  ASSERT_TRUE(missing);
  EXPECT_EQ(missing->status, 404);
  int status = 0;
  post(c, good, &status);
  EXPECT_EQ(status, 200);  // still serving
}

TEST(Serve, OversizedRequestsAre413AndTheApiKeyIsEnforced) {
  ServerOptions opt;
  opt.max_body_bytes = 64 * 1024;
  opt.api_key = "sekret";
  LiveServer s(opt);
  auto c = s.client();
  json big = s.first_request();
  big["messages"][1]["content"] = std::string(70 * 1024, 'a');
  c.set_bearer_token_auth("sekret");
  auto res = c.Post("/v1/chat/completions", big.dump(), "application/json");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 413);
  auto ok = c.Post("/v1/chat/completions", s.first_request().dump(), "application/json");
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->status, 200);

  auto anon = s.client();
  auto denied = anon.Post("/v1/chat/completions", s.first_request().dump(), "application/json");
  ASSERT_TRUE(denied);
  EXPECT_EQ(denied->status, 401);
  auto models = anon.Get("/v1/models");
  ASSERT_TRUE(models);
  EXPECT_EQ(models->status, 401);
  anon.set_bearer_token_auth("wrong");
  auto wrong = anon.Get("/v1/models");
  ASSERT_TRUE(wrong);
  EXPECT_EQ(wrong->status, 401);
}
