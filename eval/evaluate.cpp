// Teacher-forced step accuracy and closed-loop success of a policy (see evaluate.h).
#include "eval/evaluate.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>

#include "common/error.h"
#include "common/files.h"
#include "common/progress.h"
#include "datasets/rationale.h"
#include "eval/plots.h"
#include "agent/expert.h"
#include "agent/scan.h"

namespace russ {

namespace {

// The history after the first k steps of an episode, as the policy would have seen it.
rt::History prefix_history(const rt::History& full, size_t k) {
  rt::History h;
  h.task = full.task;
  h.guideline = full.guideline;
  h.steps.assign(full.steps.begin(), full.steps.begin() + static_cast<long>(k));
  for (const auto& s : h.steps)
    if (s.result.is_object() && s.result.contains("observes"))
      for (const auto& [key, v] : s.result.at("observes").items()) h.vars[key] = v;
  return h;
}


// Several closed-loop episodes in lockstep over one BatchPolicy: each live episode runs run_sim_scan in its own
// thread with a proxy policy that posts its history and waits; the calling thread answers all posted histories
// with one respond_batch() once every live episode is waiting (or has ended).
class Lockstep {
 public:
  explicit Lockstep(BatchPolicy& policy) : policy_(policy) {}

  class Proxy : public rt::Policy {
   public:
    Proxy(Lockstep& ls, std::string name) : ls_(ls), name_(std::move(name)) {}
    std::string name() const override { return name_; }
    std::string respond(const rt::History& h) override { return ls_.post(h); }

   private:
    Lockstep& ls_;
    std::string name_;
  };

  // Runs job(i, proxy) for the i in [0, n) it takes from `next` (shared by several groups) on up to `width`
  // threads, calling done() after each; returns when all are done.
  void run(size_t n, int width, std::atomic<size_t>& next, const std::function<void(size_t, rt::Policy&)>& job,
           const std::function<void()>& done) {
    const int threads = static_cast<int>(std::min<size_t>(n, static_cast<size_t>(std::max(1, width))));
    {
      std::lock_guard<std::mutex> lk(m_);
      alive_ = threads;
    }
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t)
      pool.emplace_back([&] {
        Proxy proxy(*this, policy_.name());
        for (size_t i = next++; i < n; i = next++) {
          job(i, proxy);
          done();
        }
        std::lock_guard<std::mutex> lk(m_);
        --alive_;
        cv_.notify_all();
      });
    std::exception_ptr error;
    for (;;) {
      std::vector<Request*> batch;
      {
        std::unique_lock<std::mutex> lk(m_);
        cv_.wait(lk, [&] { return alive_ == 0 || pending_.size() == static_cast<size_t>(alive_); });
        if (alive_ == 0) break;
        batch.swap(pending_);
      }
      std::vector<const rt::History*> hs;
      for (Request* r : batch) hs.push_back(r->history);
      std::vector<std::string> out;
      if (!error) try {
          out = policy_.respond_batch(hs);
          if (out.size() != hs.size()) fail("respond_batch returned " + std::to_string(out.size()) + " responses for " +
                                            std::to_string(hs.size()) + " histories");
        } catch (...) {
          error = std::current_exception();  // the episodes go on with empty responses and end; rethrown below
        }
      std::lock_guard<std::mutex> lk(m_);
      for (size_t k = 0; k < batch.size(); ++k) {
        batch[k]->response = error ? std::string() : std::move(out[k]);
        batch[k]->done = true;
      }
      cv_.notify_all();
    }
    for (auto& th : pool) th.join();
    if (error) std::rethrow_exception(error);
  }

 private:
  struct Request {
    const rt::History* history = nullptr;
    std::string response;
    bool done = false;
  };

  std::string post(const rt::History& h) {
    Request r;
    r.history = &h;
    std::unique_lock<std::mutex> lk(m_);
    pending_.push_back(&r);
    cv_.notify_all();
    cv_.wait(lk, [&] { return r.done; });
    return std::move(r.response);
  }

