// Shared fixture of the rollout and PPO tests: an easy synthetic task in the handbook's tool catalog (every
// context's reference call is finish{status: success}), written as trace records, a tokenizer trained on it and a
// random tiny model saved as an HF directory (the "SFT model" PPO starts from), plus a briefly fine-tuned variant.
#pragma once

#include <string>
#include <vector>

#include "guidelines/handbook.h"
#include "model/tokenizer.h"

namespace russ::testing {

struct PpoFixture {
  std::string dir;
  std::string train;    // trace JSONL
  std::string val;
  std::string policy;   // HF model directory with tokenizer.model
  std::string handbook;
};

const PpoFixture& ppo_fixture();
// The fixture's policy after a short SFT on the same prompts answered, in rotation, finish{status: success},
// finish{status: failed} (twice) and voice_guidance{hold_still}: a well-formed policy that seldom picks the rewarded
// call — what PPO starts from in practice (HF directory with tokenizer.model; built once per process).
const std::string& warm_policy();
const Handbook& handbook();
std::string temp_dir(const std::string& name);

}  // namespace russ::testing
