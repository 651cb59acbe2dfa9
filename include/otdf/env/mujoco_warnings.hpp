#pragma once
// The warnings MuJoCo counted in one or more simulations, by kind. A plain value type without
// MuJoCo's headers, so results that carry it (env::EvalResult) need no MuJoCo to be used;
// env/mujoco_messages.hpp fills it from mjData and checks the kinds against mjtWarning.
#include <array>
#include <cstddef>
#include <string>

namespace otdf::env {

// MuJoCo's mjNWARNING (mjtWarning's kinds), checked where mujoco.h is included.
inline constexpr std::size_t kMujocoWarningKinds = 8;

// Warnings of one or more simulations, by MuJoCo's kinds (mjtWarning). MuJoCo prints the
// first warning of each kind per mjData and counts all of them in mjData::warning[k].number.
struct MujocoWarnings {
  std::array<long long, kMujocoWarningKinds> number{};

  [[nodiscard]] long long total() const {
    long long t = 0;
    for (long long n : number) t += n;
    return t;
  }
  MujocoWarnings& operator+=(const MujocoWarnings& o) {
    for (std::size_t k = 0; k < number.size(); ++k) number[k] += o.number[k];
    return *this;
  }
  // Names of the kinds, in mjtWarning order.
  [[nodiscard]] static const char* kind_name(std::size_t k) {
    static constexpr std::array<const char*, kMujocoWarningKinds> names = {
        "inertia", "contact_full", "constraint_full", "vgeom_full", "bad_qpos", "bad_qvel", "bad_qacc", "bad_ctrl"};
    return k < names.size() ? names[k] : "unknown";
  }
  // "N MuJoCo warnings (bad_qacc 3, contact_full 1)" for a summary line on stderr.
  [[nodiscard]] std::string summary() const {
    std::string s = std::to_string(total()) + " MuJoCo warning" + (total() == 1 ? "" : "s") + " (";
    bool first = true;
    for (std::size_t k = 0; k < number.size(); ++k)
      if (number[k] > 0) {
        s += (first ? "" : ", ") + std::string(kind_name(k)) + " " + std::to_string(number[k]);
        first = false;
      }
    return s + ")";
  }
  // {"total": N, "by_kind": {"inertia": n0, ...}} with every kind, for --json outputs.
  [[nodiscard]] std::string json() const {
    std::string s = "{\"total\": " + std::to_string(total()) + ", \"by_kind\": {";
    for (std::size_t k = 0; k < number.size(); ++k)
      s += (k ? ", \"" : "\"") + std::string(kind_name(k)) + "\": " + std::to_string(number[k]);
    return s + "}}";
  }
};

}  // namespace otdf::env
