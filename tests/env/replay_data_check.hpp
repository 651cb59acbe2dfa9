// Replay fidelity on the real OTDF target data: every one of the 36 files in
// ../shared/data/otdf-target reproduces at float32 round-off in its own target env
// (legacy inertia) and is far off in the unshifted env. One CTest entry per robot
// (test_replay_data_<robot>.cpp) so CTest can run them side by side.
#pragma once
#include <doctest/doctest.h>

#include <filesystem>
#include <string>

#include "otdf/data/hdf5.hpp"
#include "otdf/env/env.hpp"

namespace replay_data_check {

namespace fs = std::filesystem;
using namespace otdf::env;

namespace {

// Every k-th row (the unshifted comparison only needs a robust median).
otdf::data::TransitionDataset every_kth(const otdf::data::TransitionDataset& d, std::size_t k) {
  otdf::data::TransitionDataset s;
  const std::size_t n = (d.size() + k - 1) / k;
  s.observations = xt::empty<float>({n, d.obs_dim()});
  s.next_observations = xt::empty<float>({n, d.obs_dim()});
  s.actions = xt::empty<float>({n, d.act_dim()});
  s.rewards = xt::empty<float>({n});
  s.terminals = xt::empty<float>({n});
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = 0; j < d.obs_dim(); ++j) {
      s.observations(i, j) = d.observations(i * k, j);
      s.next_observations(i, j) = d.next_observations(i * k, j);
    }
    for (std::size_t j = 0; j < d.act_dim(); ++j) s.actions(i, j) = d.actions(i * k, j);
    s.rewards(i) = d.rewards(i * k);
    s.terminals(i) = d.terminals(i * k);
  }
  return s;
}

}  // namespace

// Replays the 9 files of robot `r` (3 shifts x 3 qualities).
inline void check_target_files(Robot r) {
  const fs::path dir = fs::path(OTDF_SHARED_DEFAULT) / "data/otdf-target";
  if (!fs::is_directory(dir)) {
    MESSAGE("skipped: " << dir.string() << " is absent");
    return;
  }
  int files = 0;
  {
    const GymEnv source(r);
    for (const std::string shift : {"kinematic", "morph", "gravity"}) {
      const GymEnv target(r, EnvOptions{{named_shift(r, shift)}, Inertia::legacy, 1000});
      for (const char* quality : {"medium", "medium_expert", "expert"}) {
        const std::string name = std::string(robot_name(r)) + "_" + (shift == "gravity" ? "gravity_0.5" : shift) + "_" +
                                 quality + ".hdf5";
        CAPTURE(name);
        const fs::path path = dir / name;
        REQUIRE_MESSAGE(fs::exists(path), "missing " << path.string());
        const auto ds = otdf::data::load_d4rl(path);
        const ReplayReport t = replay(target, ds, 0, name);
        CHECK(t.rows == ds.size());
        CHECK(t.used > t.rows / 2);
        CHECK(t.state_err_median <= 2e-6);
        CHECK(t.state_err_p90 <= 1e-5);
        CHECK(t.reward_err_median <= 1e-5);
        // Ant's reward needs the predecessor's stale position: an episode's first row in a
        // medium_expert file (next = obs[i + 1] across episode ends) must not take it from
        // the previous episode's last row (error up to 1.5e-2 before).
        if (r == Robot::ant) CHECK(t.reward_err_max <= 1e-4);
        CHECK(t.terminal_mismatches == 0);
        CHECK(t.contact_dims_max == 0.0);
        const ReplayReport s = replay(source, every_kth(ds, 5), 0, name);
        CHECK(s.state_err_median >= 1e4 * t.state_err_median);
        ++files;
      }
    }
  }
  CHECK(files == 9);
}

}  // namespace replay_data_check
