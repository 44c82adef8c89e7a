// Export and verification of deployment bundles (see bundle.h).
#include "runtime/bundle.h"

#include <openssl/evp.h>

#include <chrono>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <unistd.h>

#include "common/error.h"
#include "common/files.h"
#include "common/json_util.h"
#include "guidelines/handbook.h"

namespace russ::rt {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::string hex(const unsigned char* d, unsigned n) {
  static const char* digits = "0123456789abcdef";
  std::string s;
  for (unsigned i = 0; i < n; ++i) {
    s += digits[d[i] >> 4];
    s += digits[d[i] & 15];
  }
  return s;
}

struct Sha256 {
  EVP_MD_CTX* ctx = EVP_MD_CTX_new();
  Sha256() { EVP_DigestInit_ex(ctx, EVP_sha256(), nullptr); }
  ~Sha256() { EVP_MD_CTX_free(ctx); }
  void update(const char* p, size_t n) { EVP_DigestUpdate(ctx, p, n); }
  std::string final() {
    unsigned char d[EVP_MAX_MD_SIZE];
    unsigned n = 0;
    EVP_DigestFinal_ex(ctx, d, &n);
    return hex(d, n);
  }
};

json read_json(const std::string& path) {
  json j;
  std::string why;
  if (!json_try_parse(read_file(path), j, why)) fail(Location{path}, "not valid JSON: " + why);
  return j;
}

// Every regular file under `dir`, relative to it, sorted.
std::vector<std::string> relative_files(const std::string& dir) {
  std::vector<std::string> out;
  for (const auto& f : list_files_recursive(dir, {""})) out.push_back(fs::relative(f, dir).generic_string());
  return out;
}

void copy_tree(const std::string& from, const std::string& to) {
  for (const std::string& rel : relative_files(from)) {
    make_dirs((fs::path(to) / rel).parent_path().string());
    fs::copy_file(fs::path(from) / rel, fs::path(to) / rel, fs::copy_options::overwrite_existing);
  }
}

bool is_model_dir(const std::string& d) {
  return file_exists(d + "/config.json") && (file_exists(d + "/tokenizer.model") || file_exists(d + "/tokenizer.json"));
}

// The chat template the run was trained with: the first "chat_template" object found in the stage configs
// (top level or under "sft"/"ppo"), else the default (compact).
std::pair<ChatTemplateConfig, std::string> find_chat_template(const std::vector<std::string>& configs) {
  for (const std::string& path : configs) {
    if (!file_exists(path)) continue;
    const json c = read_json(path);
    for (const json* j : {&c, c.contains("sft") ? &c["sft"] : nullptr, c.contains("ppo") ? &c["ppo"] : nullptr}) {
      if (!j || !j->is_object() || !j->contains("chat_template")) continue;
      const json& t = (*j)["chat_template"];
      if (!t.is_object()) fail(Location{path, 0, 0, "/chat_template"}, "chat_template must be an object");
      return {chat_template_config_from_json(t), path};
    }
  }
  return {ChatTemplateConfig{}, "default"};
}

std::string find_handbook(const std::string& run_config, const std::string& fallback) {
  if (file_exists(run_config)) {
    const json c = read_json(run_config);
    for (const json* j : {&c, c.contains("dataset") ? &c["dataset"] : nullptr})
      if (j && j->is_object() && j->contains("handbook") && (*j)["handbook"].is_string() &&
          is_directory((*j)["handbook"].get<std::string>()))
        return (*j)["handbook"].get<std::string>();
  }
  if (fallback.empty() || !is_directory(fallback))
    fail("no handbook directory to put into the bundle", "pass --handbook DIR (the handbook the run was trained with)");
  return fallback;
}

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

}  // namespace

std::string sha256_hex(const std::string& data) {
  Sha256 h;
  h.update(data.data(), data.size());
  return h.final();
}

