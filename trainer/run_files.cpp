// Run-directory plumbing (see run_files.h).
#include "trainer/run_files.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <random>
#include <vector>

#include <ATen/CPUGeneratorImpl.h>
#include <ATen/core/Generator.h>
#include <torch/torch.h>

#include "common/error.h"
#include "common/files.h"
#include "common/text.h"

namespace russ::trainer {

namespace fs = std::filesystem;

MetricsLog::MetricsLog(const std::string& path, int resumed_step) {
  std::string kept;
  if (resumed_step > 0 && file_exists(path)) {
    for (const auto& line : text::split(read_file(path), '\n')) {
      if (text::trim(line).empty()) continue;
      const nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
      if (!j.is_discarded() && j.value("step", 0) <= resumed_step) kept += line + "\n";
    }
  }
  write_file_atomic(path, kept);
  out_.open(path, std::ios::app);
}

void MetricsLog::write(const nlohmann::json& j) {
  out_ << j.dump() << "\n";
  out_.flush();
}

void guard_run_dir(const std::string& out_dir, const nlohmann::json& config, bool resume, bool force,
                   const std::vector<std::string>& may_change) {
  const std::string cfg_path = out_dir + "/config.json";
  const fs::path ckpts = fs::path(out_dir) / "checkpoints";
  std::error_code ec;
  if (!resume) {
    size_t n = 0;
    if (fs::is_directory(ckpts, ec))
      for (const auto& e : fs::directory_iterator(ckpts, ec)) n += e.is_directory() && e.path().filename().string().rfind("step-", 0) == 0;
    if (!file_exists(cfg_path) && n == 0) return;
    if (!force)
      fail(Location{out_dir}, "already holds a run (" + std::string(file_exists(cfg_path) ? "config.json" : "no config.json") +
                                  ", " + std::to_string(n) + " checkpoint" + (n == 1 ? "" : "s") + ")",
           "pass --resume to continue it, --force to start over (its checkpoints are deleted), or another --out");
    fs::remove_all(ckpts, ec);
    return;
  }
  if (force || !file_exists(cfg_path)) return;
  const nlohmann::json old = nlohmann::json::parse(read_file(cfg_path), nullptr, false);
  if (old.is_discarded() || !old.is_object())
    fail(Location{cfg_path}, "the run's saved config is not a JSON object", "pass --force to resume under the new config anyway");
  std::vector<std::string> changed;
  auto allowed = [&](const std::string& k) { return std::find(may_change.begin(), may_change.end(), k) != may_change.end(); };
  for (const auto& [k, v] : config.items())
    if (!allowed(k) && (!old.contains(k) || old[k] != v)) changed.push_back(k);
  for (const auto& [k, v] : old.items())
    if (!allowed(k) && !config.contains(k)) changed.push_back(k);
  if (changed.empty()) return;
  std::string what;
  for (size_t i = 0; i < changed.size() && i < 6; ++i) {
    const std::string& k = changed[i];
    what += (i ? "; " : "") + k + ": " + text::clip(old.contains(k) ? old[k].dump() : "(absent)", 60) + " -> " +
            text::clip(config.contains(k) ? config[k].dump() : "(absent)", 60);
  }
  if (changed.size() > 6) what += "; and " + std::to_string(changed.size() - 6) + " more";
  fail(Location{cfg_path}, "the run was started with another config (" + what + ")",
       "resume with the run's own config, or pass --force to continue under the new one");
}

std::vector<std::string> checkpoints_newest_first(const std::string& run_dir) {
  std::vector<std::string> out;
  const fs::path root = fs::path(run_dir) / "checkpoints";
  std::error_code ec;
  if (!fs::is_directory(root, ec)) return out;
  for (const auto& e : fs::directory_iterator(root, ec)) {
    const std::string name = e.path().filename().string();
    if (e.is_directory() && text::starts_with(name, "step-") && file_exists(e.path().string() + "/trainer_state.json"))
      out.push_back(e.path().string());
  }
  std::sort(out.begin(), out.end(), [](const std::string& a, const std::string& b) {
    return fs::path(a).filename().string() > fs::path(b).filename().string();
  });
  return out;
}

void set_aside_checkpoint(const std::string& dir, const std::string& why) {
  const fs::path p(dir);
  const fs::path to = p.parent_path() / ("corrupt-" + p.filename().string());
  std::error_code ec;
  fs::remove_all(to, ec);
  fs::rename(p, to, ec);
  std::fprintf(stderr, "resume: checkpoint %s cannot be restored (%s); set aside as %s, trying the previous one\n",
               dir.c_str(), text::clip(why, 200).c_str(), to.string().c_str());
}

void fail_no_checkpoint(const std::string& run_dir, const std::string& last_error) {
  fail(Location{run_dir}, "no checkpoint could be restored (last: " + text::clip(last_error, 200) + ")",
       "start the run without --resume (with --force, since the directory holds a run)");
}

std::vector<size_t> epoch_order(size_t n, uint64_t seed, int64_t epoch) {
  std::vector<size_t> order(n);
  for (size_t i = 0; i < n; ++i) order[i] = i;
  std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ull + static_cast<uint64_t>(epoch) + 1);
  std::shuffle(order.begin(), order.end(), rng);
  return order;
}

std::string step_dir_name(int step) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "step-%06d", step);
  return buf;
}

std::string begin_checkpoint(const std::string& run_dir, int step) {
  const std::string tmp = run_dir + "/checkpoints/.tmp-" + step_dir_name(step);
  fs::remove_all(tmp);
  make_dirs(tmp);
  return tmp;
}

void publish_checkpoint(const std::string& run_dir, int step, int keep) {
  const std::string root = run_dir + "/checkpoints";
  const std::string final_dir = root + "/" + step_dir_name(step);
  fs::remove_all(final_dir);
  fs::rename(root + "/.tmp-" + step_dir_name(step), final_dir);
  std::vector<std::string> dirs;
  for (const auto& e : fs::directory_iterator(root))
    if (e.is_directory() && text::starts_with(e.path().filename().string(), "step-")) dirs.push_back(e.path().string());
  std::sort(dirs.begin(), dirs.end());
  for (size_t i = 0; i + static_cast<size_t>(keep) < dirs.size(); ++i) fs::remove_all(dirs[i]);
}

void save_rng_state(const std::string& path) { torch::save(at::detail::getDefaultCPUGenerator().get_state(), path); }

void load_rng_state(const std::string& path) {
  torch::Tensor rng;
  torch::load(rng, path);
  at::Generator gen = at::detail::getDefaultCPUGenerator();
  gen.set_state(rng);
}

void restore_training_state(const std::string& dir, const std::vector<at::Tensor>& params, torch::optim::Optimizer& optim,
                            const std::string& holder) {
  std::vector<torch::Tensor> saved;
  torch::load(saved, dir + "/trainable.pt");
  if (saved.size() != params.size())
    fail(Location{dir}, "checkpoint holds " + std::to_string(saved.size()) + " trainable tensors, the " + holder + " has " +
                            std::to_string(params.size()), "resume with the config the run was started with");
  {
    torch::NoGradGuard no_grad;
    for (size_t i = 0; i < params.size(); ++i) {
      if (!saved[i].sizes().equals(params[i].sizes())) fail(Location{dir}, "trainable tensor " + std::to_string(i) + " has another shape");
      params[i].copy_(saved[i]);
    }
  }
  torch::load(optim, dir + "/optimizer.pt");
  load_rng_state(dir + "/rng.pt");
}

}  // namespace russ::trainer