  BatchPolicy& policy_;
  std::mutex m_;
  std::condition_variable cv_;
  std::vector<Request*> pending_;
  int alive_ = 0;
};

// Runs job(i, policy) for i in [0, n) on `workers` threads, each with its own fork of the policy; the first
// error stops the other workers after their current job and is rethrown.
void run_on_forks(const ForkablePolicy& forkable, int workers, size_t n,
                  const std::function<void(size_t, rt::Policy&)>& job, ProgressBar& bar, long bar_step_of_job = 1) {
  std::atomic<size_t> next{0};
  std::mutex bar_m;
  long finished = 0;
  std::vector<std::thread> pool;
  std::vector<std::exception_ptr> errors(static_cast<size_t>(workers));
  for (int w = 0; w < workers; ++w)
    pool.emplace_back([&, w] {
      try {
        std::unique_ptr<rt::Policy> copy = forkable.fork();
        for (size_t i = next++; i < n; i = next++) {
          job(i, *copy);
          if (bar_step_of_job == 0) continue;  // the job updates the bar itself
          std::lock_guard<std::mutex> lk(bar_m);
          finished += bar_step_of_job;
          bar.update(finished);
        }
      } catch (...) {
        errors[static_cast<size_t>(w)] = std::current_exception();
        next = n;
      }
    });
  for (auto& t : pool) t.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
}

// Runs body(g, policy) for g in [0, groups) at once: one group on the policy itself, several on forks of it (each
// with its own caches), so that one group's simulator steps overlap another's generation. The first error is
// rethrown once every group has ended.
void run_groups(BatchPolicy& policy, const ForkablePolicy* forkable, int groups,
                const std::function<void(int, BatchPolicy&)>& body) {
  if (groups <= 1 || !forkable) return body(0, policy);
  std::vector<std::exception_ptr> errors(static_cast<size_t>(groups));
  std::vector<std::thread> pool;
  for (int g = 0; g < groups; ++g)
    pool.emplace_back([&, g] {
      try {
        std::unique_ptr<rt::Policy> copy = forkable->fork();
        auto* batched = dynamic_cast<BatchPolicy*>(copy.get());
        if (!batched) fail("a fork of a batched policy is not batched");
        body(g, *batched);
      } catch (...) {
        errors[static_cast<size_t>(g)] = std::current_exception();
      }
    });
  for (auto& t : pool) t.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
}

// One closed-loop episode; a scan error (a history the bookkeeping cannot follow) is a failed episode.
EpisodeResult closed_loop_episode(const Handbook& hb, const Guideline& g, uint64_t seed, rt::Policy& policy,
                                  const rt::EpisodeOptions& eo) {
  EpisodeResult e;
  e.guideline = g.id;
  e.seed = seed;
  try {
    const rt::ScanOutcome out = rt::run_sim_scan(hb, g, seed, &policy, "", eo);
    e.success = out.success.success;
    e.steps = out.episode.history.steps.size();
    e.failure = out.success.failure;
    e.visualized = out.success.visualized;
    e.missing_steps = out.success.missing_steps;
    for (const rt::StepRecord& st : out.episode.history.steps) e.tools.push_back(st.call ? st.call->name : "<unparsed>");
  } catch (const Error& err) {
    e.success = false;
    e.failure = std::string("scan error: ") + err.what();
  }
  return e;
}

}  // namespace

