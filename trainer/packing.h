// Episode packing for SFT: a trace episode is one append-only chat (the prompt of step k is a prefix of the
// prompt of step k+1, datasets/chat_template.h), so the whole episode becomes ONE token sequence whose loss
// mask covers every assistant turn (response + <|im_end|>) and nothing else. The shared prefix is computed
// once for all steps. Segments are cut only at special tokens, so tokenizing them one by one gives the same
// ids as tokenizing the rendered prompt the runtime sees (tested). Does not batch or pad (sft.cpp does).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "datasets/chat_template.h"
#include "datasets/trace.h"
#include "model/tokenizer.h"

namespace russ::trainer {

struct PackedEpisode {
  std::string id;
  std::vector<int64_t> ids;   // [L] no BOS, as ModelPolicy encodes prompts
  std::vector<uint8_t> loss;  // [L] 1 = an assistant token the model is trained to produce
  size_t turns = 0;
  bool truncated = false;     // cut at max_len
  size_t loss_tokens() const;
};

// `last` is the last record of an episode (it holds the whole conversation).
PackedEpisode pack_episode(const TraceExample& last, const ChatTemplate& tmpl, const model::Tokenizer& tok, int max_len);

// Reads a trace JSONL file, keeps the last record of every episode (records of one episode share
// metadata.episode; the one with the highest step wins) and packs each. The chat template is built from the
// records' own `tools`; records of another template version are an error.
std::vector<PackedEpisode> load_packed_episodes(const std::string& path, const ChatTemplateConfig& tmpl_cfg,
                                                const model::Tokenizer& tok, int max_len);

// (episode id, the whole rendered episode text) of every episode in a trace file — a tokenizer corpus.
std::vector<std::pair<std::string, std::string>> episode_texts(const std::string& path, const ChatTemplateConfig& tmpl_cfg);

}  // namespace russ::trainer
