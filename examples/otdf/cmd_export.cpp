// otdf export: a run's networks at its newest checkpoint under the official OTDF PyTorch
// names and shapes (official_names.hpp), as a NumPy .npz or an HDF5 file, so that
//   Policy(state_dim, action_dim, max_action, hidden_sizes).load_state_dict(
//       {k[len("policy/"):]: torch.from_numpy(v) for k, v in np.load(f).items() if k.startswith("policy/")})
// gives the trained actor. Also written: meta/* (dims, max_action, hidden sizes, step, algo,
// seed) and check/*: the first target observations (states) and actions (data_actions), the
// deterministic actions otdf's actor takes on those states (actions) and its Q1, Q2 and V
// there (q1, q2, v), so any loader can verify itself. A run with normalize_states has the
// normalization folded into the networks' first layers: they take raw states.
#include <algorithm>
#include <cstdio>
#include <map>
#include <memory>
#include <string>

#include "cli_checks.hpp"
#include "commands.hpp"
#include "official_names.hpp"
#include "otdf/core/parallel.hpp"
#include "otdf/data/array_file.hpp"
#include "otdf/data/h5file.hpp"
#include "otdf/io/json.hpp"
#include "run_policy.hpp"

namespace otdf::cli {

namespace {

struct ExportArgs {
  std::string run, format = "npz", out;
  bool json = false, force = false, quiet = false;
};

constexpr Eigen::Index check_rows = 64;  // target observations in check/states

struct Tensor {
  std::vector<std::size_t> shape;
  std::vector<float> values;
};

// The first layer of every exported network: each takes the state as its first inputs
// (policy and v: s; the Q functions and the VAE encoder: [s, a]; the VAE decoder: [s, z]).
constexpr const char* first_layers[] = {"policy/network.network.0",          "q_funcs/network1.network.0",
                                        "q_funcs/network2.network.0",        "target_q_funcs/network1.network.0",
                                        "target_q_funcs/network2.network.0", "v_func/network.network.0",
                                        "vae_policy/encoder_shared.0",       "vae_policy/decoder.0"};

// A run with normalize_states feeds its networks (s - mean) / std. Folded into the first
// layers (W' = W / std over the state columns, b' = b - W' mean, in double), the official
// classes take raw states and compute what otdf's networks compute, to float round-off.
void fold_state_normalizer(std::map<std::string, Tensor>& t, const RowVector<float>& mean, const RowVector<float>& std) {
  for (const char* layer : first_layers) {
    const auto w = t.find(std::string(layer) + ".weight");
    if (w == t.end()) continue;  // no behavior model
    Tensor& b = t.at(std::string(layer) + ".bias");
    const std::size_t out = w->second.shape[0], in = w->second.shape[1], sd = static_cast<std::size_t>(mean.size());
    for (std::size_t i = 0; i < out; ++i) {
      double shift = 0;
      for (std::size_t j = 0; j < sd && j < in; ++j) {
        const double folded = static_cast<double>(w->second.values[i * in + j]) / static_cast<double>(std[j]);
        shift += folded * static_cast<double>(mean[j]);
        w->second.values[i * in + j] = static_cast<float>(folded);
      }
      b.values[i] = static_cast<float>(static_cast<double>(b.values[i]) - shift);
    }
  }
}

std::map<std::string, Tensor> official_tensors(RunPolicy& agent, const data::TransitionDataset& target) {
  std::map<std::string, Tensor> t;
  agent.for_each_official_parameter(true, agent.constrained(),
                              [&](const std::string& name, const std::vector<std::size_t>& shape, std::vector<float> v) {
                                t[name] = Tensor{shape, std::move(v)};
                              });
  if (const auto [mean, std] = agent.state_normalizer(); mean.size() > 0) fold_state_normalizer(t, mean, std);
  const Eigen::Index n = std::min<Eigen::Index>(check_rows, static_cast<Eigen::Index>(target.size()));
  const RowMatrix<float> states = target.obs().topRows(n);
  const RowMatrix<float> actions = agent.act(states);
  const RowMatrix<float> data_actions = target.act().topRows(n);
  const auto [q1, q2, v] = agent.critic_values(states, data_actions);
  auto put = [&](const char* name, const RowMatrix<float>& m) {
    t[name] = Tensor{{static_cast<std::size_t>(m.rows()), static_cast<std::size_t>(m.cols())},
                     std::vector<float>(m.data(), m.data() + m.size())};
  };
  put("check/states", states);
  put("check/actions", actions);
  put("check/data_actions", data_actions);
  put("check/q1", q1);
  put("check/q2", q2);
  put("check/v", v);
  return t;
}

void write_npz(const std::map<std::string, Tensor>& t, const std::map<std::string, double>& meta,
               const std::map<std::string, std::string>& text, const std::string& out) {
  data::npy::Archive z;
  for (const auto& [name, x] : t) z[name] = data::npy::make_array(x.values.data(), x.shape);
  for (const auto& [k, v] : meta) z["meta/" + k] = data::npy::make_array(&v, {});
  for (const auto& [k, v] : text) z["meta/" + k] = data::npy::make_text(v);
  data::npy::save_npz(z, out, /*compress=*/true);
}

void write_hdf5(const std::map<std::string, Tensor>& t, const std::map<std::string, double>& meta,
                const std::map<std::string, std::string>& text, const std::string& out) {
  h5::write_file(out, [&](h5::File& f) {
    for (const auto& [name, x] : t) f.write(name, x.values.data(), x.shape);
    for (const auto& [k, v] : meta) f.set_attribute("/", k, v);
    for (const auto& [k, v] : text) f.set_attribute("/", k, v);
  });
}

bool is_export_file(const fs::path& p) {
  try {
    if (data::npy::is_npz(p)) return data::npy::load_npz(p).count("meta/format") > 0;
    const h5::File f(p, h5::File::Mode::read);
    return f.has_attribute("/", "format") && f.attribute_string("/", "format") == "otdf-export-1";
  } catch (const Error&) {
    return false;
  }
}

int run_export(const ExportArgs& a) {
  RunCheckpoint r = open_run(a.run, "RUN_DIR");
  const io::TrainConfig& c = r.config;
  if (c.backbone != "iql")
    throw InvalidArgument("export writes the official OTDF networks, which use the IQL backbone; run '" +
                          r.run.string() + "' uses backbone " + c.backbone);
  const std::string out = !a.out.empty() ? a.out : (r.run / ("export." + a.format)).string();
  const bool npz = a.format == "npz";
  if (npz != data::npy::is_npz(out))
    throw InvalidArgument("--out '" + out + "' does not end in ." + a.format + " (--format " + a.format + ")");
  const bool was_export = fs::is_regular_file(out) && is_export_file(out);
  const std::vector<std::pair<std::string, std::string>> inputs = {
      {"the run's target", c.target},
      {"the run's source", c.source},
      {"the run's scores", c.scores},
      {"the run's scores", (r.run / run_files::scores).string()}};
  const bool replaces = check_output_file(out, {"--out", inputs, is_export_file, "otdf export file", a.force});
  const ThreadScope threads(static_cast<int>(c.threads));
  const RunData d = load_existing_run_data(r.run, c, "otdf export");
  const auto agent = load_run_policy(r, d, "otdf export");
  const auto tensors = official_tensors(*agent, d.target);
  const std::map<std::string, double> meta = {
      {"state_dim", static_cast<double>(d.target.obs_dim())},
      {"action_dim", static_cast<double>(d.target.act_dim())},
      {"max_action", agent->max_action()},
      {"hidden_sizes", static_cast<double>(c.hidden_sizes)},
      {"step", static_cast<double>(r.step)},
      {"seed", static_cast<double>(c.seed)},
      {"normalize_states_folded", c.normalize_states ? 1.0 : 0.0}};
  const std::map<std::string, std::string> text = {
      {"format", "otdf-export-1"}, {"algo", c.algo}, {"robot", c.robot}, {"shift", c.shift},
      {"run_dir", r.run.string()}, {"checkpoint", r.checkpoint.string()}};
  if (npz) write_npz(tensors, meta, text, out);
  else write_hdf5(tensors, meta, text, out);
  if (replaces)
    std::fprintf(stderr, "otdf export: replaced the existing %s %s\n", was_export ? "export" : "file (--force)", out.c_str());
  if (!a.quiet)
    std::fprintf(stderr, "otdf export: wrote %zu tensors of step %lld to %s\n", tensors.size(), r.step, out.c_str());
  if (a.json) {
    io::json j;
    j["out"] = out;
    j["format"] = a.format;
    j["run_dir"] = r.run.string();
    j["step"] = r.step;
    io::json names = io::json::object();
    for (const auto& [name, t] : tensors) names[name] = t.shape;
    j["tensors"] = names;
    std::printf("%s\n", io::json_text(j).c_str());
  }
  return 0;
}

}  // namespace

Command add_export_command(CLI::App& parent) {
  auto a = std::make_shared<ExportArgs>();
  auto* app = parent.add_subcommand(
      "export", "Export a run's actor and critics with the official OTDF PyTorch state_dict names (npz or HDF5)");
  app->add_option("run", a->run, "Run directory written by `otdf train` (its newest checkpoint)")->required();
  app->add_option("--format", a->format, "File format")->check(CLI::IsMember({"npz", "hdf5"}))->capture_default_str();
  app->add_option("--out", a->out, "Output file")->default_str("RUN_DIR/export.<format>");
  app->add_flag("--force", a->force, "Replace an existing --out file even if it is not an otdf export");
  app->add_flag("--json", a->json, "Print the tensor names and shapes as one JSON document on stdout");
  app->add_flag("--quiet", a->quiet, "No summary line on stderr (warnings still go there)");
  return {app, [a] { return run_export(*a); }};
}

}  // namespace otdf::cli
