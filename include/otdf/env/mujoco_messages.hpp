#pragma once
// MuJoCo's messages: its warnings go to stderr (never into a program's stdout, where
// `replay --json` / `eval --json` print their JSON), its errors end the process with a clear
// message, and the warnings MuJoCo counts per mjData are collected per environment.
//
// mju_user_warning / mju_user_error are process-wide function pointers: MuJoCo's API has no
// per-model or per-mjData callback ("these are global and not model-specific", MuJoCo's
// APIglobals). route_mujoco_messages_to_stderr() is therefore the one documented piece of
// global state of the library: a program installs it once at start (examples/otdf/main.cpp);
// the handlers keep no state of their own. A library user who installs other handlers keeps
// them by not calling it.
//
// MuJoCo's default handlers print to stdout and append to MUJOCO_LOG.TXT in the working
// directory. An error handler must not return ("MuJoCo is written with the assumption that
// mju_error will not return"), and throwing a C++ exception through MuJoCo's C frames is
// undefined, so the error handler prints "otdf: error: MuJoCo: <message>" on stderr and ends
// the process with status 1 (std::_Exit: the thread may be an OpenMP worker inside a parallel
// region, where running static destructors under the other threads is not safe).
#include <array>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <mujoco/mujoco.h>

#include "otdf/env/mujoco_warnings.hpp"

namespace otdf::env {

static_assert(mjNWARNING == kMujocoWarningKinds, "new MuJoCo warning kinds: extend MujocoWarnings::kind_name");

namespace detail {
inline void mujoco_warning_to_stderr(const char* msg) {
  std::fprintf(stderr, "otdf: MuJoCo warning: %s\n", msg ? msg : "(no message)");
}
[[noreturn]] inline void mujoco_error_exit(const char* msg) {
  std::fprintf(stderr, "otdf: error: MuJoCo: %s (the simulation cannot continue)\n", msg ? msg : "(no message)");
  std::fflush(stdout);
  std::fflush(stderr);
  std::_Exit(1);
}
}  // namespace detail

// Installs the stderr warning handler and the exiting error handler (idempotent).
inline void route_mujoco_messages_to_stderr() {
  mju_user_warning = &detail::mujoco_warning_to_stderr;
  mju_user_error = &detail::mujoco_error_exit;
}

// Counts the warnings of one mjData, called after every mj_step / mj_forward. MuJoCo zeroes
// the counters in mj_resetData — also inside mj_step when a state turns non-finite, after
// which the kind that caused it is incremented again, back to 1 — so a plain difference of
// counters misses warnings. After each update a non-zero counter is set to a sentinel far above
// any per-step count: a value below the sentinel means "reset, then that many new warnings",
// one at or above it means "that many more". A counter stays non-zero until MuJoCo resets it,
// so MuJoCo still prints only the first warning of each kind (per reset), as it does by default.
class WarningTally {
 public:
  static constexpr int sentinel = 1 << 28;

  void update(mjData* d) {
    for (std::size_t k = 0; k < seen_.size(); ++k) {
      const long long n = d->warning[k].number;
      counts_.number[k] += n >= seen_[k] ? n - seen_[k] : n;
      if (n > 0) d->warning[k].number = sentinel;
      seen_[k] = n > 0 ? sentinel : 0;
    }
  }
  // A copied mjData carries its source's counters: start from them, count nothing yet.
  void restart_from(const mjData* d) {
    for (std::size_t k = 0; k < seen_.size(); ++k) seen_[k] = d->warning[k].number;
    counts_ = {};
  }
  [[nodiscard]] const MujocoWarnings& counts() const { return counts_; }

 private:
  std::array<long long, mjNWARNING> seen_{};
  MujocoWarnings counts_;
};

}  // namespace otdf::env
