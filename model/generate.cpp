// Generation loop: one prefill over the left-padded batch, then one cached decode step per token; sampling and
// constraint masking run on the CPU copy of the last-position logits.
#include "model/generate.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <random>

#include "common/error.h"

namespace russ::model {
namespace {

struct RowState {
  ToolCallGrammar::State grammar;
  bool done = false;
};

// Picks a token from scores z (already divided by T) restricted to `allowed` (all when null).
int pick(const float* z, int V, const std::vector<char>* allowed, const GenerationOptions& opt, std::mt19937_64& rng,
         std::vector<int>& idx) {
  if (opt.temperature <= 0.0 && !allowed) return static_cast<int>(std::max_element(z, z + V) - z);
  idx.clear();
  for (int i = 0; i < V; ++i)
    if (!allowed || (*allowed)[i]) idx.push_back(i);
  if (idx.empty()) return -1;
  if (opt.temperature <= 0.0)
    return *std::max_element(idx.begin(), idx.end(), [&](int a, int b) { return z[a] < z[b]; });
  if (opt.top_k > 0 && static_cast<int>(idx.size()) > opt.top_k) {
    std::nth_element(idx.begin(), idx.begin() + opt.top_k, idx.end(), [&](int a, int b) { return z[a] > z[b]; });
    idx.resize(opt.top_k);
  }
  float mx = -INFINITY;
  for (int i : idx) mx = std::max(mx, z[i]);
  std::vector<double> p(idx.size());
  double sum = 0;
  for (size_t i = 0; i < idx.size(); ++i) sum += (p[i] = std::exp(double(z[idx[i]]) - mx));
  if (opt.top_p < 1.0) {
    std::vector<size_t> order(idx.size());
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return p[a] > p[b]; });
    double cum = 0;
    size_t keep = 0;
    while (keep < order.size()) {
      cum += p[order[keep++]] / sum;
      if (cum >= opt.top_p) break;
    }
    std::vector<int> idx2;
    std::vector<double> p2;
    sum = 0;
    for (size_t k = 0; k < keep; ++k) {
      idx2.push_back(idx[order[k]]);
      p2.push_back(p[order[k]]);
      sum += p[order[k]];
    }
    idx.swap(idx2);
    p.swap(p2);
  }
  double u = std::uniform_real_distribution<double>(0.0, sum)(rng);
  for (size_t i = 0; i < idx.size(); ++i) {
    u -= p[i];
    if (u <= 0) return idx[i];
  }
  return idx.back();
}

}  // namespace

Generator::Generator(CausalLM model, const Tokenizer* tokenizer, const nlohmann::json& tools)
    : model_(std::move(model)), tok_(tokenizer), tools_(tools) {
  if (!tools.is_null()) grammar_ = std::make_unique<ToolCallGrammar>(tools);
}

Generator::~Generator() = default;

std::vector<Generation> Generator::generate(const std::vector<std::vector<int>>& prompts, const GenerationOptions& opt) {
  return run(prompts, opt, false);
}

Generation Generator::generate_cached(const std::vector<int>& prompt, const GenerationOptions& opt) {
  return run({prompt}, opt, true).at(0);
}

