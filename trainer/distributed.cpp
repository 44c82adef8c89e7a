// ProcessGroup over c10d's TCPStore and ProcessGroupGloo (see distributed.h).
#include "trainer/distributed.h"

#include <cstdlib>
#include <mutex>

#include <torch/csrc/distributed/c10d/PrefixStore.hpp>
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>

#include "common/error.h"

namespace russ::trainer {

namespace {

std::string env_or(const char* name, const std::string& fallback) {
  const char* v = std::getenv(name);
  return v && *v ? std::string(v) : fallback;
}

int env_int(const char* name, int fallback, int min_value) {
  const char* v = std::getenv(name);
  if (!v || !*v) return fallback;
  char* end = nullptr;
  const long x = std::strtol(v, &end, 10);
  if (*end != '\0' || x < min_value || x > 1 << 30)
    fail("environment variable " + std::string(name) + "='" + v + "' is not an integer >= " + std::to_string(min_value),
         "set it as torchrun does (RANK, WORLD_SIZE, LOCAL_RANK, MASTER_PORT)");
  return static_cast<int>(x);
}

// One TCPStore per process: rank 0 may host the server, which can be started once per port. Every group made
// in this process uses it under its own key prefix.
struct SharedStore {
  std::mutex mu;
  c10::intrusive_ptr<c10d::Store> store;
  std::string key;  // addr:port the store was made for
  int groups = 0;   // groups made so far (prefix of the next one)
};

SharedStore& shared_store() {
  static SharedStore s;
  return s;
}

bool is_loopback(const std::string& addr) {
  return addr == "localhost" || addr.rfind("127.", 0) == 0 || addr == "::1";
}

}  // namespace

DistEnv dist_env_from_environment() {
  DistEnv e;
  const bool has_rank = std::getenv("RANK") && *std::getenv("RANK");
  const bool has_world = std::getenv("WORLD_SIZE") && *std::getenv("WORLD_SIZE");
  if (has_rank != has_world)
    fail(std::string("environment variable ") + (has_rank ? "WORLD_SIZE" : "RANK") + " is missing while " +
             (has_rank ? "RANK" : "WORLD_SIZE") + " is set",
         "set both (torchrun does), or neither for one process");
  e.world_size = env_int("WORLD_SIZE", 1, 1);
  e.rank = env_int("RANK", 0, 0);
  if (e.rank >= e.world_size)
    fail("RANK " + std::to_string(e.rank) + " is not below WORLD_SIZE " + std::to_string(e.world_size));
  e.local_rank = env_int("LOCAL_RANK", e.rank, 0);
  e.master_addr = env_or("MASTER_ADDR", e.master_addr);
  e.master_port = env_int("MASTER_PORT", e.master_port, 1);
  if (e.master_port > 65535) fail("MASTER_PORT " + std::to_string(e.master_port) + " is not a TCP port");
  e.agent_store = env_or("TORCHELASTIC_USE_AGENT_STORE", "") == "True";
  e.restart_count = env_int("TORCHELASTIC_RESTART_COUNT", 0, 0);
  return e;
}

struct ProcessGroup::Impl {
  c10::intrusive_ptr<c10d::ProcessGroupGloo> pg;
};

ProcessGroup::ProcessGroup(const DistEnv& env) : env_(env) {
  if (!active()) return;
  SharedStore& s = shared_store();
  std::lock_guard<std::mutex> lock(s.mu);
  const std::string key = env.master_addr + ":" + std::to_string(env.master_port);
  if (!s.store) {
    c10d::TCPStoreOptions so;
    so.port = static_cast<uint16_t>(env.master_port);
    so.isServer = env.rank == 0 && !env.agent_store;
    so.numWorkers = env.world_size;
    so.waitWorkers = false;
    try {
      auto tcp = c10::make_intrusive<c10d::TCPStore>(env.master_addr, so);
      // torchrun's agent store outlives restarts: keep each attempt's keys apart, as torch's env:// does.
      s.store = c10::make_intrusive<c10d::PrefixStore>("/worker/attempt_" + std::to_string(env.restart_count), tcp);
    } catch (const std::exception& ex) {
      fail("rank " + std::to_string(env.rank) + " cannot reach the TCPStore at " + key + ": " + ex.what(),
           "check MASTER_ADDR/MASTER_PORT (rank 0 hosts the store unless torchrun does) and that the port is free");
    }
    s.key = key;
  } else if (s.key != key) {
    fail("a process group at " + s.key + " exists in this process; cannot join another at " + key);
  }
  auto opts = c10d::ProcessGroupGloo::Options::create();
  const std::string iface = env_or("GLOO_SOCKET_IFNAME", "");
  if (!iface.empty())
    opts->devices.push_back(c10d::ProcessGroupGloo::createDeviceForInterface(iface));
  else if (is_loopback(env.master_addr))
    opts->devices.push_back(c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1"));
  else
    opts->devices.push_back(c10d::ProcessGroupGloo::createDefaultDevice());
  auto prefixed = c10::make_intrusive<c10d::PrefixStore>("russ/group_" + std::to_string(s.groups++), s.store);
  impl_ = std::make_unique<Impl>();
  try {
    impl_->pg = c10::make_intrusive<c10d::ProcessGroupGloo>(prefixed, env.rank, env.world_size, opts);
  } catch (const std::exception& ex) {
    fail("rank " + std::to_string(env.rank) + " could not form the Gloo group of " + std::to_string(env.world_size) +
             ": " + ex.what(),
         "every rank must start with the same WORLD_SIZE, MASTER_ADDR and MASTER_PORT");
  }
}

ProcessGroup::~ProcessGroup() = default;

namespace {

// Gloo reads a vector of tensors as one tensor per device, so the collectives on several tensors run on one
// flat buffer (in the first tensor's dtype: all fp32 here) whose result is copied back.
template <class Collective>
void on_flat_buffer(std::vector<torch::Tensor>& tensors, Collective&& collective) {
  std::vector<torch::Tensor> parts;
  for (const auto& t : tensors) parts.push_back(t.detach().reshape({-1}).to(tensors[0].scalar_type()));
  std::vector<torch::Tensor> buf{torch::cat(parts).contiguous()};
  collective(buf)->wait();
  int64_t off = 0;
  torch::NoGradGuard no_grad;
  for (auto& t : tensors) {
    const int64_t n = t.numel();
    t.copy_(buf[0].slice(0, off, off + n).view(t.sizes()));
    off += n;
  }
}

}  // namespace

void ProcessGroup::all_reduce_sum(std::vector<torch::Tensor>& tensors) {
  if (!active() || tensors.empty()) return;
  on_flat_buffer(tensors, [&](std::vector<torch::Tensor>& buf) { return impl_->pg->allreduce(buf); });
}

std::vector<double> ProcessGroup::all_reduce_sum(const std::vector<double>& values) {
  if (!active() || values.empty()) return values;
  std::vector<torch::Tensor> buf{torch::tensor(values, torch::kFloat64)};
  impl_->pg->allreduce(buf)->wait();
  const torch::Tensor r = buf[0].contiguous();
  return std::vector<double>(r.data_ptr<double>(), r.data_ptr<double>() + r.numel());
}

void ProcessGroup::broadcast_from_main(std::vector<torch::Tensor>& tensors) {
  if (!active() || tensors.empty()) return;
  c10d::BroadcastOptions bo;
  bo.rootRank = 0;
  on_flat_buffer(tensors, [&](std::vector<torch::Tensor>& buf) { return impl_->pg->broadcast(buf, bo); });
}

int64_t ProcessGroup::broadcast_from_main(int64_t x) {
  if (!active()) return x;
  std::vector<torch::Tensor> buf{torch::tensor({x}, torch::kInt64)};
  c10d::BroadcastOptions bo;
  bo.rootRank = 0;
  impl_->pg->broadcast(buf, bo)->wait();
  return buf[0].item<int64_t>();
}

}  // namespace russ::trainer
