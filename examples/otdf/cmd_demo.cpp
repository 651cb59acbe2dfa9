// otdf demo: the README's main job. A small cross-domain experiment that shows the two things
// OTDF is for, each as numbers and a picture, run as the `otdf` commands a user would type
// (each printed to stderr before it runs):
//   1. the OT filter separates source data by dynamics: a mixed source of rows with the
//      TARGET dynamics (HalfCheetah, kinematic shift) and rows of OTHER dynamics is scored
//      against the target data (otdf score); the demo reports the ROC AUC of the scores
//      (matching rows = positives), the fraction of each group the per-batch training rule
//      keeps (xi = 0.8, batches of 128), and draws a histogram of the scores per group;
//   2. training with the corrected step: IQL* and OTDF on the same mixed source + target
//      data, same steps and seed, evaluated in the target env (otdf train, otdf plot).
// Data: with ../shared (--shared, $OTDF_SHARED, else OTDF_SOURCE_DIR/../shared) the real OTDF
// files (target halfcheetah_kinematic_medium, matching rows halfcheetah_kinematic_expert,
// other-dynamics rows halfcheetah_morph_medium and halfcheetah_gravity_0.5_medium); without
// it the demo collects the target and matching rows in the kinematic-shifted env and the
// other-dynamics rows (a `medium` set) in the unshifted env itself, with short SAC runs.
// Writes only under --work; every step is cached (existing outputs are reused, training
// resumes), so re-running finishes an interrupted demo or just prints its report. The report
// goes to stdout (the children's stdout goes to stderr) and to WORK/report.json.
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "cli_checks.hpp"
#include "commands.hpp"
#include "demo_report.hpp"
#include "otdf/data/score_file.hpp"
#include "otdf/io/svg.hpp"
#include "run_files.hpp"
#include "stop_signal.hpp"
#include "otdf/data/dataset_file.hpp"
#include "otdf/io/config.hpp"
#include "otdf/io/csv.hpp"
#include "otdf/io/json.hpp"

extern char** environ;

