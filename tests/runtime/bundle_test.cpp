// Deployment bundles: export from the pipeline layout (the PPO model wins over SFT, both adapters, handbook,
// template, eval summaries) and from a plain SFT run; the manifest hashes every file; a bundle with a changed,
// missing or extra file is refused, naming the file; SHA-256 against known vectors.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "common/error.h"
#include "common/files.h"
#include "runtime/bundle.h"

using namespace russ;
using namespace russ::rt;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

std::string temp_dir(const std::string& name) {
  const auto p = fs::temp_directory_path() / ("russ_bundle_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}

// A model directory as far as export looks at it (export copies and hashes; it never loads weights).
void fake_model(const std::string& dir, const std::string& tag) {
  write_file_atomic(dir + "/config.json", json{{"model_type", "qwen3"}, {"architectures", {"Qwen3ForCausalLM"}}, {"tag", tag}}.dump());
  write_file_atomic(dir + "/model.safetensors", "weights of " + tag);
  write_file_atomic(dir + "/tokenizer.model", "tokenizer");
}

void fake_adapter(const std::string& dir, int r) {
  write_file_atomic(dir + "/adapter_config.json", json{{"r", r}, {"lora_alpha", 2 * r}, {"peft_type", "LORA"}}.dump());
  write_file_atomic(dir + "/adapter_model.safetensors", "lora " + std::to_string(r));
}

// The pipeline layout of the brief (issue 7).
std::string pipeline_run(const std::string& root) {
  const std::string run = root + "/run";
  write_file_atomic(run + "/config.json", json{{"sft", {{"chat_template", {{"form", "compact"}, {"max_history_turns", 0}}}}}}.dump());
  write_file_atomic(run + "/dataset/manifest.json", "{\"format\": \"russ-trace-v1\"}");
  fake_model(run + "/base/model", "base");
  fake_model(run + "/sft/model", "sft");
  fake_adapter(run + "/sft/adapter", 16);
  fake_model(run + "/ppo/model", "ppo");
  fake_adapter(run + "/ppo/adapter", 8);
  write_file_atomic(run + "/eval/ppo/eval.json", json{{"success_rate", 0.5}, {"step_accuracy", 0.75}, {"split", "heldout"}}.dump());
  write_file_atomic(run + "/eval/ppo/eval.md", "# eval\n");
  write_file_atomic(run + "/eval/sft/eval.json", json{{"success_rate", 0.25}}.dump());
  return run;
}

ExportOptions options(const std::string& run, const std::string& out) {
  ExportOptions o;
  o.run_dir = run;
  o.out_dir = out;
  o.handbook_dir = RUSS_DEFAULT_HANDBOOK;
  return o;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Sha256, KnownVectors) {
  EXPECT_EQ(sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  const std::string dir = temp_dir("sha");
  write_file_atomic(dir + "/f", "abc");
  EXPECT_EQ(sha256_file(dir + "/f"), sha256_hex("abc"));
}

TEST(Bundle, ExportFromThePipelineLayoutTakesThePpoModelAndEverythingItWasTrainedWith) {
  const std::string root = temp_dir("pipeline");
  const std::string run = pipeline_run(root), out = root + "/bundle";
  const json m = export_bundle(options(run, out));
  EXPECT_EQ(m["format"], kBundleFormat);
  EXPECT_EQ(m["model"]["stage"], "ppo");
  EXPECT_EQ(read_file(out + "/model/model.safetensors"), "weights of ppo");
  EXPECT_EQ(m["adapters"]["sft"]["r"], 16);
  EXPECT_EQ(m["adapters"]["ppo"]["r"], 8);
  EXPECT_TRUE(file_exists(out + "/adapters/ppo/adapter_model.safetensors"));
  EXPECT_TRUE(file_exists(out + "/handbook/tools.json"));
  EXPECT_GT(m["handbook"]["heldout"].get<int>(), 0);
  EXPECT_EQ(m["chat_template"]["version"], "russ-compact-v1");
  EXPECT_EQ(m["eval"]["ppo"]["success_rate"], 0.5);
  EXPECT_EQ(m["eval"]["sft"]["success_rate"], 0.25);
  EXPECT_TRUE(file_exists(out + "/dataset/manifest.json"));
  // Every file but the manifest is listed with its hash and size.
  size_t files = 0;
  for (const auto& f : list_files_recursive(out, {""})) {
    const std::string rel = fs::relative(f, out).generic_string();
    if (rel == "manifest.json") continue;
    ++files;
    ASSERT_TRUE(m["files"].contains(rel)) << rel;
    EXPECT_EQ(m["files"][rel]["sha256"], sha256_file(f));
    EXPECT_EQ(m["files"][rel]["bytes"], fs::file_size(f));
  }
  EXPECT_EQ(files, m["files"].size());
  const Bundle b = open_bundle(out);
  EXPECT_EQ(b.template_version, "russ-compact-v1");
  EXPECT_EQ(b.chat_template.form, "compact");
  EXPECT_FALSE(fs::exists(out + ".tmp-" + std::to_string(::getpid())));
}

TEST(Bundle, ARunWhoseFinalEvalNeverFinishedIsExportedWithTheGapStatedInTheManifest) {
  const std::string root = temp_dir("unfinished");
  const std::string run = pipeline_run(root), out = root + "/bundle";
  fs::remove_all(run + "/eval/ppo");  // the pipeline stopped after `ppo`: eval_ppo and eval_expert never ran
  write_file_atomic(run + "/state.json", json{{"stages", {{"sft", json::object()}, {"ppo", json::object()}, {"eval_sft", json::object()}}}}.dump());
  write_file_atomic(run + "/config.json", json{{"sft", {{"chat_template", {{"form", "compact"}, {"max_history_turns", 0}}}}},
                                               {"eval", {{"max_episode_steps", 30}, {"max_new_tokens", 200}, {"first_seed", 90000}, {"workers", 2}}}}.dump());
  const json m = export_bundle(options(run, out));
  EXPECT_EQ(m["model"]["stage"], "ppo");
  EXPECT_EQ(m["model"]["eval"]["status"], "missing");
  EXPECT_NE(m["model"]["eval"]["note"].get<std::string>().find("other stages"), std::string::npos);
  EXPECT_FALSE(m["eval"].contains("ppo"));
  EXPECT_EQ(m["eval"]["sft"]["success_rate"], 0.25);  // kept, as the SFT stage's number
  EXPECT_EQ(m["run_state"]["evals_missing"], json({"eval_base", "eval_ppo", "eval_expert"}));
  EXPECT_EQ(m["run_state"]["stages_done"], json({"eval_sft", "ppo", "sft"}));
  EXPECT_EQ(m["eval_settings"]["max_episode_steps"], 30);
  EXPECT_FALSE(m["eval_settings"].contains("workers"));
  const Bundle b = open_bundle(out);
  EXPECT_EQ(b.eval_setting("max_episode_steps", 40), 30);
  EXPECT_EQ(b.eval_setting("max_new_tokens", 320), 200);
  EXPECT_EQ(b.eval_setting("no_such_setting", 7), 7);
  // With the PPO eval present it is the model's eval, and a run without an "eval" config has no settings.
  const std::string run2 = pipeline_run(root + "/2");
  const json m2 = export_bundle(options(run2, root + "/bundle2"));
  EXPECT_EQ(m2["model"]["eval"], json({{"status", "present"}, {"name", "ppo"}}));
  EXPECT_FALSE(m2.contains("eval_settings"));
  EXPECT_FALSE(m2.contains("run_state"));
  EXPECT_EQ(open_bundle(root + "/bundle2").eval_setting("max_episode_steps", 40), 40);
}

TEST(Bundle, ExportFromAPlainSftRunDirectory) {
  const std::string root = temp_dir("plain");
  const std::string run = root + "/sft";
  fake_model(run + "/model", "sft");
  fake_adapter(run + "/adapter", 16);
  write_file_atomic(run + "/config.json", json{{"chat_template", {{"form", "full"}, {"max_history_turns", 4}}}}.dump());
  write_file_atomic(root + "/evaldir/eval.json", json{{"success_rate", 0.1}}.dump());
  ExportOptions o = options(run, root + "/bundle");
  o.eval_dirs = {root + "/evaldir"};
  const json m = export_bundle(o);
  EXPECT_EQ(m["model"]["stage"], "sft");
  EXPECT_EQ(m["adapters"].size(), 1u);
  EXPECT_EQ(m["chat_template"]["version"], "russ-full-v1-h4");
  EXPECT_EQ(m["eval"]["evaldir"]["success_rate"], 0.1);
  EXPECT_EQ(open_bundle(root + "/bundle").chat_template.max_history_turns, 4);
  // An existing bundle is not overwritten unless asked.
  EXPECT_NE(error_of([&] { export_bundle(o); }).find("exists already"), std::string::npos);
  o.overwrite = true;
  EXPECT_NO_THROW(export_bundle(o));
}

TEST(Bundle, ARunWithoutAMergedModelIsRefused) {
  const std::string root = temp_dir("nomodel");
  fake_adapter(root + "/run/sft/adapter", 16);
  EXPECT_NE(error_of([&] { export_bundle(options(root + "/run", root + "/bundle")); }).find("no merged model"), std::string::npos);
  EXPECT_FALSE(fs::exists(root + "/bundle"));
}

TEST(Bundle, TheRuntimeRefusesABundleThatDoesNotMatchItsManifest) {
  const std::string root = temp_dir("tamper");
  const std::string run = pipeline_run(root);
  auto fresh = [&](const std::string& name) {
    const std::string out = root + "/" + name;
    export_bundle(options(run, out));
    return out;
  };
  {  // one changed byte (same size)
    const std::string b = fresh("changed");
    write_file_atomic(b + "/model/model.safetensors", "weights of PPO");
    const std::string e = error_of([&] { open_bundle(b); });
    EXPECT_NE(e.find("model/model.safetensors: SHA-256 differs"), std::string::npos) << e;
  }
  {  // a missing file
    const std::string b = fresh("missing");
    fs::remove(b + "/handbook/tools.json");
    EXPECT_NE(error_of([&] { open_bundle(b); }).find("handbook/tools.json: missing"), std::string::npos);
  }
  {  // an extra file (e.g. a guideline dropped in by hand)
    const std::string b = fresh("extra");
    write_file_atomic(b + "/handbook/heldout/new.yaml", "id: new\n");
    EXPECT_NE(error_of([&] { open_bundle(b); }).find("handbook/heldout/new.yaml: not in the manifest"), std::string::npos);
  }
  {  // a manifest edited to a different template version
    const std::string b = fresh("template");
    json m = json::parse(read_file(b + "/manifest.json"));
    m["chat_template"]["version"] = "russ-compact-v0";
    write_file_atomic(b + "/manifest.json", m.dump());
    EXPECT_NE(error_of([&] { open_bundle(b); }).find("chat template russ-compact-v0"), std::string::npos);
  }
  {  // no manifest at all
    const std::string b = fresh("nomanifest");
    fs::remove(b + "/manifest.json");
    EXPECT_NE(error_of([&] { open_bundle(b); }).find("no manifest.json"), std::string::npos);
  }
  EXPECT_TRUE(verify_bundle(fresh("clean")).empty());
}