EvalRun evaluate_policy(const Handbook& hb, rt::Policy& policy, const EvalOptions& opt) {
  std::vector<const Guideline*> gs;
  if (opt.guidelines.empty()) gs = hb.split(opt.split);
  else
    for (const auto& id : opt.guidelines) gs.push_back(&hb.get(id));
  if (gs.empty()) fail("no guidelines in split '" + opt.split + "'");
  rt::EpisodeOptions eo;
  eo.max_steps = opt.max_episode_steps;
  EvalRun run;
  BatchPolicy* batched = dynamic_cast<BatchPolicy*>(&policy);
  const ForkablePolicy* forkable = dynamic_cast<const ForkablePolicy*>(&policy);
  const size_t batch = batched ? static_cast<size_t>(std::max(1, opt.batch_size)) : 1;
  // Lockstep groups: `workers` forks share the batch_size live episodes (lanes), when the policy can fork.
  auto lockstep_groups = [&](size_t width) {
    if (!forkable || opt.closed_loop != "lockstep") return 1;
    return static_cast<int>(std::min<size_t>(width, static_cast<size_t>(std::max(1, opt.workers))));
  };
  auto group_width = [](size_t width, int groups) { return (width + static_cast<size_t>(groups) - 1) / static_cast<size_t>(groups); };

  // Step-wise accuracy on expert histories: collect every (history, reference) first; then either forks answer
  // whole episodes in order (parallel mode: prefix cache, each call timed), or lanes of episodes are asked one
  // step each per batched call (see below).
  if (opt.step_seeds > 0) {
    const auto t_steps = std::chrono::steady_clock::now();
    struct Item {
      rt::History history;
      ToolCall reference;
      StepResult meta;
    };
    std::vector<Item> items;
    for (const Guideline* g : gs) {
      int scored = 0;
      for (int s = 0; s < opt.step_seeds; ++s) {
        const uint64_t seed = opt.first_seed + static_cast<uint64_t>(s);
        // The reference expert writes its reasoning as the SFT traces do (datasets/rationale.h), so the
        // history a model is scored on reads like the histories it was trained on.
        rt::ExpertPolicy reference(std::make_shared<WorkflowRationale>(seed, &hb.catalog));
        const rt::ScanOutcome ref = rt::run_sim_scan(hb, *g, seed, &reference, "", eo);
        const rt::History& full = ref.episode.history;
        for (size_t k = 0; k < full.steps.size(); ++k) {
          if (opt.max_steps_per_guideline > 0 && scored >= opt.max_steps_per_guideline) break;
          if (!full.steps[k].call) continue;  // the expert always calls; kept for safety
          Item it{prefix_history(full, k), *full.steps[k].call, {}};
          it.meta.guideline = g->id;
          it.meta.episode = g->id + "/s" + std::to_string(seed);
          it.meta.step = k;
          items.push_back(std::move(it));
          ++scored;
        }
      }
    }
    std::vector<StepResult> results(items.size());
    ProgressBar bar("step-wise", static_cast<long>(items.size()));
    auto score = [&](size_t i, const std::string& response, double secs) {
      Item& it = items[i];
      StepResult r = score_step(hb.catalog, it.reference, response);
      r.guideline = it.meta.guideline;
      r.episode = it.meta.episode;
      r.step = it.meta.step;
      r.latency_s = secs;
      results[i] = std::move(r);
    };
    std::vector<std::pair<size_t, size_t>> episodes;  // [begin, end) of items
    for (size_t i = 0; i < items.size(); ++i)
      if (i == 0 || items[i].meta.episode != items[i - 1].meta.episode) episodes.emplace_back(i, i + 1);
      else episodes.back().second = i + 1;
    if (forkable && opt.closed_loop == "parallel" && opt.workers > 1) {
      // One episode's prompts are prefixes of each other: a fork answers them in order, so its prefix cache
      // prefills only each step's new tokens, and the latency is each call's own.
      std::mutex m;
      long done_items = 0;
      run_on_forks(*forkable, opt.workers, episodes.size(), [&](size_t e, rt::Policy& copy) {
        for (size_t i = episodes[e].first; i < episodes[e].second; ++i) {
          const auto t0 = std::chrono::steady_clock::now();
          const std::string response = copy.respond(items[i].history);
          score(i, response, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
          std::lock_guard<std::mutex> lk(m);
          bar.update(++done_items);
        }
      }, bar, 0);
      bar.finish();
      run.steps = std::move(results);
    }
    if (run.steps.empty() && !items.empty()) {
      // Lanes: each of `batch` lanes walks one episode's steps in order and one call answers every lane's next
      // step, so a lane's prompts are prefixes of each other and a row-caching BatchPolicy prefills only each
      // step's new tokens. Latency per step = the call's wall time divided by its size. With groups (lockstep
      // and workers > 1) each group has batch / groups lanes on its own fork and takes episodes from a shared
      // counter.
      std::atomic<size_t> next_ep{0};
      std::mutex m;
      long done_items = 0;
      auto lanes_on = [&](rt::Policy& p, BatchPolicy* bp, size_t width) {
        std::vector<std::pair<size_t, size_t>> lanes;  // [next item, end) of the lane's episode
        for (;;) {
          for (auto& lane : lanes)
            if (lane.first == lane.second)
              if (const size_t e = next_ep++; e < episodes.size()) lane = episodes[e];
          while (lanes.size() < width)
            if (const size_t e = next_ep++; e < episodes.size()) lanes.push_back(episodes[e]);
            else break;
          std::vector<size_t> asked;
          for (auto& lane : lanes)
            if (lane.first < lane.second) asked.push_back(lane.first++);
          if (asked.empty()) break;
          std::vector<const rt::History*> hs;
          for (size_t i : asked) hs.push_back(&items[i].history);
          const auto t0 = std::chrono::steady_clock::now();
          std::vector<std::string> responses;
          if (bp) responses = bp->respond_batch(hs);
          else
            for (const rt::History* h : hs) responses.push_back(p.respond(*h));
          const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          for (size_t k = 0; k < asked.size(); ++k) score(asked[k], responses.at(k), secs / static_cast<double>(asked.size()));
          std::lock_guard<std::mutex> lk(m);
          done_items += static_cast<long>(asked.size());
          bar.update(done_items);
        }
      };
      if (batched) {
        const int groups = lockstep_groups(batch);
        run_groups(*batched, forkable, groups, [&](int, BatchPolicy& bp) { lanes_on(bp, &bp, group_width(batch, groups)); });
      } else {
        lanes_on(policy, nullptr, 1);
      }
      bar.finish();
      run.steps = std::move(results);
    }
    run.stepwise_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_steps).count();
  }

  // Closed-loop success: the policy drives the simulator.
  if (opt.success_seeds > 0) {
    const auto t_loop = std::chrono::steady_clock::now();
    std::vector<std::pair<const Guideline*, uint64_t>> jobs;
    for (const Guideline* g : gs)
      for (int s = 0; s < opt.success_seeds; ++s) jobs.emplace_back(g, opt.first_seed + 1000 + static_cast<uint64_t>(s));
    run.episodes.resize(jobs.size());
    ProgressBar bar("closed-loop", static_cast<long>(jobs.size()));
    if (forkable && opt.closed_loop == "parallel" && opt.workers > 1) {
      run_on_forks(*forkable, opt.workers, jobs.size(), [&](size_t i, rt::Policy& copy) {
        run.episodes[i] = closed_loop_episode(hb, *jobs[i].first, jobs[i].second, copy, eo);
      }, bar);
    } else if (batched && opt.closed_loop == "lockstep" && batch > 1) {
      std::atomic<size_t> next{0};
      std::atomic<long> finished{0};
      std::mutex bar_m;
      const int groups = lockstep_groups(batch);
      run_groups(*batched, forkable, groups, [&](int, BatchPolicy& bp) {
        Lockstep ls(bp);
        ls.run(jobs.size(), static_cast<int>(group_width(batch, groups)), next, [&](size_t i, rt::Policy& proxy) {
          run.episodes[i] = closed_loop_episode(hb, *jobs[i].first, jobs[i].second, proxy, eo);
        }, [&] {
          std::lock_guard<std::mutex> lk(bar_m);
          bar.update(++finished);
        });
      });
    } else {
      for (size_t i = 0; i < jobs.size(); ++i) {
        run.episodes[i] = closed_loop_episode(hb, *jobs[i].first, jobs[i].second, policy, eo);
        bar.update(static_cast<long>(i + 1));
      }
    }
    bar.finish();
    run.closed_loop_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_loop).count();
  }
  run.summary = summarize(opt.split, run.steps, run.episodes);
  return run;
}

