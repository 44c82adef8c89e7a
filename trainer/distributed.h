// Data parallel for the trainers: a c10d process group (Gloo, CPU) joined from torchrun's environment, with the
// few collectives the SFT loop needs (sum-all-reduce of gradients and scalars, broadcast from rank 0).
//
// Launch (from the repository root), either with torchrun (python3-torch; Debian's 1.13 spells the flags with
// underscores, and on Python 3.11 it needs `--redirects 1 --tee 1`, see docs/notes/issue-6.md):
//   torchrun --no_python --nproc_per_node 2 --redirects 1 --tee 1 ./build/russ train sft --config C --out D
// or by hand, one process per rank with the same variables torchrun sets:
//   MASTER_ADDR=127.0.0.1 MASTER_PORT=29500 WORLD_SIZE=2 RANK=0 ./build/russ train sft ... &
//   MASTER_ADDR=127.0.0.1 MASTER_PORT=29500 WORLD_SIZE=2 RANK=1 ./build/russ train sft ...
// Variables: RANK, WORLD_SIZE (both or neither; absent or WORLD_SIZE=1 = one process, no communication),
// LOCAL_RANK (informational), MASTER_ADDR, MASTER_PORT (the TCPStore; rank 0 hosts it unless torchrun's agent
// already does, TORCHELASTIC_USE_AGENT_STORE=True), GLOO_SOCKET_IFNAME (optional network interface).
//
// Backend: Gloo on CPU. NCCL is not built: Debian's libtorch 1.13 is CPU-only (no libtorch_cuda, no nccl.h, so
// ProcessGroupNCCL.hpp does not compile here) and the trainers run on the CPU.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <torch/torch.h>

namespace russ::trainer {

// The torchrun variables of this process.
struct DistEnv {
  int rank = 0;
  int world_size = 1;
  int local_rank = 0;
  std::string master_addr = "127.0.0.1";
  int master_port = 29500;
  bool agent_store = false;  // torchrun's agent hosts the TCPStore; every rank is a client
  int restart_count = 0;     // TORCHELASTIC_RESTART_COUNT: keys of earlier attempts live under another prefix
};

// Reads the variables above; fails with the variable's name on a malformed or inconsistent value.
DistEnv dist_env_from_environment();

class ProcessGroup {
 public:
  // World size 1: every collective is a no-op. Otherwise connects to the store and forms a Gloo group with
  // the other ranks (blocks until all have joined). Several groups may be made one after another in one
  // process (the trainer makes one per train_sft call) as long as every rank makes them in the same order.
  explicit ProcessGroup(const DistEnv& env);
  ~ProcessGroup();
  ProcessGroup(const ProcessGroup&) = delete;
  ProcessGroup& operator=(const ProcessGroup&) = delete;

  int rank() const { return env_.rank; }
  int world_size() const { return env_.world_size; }
  bool is_main() const { return env_.rank == 0; }
  bool active() const { return env_.world_size > 1; }

  // In place: every tensor becomes the element-wise sum over the ranks (one collective for all of them).
  void all_reduce_sum(std::vector<torch::Tensor>& tensors);
  // Sum over the ranks of each value (done in float64).
  std::vector<double> all_reduce_sum(const std::vector<double>& values);
  // In place: every tensor becomes rank 0's.
  void broadcast_from_main(std::vector<torch::Tensor>& tensors);
  // Rank 0's value of x.
  int64_t broadcast_from_main(int64_t x);

 private:
  struct Impl;
  DistEnv env_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace russ::trainer
