// bench_deploy — per-step latency (prompt → validated tool call) of the deployed runtime with a bundle's
// model: `russ run` on the simulator (policy time per step of real episodes on held-out guidelines), and
// `russ serve` (an in-process OpenAIServer on 127.0.0.1, a real HTTP client replaying the same steps'
// prompts as OpenAI messages with tools, one client and 4 concurrent clients; wall time until the reply's
// tool call is parsed and schema-checked). Usage: bench_deploy BUNDLE [guidelines=3] [seed=91000]
// [max_steps=12]. Prints JSON.

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <sstream>
#include <thread>

#include "eval/metrics.h"
#include "eval/model_policy.h"
#include "guidelines/handbook.h"
#include "model/runtime.h"
#include "reward/protocol.h"
#include "runtime/bundle_model.h"
#include "runtime/deploy.h"
#include "runtime/openai_server.h"

#include <httplib.h>  // after Eigen (via runtime/): its macros break Eigen's product kernels otherwise

using namespace russ;
using namespace russ::rt;
using nlohmann::json;

namespace {

json quantiles(const std::vector<double>& v) {
  if (v.empty()) return {{"n", 0}};
  return {{"n", v.size()}, {"p50", quantile(v, 0.5)}, {"p95", quantile(v, 0.95)}, {"mean", [&] {
             double s = 0;
             for (double x : v) s += x;
             return s / double(v.size());
           }()}};
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: bench_deploy BUNDLE [guidelines] [seed] [max_steps]\n");
    return 2;
  }
  model::configure_runtime();
  const std::string bundle_dir = argv[1];
  const int n_guidelines = argc > 2 ? std::atoi(argv[2]) : 3;
  const uint64_t seed = argc > 3 ? std::strtoull(argv[3], nullptr, 10) : 91000;
  const int max_steps = argc > 4 ? std::atoi(argv[4]) : 12;
  try {
    const Bundle bundle = open_bundle(bundle_dir);
    const Handbook hb = Handbook::load(bundle.handbook_dir());
    const int max_new_tokens = bundle.eval_setting("max_new_tokens", 320);  // as `russ run` uses it
    auto policy = bundle_policy(bundle, hb.catalog, true, max_new_tokens);
    const ChatTemplate tmpl(bundle.chat_template, hb.catalog.openai_tools());

    // russ run: real episodes, policy time per step.
    std::vector<double> run_ms;
    std::vector<json> prompts;  // OpenAI messages of every step, for the server replay
    std::vector<const Guideline*> gs = hb.split("heldout");
    if (int(gs.size()) > n_guidelines) gs.resize(size_t(n_guidelines));
    int valid = 0, steps = 0;
    for (const Guideline* g : gs) {
      DeployOptions d;
      d.guideline = g->id;
      d.seed = seed;
      d.max_steps = max_steps;
      d.voice = "off";
      std::istringstream in;
      std::ostringstream out;
      const DeployResult r = run_deployed(hb, *policy, d, in, out);
      History h;
      h.task = r.episode.history.task;
      h.guideline = g;
      for (const StepRecord& s : r.episode.history.steps) {
        run_ms.push_back(s.policy_ms);
        valid += s.valid;
        ++steps;
        prompts.push_back(tmpl.openai_messages(prompt_input(h)));
        h.steps.push_back(s);
      }
    }

    // russ serve: the same prompts over HTTP.
    ModelEngine engine(bundle, hb.catalog, "russ-bench");
    ServerOptions so;
    so.port = 0;
    so.keep_client_system = false;
    OpenAIServer server(engine, hb.catalog, so);
    const int port = server.bind();
    std::thread serving([&] { server.serve(); });
    const json tools = hb.catalog.openai_tools();
    auto one = [&](httplib::Client& c, const json& messages, double& ms) {
      const json req = {{"messages", messages}, {"tools", tools}, {"max_tokens", max_new_tokens}};
      const auto t0 = std::chrono::steady_clock::now();
      auto res = c.Post("/v1/chat/completions", req.dump(), "application/json");
      bool ok = false;
      if (res && res->status == 200) {
        const json body = json::parse(res->body);
        const json& m = body["choices"][0]["message"];
        if (m.contains("tool_calls")) {
          const json& f = m["tool_calls"][0]["function"];
          const ToolCall call{f["name"].get<std::string>(), json::parse(f["arguments"].get<std::string>())};
          ok = parse_response(render_response("", call), &hb.catalog).valid();
        }
      }
      ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      return ok;
    };
    std::vector<double> serve_ms;
    int serve_valid = 0;
    {
      httplib::Client c("127.0.0.1", port);
      c.set_read_timeout(300, 0);
      for (const json& p : prompts) {
        double ms = 0;
        serve_valid += one(c, p, ms);
        serve_ms.push_back(ms);
      }
    }
    std::vector<double> conc_ms(prompts.size());
    const auto tc = std::chrono::steady_clock::now();
    {
      std::vector<std::thread> clients;
      for (int t = 0; t < 4; ++t)
        clients.emplace_back([&, t] {
          httplib::Client c("127.0.0.1", port);
          c.set_read_timeout(600, 0);
          for (size_t i = size_t(t); i < prompts.size(); i += 4) one(c, prompts[i], conc_ms[i]);
        });
      for (auto& th : clients) th.join();
    }
    const double conc_wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - tc).count();
    server.stop();
    serving.join();
    const json out = {{"bundle", bundle_dir},
                      {"model", bundle.manifest["model"]},
                      {"guidelines", gs.size()},
                      {"seed", seed},
                      {"max_new_tokens", max_new_tokens},
                      {"steps", steps},
                      {"run", {{"policy_ms", quantiles(run_ms)}, {"valid_calls", valid}}},
                      {"serve_1_client", {{"request_ms", quantiles(serve_ms)}, {"tool_calls_valid", serve_valid}}},
                      {"serve_4_clients", {{"request_ms", quantiles(conc_ms)}, {"wall_s", conc_wall},
                                           {"requests_per_s", double(prompts.size()) / conc_wall}}}};
    std::cout << out.dump(2) << std::endl;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_deploy: %s\n", e.what());
    return 1;
  }
  return 0;
}
