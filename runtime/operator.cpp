// Emergency stop, arming and voice guidance (see operator.h).
#include "runtime/operator.h"

#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <istream>
#include <ostream>

#include "common/error.h"
#include "common/text.h"

extern char** environ;

namespace russ::rt {

namespace {

// The one stop whose pipe the signal handler writes to (async-signal-safe: write() only).
std::atomic<int> g_signal_pipe{-1};
struct sigaction g_old_int, g_old_term;

void on_signal(int sig) {
  const int fd = g_signal_pipe.load();
  if (fd >= 0) {
    const char c = sig == SIGINT ? 'I' : 'T';
    [[maybe_unused]] ssize_t n = ::write(fd, &c, 1);
  }
}

}  // namespace

EmergencyStop::EmergencyStop(std::function<void(const std::string&)> handler) : handler_(std::move(handler)) {
  if (::pipe(pipe_) != 0) fail("cannot create the emergency-stop pipe");
  thread_ = std::thread([this] { run(); });
}

EmergencyStop::~EmergencyStop() {
  if (signals_installed_) {
    sigaction(SIGINT, &g_old_int, nullptr);
    sigaction(SIGTERM, &g_old_term, nullptr);
    g_signal_pipe = -1;
  }
  quit_ = true;
  const char c = 'Q';
  [[maybe_unused]] ssize_t n = ::write(pipe_[1], &c, 1);
  thread_.join();
  ::close(pipe_[0]);
  ::close(pipe_[1]);
}

void EmergencyStop::install_signal_handlers() {
  g_signal_pipe = pipe_[1];
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, &g_old_int);
  sigaction(SIGTERM, &sa, &g_old_term);
  signals_installed_ = true;
}

void EmergencyStop::watch_terminal(int fd) { watch_fd_ = fd; }

void EmergencyStop::trigger(const std::string& reason) {
  if (triggered_.exchange(true)) return;
  {
    std::lock_guard<std::mutex> lock(mu_);
    reason_ = reason;
  }
  if (handler_) handler_(reason);
}

std::string EmergencyStop::reason() const {
  std::lock_guard<std::mutex> lock(mu_);
  return reason_;
}

void EmergencyStop::run() {
  std::string line;
  while (!quit_) {
    pollfd p[2] = {{pipe_[0], POLLIN, 0}, {watch_fd_.load(), POLLIN, 0}};
    const int n = ::poll(p, p[1].fd >= 0 ? 2 : 1, 100);
    if (n <= 0) continue;
    if (p[0].revents & POLLIN) {
      char c = 0;
      if (::read(pipe_[0], &c, 1) == 1) {
        if (c == 'Q') break;
        trigger(c == 'I' ? "SIGINT" : "SIGTERM");
      }
    }
    if (p[1].fd >= 0 && (p[1].revents & (POLLIN | POLLHUP))) {
      char buf[256];
      const ssize_t k = ::read(p[1].fd, buf, sizeof buf);
      if (k <= 0) {
        watch_fd_ = -1;  // end of input: stop watching, do not stop the robot
        continue;
      }
      line.append(buf, size_t(k));
      size_t nl;
      while ((nl = line.find('\n')) != std::string::npos) {
        const std::string word = text::lower(text::trim(line.substr(0, nl)));
        line.erase(0, nl + 1);
        if (word == "s" || word == "stop") trigger("operator key");
      }
    }
  }
}

ArmingDecision ask_to_arm(bool arm_flag, std::istream& in, std::ostream& out) {
  ArmingDecision d;
  if (arm_flag) {
    d.armed = true;
    d.by = "--arm flag";
    out << "Robot armed by the --arm flag (scripted use; logged).\n";
    return d;
  }
  out << "The robot will move under the agent's control. Clear the workspace, keep the emergency stop at hand\n"
         "(Ctrl-C, or type s + Enter), and type START to arm the robot: " << std::flush;
  std::getline(in, d.answer);
  d.armed = text::trim(d.answer) == "START";
  d.by = d.armed ? "operator" : "";
  if (!d.armed) out << "Not armed (you typed '" << text::trim(d.answer) << "'); the robot will not move.\n";
  return d;
}

std::string find_on_path(const std::string& name) {
  const char* path = std::getenv("PATH");
  if (!path) return "";
  for (const std::string& dir : text::split(path, ':')) {
    const std::string full = (dir.empty() ? "." : dir) + "/" + name;
    if (::access(full.c_str(), X_OK) == 0) return full;
  }
  return "";
}

Voice::Voice(const std::string& mode, std::ostream& out) : out_(out) {
  if (mode == "off") engine_ = "off";
  else if (mode == "print") engine_ = "print";
  else if (mode == "auto" || mode == "espeak") {
    espeak_path_ = find_on_path("espeak-ng");
    if (espeak_path_.empty() && mode == "espeak") fail("--voice espeak: espeak-ng is not installed", "install espeak-ng or use --voice print");
    engine_ = espeak_path_.empty() ? "print" : "espeak-ng";
  } else {
    fail("--voice must be auto, espeak, print or off, not '" + mode + "'");
  }
}

void Voice::say(const std::string& text) {
  if (engine_ == "off") return;
  out_ << "[voice] " << text << "\n" << std::flush;
  if (engine_ != "espeak-ng") return;
  const char* argv[] = {espeak_path_.c_str(), "--", text.c_str(), nullptr};
  pid_t pid = 0;
  if (posix_spawn(&pid, espeak_path_.c_str(), nullptr, nullptr, const_cast<char* const*>(argv), environ) != 0) return;
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
}

}  // namespace russ::rt
