// The copy probe (see copy_probe.h).
#include "eval/copy_probe.h"

#include <chrono>
#include <random>
#include <utility>
#include <sstream>

#include "common/error.h"
#include "common/files.h"
#include "reward/dense_reward.h"

namespace russ {

using nlohmann::json;

std::vector<ProbeTask> copy_probe_tasks(const CopyProbeOptions& opt) {
  if (opt.episodes <= 0) fail(Location{"copy probe"}, "episodes must be positive");
  SyntheticTaskGenerator gen(opt.tasks);
  std::mt19937_64 rng(opt.seed);
  std::vector<ProbeTask> out;
  for (int i = 0; i < opt.episodes; ++i) {
    ProbeTask p{gen.generate(rng), {}};
    p.episode = gen.run_episode(p.task, opt.seed * 1000003 + static_cast<uint64_t>(i), "probe/" + std::to_string(i));
    out.push_back(std::move(p));
  }
  return out;
}

CopyProbeResult run_copy_probe(const CopyProbeOptions& opt, const ProbeResponder& respond) {
  const auto t0 = std::chrono::steady_clock::now();
  CopyProbeResult r;
  for (const ProbeTask& pt : copy_probe_tasks(opt)) {
    const SyntheticTask& task = pt.task;
    const TraceEpisode& ep = pt.episode;
    const std::string& id = ep.id;
    std::vector<PromptInput> prompts;
    for (size_t t = 0; t < ep.turns.size(); ++t) prompts.push_back(ep.prompt_before(t));
    const std::vector<std::string> responses = respond(task, prompts);
    if (responses.size() != prompts.size())
      fail(Location{id}, "the policy gave " + std::to_string(responses.size()) + " responses to " +
                             std::to_string(prompts.size()) + " prompts");
    const DenseArgumentReward reward(task.catalog);
    for (size_t t = 0; t < ep.turns.size(); ++t) {
      const ToolCall& ref = ep.turns[t].call;
      StepResult s = score_step(task.catalog, ref, responses[t]);
      s.guideline = "synthetic";
      s.episode = id;
      s.step = t;
      const bool terminal = task.catalog.get(ref.name).terminal;
      r.exact.n++, r.tool.n++, r.validity.n++;
      r.exact.k += s.correct;
      r.validity.k += s.valid;
      if (!terminal) r.exact_non_terminal.n++, r.exact_non_terminal.k += s.correct;
      const RewardBreakdown b = reward.score_text(ref, responses[t]);
      if (b.tool_match) {
        r.tool.k++;
        for (const auto& [key, ok] : b.key_correct) {
          if (!ref.arguments.contains(key)) continue;
          Rate& rate = ref.arguments[key].is_string() ? r.name_args : r.number_args;
          if (!ref.arguments[key].is_string() && !ref.arguments[key].is_number()) continue;
          rate.n++;
          rate.k += ok;
        }
      }
      r.reference_calls.push_back(ref.to_json());
      r.steps.push_back(std::move(s));
    }
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

json CopyProbeResult::to_json() const {
  return {{"exact", exact.to_json()},
          {"exact_non_terminal", exact_non_terminal.to_json()},
          {"tool", tool.to_json()},
          {"validity", validity.to_json()},
          {"name_arguments_given_tool", name_args.to_json()},
          {"number_arguments_given_tool", number_args.to_json()},
          {"n_steps", steps.size()},
          {"seconds", seconds}};
}

std::string CopyProbeResult::markdown() const {
  std::ostringstream o;
  auto row = [&](const char* what, const Rate& r) {
    char buf[200];
    const Interval c = r.ci();
    std::snprintf(buf, sizeof buf, "| %s | %zu/%zu | %.3f | [%.3f, %.3f] |\n", what, r.k, r.n, r.value(), c.lo, c.hi);
    o << buf;
  };
  o << "| copy probe (fresh synthetic tasks) | k/n | value | Wilson 95% |\n|---|---|---|---|\n";
  row("exact call", exact);
  row("exact call, non-terminal steps", exact_non_terminal);
  row("tool", tool);
  row("validity", validity);
  row("names copied (tool right)", name_args);
  row("numbers copied (tool right)", number_args);
  return o.str();
}

void write_copy_probe(const CopyProbeResult& r, const CopyProbeOptions& opt, const std::string& out_dir, const json& extra) {
  make_dirs(out_dir);
  json j = r.to_json();
  j["episodes"] = opt.episodes;
  j["seed"] = opt.seed;
  j["tasks"] = russ::to_json(opt.tasks);
  for (const auto& [k, v] : extra.items()) j[k] = v;
  write_file_atomic(out_dir + "/probe.json", j.dump(2) + "\n");
  write_file_atomic(out_dir + "/probe.md", r.markdown());
  std::string lines;
  for (size_t i = 0; i < r.steps.size(); ++i) {
    const StepResult& s = r.steps[i];
    lines += json{{"episode", s.episode}, {"step", s.step}, {"reference", r.reference_calls[i]},
                  {"response", s.response}, {"correct", s.correct}, {"valid", s.valid}, {"reward", s.reward}}
                 .dump() +
             "\n";
  }
  write_file_atomic(out_dir + "/responses.jsonl", lines);
}

}  // namespace russ