namespace otdf::cli {

namespace {

struct DemoArgs {
  std::string shared, work = "otdf-demo";
  // 4000 steps: the whole demo stays within 10 minutes on a 2-core AVX2 machine (docs/results.md).
  long long steps = 4000, eval_every = 1000, eval_episodes = 5, vae_steps = 2000, vae_hidden = 256;
  long long sac_steps = 10000, sac_hidden = 128;
  long long source_size = 10000, target_size = 5000, matching_size = 5000, shifted_size = 5000;
  long long filter_batches = 20000;
  long long seed = 0, threads = 0;
  std::string config;  // extra train config (e.g. smaller networks for a smoke test)
  bool quiet = false;
};

// The batch rule the demo simulates: the official batch size and xi. The data preparation
// has fixed seeds (the mixed file depends on its inputs only, not on --seed).
constexpr long long filter_batch = 128;
constexpr double filter_proportion = 0.8;
constexpr std::uint64_t shuffle_seed = 1, filter_seed = 2;

std::string quote(const std::string& s) {
  if (s.find_first_of(" \t'\"\\$") == std::string::npos) return s;
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// A stop by SIGINT/SIGTERM/SIGHUP (run_demo's StopSignals), checked between steps and while a
// child runs: everything finished so far is cached, so the same command continues.
void stop_if_requested() {
  if (const int sig = StopSignals::received())
    throw Error("stopped by " + StopSignals::name(sig) + "; run the same command again to continue the demo");
}

// Runs `otdf ARGS...` (this executable; with --quiet and not echoed when quiet) and fails unless it exits 0.
void run_otdf(std::vector<std::string> args, bool quiet) {
  if (quiet) args.emplace_back("--quiet");
  // /proc/self/exe (not the path it links to): the same program even if the file on disk
  // is replaced (rebuilt) while the demo runs.
  const std::string exe = "/proc/self/exe";
  std::string shown = "otdf";
  for (const auto& a : args) shown += " " + quote(a);
  if (!quiet) std::fprintf(stderr, "\n$ %s\n", shown.c_str());
  std::vector<std::string> full{exe};
  full.insert(full.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : full) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::fflush(stdout);
  // The children's stdout goes to stderr: the demo's stdout is its report alone.
  posix_spawn_file_actions_t io;
  posix_spawn_file_actions_init(&io);
  posix_spawn_file_actions_adddup2(&io, STDERR_FILENO, STDOUT_FILENO);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, exe.c_str(), &io, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&io);
  if (rc != 0) throw IoError("cannot start '" + exe + "'");
  // Polled, so a stop signal (run_demo's StopSignals) is passed on within 0.1 s: the child
  // checkpoints and exits, and is waited for, so no orphan keeps the run directory locked.
  int status = 0;
  bool forwarded = false;
  for (;;) {
    if (StopSignals::received() && !forwarded) {
      ::kill(pid, SIGTERM);
      forwarded = true;
    }
    const pid_t done = waitpid(pid, &status, WNOHANG);
    if (done == pid) break;
    if (done < 0 && errno != EINTR) throw IoError("waitpid failed for: " + shown);
    ::usleep(100000);
  }
  stop_if_requested();
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw Error("demo step failed (" + (WIFEXITED(status) ? "exit " + std::to_string(WEXITSTATUS(status)) : std::string("killed")) +
                "): " + shown);
}

// The shared folder's data/otdf-target/ directory: --shared, else $OTDF_SHARED, else the
// shared/ folder beside the source tree; only when it holds the target file.
std::optional<fs::path> find_shared_data(const DemoArgs& a) {
  fs::path root;
  if (!a.shared.empty()) root = a.shared;
  else if (const char* env = std::getenv("OTDF_SHARED"); env && *env) root = env;
  else root = fs::path(OTDF_SOURCE_DIR) / ".." / "shared";
  const fs::path dir = root / "data" / "otdf-target";
  if (fs::is_regular_file(dir / "halfcheetah_kinematic_medium.hdf5")) return fs::absolute(dir).lexically_normal();
  std::fprintf(stderr, "otdf demo: no target data at %s; the demo collects its own\n",
               (dir / "halfcheetah_kinematic_medium.hdf5").c_str());
  return std::nullopt;
}

// ---- the mixed source ----------------------------------------------------------------------
// One input of the mixed source: the first `rows` rows of `file`, all with group `domain`
// (1 = target dynamics, 0 = other dynamics).
struct Part {
  fs::path file;
  int domain = 0;
  std::string name;         // short, for tables ("kinematic expert (real)")
  std::string description;  // where the rows come from
  long long rows = 0;
};

// What the mixed file is made of; stored in it so a cached file made from other inputs is
// refused instead of silently reused.
std::string mixed_recipe(const std::vector<Part>& parts, std::uint64_t seed) {
  std::string s = "shuffle seed " + std::to_string(seed) + "\n";
  for (std::size_t k = 0; k < parts.size(); ++k)
    s += std::to_string(k) + ": domain " + std::to_string(parts[k].domain) + ", rows 0.." +
         std::to_string(parts[k].rows) + " of " + parts[k].file.string() + " (" + parts[k].description + ")\n";
  return s;
}

// Concatenates the parts, shuffles the rows (seeded: every OT chunk then holds the same mix)
// and writes a D4RL file with the per-row labels infos/domain (1 = target dynamics, 0 =
// other), infos/origin (index of the part) and infos/origin_row (row in that part's file).
void build_mixed_source(const std::vector<Part>& parts, std::uint64_t seed, const fs::path& out) {
  std::vector<data::TransitionDataset> in;
  std::size_t n = 0;
  for (const auto& p : parts) {
    in.push_back(data::load_d4rl(p.file));
    const auto& d = in.back();
    if (static_cast<long long>(d.size()) < p.rows)
      throw DataError("'" + p.file.string() + "' has " + std::to_string(d.size()) + " rows, the demo needs " +
                      std::to_string(p.rows));
    if (d.obs_dim() != in.front().obs_dim() || d.act_dim() != in.front().act_dim())
      throw DataError("'" + p.file.string() + "' has other observation/action dims than '" + parts.front().file.string() + "'");
    n += static_cast<std::size_t>(p.rows);
  }
  std::vector<std::pair<std::size_t, std::size_t>> rows;  // (part, row)
  rows.reserve(n);
  for (std::size_t k = 0; k < parts.size(); ++k)
    for (long long i = 0; i < parts[k].rows; ++i) rows.emplace_back(k, static_cast<std::size_t>(i));
  Rng rng(seed);
  for (std::size_t i = n; i > 1; --i) std::swap(rows[i - 1], rows[rng.below(i)]);

  const std::size_t od = in.front().obs_dim(), ad = in.front().act_dim();
  data::TransitionDataset m;
  m.observations = xt::xtensor<float, 2>::from_shape({n, od});
  m.next_observations = xt::xtensor<float, 2>::from_shape({n, od});
  m.actions = xt::xtensor<float, 2>::from_shape({n, ad});
  m.rewards = xt::xtensor<float, 1>::from_shape({n});
  m.terminals = xt::xtensor<float, 1>::from_shape({n});
  m.timeouts = xt::xtensor<float, 1>::from_shape({n});
  std::vector<double> domain(n), origin(n), origin_row(n);
  for (std::size_t r = 0; r < n; ++r) {
    const auto [k, i] = rows[r];
    const auto& d = in[k];
    for (std::size_t c = 0; c < od; ++c) {
      m.observations(r, c) = d.observations(i, c);
      m.next_observations(r, c) = d.next_observations(i, c);
    }
    for (std::size_t c = 0; c < ad; ++c) m.actions(r, c) = d.actions(i, c);
    m.rewards(r) = d.rewards(i);
    m.terminals(r) = d.terminals(i);
    (*m.timeouts)(r) = d.timeouts ? (*d.timeouts)(i) : 0.0f;
    domain[r] = parts[k].domain;
    origin[r] = static_cast<double>(k);
    origin_row[r] = static_cast<double>(i);
  }
  using K = data::ExtraArray::Kind;
  m.extras["infos/domain"] = {K::int64, {n}, domain, {}};
  m.extras["infos/origin"] = {K::int64, {n}, origin, {}};
  m.extras["infos/origin_row"] = {K::int64, {n}, origin_row, {}};
  m.root_attributes["demo_recipe"] = {K::string, {}, {}, mixed_recipe(parts, seed)};
  m.root_attributes["domain_labels"] = {K::string, {}, {}, "infos/domain: 1 = target dynamics (HalfCheetah kinematic shift), "
                                                           "0 = other dynamics; infos/origin: index into demo_recipe"};
  data::save_d4rl(m, out);
}

// ---- the report --------------------------------------------------------------------------
void write_text(const fs::path& path, const std::string& text) { write_file_atomically(path, text); }

// How the demo's runs read their data: the mixed source is shuffled transitions (s' from the
// stored next_observations), so neither run takes s' = observations[i+1].
constexpr const char* demo_next_obs = "stored";

// The train config of both runs: the user's --config with vae_hidden set to --vae-hidden
// (flags override the config, as in `otdf train`). Rewritten only when it changes.
// The user's --config as a YAML mapping, checked as `otdf train --config` checks it (keys and
// values), so a bad file is refused before any data are mixed or scored.
YAML::Node user_train_config(const DemoArgs& a) {
  if (a.config.empty()) return YAML::Node(YAML::NodeType::Map);
  const std::string where = "--config '" + a.config + "'";
  try {
    io::TrainConfig c = io::load_config(a.config);
    // What the demo's train commands set by flag (flags override the config, as in train).
    c.robot = "halfcheetah", c.shift = "kinematic", c.algo = "otdf";
    c.steps = a.steps, c.eval_freq = a.eval_every, c.eval_episodes = a.eval_episodes;
    c.vae_steps = a.vae_steps, c.vae_hidden = a.vae_hidden, c.threads = a.threads;
    c.seed = static_cast<std::uint64_t>(a.seed);
    io::validate(c);
  } catch (const Error& e) {
    throw InvalidArgument(where + ": " + e.what());
  }
  YAML::Node n = YAML::Load(io::read_config_text(a.config));
  if (!n.IsMap()) throw InvalidArgument(where + " must be a YAML mapping");
  if (n["next_obs"] && n["next_obs"].as<std::string>() != demo_next_obs)
    throw InvalidArgument(where + ": next_obs '" + n["next_obs"].as<std::string>() + "': the demo's mixed source is " +
                          "shuffled transitions, read with next_obs " + demo_next_obs +
                          " (s' = observations[i+1] would pair rows of different episodes)");
  return n;
}

fs::path write_train_config(const DemoArgs& a, const fs::path& work) {
  YAML::Node n = user_train_config(a);
  n["vae_hidden"] = a.vae_hidden;
  n["next_obs"] = std::string(demo_next_obs);
  YAML::Emitter e;
  e << n;
  const std::string text = std::string("# written by otdf demo: --config ") + (a.config.empty() ? "(none)" : a.config) +
                           " with vae_hidden = --vae-hidden and next_obs = stored\n" + e.c_str() + "\n";
  const fs::path path = work / "train-config.yaml";
  std::ifstream old(path, std::ios::binary);
  std::stringstream have;
  have << old.rdbuf();
  if (!old || have.str() != text) write_text(path, text);
  return path;
}

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

int run_demo(const DemoArgs& a) {
  const auto t0 = std::chrono::steady_clock::now();
  const StopSignals stop({SIGINT, SIGTERM, SIGHUP});  // passed on to the running child (run_otdf)
  const fs::path work = fs::absolute(a.work).lexically_normal();
  user_train_config(a);  // refused now, not after scoring
  fs::create_directories(work / "data");
  fs::create_directories(work / "runs");
  const std::string threads = std::to_string(a.threads), seed = std::to_string(a.seed);
  io::json timing = io::json::object();
  auto timed = [&](const char* step, auto&& f) {
    stop_if_requested();
    const auto t = std::chrono::steady_clock::now();
    f();
    timing[step] = std::round(seconds_since(t) * 10) / 10;
  };
  auto collect = [&](const fs::path& out, const std::string& shift, const std::string& recipe, long long size,
                     const fs::path& sac_dir) {
    if (fs::exists(out)) return;
    run_otdf({"collect", "--env", "halfcheetah", "--shift", shift, "--recipe", recipe, "--size", std::to_string(size),
              "--sac-steps", std::to_string(a.sac_steps), "--sac-hidden", std::to_string(a.sac_hidden), "--out",
              out.string(), "--work", sac_dir.string(), "--seed", seed, "--threads", threads}, a.quiet);
  };

  // 1. data: the target, the rows with the target dynamics, the rows with other dynamics
  const auto shared = find_shared_data(a);
  fs::path target;
  std::string target_origin;
  std::vector<Part> parts;
  const fs::path sac_other = work / "data" / "halfcheetah_medium_source_env.hdf5";
  const std::string sac = std::to_string(a.sac_steps) + " SAC steps, 2 x " + std::to_string(a.sac_hidden) + " hidden";
  timed("collect", [&] {
    if (shared) {
      target = *shared / "halfcheetah_kinematic_medium.hdf5";
      target_origin = "real OTDF target data";
      parts.push_back({*shared / "halfcheetah_kinematic_expert.hdf5", 1, "kinematic expert (real OTDF file)",
                       "real OTDF file, kinematic shift, expert", a.matching_size});
    } else {
      target = work / "data" / "halfcheetah_kinematic_medium_target.hdf5";
      target_origin = "collected by the demo in the kinematic-shifted env";
      const fs::path matching = work / "data" / "halfcheetah_kinematic_expert_matching.hdf5";
      collect(target, "kinematic", "medium", a.target_size, work / "sac-target");
      collect(matching, "kinematic", "expert", a.matching_size, work / "sac-target");  // the same SAC run
      parts.push_back({matching, 1, "kinematic expert (demo SAC)",
                       "demo SAC, kinematic shift, expert recipe of the target's run: " + sac, a.matching_size});
    }
    // With the real files, the other-dynamics rows are the OTDF release's morph and gravity
    // medium data (real medium-quality behaviour); a 10-minute SAC run would only give a
    // near-random unshifted policy, whose data teach neither backbone anything in a short run.
    if (!shared) {
      collect(sac_other, "none", "medium", a.source_size, work / "sac-source");
      parts.push_back({sac_other, 0, "unshifted medium (demo SAC)", "demo SAC, no shift, medium recipe: " + sac,
                       a.source_size});
    }
    if (shared) {
      parts.push_back({*shared / "halfcheetah_morph_medium.hdf5", 0, "morph medium (real OTDF file)",
                       "real OTDF file, morph shift, medium", a.shifted_size});
      parts.push_back({*shared / "halfcheetah_gravity_0.5_medium.hdf5", 0, "gravity 0.5 medium (real OTDF file)",
                       "real OTDF file, gravity 0.5 shift, medium", a.shifted_size});
    }
  });

  // 2. the mixed source (cached; refused if it was made from other inputs)
  const fs::path mixed = work / "data" / "mixed_source.hdf5";
  timed("mix", [&] {
    if (fs::exists(mixed)) {
      const auto d = data::load_d4rl(mixed);
      const auto it = d.root_attributes.find("demo_recipe");
      if (it == d.root_attributes.end() || it->second.text != mixed_recipe(parts, shuffle_seed))
        throw DataError("'" + mixed.string() + "' was made from other inputs than this demo's (" +
                        std::to_string(d.size()) + " rows): remove it or use another --work");
      return;
    }
    std::fprintf(stderr, "\n# mixed source: %zu inputs, shuffled (seed %llu) -> %s\n", parts.size(),
                 static_cast<unsigned long long>(shuffle_seed), mixed.c_str());
    build_mixed_source(parts, shuffle_seed, mixed);
  });
  const auto mixed_data = data::load_d4rl(mixed);
  // Which SAC policy the demo's collected parts were logged with (otdf collect's attributes).
  std::vector<std::optional<std::pair<double, double>>> policy(parts.size());
  for (std::size_t k = 0; k < parts.size(); ++k) {
    if (parts[k].file.parent_path() != work / "data") continue;
    const auto d = data::load_d4rl(parts[k].file);
    const auto step = d.root_attributes.find("policy_step"), norm = d.root_attributes.find("policy_return_normalized");
    if (step != d.root_attributes.end() && norm != d.root_attributes.end() && !step->second.numbers.empty() &&
        !norm->second.numbers.empty())
      policy[k] = {step->second.numbers[0], norm->second.numbers[0]};
  }
  const std::size_t n = mixed_data.size();
  std::vector<int> domain(n), origin(n);
  std::vector<double> reward_sum(parts.size(), 0.0);
  for (const char* key : {"infos/domain", "infos/origin"}) {
    const auto it = mixed_data.extras.find(key);
    if (it == mixed_data.extras.end() || it->second.numbers.size() != n)
      throw DataError("'" + mixed.string() + "': dataset '" + key + "' is missing or has not one value per row");
  }
  for (std::size_t i = 0; i < n; ++i) {
    domain[i] = static_cast<int>(mixed_data.extras.at("infos/domain").numbers[i]);
    origin[i] = static_cast<int>(mixed_data.extras.at("infos/origin").numbers[i]);
    if ((domain[i] != 0 && domain[i] != 1) || origin[i] < 0 || origin[i] >= static_cast<int>(parts.size()))
      throw DataError("'" + mixed.string() + "': row " + std::to_string(i) + " has a bad infos/domain or infos/origin");
    reward_sum[static_cast<std::size_t>(origin[i])] += static_cast<double>(mixed_data.rewards(i));
  }

  // 3. scores. Chunks of equal size (<= 10000 rows, the official chunk): the score of a row
  // is -sum_j P_ij C_ij with row marginals 1 / (chunk rows), so unequal chunks would differ in scale.
  const fs::path scores_file = work / "data" / "mixed_scores.hdf5";
  const long long n_chunks = (static_cast<long long>(n) + 9999) / 10000;
  const long long chunk = (static_cast<long long>(n) + n_chunks - 1) / n_chunks;
  timed("score", [&] {
    if (!fs::exists(scores_file))
      run_otdf({"score", "--source", mixed.string(), "--target", target.string(), "--out", scores_file.string(),
                "--chunk", std::to_string(chunk), "--next-obs", demo_next_obs, "--threads", threads}, a.quiet);
  });
  const auto sf = data::read_score_file(scores_file);
  if (static_cast<std::size_t>(sf.cost.size()) != n)
    throw DataError("'" + scores_file.string() + "' has " + std::to_string(sf.cost.size()) + " scores, '" +
                    mixed.string() + "' has " + std::to_string(n) + " rows: remove the score file");
  const std::vector<double> scores(sf.cost.data(), sf.cost.data() + sf.cost.size());

  // 4. how well the scores separate the groups
  const double auc = demo::roc_auc(scores, domain);
  std::vector<double> auc_by_origin(parts.size(), std::nan(""));
  for (std::size_t k = 0; k < parts.size(); ++k) {
    if (parts[k].domain != 0) continue;
    std::vector<int> lab(n);
    for (std::size_t i = 0; i < n; ++i) lab[i] = domain[i] == 1 ? 1 : origin[i] == static_cast<int>(k) ? 0 : -1;
    auc_by_origin[k] = demo::roc_auc(scores, lab);
  }
  const ot::TopFractionFilter rule{filter_proportion, true};
  Rng filter_rng(filter_seed);
  const auto filt = demo::simulate_batch_filter(scores, domain, 2, rule, filter_batch, a.filter_batches, filter_rng);
  const double no_order = static_cast<double>(rule.kept_count(filter_batch)) / static_cast<double>(filter_batch);
  long long rows_by_domain[2] = {0, 0};
  for (int d : domain) ++rows_by_domain[d];
  const fs::path histogram = work / "score_histogram.svg";
  {
    io::HistogramGroup tar{"target dynamics (" + std::to_string(rows_by_domain[1]) + " rows)", {}};
    io::HistogramGroup oth{"other dynamics (" + std::to_string(rows_by_domain[0]) + " rows)", {}};
    for (std::size_t i = 0; i < n; ++i) (domain[i] == 1 ? tar : oth).values.push_back(scores[i]);
    io::HistogramOptions o;
    o.title = "OT scores of the mixed source against the target data (ROC AUC " + io::format_fixed(auc, 3) + ")";
    o.x_label = "OT deviation score -sum_j P_ij C_ij (higher = closer to the target data)";
    o.y_label = "fraction of the group's rows";
    o.bins = 50;
    io::write_histogram_svg({tar, oth}, o, histogram);
  }

  // 5. training: IQL* and OTDF on the mixed source + the target data
  const fs::path train_config = write_train_config(a, work);
  std::vector<fs::path> runs;
  timed("train", [&] {
    for (const std::string algo : {"iql-star", "otdf"}) {
      const fs::path run = work / "runs" / (algo + "-seed" + seed);
      std::vector<std::string> args = {"train", "--source", mixed.string(), "--target", target.string(), "--env",
                                       "halfcheetah", "--shift", "kinematic", "--algo", algo, "--out", run.string(),
                                       "--steps", std::to_string(a.steps), "--eval-every", std::to_string(a.eval_every),
                                       "--eval-episodes", std::to_string(a.eval_episodes), "--vae-steps",
                                       std::to_string(a.vae_steps), "--seed", seed, "--threads", threads, "--config",
                                       train_config.string(), "--resume"};
      if (algo == "otdf") args.insert(args.end(), {"--scores", scores_file.string()});
      run_otdf(args, a.quiet);
      runs.push_back(run);
    }
  });
  const fs::path curves = work / "curves.svg", table = work / "table.md";
  timed("plot", [&] {
    std::vector<std::string> plot = {"plot"};
    for (const auto& r : runs) plot.push_back(r.string());
    plot.insert(plot.end(), {"--out", curves.string(), "--table", table.string(), "--title",
                             "IQL* vs OTDF on the mixed source, HalfCheetah kinematic target (demo)"});
    run_otdf(plot, a.quiet);
  });
  std::vector<io::RunSummary> sums;
  for (const auto& r : runs) sums.push_back(io::read_summary(r / run_files::summary));
  const auto target_data = data::load_d4rl(target);
  double target_mean_reward = 0;
  for (std::size_t i = 0; i < target_data.size(); ++i) target_mean_reward += static_cast<double>(target_data.rewards(i));
  target_mean_reward /= static_cast<double>(target_data.size());
  const double total = seconds_since(t0);

  // ---- stdout ----
  std::string o;
  auto line = [&o](const std::string& s = "") { o += s + "\n"; };
  char b[512];
  line();
  line("otdf demo: what OTDF is for, on HalfCheetah with the kinematic shift (work: " + work.string() + ")");
  line();
  line("1. The OT filter separates source data by dynamics");
  std::snprintf(b, sizeof b, "   target data: %zu rows, mean reward %.2f: %s (%s)", target_data.size(),
                target_mean_reward, target.string().c_str(), target_origin.c_str());
  line(b);
  line("   mixed source: " + std::to_string(n) + " rows, " + mixed.string() +
       " (rows shuffled, seed " + std::to_string(shuffle_seed) + "; infos/domain: 1 = target dynamics, 0 = other)");
  for (std::size_t k = 0; k < parts.size(); ++k) {
    std::snprintf(b, sizeof b, "     %-16s %6lld rows, mean reward %5.2f: %s (%s)",
                  parts[k].domain ? "target dynamics" : "other dynamics", parts[k].rows,
                  reward_sum[k] / static_cast<double>(parts[k].rows), parts[k].file.filename().c_str(),
                  parts[k].description.c_str());
    line(b);
    if (policy[k]) {
      std::snprintf(b, sizeof b, "%25s logged with the SAC policy of step %.0f (normalized score %.1f)", "",
                    policy[k]->first, policy[k]->second);
      line(b);
    }
  }
  line("   scored with `otdf score` (official settings, " + std::to_string(n_chunks) + " chunk(s) of <= " +
       std::to_string(chunk) + " rows against all target rows): " + scores_file.string());
  line("   ROC AUC, target-dynamics rows vs other rows: " + io::format_fixed(auc, 3));
  for (std::size_t k = 0; k < parts.size(); ++k)
    if (parts[k].domain == 0) line("     vs " + parts[k].name + " only: " + io::format_fixed(auc_by_origin[k], 3));
  line("     (the probability that a random target-dynamics row scores above a random other row:");
  line("      0.5 = no separation, 1 = every target-dynamics row ranked above every other row)");
  std::snprintf(b, sizeof b,
                "   kept by the training filter (top xi = %.1f of each batch of %lld, %lld batches drawn uniformly, seed %llu):",
                filter_proportion, filter_batch, a.filter_batches, static_cast<unsigned long long>(filter_seed));
  line(b);
  std::snprintf(b, sizeof b, "     target-dynamics rows %.3f (mean weight %.3f), other rows %.3f (mean weight %.3f)",
                filt.kept_fraction(1), filt.mean_weight(1), filt.kept_fraction(0), filt.mean_weight(0));
  line(b);
  std::snprintf(b, sizeof b,
                "     (a filter that ignored dynamics would keep %.3f of both; 1 vs %.3f would be a perfect split here)",
                no_order, (no_order * static_cast<double>(n) - static_cast<double>(rows_by_domain[1])) /
                              static_cast<double>(rows_by_domain[0]));
  line(b);
  line("   histogram of the scores per group: " + histogram.string());
  line();
  line("2. Training with the corrected step: IQL* vs OTDF on the mixed source + target data (same steps and seed),");
  line("   evaluated in the kinematic-shifted (target) env");
  std::snprintf(b, sizeof b, "   %-9s %5s %7s %12s %12s %10s  %s", "algorithm", "seed", "steps", "final score", "best score",
                "best step", "run directory");
  line(b);
  for (const auto& s : sums) {
    std::snprintf(b, sizeof b, "   %-9s %5llu %7lld %12.2f %12.2f %10lld  %s", s.algo.c_str(),
                  static_cast<unsigned long long>(s.seed), s.steps, s.final_target_score, s.best_target_score,
                  s.best_step, s.run_dir.c_str());
    line(b);
  }
  line("   (normalized score of the deterministic policy in the target env: 0 = random, 100 = expert, OTDF's");
  line("   HalfCheetah-kinematic references; final = the last, best = the best of the evaluations every " +
       std::to_string(a.eval_every) + " steps,");
  char share[32];
  std::snprintf(share, sizeof share, "%.2g%%", 100.0 * static_cast<double>(a.steps) / 1e6);
  line("   " + std::to_string(a.eval_episodes) + " episodes each. " + std::to_string(a.steps) + " steps are " + share +
       " of a full run and this is one seed: a gap of a few points can be");
  line("   noise. A full run (1e6 steps, 5 seeds) is the experiment: the paper reports OTDF 40.2");
  line("   vs IQL* 12.3 on HalfCheetah kinematic medium, with a 1e6-row D4RL medium source.)");
  line("   demo settings: " + std::to_string(a.steps) + " steps, CVAE " + std::to_string(a.vae_hidden) + " wide with " +
       std::to_string(a.vae_steps) + " pre-training steps; a full run uses the official 750-wide CVAE,");
  line("   1e4 pre-training steps and 1e6 steps.");
  line("   learning curves: " + curves.string() + " (table: " + table.string() + ")");
  line();
  line("report: " + (work / "report.json").string() + "; total " + io::format_fixed(total, 0) +
       " s (this invocation; finished steps are reused)");
  std::fputs(o.c_str(), stdout);

  // ---- report.json ----
  io::json j;
  j["work"] = work.string();
  j["target"] = {{"file", target.string()}, {"origin", target_origin}, {"rows", target_data.size()},
                 {"mean_reward", target_mean_reward}};
  io::json groups = io::json::array();
  for (std::size_t k = 0; k < parts.size(); ++k)
    groups.push_back({{"origin", k}, {"domain", parts[k].domain}, {"name", parts[k].name}, {"file", parts[k].file.string()},
                      {"description", parts[k].description}, {"rows", parts[k].rows},
                      {"mean_reward", reward_sum[k] / static_cast<double>(parts[k].rows)},
                      {"sac_policy_step", policy[k] ? io::json(policy[k]->first) : io::json(nullptr)},
                      {"sac_policy_normalized_score", policy[k] ? io::json(policy[k]->second) : io::json(nullptr)},
                      {"auc_vs_target_dynamics", parts[k].domain == 0 ? io::json(auc_by_origin[k]) : io::json(nullptr)}});
  j["mixed_source"] = {{"file", mixed.string()},
                       {"rows", n},
                       {"rows_target_dynamics", rows_by_domain[1]},
                       {"rows_other_dynamics", rows_by_domain[0]},
                       {"label_dataset", "infos/domain"},
                       {"groups", groups}};
  j["scores"] = {{"file", scores_file.string()}, {"chunk", chunk}, {"chunks", n_chunks}};
  j["auc"] = auc;
  j["filter"] = {{"rule", "TopFractionFilter"},
                 {"proportion", filter_proportion},
                 {"batch", filter_batch},
                 {"batches", a.filter_batches},
                 {"seed", filter_seed},
                 {"kept_fraction_target_dynamics", filt.kept_fraction(1)},
                 {"kept_fraction_other_dynamics", filt.kept_fraction(0)},
                 {"mean_weight_target_dynamics", filt.mean_weight(1)},
                 {"mean_weight_other_dynamics", filt.mean_weight(0)},
                 {"sampled", {{"target_dynamics", filt.sampled[1]}, {"other_dynamics", filt.sampled[0]}}},
                 {"kept", {{"target_dynamics", filt.kept[1]}, {"other_dynamics", filt.kept[0]}}},
                 {"kept_fraction_without_ordering", no_order}};
  io::json tr = io::json::array();
  for (const auto& s : sums)
    tr.push_back({{"algo", s.algo}, {"seed", s.seed}, {"steps", s.steps}, {"final_target_score", s.final_target_score},
                  {"best_target_score", s.best_target_score}, {"best_step", s.best_step},
                  {"final_source_score", s.final_source_score}, {"run_dir", s.run_dir}, {"finished", s.finished}});
  j["training"] = {{"steps", a.steps},
                   {"eval_every", a.eval_every},
                   {"eval_episodes", a.eval_episodes},
                   {"vae_hidden", a.vae_hidden},
                   {"vae_steps", a.vae_steps},
                   {"config", train_config.string()},
                   {"runs", tr}};
  j["svg"] = {{"histogram", histogram.string()}, {"curves", curves.string()}};
  j["table"] = table.string();
  j["seconds"] = {{"total", std::round(total * 10) / 10}, {"steps", timing}};
  write_text(work / "report.json", io::json_text(j) + "\n");
  return 0;
}

}  // namespace

Command add_demo_command(CLI::App& parent) {
  auto a = std::make_shared<DemoArgs>();
  auto* app = parent.add_subcommand(
      "demo", "A small cross-domain experiment: how the OT filter separates source data by dynamics, then IQL* vs OTDF");
  app->add_option("--shared", a->shared, "Shared folder with data/otdf-target/")->default_str("$OTDF_SHARED, else ../shared");
  app->add_option("--work", a->work, "Working directory; the demo writes only here")->capture_default_str();
  app->add_option("--steps", a->steps, "Gradient steps per run")->capture_default_str()->check(integer_in(1LL, 999999999999LL));
  app->add_option("--eval-every", a->eval_every, "Evaluate every N steps")->capture_default_str()->check(integer_in(1LL));
  app->add_option("--eval-episodes", a->eval_episodes, "Episodes per evaluation")->capture_default_str()->check(integer_in(1LL, 100000LL));
  app->add_option("--vae-steps", a->vae_steps, "CVAE pre-training steps")->capture_default_str()->check(integer_in(0LL));
  app->add_option("--vae-hidden", a->vae_hidden, "CVAE hidden width (official 750)")->capture_default_str()->check(integer_in(1LL, 65536LL));
  app->add_option("--sac-steps", a->sac_steps, "SAC steps for collecting data")->capture_default_str()->check(integer_in(1LL, 1000000000LL));
  app->add_option("--sac-hidden", a->sac_hidden, "Width of SAC's two hidden layers for collecting data")
      ->capture_default_str()->check(integer_in(1LL, 65536LL));
  app->add_option("--source-size", a->source_size, "Rows of the demo's SAC medium set in the unshifted env (other dynamics; only without shared data)")
      ->capture_default_str()->check(integer_in(1LL));
  app->add_option("--target-size", a->target_size, "Target dataset rows when the demo collects them")
      ->capture_default_str()->check(integer_in(1LL));
  app->add_option("--matching-size", a->matching_size,
                  "Rows with the target dynamics in the mixed source (kinematic expert: the real file's first rows, or collected)")
      ->capture_default_str()->check(integer_in(1LL));
  app->add_option("--shifted-size", a->shifted_size,
                  "Rows from each of the real morph and gravity medium files (the other-dynamics rows; only with the shared data)")
      ->capture_default_str()->check(integer_in(1LL));
  app->add_option("--filter-batches", a->filter_batches, "Source batches of 128 drawn to measure the kept fractions")
      ->capture_default_str()->check(integer_in(1LL));
  app->add_option("--seed", a->seed, "Seed")->capture_default_str()->check(integer_in(0LL, 1LL << 53));
  app->add_flag("--quiet", a->quiet, "No progress output (the steps run with --quiet and are not echoed)");
  app->add_option("--threads", a->threads, "Threads (0 = all)")->capture_default_str()->check(thread_count());
  app->add_option("--config", a->config, "Extra YAML train config (e.g. smaller networks)")->check(CLI::ExistingFile);
  return {app, [a] { return run_demo(*a); }};
}

}  // namespace otdf::cli