std::string sha256_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(Location{path}, "cannot read the file");
  Sha256 h;
  std::vector<char> buf(1 << 20);
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    h.update(buf.data(), static_cast<size_t>(in.gcount()));
  }
  return h.final();
}

json export_bundle(const ExportOptions& opt) {
  const std::string run = opt.run_dir;
  if (!is_directory(run)) fail(Location{run}, "the run directory does not exist");
  if (opt.out_dir.empty()) fail("no bundle directory given", "pass --out BUNDLE");
  if (fs::exists(opt.out_dir) && !opt.overwrite)
    fail(Location{opt.out_dir}, "the bundle directory exists already", "choose another --out or pass --force");

  // The final model: RUN/ppo/model, else RUN/sft/model, else RUN/model (a plain SFT run directory).
  json source = json::object();
  std::string model_dir, stage;
  for (const auto& [st, d] : std::vector<std::pair<std::string, std::string>>{
           {"ppo", run + "/ppo/model"}, {"sft", run + "/sft/model"}, {"sft", run + "/model"}}) {
    if (is_model_dir(d)) {
      model_dir = d;
      stage = st;
      break;
    }
  }
  if (model_dir.empty())
    fail(Location{run}, "no merged model found (looked for ppo/model, sft/model and model/ with config.json and tokenizer.model)",
         "export a run that finished `russ train sft` (or the pipeline)");
  std::vector<std::pair<std::string, std::string>> adapters;  // (name, dir)
  for (const auto& candidate : std::vector<std::pair<std::string, std::string>>{
           {"sft", run + "/sft/adapter"}, {"ppo", run + "/ppo/adapter"}, {"sft", run + "/adapter"}})
    if (file_exists(candidate.second + "/adapter_config.json") &&
        std::none_of(adapters.begin(), adapters.end(), [&](const auto& a) { return a.first == candidate.first; }))
      adapters.push_back(candidate);  // no structured binding: a lambda cannot capture one in C++17 (clang refuses)
  const auto [tmpl_cfg, tmpl_source] = find_chat_template(
      {run + "/" + stage + "/config.json", fs::path(model_dir).parent_path().string() + "/config.json", run + "/config.json"});
  const std::string handbook = find_handbook(run + "/config.json", opt.handbook_dir);
  const Handbook hb = Handbook::load(handbook);  // validated before anything is written
  const ChatTemplate tmpl(tmpl_cfg, hb.catalog.openai_tools());

  const std::string tmp = opt.out_dir + ".tmp-" + std::to_string(::getpid());
  fs::remove_all(tmp);
  make_dirs(tmp);
  copy_tree(model_dir, tmp + "/model");
  for (const auto& [name, d] : adapters) copy_tree(d, tmp + "/adapters/" + name);
  copy_tree(handbook, tmp + "/handbook");
  if (file_exists(run + "/dataset/manifest.json")) {
    make_dirs(tmp + "/dataset");
    fs::copy_file(run + "/dataset/manifest.json", tmp + "/dataset/manifest.json");
  }
  std::vector<std::string> evals;
  if (is_directory(run + "/eval"))
    for (const auto& e : fs::directory_iterator(run + "/eval"))
      if (file_exists(e.path().string() + "/eval.json")) evals.push_back(e.path().string());
  std::sort(evals.begin(), evals.end());
  for (const std::string& e : opt.eval_dirs) {
    if (!file_exists(e + "/eval.json")) fail(Location{e}, "no eval.json in the eval directory");
    evals.push_back(e);
  }
  json eval_summary = json::object();
  for (const std::string& e : evals) {
    const std::string name = fs::path(e).lexically_normal().filename().string();
    const json ej = read_json(e + "/eval.json");
    for (const char* f : {"eval.json", "eval.md"})
      if (file_exists(e + "/" + f)) {
        make_dirs(tmp + "/eval/" + name);
        fs::copy_file(e + "/" + f, tmp + "/eval/" + name + "/" + f, fs::copy_options::overwrite_existing);
      }
    json s = json::object();
    for (const char* k : {"policy", "split", "step_accuracy", "success_rate", "validity", "n_steps", "n_episodes",
                          "first_seed", "success_seeds", "constrained"})
      if (ej.contains(k)) s[k] = ej[k];
    eval_summary[name] = s;
  }
  // The exported model's own evaluation, stated honestly: the eval whose name is the model's stage or whose
  // policy is the model's directory; when there is none (e.g. the pipeline's eval_ppo never finished) the
  // manifest says so, and the other evals stay what they are (evaluations of other stages).
  const std::string model_abs = fs::absolute(model_dir).lexically_normal().string();
  json model_eval = {{"status", "missing"}};
  for (const auto& [name, s] : eval_summary.items()) {
    const std::string pol = s.value("policy", "");
    const bool same_dir = pol.rfind("model:", 0) == 0 && fs::absolute(pol.substr(6)).lexically_normal().string() == model_abs;
    if (name == stage || same_dir) {
      model_eval = {{"status", "present"}, {"name", name}};
      break;
    }
  }
  if (model_eval["status"] == "missing")
    model_eval["note"] = "no evaluation of this model (" + stage + ") in the run; the eval summaries in this bundle are of other stages";
  // The pipeline layout (RUN/state.json): the stages it finished, and which of its evals are not there.
  json run_state = nullptr;
  if (file_exists(run + "/state.json")) {
    const json st = read_json(run + "/state.json");
    json done = json::array(), missing = json::array();
    if (st.contains("stages") && st["stages"].is_object())
      for (const auto& [name, v] : st["stages"].items()) done.push_back(name);
    for (const char* e : {"base", "sft", "ppo", "expert"})
      if (!eval_summary.contains(e) && !(std::string(e) == "ppo" && stage != "ppo")) missing.push_back(std::string("eval_") + e);
    run_state = {{"stages_done", done}, {"evals_missing", missing}};
  }
  // The settings the run's evaluations used (RUN/config.json "eval"): `russ run` / `russ eval --bundle` default to them.
  json eval_settings = nullptr;
  if (file_exists(run + "/config.json")) {
    const json rc = read_json(run + "/config.json");
    if (rc.contains("eval") && rc["eval"].is_object()) {
      eval_settings = json::object();
      for (const char* k : {"max_episode_steps", "max_new_tokens", "max_think_chars", "context_enums", "sorted_keys", "one_step_values",
                            "first_seed", "success_seeds", "split"})
        if (rc["eval"].contains(k)) eval_settings[k] = rc["eval"][k];
      eval_settings["source"] = fs::absolute(run + "/config.json").lexically_normal().string() + " /eval";
    }
  }
  const json model_config = read_json(model_dir + "/config.json");
  json tmpl_manifest = russ::to_json(tmpl_cfg);
  tmpl_manifest["version"] = tmpl.version();
  tmpl_manifest["source"] = tmpl_source;
  json manifest = {
      {"format", kBundleFormat},
      {"russ_version", RUSS_VERSION},
      {"created_utc", utc_now()},
      {"source_run", fs::absolute(run).lexically_normal().string()},
      {"model", {{"dir", "model"}, {"stage", stage}, {"source", fs::absolute(model_dir).lexically_normal().string()},
                 {"model_type", model_config.value("model_type", "")},
                 {"architectures", model_config.value("architectures", json::array())}, {"eval", model_eval}}},
      {"adapters", json::object()},
      {"chat_template", tmpl_manifest},
      {"handbook", {{"dir", "handbook"}, {"source", fs::absolute(handbook).lexically_normal().string()},
                    {"catalog_version", hb.catalog.version()}, {"guidelines", hb.guidelines.size()},
                    {"heldout", hb.split("heldout").size()}}},
      {"eval", eval_summary},
      {"files", json::object()}};
  if (!run_state.is_null()) manifest["run_state"] = run_state;
  if (!eval_settings.is_null()) manifest["eval_settings"] = eval_settings;
  for (const auto& [name, d] : adapters) {
    const json ac = read_json(d + "/adapter_config.json");
    manifest["adapters"][name] = {{"dir", "adapters/" + name}, {"r", ac.value("r", 0)}, {"lora_alpha", ac.value("lora_alpha", 0.0)}};
  }
  for (const std::string& rel : relative_files(tmp))
    manifest["files"][rel] = {{"sha256", sha256_file(tmp + "/" + rel)}, {"bytes", fs::file_size(tmp + "/" + rel)}};
  write_file_atomic(tmp + "/manifest.json", manifest.dump(2) + "\n");
  const std::vector<std::string> problems = verify_bundle(tmp);
  if (!problems.empty()) fail(Location{tmp}, "the written bundle does not verify: " + problems.front());
  if (fs::exists(opt.out_dir)) fs::remove_all(opt.out_dir);
  make_dirs(fs::absolute(opt.out_dir).parent_path().string());
  fs::rename(tmp, opt.out_dir);
  return manifest;
}

