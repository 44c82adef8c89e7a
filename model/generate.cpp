// Generation loop: one prefill over the left-padded batch, then one cached decode step per token; sampling and
// constraint masking run on the CPU copy of the last-position logits.
#include "model/generate.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <random>
#include <tuple>

#include "common/error.h"

namespace russ::model {
namespace {

struct RowState {
  const ToolCallGrammar* g = nullptr;  // this row's grammar (constrained decoding)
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
  c10::InferenceMode inference;
  const int B = static_cast<int>(prompts.size());
  if (B == 0) return {};
  check_prompts(prompts);
  // Left-pad to a common length; the pad cells are masked out and do not advance RoPE positions.
  size_t P = 0;
  for (const auto& p : prompts) P = std::max(P, p.size());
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
  KvCache cache = model_->new_cache(B, static_cast<int64_t>(P) + opt.max_new_tokens);
  const torch::Tensor hidden = model_->forward_cached(ids.to(dev), cache, padded ? mask.to(dev) : torch::Tensor());
  const torch::Tensor first = model_->logits(hidden.select(1, static_cast<int64_t>(P) - 1));
  // Every row is fed each step (finished rows an end id) so the batch keeps its shape.
  const int first_eos = eos_ids(opt).empty() ? 0 : eos_ids(opt)[0];
  return decode(B, first, opt, [&](const std::vector<int>& fed, const std::vector<int64_t>& next) {
    std::vector<int64_t> all(B, first_eos);
    for (size_t k = 0; k < next.size(); ++k) all[static_cast<size_t>(fed[k])] = next[k];
    const torch::Tensor next_ids = torch::from_blob(all.data(), {B, 1}, torch::kInt64).to(dev);
    return model_->logits(model_->forward_cached(next_ids, cache).squeeze(1));
  }, /*compact=*/false);
}

Generation Generator::generate_cached(const std::vector<int>& prompt, const GenerationOptions& opt) {
  return generate_rows({prompt}, opt).at(0);
}

std::vector<Generation> Generator::generate_rows(const std::vector<std::vector<int>>& prompts, const GenerationOptions& opt) {
  c10::InferenceMode inference;
  const int B = static_cast<int>(prompts.size());
  if (B == 0) return {};
  check_prompts(prompts);
  int64_t need = 0;
  for (const auto& p : prompts) need = std::max<int64_t>(need, static_cast<int64_t>(p.size()) + opt.max_new_tokens);
  ensure_rows(B, need);
  // Each prompt takes the free row whose tokens share the longest prefix with it (greedy over all pairs). At least
  // one prompt token is always prefilled: its hidden state gives the first logits.
  const int R = static_cast<int>(row_tokens_.size());
  std::vector<std::tuple<int64_t, int, int>> pairs;  // (common prefix, prompt, row)
  for (int b = 0; b < B; ++b)
    for (int r = 0; r < R; ++r) {
      const std::vector<int>& c = row_tokens_[static_cast<size_t>(r)];
      const std::vector<int>& p = prompts[static_cast<size_t>(b)];
      int64_t k = 0;
      while (k < static_cast<int64_t>(c.size()) && k + 1 < static_cast<int64_t>(p.size()) && c[k] == p[k]) ++k;
      pairs.emplace_back(k, b, r);
    }
  std::stable_sort(pairs.begin(), pairs.end(), [](const auto& x, const auto& y) { return std::get<0>(x) > std::get<0>(y); });
  std::vector<int> row_of(B, -1);
  std::vector<char> taken(R, 0);
  std::vector<int64_t> keep(B, 0);
  for (const auto& [k, b, r] : pairs)
    if (row_of[b] < 0 && !taken[r]) {
      row_of[b] = r;
      taken[r] = 1;
      keep[b] = k;
    }
  const auto dev = model_->device();
  KvCache& cache = *rows_cache_;
  std::vector<torch::Tensor> last;
  std::vector<int64_t> lengths(B);
  for (int b = 0; b < B; ++b) {  // row by row: each prefills only its new tokens, at its own length
    const std::vector<int>& p = prompts[static_cast<size_t>(b)];
    const int64_t n = static_cast<int64_t>(p.size()) - keep[b];
    std::vector<int64_t> fresh(p.begin() + keep[b], p.end());
    const torch::Tensor ids = torch::from_blob(fresh.data(), {1, n}, torch::kInt64).to(dev);
    const torch::Tensor hidden = model_->prefill_row(ids, cache, row_of[b], keep[b]);
    last.push_back(hidden.select(1, n - 1));
    lengths[b] = static_cast<int64_t>(p.size());
    row_tokens_[static_cast<size_t>(row_of[b])] = p;
    stats_.prompt_tokens += static_cast<int64_t>(p.size());
    stats_.prefilled_tokens += n;
  }
  reused_tokens_ = keep[0];
  last_row_ = row_of[0];
  const torch::Tensor first = model_->logits(torch::cat(last, 0));
  std::vector<Generation> out = decode(B, first, opt, [&](const std::vector<int>& live, const std::vector<int64_t>& next) {
    std::vector<int64_t> rows, lens;
    for (size_t k = 0; k < live.size(); ++k) {
      const int b = live[k];
      rows.push_back(row_of[b]);
      lens.push_back(lengths[b]);
      row_tokens_[static_cast<size_t>(row_of[b])].push_back(static_cast<int>(next[k]));  // fed back: now cached
      ++lengths[b];
    }
    const torch::Tensor next_ids = torch::from_blob(const_cast<int64_t*>(next.data()),
                                                    {static_cast<int64_t>(next.size())}, torch::kInt64).to(dev);
    return model_->logits(model_->decode_rows(next_ids, cache, rows, lens));
  }, /*compact=*/true);
  ++stats_.calls;
  for (const auto& g : out) stats_.generated_tokens += static_cast<int64_t>(g.tokens.size());
  return out;
}

const std::vector<int>& Generator::cached_tokens() const {
  static const std::vector<int> none;
  return last_row_ < 0 ? none : row_tokens_[static_cast<size_t>(last_row_)];
}

void Generator::ensure_rows(int rows, int64_t capacity) {
  const int R = rows_cache_ ? static_cast<int>(rows_cache_->batch) : 0;
  const int64_t C = rows_cache_ ? rows_cache_->capacity : 0;
  if (rows <= R && capacity <= C) return;
  const int new_rows = std::max(rows, R);
  // Room for a whole conversation at once (the model's context) so that a growing prompt rarely reallocates.
  const int64_t new_cap = std::max<int64_t>({capacity, C > 0 ? 2 * C : 0, model_->config().max_position_embeddings});
  auto fresh = std::make_unique<KvCache>(model_->new_cache(new_rows, new_cap));
  for (int r = 0; r < R; ++r) {  // keep what the old rows hold
    const int64_t n = static_cast<int64_t>(row_tokens_[static_cast<size_t>(r)].size());
    if (n == 0) continue;
    for (size_t l = 0; l < fresh->k.size(); ++l) {
      fresh->k[l].select(0, r).narrow(1, 0, n).copy_(rows_cache_->k[l].select(0, r).narrow(1, 0, n));
      fresh->v[l].select(0, r).narrow(1, 0, n).copy_(rows_cache_->v[l].select(0, r).narrow(1, 0, n));
    }
  }
  rows_cache_ = std::move(fresh);
  row_tokens_.resize(static_cast<size_t>(new_rows));
}

void Generator::check_prompts(const std::vector<std::vector<int>>& prompts) const {
  const int V = static_cast<int>(model_->config().vocab_size);
  for (const auto& p : prompts) {
    if (p.empty()) fail("every prompt needs at least one token");
    for (int id : p)
      if (id < 0 || id >= V) fail("prompt token id " + std::to_string(id) + " is outside the vocabulary");
  }
}

std::vector<int> Generator::eos_ids(const GenerationOptions& opt) const {
  std::vector<int> eos = opt.eos_ids;
  if (eos.empty() && tok_) {
    eos.push_back(tok_->eos_id());
    if (const int im_end = tok_->piece_to_id("<|im_end|>"); im_end >= 0) eos.push_back(im_end);
  } else if (eos.empty() && model_->config().eos_token_id >= 0) {
    eos.push_back(static_cast<int>(model_->config().eos_token_id));
  }
  return eos;
}

const ToolCallGrammar* Generator::grammar_for(const GenerationOptions& opt) {
  if (!opt.constrained) return grammar_.get();
  if (!tok_ || !grammar_) fail("constrained decoding needs a tokenizer and the tool catalog", "pass --tools or load a handbook");
  const ToolGrammarOptions& g = opt.grammar;
  const bool same = call_grammar_ && call_grammar_opt_.start_in_think == g.start_in_think &&
                    call_grammar_opt_.max_think_chars == g.max_think_chars &&
                    call_grammar_opt_.default_max_string == g.default_max_string &&
                    call_grammar_opt_.sorted_keys == g.sorted_keys;
  if (!same) {  // options may differ per call (think budget, start state); compiled once per setting
    call_grammar_ = std::make_unique<ToolCallGrammar>(tools_, g);
    call_grammar_opt_ = g;
  }
  return call_grammar_.get();
}

std::vector<Generation> Generator::decode(int B, torch::Tensor logits, const GenerationOptions& opt,
                                          const Advance& advance, bool compact) {
  const int V = static_cast<int>(model_->config().vocab_size);
  if (!opt.stop.empty() && !tok_) fail("stop strings need a tokenizer");
  const ToolCallGrammar* grammar = grammar_for(opt);
  if (opt.constrained && !opt.row_grammars.empty()) {
    if (static_cast<int>(opt.row_grammars.size()) != B)
      fail("row_grammars has " + std::to_string(opt.row_grammars.size()) + " grammars for " + std::to_string(B) + " prompts");
    for (const ToolCallGrammar* g : opt.row_grammars)
      if (!g) fail("row_grammars holds a null grammar");
  }
  const std::vector<int> eos = eos_ids(opt);
  std::vector<char> is_eos(V, 0);
  for (int e : eos)
    if (e >= 0 && e < V) is_eos[e] = 1;

  std::vector<Generation> out(B);
  std::vector<RowState> rows(B);
  for (int b = 0; b < B; ++b) {
    RowState& r = rows[b];
    r.g = opt.constrained && !opt.row_grammars.empty() ? opt.row_grammars[b] : grammar;
    r.grammar = r.g ? r.g->initial() : ToolCallGrammar::State{};
  }
  std::mt19937_64 rng(opt.seed);
  std::vector<int> scratch;
  std::vector<char> allowed(V);
  const double T = opt.temperature > 0 ? opt.temperature : 1.0;

  auto token_fits = [&](const RowState& r, int t) {
    if (is_eos[t]) return r.g->complete(r.grammar);
    const std::string& text = tok_->token_text(t);
    if (text.empty()) return false;
    ToolCallGrammar::State s = r.grammar;
    return r.g->feed(s, text);
  };

  // live: the rows whose logits are in `logits`, in order (all rows, or with compact only the unfinished ones).
  std::vector<int> live(B);
  std::iota(live.begin(), live.end(), 0);
  for (int step = 0; step < opt.max_new_tokens; ++step) {
    // Scores z = logits / T and their log-normaliser, vectorised over the batch; rows are then picked in C++.
    const torch::Tensor zt = (logits.to(torch::kCPU, torch::kFloat32) / T).contiguous();
    const torch::Tensor lse_t = torch::logsumexp(zt, -1).contiguous();
    const float* base = zt.data_ptr<float>();
    const float* lse_row = lse_t.data_ptr<float>();
    std::vector<int> fed;        // rows whose token is fed back (compact mode: the unfinished ones)
    std::vector<int64_t> next;   // their tokens
    for (size_t k = 0; k < live.size(); ++k) {
      const int b = live[k];
      RowState& r = rows[b];
      if (r.done) continue;
      const float* zrow = base + k * static_cast<size_t>(V);
      const double lse = lse_row[k];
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
            first_ok[c] = r.g->feed(s, static_cast<char>(c)) ? 1 : 0;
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
      if (opt.constrained && !is_eos[t]) r.g->feed(r.grammar, tok_->token_text(t));
      auto feed = [&] {
        fed.push_back(b);
        next.push_back(t);
      };
      if (is_eos[t]) {
        r.done = true;
        g.finish_reason = "eos";
        if (!compact) feed();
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
        if (r.done) {
          if (!compact) feed();
          continue;
        }
      }
      if (opt.constrained && r.g->complete(r.grammar) && eos.empty()) {
        r.done = true;
        g.finish_reason = "stop";
        if (!compact) feed();
        continue;
      }
      feed();
    }
    if (std::all_of(rows.begin(), rows.end(), [](const RowState& r) { return r.done; })) break;
    if (step + 1 == opt.max_new_tokens) break;
    logits = advance(fed, next);
    if (compact) live = std::move(fed);
  }
  for (auto& g : out)
    if (g.finish_reason.empty()) g.finish_reason = "length";
  return out;
}

}  // namespace russ::model
