// otdf collect: D4RL-style datasets made with the D4RL recipes (uniform random, or online SAC
// checkpoints and replay buffer) in a (shifted) Gym robot. Progress on stderr; one JSON
// summary line on stdout; the output is written atomically (never a partial file).
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <unistd.h>

#include "cli_checks.hpp"
#include "commands.hpp"
#include "otdf/collect/d4rl_recipes.hpp"
#include "otdf/data/dataset_file.hpp"
#include "otdf/data/hdf5.hpp"
#include "otdf/io/json.hpp"

namespace otdf::cli {
namespace {

struct CollectArgs {
  std::string env, shift = "none", recipe, out, work;
  long long size = 0, sac_steps = 300000;
  unsigned long long seed = 0;
  int threads = 0, hidden = 256;
  bool quiet = false, force = false;
};

// Removes a temporary work directory on exit.
struct TempDir {
  std::filesystem::path path;
  ~TempDir() {
    std::error_code ec;
    if (!path.empty()) std::filesystem::remove_all(path, ec);
  }
};

// A dataset otdf collect wrote (what --out may replace without --force): HDF5 with collect's
// root attribute policy_step (a downloaded D4RL file has observations too, and is kept), or an
// .npz with D4RL's observations array (.npz files carry no root attributes).
bool is_collected_dataset(const std::filesystem::path& p) {
  try {
    if (data::npy::is_npz(p)) return data::npy::load_npz(p).count("observations") > 0;
    const h5::File f(p, h5::File::Mode::read);
    return f.has("observations") && f.has_attribute("/", "policy_step");
  } catch (const std::exception&) {  // unreadable: not a dataset
    return false;
  }
}

int run_collect(const CollectArgs& a) {
  collect::CollectConfig cfg;
  cfg.robot = env::robot_from_name(a.env);  // InvalidArgument -> exit 2
  (void)env::named_shift(cfg.robot, a.shift);
  cfg.shift = a.shift;
  cfg.recipe = parse_enum<collect::Recipe>(a.recipe);
  if (a.size <= 0) throw InvalidArgument("--size must be positive");
  if (a.sac_steps <= 0) throw InvalidArgument("--sac-steps must be positive");
  if (a.hidden <= 0) throw InvalidArgument("--sac-hidden must be positive");
  cfg.size = static_cast<std::size_t>(a.size);
  cfg.seed = a.seed;
  cfg.sac_steps = a.sac_steps;
  cfg.threads = a.threads;
  cfg.hidden = a.hidden;
  cfg.progress = !a.quiet;
  const std::filesystem::path out(a.out);
  // Checked before the SAC run: writable, and never over a file that is not a dataset.
  const bool replaces = check_output_file(a.out, {"--out", {}, is_collected_dataset, "dataset made by otdf collect", a.force});

  TempDir temp;
  if (a.work.empty()) {
    // A new directory of this process's own (mkdtemp), never one that exists already.
    std::string name = (std::filesystem::temp_directory_path() / "otdf-collect-XXXXXX").string();
    if (::mkdtemp(name.data()) == nullptr) throw IoError(system_error_message("create a work directory", name, errno));
    temp.path = name;
    cfg.work = temp.path;
  } else {
    cfg.work = a.work;
  }
  std::filesystem::create_directories(cfg.work);

  const auto t0 = std::chrono::steady_clock::now();
  const data::TransitionDataset d = collect::collect_dataset(cfg);
  data::save_dataset(d, out);  // D4RL HDF5, or a NumPy .npz with the D4RL keys by extension
  if (replaces) std::fprintf(stderr, "otdf collect: replaced the existing dataset %s\n", a.out.c_str());
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const auto& at = d.root_attributes;
  io::json j;
  j["out"] = a.out;
  j["env"] = env::robot_name(cfg.robot);
  j["shift"] = cfg.shift;
  j["recipe"] = to_string(cfg.recipe);
  j["rows"] = d.size();
  j["seed"] = a.seed;
  for (const char* key : {"policy_step", "policy_return", "policy_return_normalized"}) j[key] = at.at(key).numbers;
  j["data_return"] = at.at("data_return").numbers[0];
  j["data_return_normalized"] = at.at("data_return_normalized").numbers[0];
  j["seconds"] = secs;
  std::printf("%s\n", j.dump(-1, ' ', false, io::json::error_handler_t::replace).c_str());  // one line; NaN -> null
  return 0;
}

}  // namespace

Command add_collect_command(CLI::App& parent) {
  auto args = std::make_shared<CollectArgs>();
  auto* app = parent.add_subcommand(
      "collect", "Make a D4RL-style dataset (random, medium, medium-replay, expert, medium-expert) with online SAC");
  app->add_option("--env", args->env, "Robot")->required()->check(CLI::IsMember(enum_choices<env::Robot>()));
  app->add_option("--shift", args->shift, "Domain")->check(CLI::IsMember(choices(env::shift_names)))->capture_default_str();
  app->add_option("--recipe", args->recipe, "Dataset recipe (D4RL's)")
      ->required()
      ->check(CLI::IsMember(enum_choices<collect::Recipe>()));
  app->add_option("--size", args->size, "Rows of the output (exactly)")->required()->check(integer_in(1LL));
  app->add_option("--out", args->out, "Output dataset: D4RL-format HDF5, or .npz with the D4RL keys")->required();
  // The file records the seed as an int64 that must read back exactly (data/dataset.hpp).
  app->add_option("--seed", args->seed, "Seed of the SAC run and of the logging")
      ->check(integer_in<std::uint64_t>(0, std::uint64_t(1) << 53))
      ->capture_default_str();
  // A SAC run keeps its whole replay buffer in memory: 10^9 steps is far past any recipe.
  app->add_option("--sac-steps", args->sac_steps, "SAC training budget in environment steps")
      ->check(integer_in(1LL, 1000000000LL))
      ->capture_default_str();
  app->add_option("--work", args->work,
                  "Directory caching SAC runs and checkpoints (created if missing; shared by the recipes of one env "
                  "and shift; an interrupted run resumes from it)")
      ->default_str("a temporary directory");
  app->add_option("--threads", args->threads, "Threads (0 = all)")->check(thread_count())->capture_default_str();
  app->add_option("--sac-hidden", args->hidden, "Width of SAC's two hidden layers")->check(integer_in(1LL, 65536LL))->capture_default_str();
  app->add_flag("--force", args->force, "Replace an existing --out file even if it is not a D4RL dataset");
  app->add_flag("--quiet", args->quiet, "No progress on stderr");
  return {app, [args] { return run_collect(*args); }};
}

}  // namespace otdf::cli