std::vector<Generation> Generator::run(const std::vector<std::vector<int>>& prompts, const GenerationOptions& opt, bool reuse) {
  c10::InferenceMode inference;
  const int B = static_cast<int>(prompts.size());
  const int V = static_cast<int>(model_->config().vocab_size);
  if (B == 0) return {};
  if (opt.constrained && (!tok_ || !grammar_))
    fail("constrained decoding needs a tokenizer and the tool catalog", "pass --tools or load a handbook");
  if (!opt.stop.empty() && !tok_) fail("stop strings need a tokenizer");
  std::unique_ptr<ToolCallGrammar> local_grammar;
  const ToolCallGrammar* grammar = grammar_.get();
  if (opt.constrained) {  // options may differ per call (think budget, start state)
    local_grammar = std::make_unique<ToolCallGrammar>(tools_, opt.grammar);
    grammar = local_grammar.get();
  }
  std::vector<int> eos = opt.eos_ids;
  if (eos.empty() && tok_) {
    eos.push_back(tok_->eos_id());
    if (const int im_end = tok_->piece_to_id("<|im_end|>"); im_end >= 0) eos.push_back(im_end);
  } else if (eos.empty() && model_->config().eos_token_id >= 0) {
    eos.push_back(static_cast<int>(model_->config().eos_token_id));
  }
  std::vector<char> is_eos(V, 0);
  for (int e : eos)
    if (e >= 0 && e < V) is_eos[e] = 1;

  // Left-pad to a common length; the pad cells are masked out and do not advance RoPE positions.
  size_t P = 0;
  for (const auto& p : prompts) {
    if (p.empty()) fail("every prompt needs at least one token");
    P = std::max(P, p.size());
    for (int id : p)
      if (id < 0 || id >= V) fail("prompt token id " + std::to_string(id) + " is outside the vocabulary");
  }
  const auto dev = model_->device();
  torch::Tensor ids = torch::zeros({B, static_cast<int64_t>(P)}, torch::kInt64);
  torch::Tensor mask = torch::zeros({B, static_cast<int64_t>(P)}, torch::kBool);
  bool padded = false;
  for (int b = 0; b < B; ++b) {
    const size_t off = P - prompts[b].size();
    padded |= off > 0;
    for (size_t i = 0; i < prompts[b].size(); ++i) ids[b][off + i] = prompts[b][i];
    mask.narrow(0, b, 1).narrow(1, off, prompts[b].size()).fill_(true);
  }
  KvCache local;
  KvCache* cache_ptr = &local;
  int64_t keep = 0;  // prompt tokens whose keys/values are reused from the prefix cache
  const int64_t need = static_cast<int64_t>(P) + opt.max_new_tokens;
  if (reuse) {
    if (!prefix_cache_ || prefix_cache_->capacity < need) {
      const int64_t cap = std::max<int64_t>(need + 1024, prefix_cache_ ? 2 * prefix_cache_->capacity : 0);
      prefix_cache_ = std::make_unique<KvCache>(model_->new_cache(1, cap));
      cached_tokens_.clear();
    }
    const std::vector<int>& p = prompts[0];
    while (keep < static_cast<int64_t>(cached_tokens_.size()) && keep + 1 < static_cast<int64_t>(p.size()) &&
           cached_tokens_[keep] == p[keep])
      ++keep;
    KvCache& c = *prefix_cache_;
    c.length = keep;  // forget everything after the common prefix
    c.key_valid.narrow(1, keep, c.capacity - keep).fill_(false);
    c.next_pos.fill_(keep);
    c.any_padding = false;
    cache_ptr = prefix_cache_.get();
    reused_tokens_ = keep;
  } else {
    local = model_->new_cache(B, need);
  }
  KvCache& cache = *cache_ptr;
  const torch::Tensor fresh = ids.narrow(1, keep, static_cast<int64_t>(P) - keep);
  torch::Tensor hidden = model_->forward_cached(fresh.to(dev), cache, padded ? mask.to(dev) : torch::Tensor());
  torch::Tensor logits = model_->logits(hidden.select(1, static_cast<int64_t>(P) - keep - 1));

  std::vector<Generation> out(B);
  std::vector<RowState> rows(B);
  for (auto& r : rows) r.grammar = grammar ? grammar->initial() : ToolCallGrammar::State{};
  std::mt19937_64 rng(opt.seed);
  std::vector<int> scratch;
  std::vector<char> allowed(V);
  const double T = opt.temperature > 0 ? opt.temperature : 1.0;

  auto token_fits = [&](const RowState& r, int t) {
    if (is_eos[t]) return grammar->complete(r.grammar);
    const std::string& text = tok_->token_text(t);
    if (text.empty()) return false;
    ToolCallGrammar::State s = r.grammar;
    return grammar->feed(s, text);
  };

  for (int step = 0; step < opt.max_new_tokens; ++step) {
    // Scores z = logits / T and their log-normaliser, vectorised over the batch; rows are then picked in C++.
    const torch::Tensor zt = (logits.to(torch::kCPU, torch::kFloat32) / T).contiguous();
    const torch::Tensor lse_t = torch::logsumexp(zt, -1).contiguous();
    const float* base = zt.data_ptr<float>();
    const float* lse_row = lse_t.data_ptr<float>();
    std::vector<int64_t> next(B, eos.empty() ? 0 : eos[0]);
    for (int b = 0; b < B; ++b) {
      RowState& r = rows[b];
      if (r.done) continue;
      const float* zrow = base + static_cast<size_t>(b) * V;
      const double lse = lse_row[b];
      int t = pick(zrow, V, nullptr, opt, rng, scratch);
      if (opt.constrained && !token_fits(r, t)) {  // sample first; mask the whole vocabulary only on rejection
        std::array<signed char, 256> first_ok;
        first_ok.fill(-1);
        for (int i = 0; i < V; ++i) {
          if (is_eos[i] || tok_->token_text(i).empty()) {
            allowed[i] = token_fits(r, i);
            continue;
          }
          const auto c = static_cast<unsigned char>(tok_->token_text(i)[0]);
          if (first_ok[c] < 0) {
            ToolCallGrammar::State s = r.grammar;
            first_ok[c] = grammar->feed(s, static_cast<char>(c)) ? 1 : 0;
          }
          allowed[i] = first_ok[c] && token_fits(r, i);
        }
        t = pick(zrow, V, &allowed, opt, rng, scratch);
        if (t < 0) {
          r.done = true;
          out[b].finish_reason = "constraint";
          continue;
        }
      }
      Generation& g = out[b];
      g.tokens.push_back(t);
      g.logprobs.push_back(static_cast<float>(zrow[t] - lse));
      next[b] = t;
      if (opt.constrained && !is_eos[t]) grammar->feed(r.grammar, tok_->token_text(t));
      if (is_eos[t]) {
        r.done = true;
        g.finish_reason = "eos";
        continue;
      }
      if (tok_) {
        const std::string& piece = tok_->token_text(t);
        g.text += piece;
        for (const auto& s : opt.stop) {
          const size_t from = g.text.size() > s.size() + piece.size() ? g.text.size() - s.size() - piece.size() : 0;
          const size_t at = g.text.find(s, from);
          if (!s.empty() && at != std::string::npos) {
            g.text.resize(at);
            r.done = true;
            g.finish_reason = "stop";
            break;
          }
        }
        if (r.done) continue;
      }
      if (opt.constrained && grammar->complete(r.grammar) && eos.empty()) {
        r.done = true;
        g.finish_reason = "stop";
      }
    }
    if (std::all_of(rows.begin(), rows.end(), [](const RowState& r) { return r.done; })) break;
    if (step + 1 == opt.max_new_tokens) break;
    const torch::Tensor next_ids = torch::from_blob(next.data(), {B, 1}, torch::kInt64).to(dev);
    logits = model_->logits(model_->forward_cached(next_ids, cache).squeeze(1));
  }
  for (auto& g : out)
    if (g.finish_reason.empty()) g.finish_reason = "length";
  if (reuse) {  // the cache now holds the prompt and every generated token that was fed back
    cached_tokens_ = prompts[0];
    cached_tokens_.insert(cached_tokens_.end(), out[0].tokens.begin(), out[0].tokens.end());
    cached_tokens_.resize(static_cast<size_t>(std::min<int64_t>(cache.length, static_cast<int64_t>(cached_tokens_.size()))));
  }
  return out;
}

}  // namespace russ::model