void write_eval_outputs(const EvalRun& run, const std::string& out_dir, const std::string& metrics_jsonl,
                        const nlohmann::json& extra) {
  make_dirs(out_dir);
  nlohmann::json j = run.summary.to_json();
  j["phase_wall_s"] = {{"step_wise", run.stepwise_s}, {"closed_loop", run.closed_loop_s}};
  for (const auto& [k, v] : extra.items()) j[k] = v;
  write_file_atomic(out_dir + "/eval.json", j.dump(2) + "\n");
  write_file_atomic(out_dir + "/eval.md", run.summary.markdown());
  write_file_atomic(out_dir + "/steps.csv", run.summary.steps_csv(run.steps));
  std::string responses;  // the raw responses, for error analysis
  for (const auto& st : run.steps)
    responses += nlohmann::json{{"episode", st.episode}, {"step", st.step}, {"reference_tool", st.reference_tool},
                                {"correct", st.correct}, {"reward", st.reward}, {"response", st.response}}.dump() + "\n";
  write_file_atomic(out_dir + "/responses.jsonl", responses);
  std::string eps;
  for (const auto& e : run.episodes)
    eps += nlohmann::json{{"guideline", e.guideline}, {"seed", e.seed}, {"success", e.success}, {"steps", e.steps},
                          {"failure", e.failure}, {"visualized", e.visualized}, {"missing_steps", e.missing_steps},
                          {"tools", e.tools}}.dump() + "\n";
  write_file_atomic(out_dir + "/episodes.jsonl", eps);
  if (!run.summary.confusion.empty())
    write_confusion_png(out_dir + "/confusion.png", "tool confusion (" + run.summary.split + ")", run.summary.confusion);
  if (!metrics_jsonl.empty() && file_exists(metrics_jsonl))
    plot_metrics_jsonl(metrics_jsonl, out_dir, {"loss", "val_loss", "lr", "grad_norm"}, "train_");
}

}  // namespace russ
