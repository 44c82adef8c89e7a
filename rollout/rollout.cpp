// Rollout (see rollout.h): batching, the policy/value forward pass, reference log-probabilities with the adapter
// off, trace contexts, and the step / episode samplers.
#include "rollout/rollout.h"

#include <algorithm>
#include <array>
#include <limits>
#include <map>
#include <memory>

#include "common/error.h"
#include "common/files.h"
#include "common/text.h"
#include "datasets/trace.h"
#include "model/runtime.h"
#include "agent/expert.h"
#include "agent/scan.h"

namespace russ::rollout {

namespace {

std::string strip_im_end(std::string text) {
  if (text::ends_with(text, ChatTemplate::kImEnd)) text.resize(text.size() - std::string(ChatTemplate::kImEnd).size());
  return text;
}

// Replays the tool-call grammar over a constrained response and records, at every position, the tokens the
// decoder allowed there — generate.cpp's rule: an end-of-sequence id only once the call is complete, never a token
// with empty text, otherwise the token's text must continue the grammar. A sampled token outside its set means the
// replay and the decoder disagree, which is an error rather than a silent wrong log-probability.
void record_allowed(Sample& s, const model::ToolCallGrammar& grammar, const model::Tokenizer& tok,
                    const std::vector<char>& is_eos) {
  const int V = static_cast<int>(is_eos.size());
  const int64_t W = (V + 63) / 64, R = static_cast<int64_t>(s.response.size());
  s.allowed_words = W;
  s.allowed.assign(static_cast<size_t>(R * W), 0);
  s.allowed_count.assign(static_cast<size_t>(R), 0);
  model::ToolCallGrammar::State state = grammar.initial();
  for (int64_t j = 0; j < R; ++j) {
    uint64_t* bits = s.allowed.data() + j * W;
    std::array<signed char, 256> first_ok;
    first_ok.fill(-1);
    const bool complete = grammar.complete(state);
    int32_t count = 0;
    for (int v = 0; v < V; ++v) {
      bool ok;
      if (is_eos[v]) {
        ok = complete;
      } else {
        const std::string& text = tok.token_text(v);
        ok = false;
        if (!text.empty()) {
          const auto c = static_cast<unsigned char>(text[0]);
          if (first_ok[c] < 0) {
            model::ToolCallGrammar::State probe = state;
            first_ok[c] = grammar.feed(probe, static_cast<char>(c)) ? 1 : 0;
          }
          if (first_ok[c]) {
            model::ToolCallGrammar::State probe = state;
            ok = grammar.feed(probe, text);
          }
        }
      }
      if (ok) {
        bits[v >> 6] |= uint64_t{1} << (v & 63);
        ++count;
      }
    }
    s.allowed_count[j] = count;
    const int64_t t = s.response[j];
    if (t < 0 || t >= V || !((bits[t >> 6] >> (t & 63)) & 1u))
      fail("sample " + s.context_id + ": response token " + std::to_string(j) + " (id " + std::to_string(t) +
           ") is outside the grammar's allowed set on replay");
    if (!is_eos[t]) grammar.feed(state, tok.token_text(static_cast<int>(t)));
  }
}

}  // namespace

ValueHeadImpl::ValueHeadImpl(int64_t hidden) { summary = register_module("summary", torch::nn::Linear(hidden, 1)); }

torch::Tensor ValueHeadImpl::forward(const torch::Tensor& hidden) {
  return summary->forward(hidden.to(torch::kFloat32)).squeeze(-1);
}

TokenBatch make_batch(const std::vector<Sample>& samples, const std::vector<size_t>& rows, int64_t vocab) {
  if (rows.empty()) fail("make_batch: no rows");
  int64_t L = 0, T = 0;
  for (size_t r : rows) {
    const Sample& s = samples.at(r);
    if (s.prompt.empty()) fail("sample " + s.context_id + " has an empty prompt");
    if (s.response.empty()) fail("sample " + s.context_id + " has an empty response");
    L = std::max<int64_t>(L, static_cast<int64_t>(s.prompt.size() + s.response.size()));
    T = std::max<int64_t>(T, static_cast<int64_t>(s.response.size()));
  }
  const int64_t B = static_cast<int64_t>(rows.size());
  std::vector<int64_t> ids(B * L, 0), attn(B * L, 0), gather(B * T, 0), targets(B * T, 0);
  std::vector<float> mask(B * T, 0.f);
  TokenBatch b;
  for (int64_t i = 0; i < B; ++i) {
    const Sample& s = samples[rows[i]];
    const int64_t P = static_cast<int64_t>(s.prompt.size()), R = static_cast<int64_t>(s.response.size());
    for (int64_t t = 0; t < P; ++t) ids[i * L + t] = s.prompt[t];
    for (int64_t t = 0; t < R; ++t) ids[i * L + P + t] = s.response[t];
    for (int64_t t = 0; t < P + R; ++t) attn[i * L + t] = 1;
    for (int64_t j = 0; j < T; ++j) {
      // Response token j sits at position P + j and is predicted by the hidden state at P + j - 1.
      gather[i * T + j] = j < R ? P + j - 1 : P + R - 1;
      if (j < R) {
        targets[i * T + j] = s.response[j];
        mask[i * T + j] = 1.f;
      }
    }
    b.tokens += P + R;
  }
  b.ids = torch::tensor(ids).view({B, L});
  if (b.tokens != B * L) b.attn = torch::tensor(attn).view({B, L});
  b.gather = torch::tensor(gather).view({B, T});
  b.targets = torch::tensor(targets).view({B, T});
  b.mask = torch::tensor(mask).view({B, T});
  b.choice = b.mask;
  bool any_allowed = false;
  for (size_t r : rows) any_allowed |= !samples[r].allowed.empty();
  if (any_allowed && vocab > 0) {
    std::vector<uint8_t> allowed(static_cast<size_t>(B * T * vocab), 1);  // padding and unconstrained rows: all
    std::vector<float> choice = mask;
    for (int64_t i = 0; i < B; ++i) {
      const Sample& s = samples[rows[i]];
      if (s.allowed.empty()) continue;
      const int64_t R = static_cast<int64_t>(s.response.size()), W = s.allowed_words;
      if (W * 64 < vocab || static_cast<int64_t>(s.allowed.size()) != R * W)
        fail("sample " + s.context_id + ": its allowed sets do not cover the vocabulary of " + std::to_string(vocab));
      for (int64_t j = 0; j < R; ++j) {
        const uint64_t* bits = s.allowed.data() + j * W;
        uint8_t* out = allowed.data() + (i * T + j) * vocab;
        for (int64_t v = 0; v < vocab; ++v) out[v] = (bits[v >> 6] >> (v & 63)) & 1u;
        if (s.allowed_count[j] <= 1) choice[i * T + j] = 0.f;
      }
    }
    b.allowed = torch::from_blob(allowed.data(), {B, T, vocab}, torch::kUInt8).to(torch::kBool);  // copies
    b.choice = torch::tensor(choice).view({B, T});
  }
  return b;
}

ForwardOut forward_batch(model::CausalLM& net, ValueHead* head, const TokenBatch& batch, double temperature, bool bf16,
                         bool entropy, bool value_grad_into_policy) {
  const double T = temperature > 0 ? temperature : 1.0;
  model::CpuAutocastBf16 autocast(bf16);
  const torch::Tensor hidden = net->hidden_states(batch.ids, batch.attn);  // [B, L, H]
  const int64_t B = hidden.size(0), H = hidden.size(2), R = batch.gather.size(1);
  const torch::Tensor h = hidden.gather(1, batch.gather.unsqueeze(-1).expand({B, R, H}));  // [B, T, H]
  torch::Tensor z = net->logits(h).to(torch::kFloat32) / T;                                 // [B, T, V]
  // Constrained decoding: the distribution the sampler drew from is the one restricted to the allowed set.
  if (batch.allowed.defined()) z = z.masked_fill(batch.allowed.logical_not(), -std::numeric_limits<float>::infinity());
  const torch::Tensor logp_all = torch::log_softmax(z, -1);
  ForwardOut out;
  out.logprobs = logp_all.gather(-1, batch.targets.unsqueeze(-1)).squeeze(-1) * batch.mask;
  if (head) {
    model::CpuAutocastBf16 fp32(false);  // the value head stays fp32
    const torch::Tensor hv = value_grad_into_policy ? h : h.detach();
    out.values = (*head)->forward(hv.to(torch::kFloat32)) * batch.mask;
  }
  if (entropy) {
    // p log p with p = 0 outside the allowed set (where log p is -inf): those terms are 0.
    const torch::Tensor logp_finite = batch.allowed.defined() ? logp_all.masked_fill(batch.allowed.logical_not(), 0.f) : logp_all;
    out.entropy = -(logp_all.exp() * logp_finite).sum(-1) * batch.mask;
  }
  return out;
}

void score_samples(model::CausalLM& net, ValueHead& head, std::vector<Sample>& samples, double temperature, bool bf16,
                   int batch) {
  // Grad mode stays on: the model's inference-only fast paths (fused QKV GEMMs, the hand-written RMSNorm) are then
  // off, so these passes run the very kernels of the PPO update. The old log-probabilities then equal the first
  // update's bit for bit (ratio exactly 1), and with the fresh zero adapter the reference equals the policy
  // (KL exactly 0). The graph of each pass is dropped with its outputs (copied out detached below).
  torch::AutoGradMode same_kernels_as_training(true);
  const bool was_training = net->is_training();
  net->eval();
  const bool adapters = net->adapters_enabled();
  for (size_t start = 0; start < samples.size(); start += static_cast<size_t>(std::max(1, batch))) {
    std::vector<size_t> rows;
    for (size_t i = start; i < std::min(samples.size(), start + static_cast<size_t>(std::max(1, batch))); ++i) rows.push_back(i);
    const TokenBatch b = make_batch(samples, rows, net->config().vocab_size);
    net->set_adapters_enabled(adapters);
    const ForwardOut pol = forward_batch(net, &head, b, temperature, bf16, false);
    net->set_adapters_enabled(false);  // the reference policy: the same network without the adapter
    const ForwardOut ref = forward_batch(net, nullptr, b, temperature, bf16, false);
    net->set_adapters_enabled(adapters);
    const torch::Tensor lp = pol.logprobs.detach().contiguous(), rl = ref.logprobs.detach().contiguous(),
                        v = pol.values.detach().contiguous();
    const int64_t T = lp.size(1);
    for (size_t i = 0; i < rows.size(); ++i) {
      Sample& s = samples[rows[i]];
      const size_t R = s.response.size();
      const float* plp = lp.data_ptr<float>() + i * T;
      const float* prl = rl.data_ptr<float>() + i * T;
      const float* pv = v.data_ptr<float>() + i * T;
      s.logprobs.assign(plp, plp + R);
      s.ref_logprobs.assign(prl, prl + R);
      s.values.assign(pv, pv + R);
    }
  }
  net->set_adapters_enabled(adapters);
  if (was_training) net->train();
}

std::vector<StepContext> load_step_contexts(const std::string& path, const ChatTemplateConfig& tmpl_cfg,
                                            const model::Tokenizer& tok, int max_prompt_tokens, size_t* skipped) {
  std::vector<StepContext> out;
  std::map<std::string, ChatTemplate> templates;  // by tools JSON
  size_t skip = 0;
  int line_no = 0;
  for (const auto& line : text::split(read_file(path), '\n')) {
    ++line_no;
    if (text::trim(line).empty()) continue;
    nlohmann::json rec;
    try {
      rec = nlohmann::json::parse(line);
    } catch (const nlohmann::json::exception& e) {
      fail(Location{path, line_no}, std::string("not a JSON line: ") + e.what());
    }
    const nlohmann::json tools = rec.value("tools", nlohmann::json::array());
    auto t = templates.find(tools.dump());
    if (t == templates.end()) t = templates.emplace(tools.dump(), ChatTemplate(tmpl_cfg, tools)).first;
    const std::string version = rec.value("/metadata/template"_json_pointer, std::string());
    if (!version.empty() && version != t->second.version())
      fail(Location{path, line_no}, "record rendered with template " + version + ", the config asks for " + t->second.version(),
           "set chat_template to the dataset's form");
    const TraceExample ex = parse_record(rec, path + ":" + std::to_string(line_no));
    StepContext c;
    c.id = ex.episode_id + "#" + std::to_string(ex.step);
    c.prompt_ids = tok.encode(t->second.render_prompt(ex.prompt));
    c.reference = ex.call;
    c.guideline = ex.prompt.guideline;
    if (max_prompt_tokens > 0 && static_cast<int>(c.prompt_ids.size()) > max_prompt_tokens) {
      ++skip;
      continue;
    }
    out.push_back(std::move(c));
  }
  if (skipped) *skipped = skip;
  if (out.empty())
    fail(Location{path}, "no usable step records" + (skip ? " (" + std::to_string(skip) + " over max_prompt_tokens)" : std::string()),
         "build a dataset with `russ dataset build` or raise max_prompt_tokens");
  return out;
}

Sampler::Sampler(model::CausalLM net, const model::Tokenizer& tok, const ChatTemplate& tmpl, const ToolCatalog& catalog)
    : net_(net), tok_(tok), tmpl_(tmpl), catalog_(catalog), reward_(catalog), gen_(net, &tok, catalog.openai_tools()) {}

std::vector<int> Sampler::encode_prompt(const PromptInput& in) const { return tok_.encode(tmpl_.render_prompt(in)); }

const model::ToolCallGrammar& Sampler::grammar_for(const std::string& guideline, const RolloutOptions& opt) {
  const bool grounded = !opt.context_enum_keys.empty() && !guideline.empty();
  std::string key = std::to_string(opt.max_think_chars) + (opt.sorted_keys ? "|s|" : "|u|");
  if (grounded) key += text::join(opt.context_enum_keys, ",") + (opt.one_step_values ? "|1|" : "|0|") + guideline;
  auto it = grammars_.find(key);
  if (it == grammars_.end()) {
    model::ToolGrammarOptions g;
    g.max_think_chars = opt.max_think_chars;
    g.sorted_keys = opt.sorted_keys;
    const nlohmann::json tools = grounded ? model::restrict_enums_to_context(catalog_.openai_tools(), guideline, opt.context_enum_keys,
                                                                           opt.one_step_values)
                                          : catalog_.openai_tools();
    if (grammars_.size() > 256) grammars_.clear();  // a bounded cache: one entry per guideline in practice
    it = grammars_.emplace(key, std::make_unique<model::ToolCallGrammar>(tools, g)).first;
  }
  return *it->second;
}

std::vector<Sample> Sampler::generate(const std::vector<std::vector<int>>& prompts, const std::vector<ToolCall>& refs,
                                      const std::vector<std::string>& ids, const std::vector<std::string>& guidelines,
                                      const RolloutOptions& opt, uint64_t seed) {
  model::GenerationOptions go;
  go.max_new_tokens = opt.max_new_tokens;
  go.temperature = opt.temperature;
  go.top_k = opt.top_k;
  go.top_p = opt.top_p;
  go.seed = seed;
  go.constrained = opt.constrained;
  go.grammar.max_think_chars = opt.max_think_chars;
  go.grammar.sorted_keys = opt.sorted_keys;
  // One grammar per row, the one evaluation would decode that context with.
  std::vector<const model::ToolCallGrammar*> rows;
  if (opt.constrained) {
    for (size_t i = 0; i < prompts.size(); ++i) rows.push_back(&grammar_for(i < guidelines.size() ? guidelines[i] : std::string(), opt));
    go.row_grammars = rows;
  }
  const bool was_training = net_->is_training();
  net_->eval();
  std::vector<model::Generation> gens;
  {
    torch::NoGradGuard no_grad;
    gens = gen_.generate(prompts, go);
  }
  if (was_training) net_->train();
  // The allowed sets of constrained decoding, replayed with each row's grammar and the decoder's end ids.
  std::vector<char> is_eos;
  const bool record = opt.constrained && opt.record_allowed;
  if (record) {
    is_eos.assign(static_cast<size_t>(net_->config().vocab_size), 0);
    for (int e : {tok_.eos_id(), tok_.piece_to_id("<|im_end|>")})
      if (e >= 0 && e < static_cast<int>(is_eos.size())) is_eos[e] = 1;
  }
  std::vector<Sample> out(prompts.size());
  for (size_t i = 0; i < prompts.size(); ++i) {
    Sample& s = out[i];
    s.context_id = ids[i];
    s.prompt.assign(prompts[i].begin(), prompts[i].end());
    s.response.assign(gens[i].tokens.begin(), gens[i].tokens.end());
    s.sampler_logprobs = gens[i].logprobs;
    s.text = strip_im_end(gens[i].text);
    s.finish_reason = gens[i].finish_reason;
    s.eos = gens[i].finish_reason == "eos";
    s.reference = refs[i];
    s.breakdown = reward_.score_text(refs[i], s.text);
    s.score = s.breakdown.reward;
    if (record) record_allowed(s, *rows[i], tok_, is_eos);
  }
  return out;
}

std::vector<Sample> Sampler::sample_steps(const std::vector<StepContext>& contexts, const RolloutOptions& opt) {
  std::vector<Sample> out;
  const size_t gb = static_cast<size_t>(std::max(1, opt.generation_batch));
  for (size_t start = 0; start < contexts.size(); start += gb) {
    std::vector<std::vector<int>> prompts;
    std::vector<ToolCall> refs;
    std::vector<std::string> ids, guidelines;
    for (size_t i = start; i < std::min(contexts.size(), start + gb); ++i) {
      prompts.push_back(contexts[i].prompt_ids);
      refs.push_back(contexts[i].reference);
      ids.push_back(contexts[i].id);
      guidelines.push_back(contexts[i].guideline);
    }
    // A distinct sampler stream per generation batch, fixed by (seed, batch index).
    std::vector<Sample> part = generate(prompts, refs, ids, guidelines, opt, opt.seed * 1000003ull + start);
    for (auto& s : part) out.push_back(std::move(s));
  }
  return out;
}

namespace {

// The expert has no reference for this state (the episode is over for it, or the history left the guideline).
struct NoReference {};

// The current policy as an rt::Policy that records a Sample per step, the expert's call as its reference.
class RecordingPolicy : public rt::Policy {
 public:
  using Generate = std::function<Sample(const std::vector<int>&, const ToolCall&, const std::string&, uint64_t)>;
  RecordingPolicy(const Guideline& g, const ChatTemplate& tmpl, const model::Tokenizer& tok, Generate gen, std::string id,
                  uint64_t seed)
      : g_(g), tmpl_(tmpl), tok_(tok), gen_(std::move(gen)), id_(std::move(id)), seed_(seed) {}
  std::string name() const override { return "rollout"; }
  std::string respond(const rt::History& h) override {
    rt::ExpertDecision d;
    try {
      d = rt::expert_decide(g_, h);
    } catch (const Error&) {
      throw NoReference{};
    }
    if (d.step < 0) throw NoReference{};
    PromptInput in;
    in.query = h.task;
    in.guideline = g_.render();
    for (const auto& s : h.steps) in.history.push_back({s.response, s.observation});
    const std::string id = id_ + "#" + std::to_string(h.steps.size());
    samples.push_back(gen_(tok_.encode(tmpl_.render_prompt(in)), d.call, id, seed_ * 7919ull + h.steps.size()));
    return samples.back().text;
  }
  std::vector<Sample> samples;

