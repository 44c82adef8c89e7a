// russ run — one examination with a bundle's model on the simulator, a bridged robot or a ROS robot (runtime/deploy.h).
#include <ctime>
#include <iostream>

#include "app/commands.h"
#include "common/error.h"
#include "common/text.h"
#include "guidelines/handbook.h"
#include "runtime/bundle_model.h"
#include "runtime/deploy.h"
#include "agent/expert.h"

namespace russ::app {

void register_run(CLI::App& app) {
  auto* r = app.add_subcommand("run", "Run one examination with a bundle's model: retrieval, agent loop, safety, tools on sim, bridge or ROS");
  static std::string bundle_dir, bridge_addr = "127.0.0.1:7070";
  static bool unconstrained = false, expert = false;
  static int max_new_tokens = 320;
  static rt::DeployOptions opt;
  r->add_option("--bundle", bundle_dir, "Bundle directory written by russ export")->required();
  r->add_option("--query", opt.query, "The request, e.g. \"scan the right kidney\" (the guideline is retrieved with BM25)");
  r->add_option("--guideline", opt.guideline, "Use this guideline id instead of retrieval");
  r->add_option("--split", opt.split, "Guidelines retrieval may return")->check(CLI::IsMember({"all", "train", "heldout"}));
  r->add_option("--seed", opt.seed, "Simulator seed (russ eval's closed loop uses first_seed + 1000 + i)");
  r->add_option("--backend", opt.backend, "sim (default), bridge (docs/bridge.md) or ros (docs/ros.md)")->check(CLI::IsMember({"sim", "bridge", "ros"}));
  r->add_option("--bridge", bridge_addr, "HOST:PORT of the robot bridge (docs/bridge.md)");
  static std::string ros_config;
  static bool no_bag = false;
  r->add_option("--ros-config", ros_config, "ROS backend config (configs/ros.json form): master, topics, frames, timing");
  r->add_option("--bag", opt.ros.bag_path, "ROS backend: write the examination's rosbag here (default OUT/examination.bag)");
  r->add_flag("--no-bag", no_bag, "ROS backend: record no rosbag");
  r->add_flag("--arm", opt.arm, "Arm the robot without asking (scripted use; logged in the audit)");
  r->add_option("--voice", opt.voice, "auto (espeak-ng if installed), espeak, print or off")->check(CLI::IsMember({"auto", "espeak", "print", "off"}));
  r->add_option("--out", opt.out_dir, "Output directory (audit.jsonl, episode.jsonl, report.md, summary.json); default russ-run-<time>");
  static CLI::Option* max_steps_opt = r->add_option("--max-steps", opt.max_steps, "Step limit of the episode (default: the run's eval setting, else 40)");
  static CLI::Option* max_tokens_opt = r->add_option("--max-new-tokens", max_new_tokens, "Generation limit per step (default: the run's eval setting, else 320)");
  r->add_flag("--unconstrained", unconstrained, "Free decoding instead of tool-call constrained decoding");
  r->add_flag("--expert", expert, "Drive with the expert policy instead of the model (checks a robot setup)");
  r->callback([] {
    const rt::Bundle bundle = rt::open_bundle(bundle_dir);
    const Handbook hb = Handbook::load(bundle.handbook_dir());
    // The episode russ eval counted: the step and token limits of the run's evaluation unless given here.
    if (max_steps_opt->count() == 0) opt.max_steps = bundle.eval_setting("max_episode_steps", opt.max_steps);
    if (max_tokens_opt->count() == 0) max_new_tokens = bundle.eval_setting("max_new_tokens", max_new_tokens);
    std::cout << "Limits: " << opt.max_steps << " steps, " << max_new_tokens << " new tokens per step\n";
    if (!ros_config.empty()) {
      const std::string bag = opt.ros.bag_path;
      opt.ros = rt::load_ros_options(ros_config);
      if (!bag.empty()) opt.ros.bag_path = bag;
    }
    opt.bag = !no_bag;
    if (no_bag) opt.ros.bag_path.clear();
    const size_t colon = bridge_addr.rfind(':');
    if (colon == std::string::npos) fail("--bridge must be HOST:PORT, not '" + bridge_addr + "'");
    opt.bridge.host = bridge_addr.substr(0, colon);
    opt.bridge.port = std::stoi(bridge_addr.substr(colon + 1));
    if (opt.out_dir.empty()) {
      char buf[32];
      const std::time_t t = std::time(nullptr);
      std::strftime(buf, sizeof buf, "russ-run-%Y%m%d-%H%M%S", std::gmtime(&t));
      opt.out_dir = buf;
    }
    opt.bundle = {{"bundle", bundle.dir}, {"model", bundle.manifest["model"]}, {"chat_template", bundle.template_version},
                  {"russ_version", bundle.manifest["russ_version"]}};
    std::unique_ptr<rt::Policy> policy;
    if (expert) policy = std::make_unique<rt::ExpertPolicy>();
    else policy = rt::bundle_policy(bundle, hb.catalog, !unconstrained, max_new_tokens);
    const rt::DeployResult res = rt::run_deployed(hb, *policy, opt, std::cin, std::cout);
    std::cout << "wrote " << opt.out_dir << "/report.md and audit.jsonl\n";
    if (res.episode.end == rt::EpisodeEnd::Stopped) throw Error("the examination was stopped: " + res.episode.stop_reason);
  });
}

}  // namespace russ::app
