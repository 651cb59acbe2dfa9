// otdf plot: learning curves (normalized target score vs gradient step) of one or more runs
// as SVG. Runs of one configuration (same resolved config.yaml apart from seed and threads)
// form one curve: the mean over seeds with a min-max (or +-1 sample std) band, a marker at
// every evaluation. A run given twice (the same directory, or a copy: same configuration and
// seed) is counted once, with a warning. Also prints a Markdown table of the final normalized
// target score, mean +- sample std over seeds (n/a for one seed), per configuration.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "cli_checks.hpp"
#include "commands.hpp"
#include "otdf/core/error.hpp"
#include "otdf/io/config.hpp"
#include "otdf/io/csv.hpp"
#include "otdf/io/json.hpp"
#include "otdf/io/svg.hpp"

namespace otdf::cli {

namespace {

namespace fs = std::filesystem;

struct PlotArgs {
  std::vector<std::string> runs;
  std::string out, table, band = "minmax", title, column = "target_score";
  std::vector<double> ylim;  // empty or {lo, hi}
  bool quiet = false;
  bool json = false;
  bool force = false;
};

struct Run {
  fs::path dir;
  io::TrainConfig config;
  std::vector<double> steps, values;
  double final_score = NAN, best_score = NAN, wall_s = NAN;
  long long final_step = 0;
};

struct Group {
  std::string key, label;
  io::TrainConfig config;
  std::vector<const Run*> runs;
};

Run read_run(const fs::path& dir, const std::string& column) {
  Run r;
  r.dir = dir;
  if (!fs::is_regular_file(dir / "config.yaml") || !fs::is_regular_file(dir / "progress.csv"))
    throw DataError("'" + dir.string() + "' is not a run directory (needs config.yaml and progress.csv)");
  r.config = io::load_run_config(dir / "config.yaml", nullptr);
  const auto t = io::read_csv(dir / "progress.csv");
  const std::string where = (dir / "progress.csv").string();
  r.steps = t.numbers("step", where);
  r.values = t.numbers(column, where);
  if (!r.steps.empty()) {
    r.final_step = static_cast<long long>(r.steps.back());
    r.final_score = r.values.back();
    for (double v : r.values)  // a NaN row (a diverged evaluation) is no best
      if (std::isfinite(v) && !(r.best_score >= v)) r.best_score = v;
    r.wall_s = t.numbers("wall_s", where).back();
  }
  if (fs::is_regular_file(dir / "summary.json") && column == "target_score") {
    const auto s = io::read_summary(dir / "summary.json");
    if (s.steps == r.final_step && std::isfinite(s.final_target_score)) r.final_score = s.final_target_score;
    if (std::isfinite(s.wall_time_s)) r.wall_s = s.wall_time_s;
  }
  return r;
}

// The configuration without what differs between seeds of one experiment.
std::string group_key(io::TrainConfig c) {
  c.seed = 0;
  c.threads = 0;
  return io::to_yaml(c);
}

std::string base_label(const io::TrainConfig& c) {
  std::string l = algo::preset_label(parse_enum<algo::Algo>(c.algo));
  if (c.backbone != "iql") l += " [" + c.backbone + "]";
  return l;
}

std::string yaml_value(const io::TrainConfig& c, const std::string& key) {
  const std::string y = io::to_yaml(c);
  const auto p = y.find("\n" + key + ": ");
  if (p == std::string::npos) return "?";
  const auto b = p + key.size() + 3;
  return y.substr(b, y.find('\n', b) - b);
}

std::vector<Group> make_groups(const std::vector<Run>& runs) {
  std::vector<Group> groups;
  for (const auto& r : runs) {
    const std::string key = group_key(r.config);
    auto it = std::find_if(groups.begin(), groups.end(), [&](const Group& g) { return g.key == key; });
    if (it == groups.end()) {
      groups.push_back({key, base_label(r.config), r.config, {}});
      it = groups.end() - 1;
    }
    it->runs.push_back(&r);
  }
  // Tell apart configurations that share a label by the keys where they differ from any of
  // the others with that label: one parenthesis, each key once.
  for (std::size_t i = 0; i < groups.size(); ++i) {
    std::vector<std::string> keys;
    for (std::size_t j = 0; j < groups.size(); ++j) {
      if (i == j || base_label(groups[i].config) != base_label(groups[j].config)) continue;
      for (const auto& k : io::differing_keys(groups[i].config, groups[j].config))
        if (k != "seed" && k != "threads" && std::find(keys.begin(), keys.end(), k) == keys.end()) keys.push_back(k);
    }
    std::string extra;
    for (const auto& k : keys) {
      if (!extra.empty()) extra += ", ";
      extra.append(k).append("=").append(yaml_value(groups[i].config, k));
    }
    if (!extra.empty()) groups[i].label += " (" + extra + ")";
  }
  return groups;
}

// mean and sample standard deviation (NaN for one value: no spread to state)
std::pair<double, double> mean_std(const std::vector<double>& v) {
  double m = 0;
  for (double x : v) m += x;
  m /= static_cast<double>(v.size());
  double var = 0;
  for (double x : v) var += (x - m) * (x - m);
  return {m, v.size() > 1 ? std::sqrt(var / static_cast<double>(v.size() - 1)) : NAN};
}

io::Series curve(const Group& g, bool std_band) {
  std::map<double, std::vector<double>> at;
  for (const Run* r : g.runs)
    for (std::size_t i = 0; i < r->steps.size(); ++i)
      if (std::isfinite(r->values[i])) at[r->steps[i]].push_back(r->values[i]);
  io::Series s;
  s.label = g.label + (g.runs.size() > 1 ? " (" + std::to_string(g.runs.size()) + " seeds)" : "");
  for (const auto& [x, v] : at) {
    const auto [m, sample_sd] = mean_std(v);
    const double sd = std::isfinite(sample_sd) ? sample_sd : 0.0;  // one seed at this step
    s.x.push_back(x);
    s.y.push_back(m);
    s.lo.push_back(std_band ? m - sd : *std::min_element(v.begin(), v.end()));
    s.hi.push_back(std_band ? m + sd : *std::max_element(v.begin(), v.end()));
  }
  if (g.runs.size() < 2) s.lo.clear(), s.hi.clear();
  return s;
}

std::string markdown_table(const std::vector<Group>& groups, const std::string& column) {
  std::string t = "| method | runs (seeds) | steps | final " + column + " (mean +- std) | best (mean) | wall time per run |\n";
  t += "|---|---|---|---|---|---|\n";
  for (const auto& g : groups) {
    std::vector<double> finals, bests, walls;
    std::string seeds;
    long long steps_min = -1, steps_max = -1;
    for (const Run* r : g.runs) {
      if (std::isfinite(r->final_score)) finals.push_back(r->final_score);
      if (std::isfinite(r->best_score)) bests.push_back(r->best_score);
      if (std::isfinite(r->wall_s)) walls.push_back(r->wall_s);
      if (!seeds.empty()) seeds += ',';
      seeds += std::to_string(r->config.seed);
      steps_min = steps_min < 0 ? r->final_step : std::min(steps_min, r->final_step);
      steps_max = std::max(steps_max, r->final_step);
    }
    const auto [fm, fs_] = finals.empty() ? std::pair<double, double>{NAN, NAN} : mean_std(finals);
    const double bm = bests.empty() ? NAN : mean_std(bests).first;
    const double wm = walls.empty() ? NAN : mean_std(walls).first;
    const std::string steps = steps_min == steps_max ? std::to_string(steps_max)
                                                     : std::to_string(steps_min) + "-" + std::to_string(steps_max);
    const std::string spread = std::isfinite(fs_) ? io::format_fixed(fs_, 2) : "n/a";  // one seed has no spread
    t += "| " + g.label + " | " + std::to_string(g.runs.size()) + " (" + seeds + ") | " + steps + " | " + io::format_fixed(fm, 2) +
         " +- " + spread + " | " + io::format_fixed(bm, 2) + " | " + io::format_fixed(wm, 0) + " s |\n";
  }
  return t;
}

// The run already in `runs` that `r` repeats: the same directory, or the same configuration
// and seed (a copy, which would weigh one seed twice); nullptr if none.
const Run* repeated_run(const std::vector<Run>& runs, const Run& r) {
  for (const auto& o : runs) {
    std::error_code ec;
    if (fs::equivalent(o.dir, r.dir, ec) ||
        (o.config.seed == r.config.seed && group_key(o.config) == group_key(r.config)))
      return &o;
  }
  return nullptr;
}

// "(mean over seeds, band: min-max)": what the plot draws, as its title says it.
std::string statistic_title(const std::vector<io::Series>& series, const std::string& band) {
  const bool any_band = std::any_of(series.begin(), series.end(), [](const io::Series& s) { return !s.lo.empty() && s.x.size() >= 2; });
  if (!any_band) return "one seed per curve, no band";
  return std::string("mean over seeds, band: ") + (band == "std" ? "+-1 sample std" : "min-max");
}

// --json: per curve its runs, the final and best values over seeds and the plotted series.
io::json plot_json(const PlotArgs& a, const std::vector<Group>& groups, const std::vector<io::Series>& series) {
  auto numbers = [](const std::vector<double>& v) {
    io::json arr = io::json::array();
    for (double x : v) arr.push_back(io::detail::number_or_null(x));
    return arr;
  };
  io::json curves = io::json::array();
  for (std::size_t i = 0; i < groups.size(); ++i) {
    const Group& g = groups[i];
    std::vector<double> finals, bests;
    io::json runs = io::json::array();
    for (const Run* r : g.runs) {
      runs.push_back({{"run_dir", r->dir.string()}, {"seed", r->config.seed}, {"final_step", r->final_step},
                      {"final", io::detail::number_or_null(r->final_score)},
                      {"best", io::detail::number_or_null(r->best_score)}});
      if (std::isfinite(r->final_score)) finals.push_back(r->final_score);
      if (std::isfinite(r->best_score)) bests.push_back(r->best_score);
    }
    io::json c;
    c["label"] = g.label;
    c["runs"] = runs;
    const auto [fm, fsd] = finals.empty() ? std::pair<double, double>{NAN, NAN} : mean_std(finals);
    c["final_mean"] = io::detail::number_or_null(fm);
    c["final_std"] = finals.size() > 1 ? io::detail::number_or_null(fsd) : io::json(nullptr);  // sample std
    c["best_mean"] = io::detail::number_or_null(bests.empty() ? NAN : mean_std(bests).first);
    c["x"] = numbers(series[i].x);
    c["y"] = numbers(series[i].y);
    c["lo"] = numbers(series[i].lo);
    c["hi"] = numbers(series[i].hi);
    curves.push_back(c);
  }
  return {{"out", a.out}, {"column", a.column}, {"band", a.band}, {"curves", curves}};
}

// The first bytes of an existing file, to recognise the kinds plot writes before replacing one.
std::string file_head(const fs::path& p, std::size_t n = 256) {
  std::ifstream in(p, std::ios::binary);
  std::string head(n, '\0');
  in.read(head.data(), static_cast<std::streamsize>(n));
  head.resize(static_cast<std::size_t>(in.gcount()));
  return head;
}
bool is_svg_file(const fs::path& p) { return file_head(p).find("<svg") != std::string::npos; }
bool is_markdown_table(const fs::path& p) { return file_head(p, 1).starts_with("|"); }

// Both outputs are checked before any work: neither may be a run's own file, an existing file
// of another kind (without --force), or the other output.
void check_plot_outputs(const PlotArgs& a) {
  std::vector<std::pair<std::string, std::string>> inputs;
  for (const auto& d : a.runs)
    for (const char* f : {"config.yaml", "progress.csv", "summary.json"}) inputs.emplace_back("run file", (fs::path(d) / f).string());
  if (!a.table.empty()) {
    const auto resolved = [](const std::string& f) {
      std::error_code ec;
      const fs::path p = fs::weakly_canonical(f, ec);
      return ec ? fs::absolute(f).lexically_normal() : p;
    };
    if (resolved(a.out) == resolved(a.table)) throw InvalidArgument("--out '" + a.out + "' and --table '" + a.table + "' name the same file");
  }
  check_output_file(a.out, {"--out", inputs, is_svg_file, "SVG file", a.force});
  if (!a.table.empty()) check_output_file(a.table, {"--table", inputs, is_markdown_table, "Markdown table", a.force});
}

int run_plot(const PlotArgs& a) {
  if (a.band != "minmax" && a.band != "std") throw InvalidArgument("--band must be minmax or std, got '" + a.band + "'");
  if (!a.ylim.empty() && !(a.ylim.size() == 2 && std::isfinite(a.ylim[0]) && std::isfinite(a.ylim[1]) && a.ylim[0] < a.ylim[1]))
    throw InvalidArgument("--ylim needs two finite numbers LO HI with LO < HI");
  check_plot_outputs(a);
  std::vector<Run> runs;
  runs.reserve(a.runs.size());
  for (const auto& d : a.runs) {
    Run r = read_run(d, a.column);
    if (r.steps.empty()) {
      std::fprintf(stderr, "otdf plot: warning: %s has no evaluation yet; skipped\n", d.c_str());
      continue;
    }
    if (const Run* first = repeated_run(runs, r)) {
      std::fprintf(stderr, "otdf plot: warning: %s repeats %s (same run, or same configuration and seed %llu); "
                   "counted once\n", d.c_str(), first->dir.c_str(), static_cast<unsigned long long>(r.config.seed));
      continue;
    }
    runs.push_back(std::move(r));
  }
  if (runs.empty()) throw DataError("no run with an evaluation to plot");
  const auto groups = make_groups(runs);
  std::vector<io::Series> series;
  for (const auto& g : groups) series.push_back(curve(g, a.band == "std"));
  io::PlotOptions opt;
  const auto& c0 = runs.front().config;
  bool one_task = true;
  for (const auto& r : runs) one_task &= r.config.robot == c0.robot && r.config.shift == c0.shift;
  opt.title = !a.title.empty() ? a.title
                               : (one_task ? c0.robot + " " + c0.shift + ": " : std::string()) + "learning curves (" +
                                     statistic_title(series, a.band) + ")";
  if (!a.ylim.empty()) opt.y_min = a.ylim[0], opt.y_max = a.ylim[1];
  opt.y_label = a.column == "target_score" ? "normalized target score" : a.column;
  io::write_svg(series, opt, a.out);
  const std::string table = markdown_table(groups, a.column);
  if (!a.table.empty()) write_file_atomically(a.table, table);
  if (a.json) std::printf("%s\n", io::json_text(plot_json(a, groups, series)).c_str());
  else std::printf("%s", table.c_str());
  if (!a.quiet)
    std::fprintf(stderr, "otdf plot: %zu runs in %zu curves -> %s\n", runs.size(), groups.size(), a.out.c_str());
  return 0;
}

}  // namespace

Command add_plot_command(CLI::App& parent) {
  auto a = std::make_shared<PlotArgs>();
  auto* app = parent.add_subcommand("plot", "Learning curves of runs as SVG (mean and spread over seeds) and a table");
  app->add_option("runs", a->runs, "Run directories written by `otdf train`")->required()->check(CLI::ExistingDirectory);
  app->add_option("--out", a->out, "Output SVG file")->required();
  app->add_option("--table", a->table, "Also write the Markdown table of final scores to this file");
  app->add_option("--band", a->band, "Spread over seeds: min-max, or +-1 sample std (as the table)")
      ->check(CLI::IsMember({"minmax", "std"}))
      ->capture_default_str();
  app->add_option("--column", a->column, "progress.csv column to plot")->capture_default_str();
  app->add_option("--title", a->title, "Plot title")->default_str("the task and the statistic drawn");
  app->add_flag("--quiet", a->quiet, "No summary line on stderr (warnings still go there)");
  app->add_flag("--force", a->force, "Replace an existing --out / --table file that is not an SVG / Markdown table");
  app->add_option("--ylim", a->ylim, "Fixed y range LO HI")->expected(2)->default_str("the data's range, padded by 5 %");
  app->add_flag("--json", a->json, "Print the curves and final values as one JSON document on stdout instead of the table");
  return {app, [a] { return run_plot(*a); }};
}

}  // namespace otdf::cli
