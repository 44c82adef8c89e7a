// Shared fixture of the rollout and PPO tests: an easy synthetic task in the handbook's tool catalog (every
// context's reference call is finish{status: success}), written as trace records, a tokenizer trained on it and a
// random tiny model saved as an HF directory (the "SFT model" PPO starts from).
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
const Handbook& handbook();
std::string temp_dir(const std::string& name);

}  // namespace russ::testing
