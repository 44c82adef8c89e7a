// trainer_dp_worker: one rank of a data-parallel SFT run for the trainer tests — `trainer_dp_worker CONFIG OUT
// [STOP_AFTER] [resume]` runs train_sft under the RANK/WORLD_SIZE/MASTER_* variables its parent set.
#include <cstdio>
#include <cstdlib>
#include <string>

#include "common/error.h"
#include "model/runtime.h"
#include "trainer/sft.h"

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: trainer_dp_worker CONFIG OUT [STOP_AFTER] [resume]\n");
    return 2;
  }
  try {
    russ::model::configure_runtime();
    russ::trainer::TrainOptions opt;
    opt.out_dir = argv[2];
    opt.save_final = false;
    if (argc > 3) opt.stop_after_step = std::atoi(argv[3]);
    opt.resume = argc > 4 && std::string(argv[4]) == "resume";
    const auto r = russ::trainer::train_sft(russ::trainer::load_sft_config(argv[1]), opt);
    std::printf("steps %d loss %.6f\n", r.steps, r.last_loss);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}
