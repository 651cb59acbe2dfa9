#pragma once
// A polite stop request by signal (SIGTERM from a scheduler's preemption or `kill`, SIGUSR1
// from Slurm's --signal before the time limit): while a StopSignals lives, those signals set
// a flag instead of ending the process, and the owner polls it at a point where it can save
// its state. The flag is the one piece of process-wide state: a signal handler can reach
// nothing else. Restored on destruction.
#include <signal.h>

#include <atomic>
#include <cstring>
#include <initializer_list>
#include <string>
#include <vector>

namespace otdf::cli {

class StopSignals {
 public:
  explicit StopSignals(std::initializer_list<int> signals) {
    flag().store(0, std::memory_order_relaxed);  // initialized here, not first inside the handler; a new scope starts unstopped
    struct sigaction sa;
    std::memset(&sa, 0, sizeof sa);
    sa.sa_handler = &StopSignals::on_signal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = 0;  // no SA_RESTART: a blocking waitpid returns EINTR so the owner can react
    for (int s : signals) {
      struct sigaction old;
      if (::sigaction(s, &sa, &old) == 0) previous_.push_back({s, old});
    }
  }
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;
  ~StopSignals() {
    for (const auto& [s, old] : previous_) ::sigaction(s, &old, nullptr);
  }

  // The first signal received (0 = none).
  [[nodiscard]] static int received() { return flag().load(std::memory_order_relaxed); }
  [[nodiscard]] static std::string name(int s) {
    if (s == SIGTERM) return "SIGTERM";
    if (s == SIGUSR1) return "SIGUSR1";
    if (s == SIGINT) return "SIGINT";
    if (s == SIGHUP) return "SIGHUP";
    return "signal " + std::to_string(s);
  }

 private:
  static std::atomic<int>& flag() {
    static std::atomic<int> f{0};
    return f;
  }
  static void on_signal(int s) {
    int none = 0;
    flag().compare_exchange_strong(none, s, std::memory_order_relaxed);
  }
  std::vector<std::pair<int, struct sigaction>> previous_;
};

}  // namespace otdf::cli
