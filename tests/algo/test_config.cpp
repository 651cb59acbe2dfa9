// Training configuration (YAML), progress.csv log, summary.json and the SVG writer.
#include <doctest/doctest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "otdf/io/config.hpp"
#include "otdf/io/csv.hpp"
#include "otdf/io/json.hpp"
#include "otdf/io/svg.hpp"

namespace algo_test_config {

namespace fs = std::filesystem;
using namespace otdf::io;

namespace {

fs::path temp_dir(const std::string& name) {
  auto d = fs::temp_directory_path() / ("otdf_test_config_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string error_of(const std::string& yaml) {
  try {
    (void)parse_config(yaml, "cfg", {}, nullptr);
  } catch (const otdf::InvalidArgument& e) {
    return e.what();
  }
  return "";
}

TrainConfig valid_config() {
  TrainConfig c;
  c.robot = "halfcheetah";
  c.shift = "kinematic";
  return c;
}

// The key set of the official config/otdf/halfcheetah_kinematic.yaml (algorithms.md §2.7).
const char* official_style_yaml = R"(
env: 'halfcheetah'
tar_env_config: {'bt_jnt_lower': 0.01}
state_dim: 17
action_dim: 6
max_action: 1.0
metric: 'cosine'
device: 'cuda'
alpha: 0.2
temperature_opt: False
update_interval: 2
expl_noise: 0.2
start_steps: 5000
tar_env_interact_freq: 10
save_freq: 50000
eval_episode: 10
max_epochs_since_update_decay_interval: 150000
batch_size: 128
actor_lr: 3e-4
critic_lr: 3e-4
gamma: 0.99
tau: 0.005
lam: 0.7
temp: 3.0
hidden_sizes: 256
max_step: 1e6
eval_freq: 10000
proportion: 0.25
)";

}  // namespace

TEST_CASE("official OTDF config files load; their unused keys only warn") {
  std::vector<std::string> warnings;
  const auto c = parse_config(official_style_yaml, "official.yaml", {},
                              [&](const std::string& w) { warnings.push_back(w); });
  CHECK(warnings.size() == 16);  // 15 unused keys ('env' is read) + the proportion override
  bool named_alpha = false, named_proportion = false;
  for (const auto& w : warnings) {
    named_alpha |= w.find("'alpha'") != std::string::npos;
    named_proportion |= w.find("'proportion: 0.25'") != std::string::npos && w.find("using 0.8") != std::string::npos;
  }
  CHECK(named_alpha);
  CHECK(named_proportion);
  CHECK(c.batch_size == 128);
  CHECK(c.max_step == 1000000);  // "1e6" read as an integer
  CHECK(c.actor_lr == doctest::Approx(3e-4));
  CHECK(c.proportion == 0.8);    // train_otdf.py overwrites the file's 0.25 with --proportion (default 0.8)
  CHECK(c.robot == "halfcheetah");
  CHECK(c.shift == "kinematic");  // env without a suffix: the kinematic task
}

TEST_CASE("official env names give robot and shift; the file name must agree") {
  using otdf::io::detail::official_task;
  CHECK(official_task("HalfCheetah-morph-2", '-') == std::pair<std::string, std::string>{"halfcheetah", "morph"});
  CHECK(official_task("Walker-gravity", '-') == std::pair<std::string, std::string>{"walker2d", "gravity"});
  CHECK(official_task("Ant", '-') == std::pair<std::string, std::string>{"ant", "kinematic"});
  CHECK(official_task("walker2d_morph", '_') == std::pair<std::string, std::string>{"walker2d", "morph"});
  CHECK(official_task("Humanoid", '-').first.empty());
  CHECK(official_task("hopper-wind", '-').first.empty());
  const std::string text = "env: Hopper-morph\nproportion: 0.8\n";
  std::vector<std::string> w;
  const auto c = parse_config(text, "x", {}, [&](const std::string& m) { w.push_back(m); }, "hopper_morph");
  CHECK(c.robot == "hopper");
  CHECK(c.shift == "morph");
  CHECK(w.empty());  // 0.8 is what runs: nothing to warn about
  std::string e;
  try {
    (void)parse_config(text, "x", {}, nullptr, "hopper_gravity");
  } catch (const otdf::InvalidArgument& ex) {
    e = ex.what();
  }
  CHECK(e.find("means hopper morph but the file name says hopper gravity") != std::string::npos);
}

TEST_CASE("unknown keys, wrong types and out-of-range values name the key") {
  CHECK(error_of("gama: 0.99\n").find("unknown key 'gama'") != std::string::npos);
  CHECK(error_of("batch_size: 12.5\n").find("'batch_size'") != std::string::npos);
  CHECK(error_of("gamma: fast\n").find("'gamma'") != std::string::npos);
  CHECK(error_of("weight: maybe\n").find("'weight'") != std::string::npos);
  CHECK(error_of("seed: -3\n").find("'seed'") != std::string::npos);
  CHECK(error_of("hidden_sizes: [256, 256]\n").find("'hidden_sizes'") != std::string::npos);
  CHECK(error_of("- a\n- b\n").find("mapping") != std::string::npos);
  CHECK(error_of("a: [1, 2\n").find("not valid YAML") != std::string::npos);
  CHECK(error_of("steps: 10\ngamma: 0.9\nsteps: 20\n").find("key 'steps' is given more than once") != std::string::npos);

  auto range_error = [](auto edit) {
    TrainConfig c = valid_config();
    edit(c);
    try {
      validate(c);
    } catch (const otdf::InvalidArgument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  CHECK(range_error([](TrainConfig&) {}).empty());
  CHECK(range_error([](TrainConfig& c) { c.proportion = 1.5; }).find("'proportion'") != std::string::npos);
  CHECK(range_error([](TrainConfig& c) { c.proportion = 0; }).find("'proportion'") != std::string::npos);
  CHECK(range_error([](TrainConfig& c) { c.gamma = 1.0; }).find("'gamma'") != std::string::npos);
  CHECK(range_error([](TrainConfig& c) { c.reg_weight = -1; }).find("'reg_weight'") != std::string::npos);
  CHECK(range_error([](TrainConfig& c) { c.batch_size = 1; }).find("'batch_size'") != std::string::npos);
  CHECK(range_error([](TrainConfig& c) { c.eval_freq = 0; }).find("'eval_freq'") != std::string::npos);
  CHECK(range_error([](TrainConfig& c) { c.robot = "cheetah"; }).find("'robot'") != std::string::npos);
  CHECK(range_error([](TrainConfig& c) { c.shift = "wind"; }).find("'shift'") != std::string::npos);
  CHECK(range_error([](TrainConfig& c) { c.algo = "bc"; }).find("'algo'") != std::string::npos);
  CHECK(range_error([](TrainConfig& c) { c.backbone = "awac"; }).find("'backbone'") != std::string::npos);
  CHECK(range_error([](TrainConfig& c) { c.reg_weight = INFINITY; }).find("'reg_weight' must be finite") != std::string::npos);
  CHECK(range_error([](TrainConfig& c) { c.temp = INFINITY; }).find("'temp' must be finite") != std::string::npos);
  CHECK(range_error([](TrainConfig& c) { c.exp_adv_max = 0; }).find("'exp_adv_max' must be finite and > 0") != std::string::npos);
  CHECK(range_error([](TrainConfig& c) { c.exp_adv_max = INFINITY; }).find("'exp_adv_max'") != std::string::npos);
  CHECK(range_error([](TrainConfig& c) { c.exp_adv_max = 1000; }).empty());
  CHECK(range_error([](TrainConfig& c) { c.steps = 1000000000000LL; }).find("'steps'") != std::string::npos);
  CHECK(range_error([](TrainConfig& c) { c.steps = 999999999999LL; }).empty());
  // uotdf's filter has no top fraction and clamps its weights: changing them would be ignored
  CHECK(range_error([](TrainConfig& c) { c.algo = "uotdf"; }).empty());
  CHECK(range_error([](TrainConfig& c) { c.algo = "uotdf", c.proportion = 0.5; }).find("'proportion'") != std::string::npos);
  CHECK(range_error([](TrainConfig& c) { c.algo = "uotdf", c.weight = false; }).find("'weight'") != std::string::npos);
  CHECK(range_error([](TrainConfig& c) { c.algo = "otdf", c.proportion = 0.5, c.weight = false; }).empty());
}

TEST_CASE("a run's config.yaml that lost its keys is damaged, not the defaults") {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("otdf_test_run_config_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  for (const char* text : {"", "robot: hopper\nshift: morph\n", "- a\n"}) {
    std::ofstream(dir / "config.yaml") << text;
    try {
      (void)otdf::io::load_run_config(dir / "config.yaml", nullptr);
      FAIL("a damaged run config must be refused: '" << text << "'");
    } catch (const otdf::Error& e) {
      CHECK(std::string(e.what()).find((dir / "config.yaml").string()) != std::string::npos);
    }
  }
  otdf::io::save_config(valid_config(), dir / "config.yaml");  // what train writes loads
  CHECK(otdf::io::load_run_config(dir / "config.yaml", nullptr).robot == valid_config().robot);
  fs::remove_all(dir);
}

TEST_CASE("a missing config file is an error naming it") {
  try {
    (void)load_config("/nonexistent/dir/cfg.yaml");
    FAIL("no error");
  } catch (const otdf::InvalidArgument& e) {
    CHECK(std::string(e.what()).find("/nonexistent/dir/cfg.yaml") != std::string::npos);
  }
}

TEST_CASE("the resolved config round-trips exactly through YAML") {
  TrainConfig c = valid_config();
  c.source = "/data/src, with comma.hdf5";
  c.target = "/data/t: colon.hdf5";
  c.seed = 18446744073709551615ULL;
  c.actor_lr = 1.0 / 3.0;
  c.tau = 0.1 + 0.2;  // not the shortest decimal of its neighbour
  c.reg_weight = 0.1;
  c.weight = false;
  c.max_step = 123456789;
  const auto text = to_yaml(c);
  const auto back = parse_config(text, "roundtrip", {}, nullptr);
  CHECK(back == c);
  CHECK(differing_keys(back, c).empty());
  CHECK(text.find("actor_lr: 0.3333333333333333") != std::string::npos);

  TrainConfig d = c;
  d.reg_weight.reset();
  CHECK(parse_config(to_yaml(d), "roundtrip", {}, nullptr) == d);
  d.gamma = 0.9;
  const auto diff = differing_keys(d, c);
  REQUIRE(diff.size() == 2);
  CHECK(diff[0] == "gamma");
  CHECK(diff[1] == "reg_weight");
}

TEST_CASE("normalize_states: off by default (official OTDF), a boolean key that round-trips") {
  CHECK_FALSE(valid_config().normalize_states);
  const auto on = parse_config("normalize_states: true\n", "cfg", valid_config(), nullptr);
  CHECK(on.normalize_states);
  CHECK(parse_config(to_yaml(on), "roundtrip", {}, nullptr) == on);
  CHECK(differing_keys(on, valid_config()) == std::vector<std::string>{"normalize_states"});
  CHECK_THROWS_WITH_AS(parse_config("normalize_states: 2\n", "cfg.yaml", valid_config(), nullptr),
                       doctest::Contains("normalize_states"), otdf::InvalidArgument);
  // a run directory written before the key existed loads with it off
  std::string legacy = to_yaml(valid_config());
  const auto at = legacy.find("\nnormalize_states:");
  REQUIRE(at != std::string::npos);
  legacy.erase(at, legacy.find('\n', at + 1) - at);
  CHECK_FALSE(parse_config(legacy, "legacy", {}, nullptr).normalize_states);
}

TEST_CASE("run length (steps) and actor-LR horizon (max_step) are two keys; actor_weighting") {
  const auto dir = temp_dir("steps");
  TrainConfig c = valid_config();
  CHECK(c.steps == 1000000);
  CHECK(c.max_step == 1000000);        // official yaml: CosineAnnealingLR(T_max = max_step)
  CHECK(c.actor_weighting == "batch_mean");  // what the official code runs
  c.steps = 50000;
  const auto back = parse_config(to_yaml(c), "roundtrip", {}, nullptr);
  CHECK(back.steps == 50000);
  CHECK(back.max_step == 1000000);
  // the official yaml's max_step sets the horizon only
  const auto official = parse_config("max_step: 1000000\n", "official", valid_config(), nullptr);
  CHECK(official.steps == 1000000);
  CHECK(parse_config("steps: 20\n", "cfg", valid_config(), nullptr).max_step == 1000000);
  TrainConfig bad = valid_config();
  bad.actor_weighting = "mean";
  CHECK_THROWS_WITH_AS(validate(bad), doctest::Contains("actor_weighting"), otdf::InvalidArgument);
  bad = valid_config();
  bad.steps = 0;
  CHECK_THROWS_WITH_AS(validate(bad), doctest::Contains("'steps'"), otdf::InvalidArgument);

  // a run directory written before the split: max_step was the run length and the horizon,
  // and the actor used per-sample weights; resuming it keeps both
  std::string legacy = to_yaml(valid_config());
  auto drop_line = [&](const std::string& key) {
    const auto at = legacy.find("\n" + key + ":");
    REQUIRE(at != std::string::npos);
    legacy.erase(at, legacy.find('\n', at + 1) - at);
  };
  drop_line("steps");
  drop_line("actor_weighting");
  drop_line("q_weighting");
  drop_line("next_obs");
  drop_line("exp_adv_max");
  const auto at = legacy.find("max_step: 1000000");
  REQUIRE(at != std::string::npos);
  legacy.replace(at, 17, "max_step: 5000");
  {
    std::ofstream(dir / "legacy.yaml") << legacy;
  }
  const auto old = load_run_config(dir / "legacy.yaml", nullptr);
  CHECK(old.steps == 5000);
  CHECK(old.max_step == 5000);
  CHECK(old.actor_weighting == "per_sample");
  CHECK(old.q_weighting == "kept_rows");  // uotdf runs of then dropped rejected rows: resumed alike
  CHECK(old.next_obs == "stored");        // the default before the official loaders
  CHECK(old.exp_adv_max == 100.0);        // the clip every run had before the key existed
  CHECK(TrainConfig{}.next_obs == "official");
  // a current run directory loads as written
  TrainConfig now = valid_config();
  now.steps = 5000;
  save_config(now, dir / "now.yaml");
  const auto cur = load_run_config(dir / "now.yaml", nullptr);
  CHECK(cur == now);
  fs::remove_all(dir);
}

TEST_CASE("per-task reg_weight and algorithm presets") {
  TrainConfig c = valid_config();
  CHECK(*resolve(c).reg_weight == 0.1);
  c.shift = "morph";
  CHECK(*resolve(c).reg_weight == 0.5);
  c.robot = "hopper";
  c.shift = "kinematic";
  CHECK(*resolve(c).reg_weight == 0.5);
  c.reg_weight = 0.3;
  CHECK(*resolve(c).reg_weight == 0.3);  // explicit values win
  c.algo = "iql-star";
  c.scores = "s.hdf5";
  const auto star = resolve(c);
  CHECK(star.proportion == 1.0);
  CHECK(!star.weight);
  CHECK(*star.reg_weight == 0.0);
  CHECK(star.scores.empty());
  c.algo = "iql";
  c.source = "src.hdf5";
  CHECK(resolve(c).source.empty());
}

TEST_CASE("every shipped example config loads and validates with the official per-task values") {
  const fs::path dir = fs::path(OTDF_SOURCE_DIR) / "examples" / "configs";
  int n = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.path().extension() != ".yaml") continue;
    const auto c = resolve(load_config(entry.path(), {}, [&](const std::string& w) { FAIL_CHECK(w); }));
    CAPTURE(entry.path().string());
    CHECK_NOTHROW(validate(c));
    CHECK(entry.path().stem().string() == c.robot + "_" + c.shift);
    CHECK(c.proportion == 0.8);
    CHECK(*c.reg_weight == default_reg_weight(c.robot, c.shift));
    CHECK(c.max_step == 1000000);
    ++n;
  }
  CHECK(n == 12);
}

TEST_CASE("progress log: resume truncates after the checkpoint step and drops a torn line") {
  const auto dir = temp_dir("csv");
  const auto path = dir / "progress.csv";
  const std::vector<std::string> header = {"step", "loss", "score"};
  {
    CsvLog log(path, header);
    for (long long s : {0LL, 10LL, 20LL, 30LL}) log.append({format_number(s), format_number(0.1 * s), "nan"});
  }
  {  // a kill -9 in the middle of a write
    std::ofstream f(path, std::ios::app);
    f << "40,4.0";
  }
  const auto torn = read_csv(path);
  CHECK(torn.rows.size() == 4);
  {
    CsvLog log(path, header, 20);
    log.append({"30", format_number(3.0000000000000004), "1.5"});
  }
  const auto t = read_csv(path);
  REQUIRE(t.rows.size() == 4);
  CHECK(t.rows[2][0] == "20");
  CHECK(t.rows[3][1] == "3.0000000000000004");
  const auto steps = t.numbers("step");
  CHECK(steps == std::vector<double>{0, 10, 20, 30});
  CHECK(std::isnan(t.numbers("score")[0]));
  CHECK_THROWS_AS((void)t.numbers("missing"), otdf::DataError);
  CHECK_THROWS_AS(CsvLog(path, {"step", "other"}, 10), otdf::DataError);
  {  // a step cell that is not an integer names the file and the row
    std::ofstream f(path, std::ios::app);
    f << "x40,4.0,1\n";
  }
  try {
    CsvLog log(path, header, 20);
    FAIL("a bad step cell was accepted");
  } catch (const otdf::DataError& e) {
    CHECK(std::string(e.what()).find("progress.csv' row 5: step 'x40' is not an integer") != std::string::npos);
  }
  fs::remove_all(dir);
}

TEST_CASE("JSON text of user strings that are not UTF-8: replaced, not an exception") {
  otdf::io::json j;
  j["source_file"] = std::string("/data/caf\xe9.hdf5");  // Latin-1
  std::string text;
  CHECK_NOTHROW(text = otdf::io::json_text(j));
  CHECK(text.find("caf\xef\xbf\xbd.hdf5") != std::string::npos);  // U+FFFD
  CHECK(otdf::io::json::parse(text).at("source_file").get<std::string>() == "/data/caf\xef\xbf\xbd.hdf5");
}

TEST_CASE("summary.json round trip keeps every field; NaN is null") {
  const auto dir = temp_dir("json");
  RunSummary s;
  s.run_dir = "/runs/a";
  s.algo = "otdf";
  s.seed = 7;
  s.steps = 500;
  s.finished = true;
  s.final_target_score = 41.25;
  s.best_target_score = 43.5;
  s.best_step = 400;
  s.steps_per_second = 27.5;
  s.source_hash = "0123456789abcdef";
  write_summary(s, dir / "summary.json");
  const auto j = read_json(dir / "summary.json");
  CHECK(j.at("final_source_score").is_null());
  const auto r = read_summary(dir / "summary.json");
  CHECK(r.run_dir == s.run_dir);
  CHECK(r.seed == 7);
  CHECK(r.finished);
  CHECK(r.final_target_score == 41.25);
  CHECK(r.best_step == 400);
  CHECK(std::isnan(r.final_source_score));
  CHECK(r.source_hash == s.source_hash);
  CHECK(r.otdf_version == otdf::version_string);
  {
    std::ofstream f(dir / "bad.json");
    f << "{\"seed\": ";
  }
  CHECK_THROWS_AS((void)read_summary(dir / "bad.json"), otdf::DataError);
  fs::remove_all(dir);
}

TEST_CASE("svg: nice ticks cover the range; labels are escaped; bad series refused") {
  const auto t = detail::nice_ticks(0, 47);
  REQUIRE(t.size() >= 3);
  CHECK(t.front() == 0);
  CHECK(t.back() >= 40);
  const double step = t[1] - t[0];
  CHECK((step == 5 || step == 10));
  Series a{"IQL* <seed 1 & 2>", {0, 10, 20}, {1, 2, 3}, {0.5, 1.5, 2.5}, {1.5, 2.5, 3.5}};
  const auto svg = render_svg({a});
  CHECK(svg.find("IQL* &lt;seed 1 &amp; 2&gt;") != std::string::npos);
  CHECK(svg.find("<polygon") != std::string::npos);
  CHECK(svg.rfind("</svg>") != std::string::npos);
  Series bad{"bad", {0, 1}, {1}, {}, {}};
  CHECK_THROWS_AS((void)render_svg({bad}), otdf::InvalidArgument);
}

TEST_CASE("the 12 official config/otdf/*.yaml files load with robot, shift and the proportion that runs") {
  const std::filesystem::path dir =
      std::filesystem::path(OTDF_SHARED_DEFAULT) / "reference" / "official-otdf" / "config" / "otdf";
  if (!std::filesystem::is_directory(dir)) {
    MESSAGE("skipped: " << dir.string() << " is absent");
    return;
  }
  int files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".yaml") continue;
    const std::string stem = entry.path().stem().string();  // robot[_shift]
    const auto cut = stem.find('_');
    const std::string robot = stem.substr(0, cut), shift = cut == std::string::npos ? "kinematic" : stem.substr(cut + 1);
    std::vector<std::string> warnings;
    TrainConfig c = load_config(entry.path(), {}, [&](const std::string& w) { warnings.push_back(w); });
    INFO(entry.path().string());
    CHECK(c.robot == robot);
    CHECK(c.shift == shift);
    CHECK(c.proportion == 0.8);
    bool warned = false;
    for (const auto& w : warnings) warned |= w.find("'proportion: 0.25'") != std::string::npos;
    CHECK(warned);
    CHECK(c.max_step == 1000000);
    CHECK(c.lam == 0.7);
    CHECK(c.temp == 3.0);
    validate(c);
    ++files;
  }
  CHECK(files == 12);
}

}  // namespace algo_test_config
