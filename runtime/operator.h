// The operator's side of a deployed examination: the emergency stop (SIGINT/SIGTERM, or a line "s"/"stop"
// typed in the terminal, or trigger() from code) that fires a handler at once from its own thread, the
// arming step a real robot needs before it moves (the operator types START, or --arm for scripted use),
// and voice guidance spoken through espeak-ng when it is installed, printed otherwise.
#pragma once

#include <atomic>
#include <functional>
#include <iosfwd>
#include <mutex>
#include <string>
#include <thread>

namespace russ::rt {

class EmergencyStop {
 public:
  // handler: called once, from the watcher thread, with the reason ("SIGINT", "operator key", ...).
  explicit EmergencyStop(std::function<void(const std::string&)> handler);
  ~EmergencyStop();  // restores the previous signal handlers
  EmergencyStop(const EmergencyStop&) = delete;
  EmergencyStop& operator=(const EmergencyStop&) = delete;

  void install_signal_handlers();     // SIGINT and SIGTERM
  void watch_terminal(int fd = 0);    // a line "s" or "stop" on fd triggers the stop
  void trigger(const std::string& reason);
  bool triggered() const { return triggered_; }
  std::string reason() const;

 private:
  void run();
  std::function<void(const std::string&)> handler_;
  std::atomic<bool> triggered_{false}, quit_{false};
  std::atomic<int> watch_fd_{-1};
  int pipe_[2] = {-1, -1};
  mutable std::mutex mu_;
  std::string reason_;
  bool signals_installed_ = false;
  std::thread thread_;
};

// Arming: `arm_flag` (logged as scripted) or the operator types START on `in`. Returns the audit record
// {"armed": bool, "by": "flag" | "operator" | "", "answer": "..."}.
struct ArmingDecision {
  bool armed = false;
  std::string by;      // "--arm flag" | "operator"
  std::string answer;  // what the operator typed
};
ArmingDecision ask_to_arm(bool arm_flag, std::istream& in, std::ostream& out);

class Voice {
 public:
  // mode: "auto" (espeak-ng if found, else print), "espeak", "print", "off".
  explicit Voice(const std::string& mode, std::ostream& out);
  void say(const std::string& text);
  std::string engine() const { return engine_; }  // "espeak-ng" | "print" | "off"

 private:
  std::string engine_, espeak_path_;
  std::ostream& out_;
};

// Full path of an executable on $PATH, "" if none.
std::string find_on_path(const std::string& name);

}  // namespace russ::rt