 private:
  const Guideline& g_;
  const ChatTemplate& tmpl_;
  const model::Tokenizer& tok_;
  Generate gen_;
  std::string id_;
  uint64_t seed_;
};

}  // namespace

std::vector<Sample> Sampler::sample_episodes(const Handbook& hb, const std::vector<EpisodeSpec>& specs,
                                             const RolloutOptions& opt, int max_episode_steps, EpisodeStats* stats) {
  std::vector<Sample> out;
  EpisodeStats st;
  double steps = 0;
  for (const EpisodeSpec& spec : specs) {
    if (!spec.guideline) fail("episode rollout without a guideline");
    const std::string id = spec.guideline->id + "/s" + std::to_string(spec.seed);
    const std::string rendered = spec.guideline->render();  // what the prompt shows, what the grammar is grounded in
    RecordingPolicy policy(
        *spec.guideline, tmpl_, tok_,
        [&](const std::vector<int>& prompt, const ToolCall& ref, const std::string& sid, uint64_t seed) {
          return std::move(generate({prompt}, {ref}, {sid}, {rendered}, opt, opt.seed * 1000003ull + seed).front());
        },
        id, spec.seed);
    rt::EpisodeOptions eo;
    eo.max_steps = max_episode_steps;
    ++st.episodes;
    try {
      const rt::ScanOutcome o = rt::run_sim_scan(hb, *spec.guideline, spec.seed, &policy, "", eo);
      st.successes += o.success.success;
    } catch (const NoReference&) {
      ++st.aborted;
    } catch (const Error&) {
      ++st.aborted;  // the scan's own expert bookkeeping could not follow the policy's history
    }
    steps += static_cast<double>(policy.samples.size());
    for (auto& s : policy.samples) out.push_back(std::move(s));
  }
  st.mean_steps = st.episodes ? steps / st.episodes : 0;
  if (stats) *stats = st;
  return out;
}

}  // namespace russ::rollout