std::vector<std::string> verify_bundle(const std::string& dir) {
  std::vector<std::string> problems;
  if (!file_exists(dir + "/manifest.json")) return {"no manifest.json"};
  json m;
  std::string why;
  if (!json_try_parse(read_file(dir + "/manifest.json"), m, why)) return {"manifest.json is not valid JSON: " + why};
  if (!m.is_object() || !m.contains("format") || m["format"] != kBundleFormat)
    return {"manifest format is not " + std::string(kBundleFormat)};
  if (!m.contains("files") || !m["files"].is_object() || m["files"].empty()) return {"manifest lists no files"};
  for (const auto& [rel, entry] : m["files"].items()) {
    const std::string path = dir + "/" + rel;
    if (rel.find("..") != std::string::npos || (!rel.empty() && rel[0] == '/')) {
      problems.push_back(rel + ": path leaves the bundle");
      continue;
    }
    if (!file_exists(path)) {
      problems.push_back(rel + ": missing");
      continue;
    }
    if (!entry.is_object() || !entry.contains("sha256") || !entry.contains("bytes")) {
      problems.push_back(rel + ": manifest entry needs sha256 and bytes");
      continue;
    }
    if (fs::file_size(path) != entry["bytes"].get<uintmax_t>()) problems.push_back(rel + ": size differs from the manifest");
    else if (sha256_file(path) != entry["sha256"].get<std::string>()) problems.push_back(rel + ": SHA-256 differs from the manifest");
  }
  for (const std::string& rel : relative_files(dir))
    if (rel != "manifest.json" && !m["files"].contains(rel)) problems.push_back(rel + ": not in the manifest");
  return problems;
}

Bundle open_bundle(const std::string& dir) {
  const std::vector<std::string> problems = verify_bundle(dir);
  if (!problems.empty()) {
    std::string msg = "the bundle does not match its manifest (" + std::to_string(problems.size()) + " problem" +
                      (problems.size() > 1 ? "s" : "") + "):";
    for (size_t i = 0; i < problems.size() && i < 10; ++i) msg += "\n  " + problems[i];
    fail(Location{dir}, msg, "re-export the bundle with `russ export`; never edit one by hand");
  }
  Bundle b;
  b.dir = dir;
  b.manifest = read_json(dir + "/manifest.json");
  const json& t = b.manifest.at("chat_template");
  b.chat_template = chat_template_config_from_json(t);
  b.template_version = t.at("version").get<std::string>();
  const Handbook hb = Handbook::load(b.handbook_dir());
  const std::string here = ChatTemplate(b.chat_template, hb.catalog.openai_tools()).version();
  if (here != b.template_version)
    fail(Location{dir + "/manifest.json", 0, 0, "/chat_template/version"},
         "the bundle was trained with chat template " + b.template_version + " but this russ renders " + here,
         "use the russ version the bundle was exported with");
  return b;
}

}  // namespace russ::rt
