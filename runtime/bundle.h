// Deployment bundle — what a lab installs next to its robot: the merged model (HF layout), the PEFT adapters,
// the handbook (guidelines + tools.json) it was trained with, the chat-template version, the eval summary and
// manifest.json with versions and the SHA-256 and size of every file. `export_bundle` writes one from a run
// directory (the pipeline layout or a plain SFT run); `open_bundle` refuses a bundle whose files do not
// match its manifest exactly (missing, changed, extra) or whose template this build renders differently.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "datasets/chat_template.h"

namespace russ::rt {

inline constexpr const char* kBundleFormat = "russ-bundle-v1";

// Lower-case hex SHA-256 of a file / of bytes.
std::string sha256_file(const std::string& path);
std::string sha256_hex(const std::string& data);

struct ExportOptions {
  std::string run_dir;                 // RUN (pipeline layout) or a plain SFT run dir (model/ + adapter/)
  std::string out_dir;                 // the bundle; must not exist unless overwrite
  std::string handbook_dir;            // used when the run's config names none
  std::vector<std::string> eval_dirs;  // extra eval directories (with eval.json); RUN/eval/* are found by themselves
  bool overwrite = false;
};

// Writes the bundle (into a temporary sibling, renamed into place at the end) and returns its manifest.
nlohmann::json export_bundle(const ExportOptions& opt);

struct Bundle {
  std::string dir;
  nlohmann::json manifest;
  ChatTemplateConfig chat_template;
  std::string template_version;
  std::string model_dir() const { return dir + "/model"; }
  std::string handbook_dir() const { return dir + "/handbook"; }
  // A setting of the run's evaluation (manifest "eval_settings", from RUN/config.json "eval"), else `fallback`:
  // `russ run` and `russ eval --bundle` use them so that an episode is the one the bundle's eval numbers counted.
  int eval_setting(const std::string& key, int fallback) const {
    const nlohmann::json v = eval_setting_json(key);
    return v.is_number_integer() ? v.get<int>() : fallback;
  }
  // The same for any JSON value (null when the run did not record it).
  nlohmann::json eval_setting_json(const std::string& key) const {
    const auto it = manifest.find("eval_settings");
    return it != manifest.end() && it->is_object() && it->contains(key) ? (*it)[key] : nlohmann::json();
  }
};

// Verifies every file against the manifest (throws russ::Error listing each mismatch) and reads it.
Bundle open_bundle(const std::string& dir);

// The problems with a bundle directory ("" list = it matches its manifest).
std::vector<std::string> verify_bundle(const std::string& dir);

}  // namespace russ::rt
