#pragma once
// The trainer of `otdf train` as a function: the command line (cmd_train.cpp) and the Python
// module's otdf.train (examples/python) fill TrainArgs and call run_train, so both run the
// same code. Defined in cmd_train.cpp (library otdf_trainer).
#include <cstdint>
#include <functional>
#include <optional>
#include <string>

namespace otdf::cli {

struct TrainArgs {
  std::string source, target, robot, shift, out, algo, backbone, scores, config, trace;
  std::optional<double> proportion, reg_weight;
  std::optional<long long> steps, eval_every, eval_episodes, threads, vae_steps, trace_steps, trace_from;
  std::optional<std::uint64_t> seed;
  bool no_weight = false, resume = false, quiet = false;
  bool accept_foreign_scores = false, json = false;  // --accept-foreign-scores, --json
  // A YAML mapping applied like a --config file, after it ("config_name" names it in
  // messages): the Python module's config dict.
  std::string config_text, config_name = "config";
  // Called between steps (and pre-training steps); an exception it throws ends the run like
  // any error, leaving the last checkpoint to --resume from (Python: KeyboardInterrupt).
  std::function<void()> check_interrupt;
  bool print_result = true;  // the one-line result on stdout
};

// Trains (or resumes) the run a.out; returns the exit status (0). Throws otdf::Error.
int run_train(const TrainArgs& a);

}  // namespace otdf::cli
