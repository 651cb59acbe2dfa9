// otdf.score (the dispatch of `otdf score`: examples/otdf/score_dispatch.hpp), the POT-shaped
// solvers behind otdf.sinkhorn / otdf.emd, and D4RL dicts <-> HDF5 files.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include "otdf/data/features.hpp"
#include "otdf/data/hdf5.hpp"
#include "otdf/ot/network_simplex.hpp"
#include "otdf/ot/sinkhorn.hpp"
#include "py_common.hpp"
#include "score_dispatch.hpp"

namespace otdf::py {

namespace {

// ---- otdf.score ---------------------------------------------------------------------------

// The [s, a, s'] features of a D4RL dict (float32 arrays are read in place), or a feature
// matrix given directly (float64 C-contiguous: no copy).
struct Features {
  std::optional<RowMatrix<double>> built;  // from a dict
  std::optional<DoubleArray> given;        // kept alive: `view` points into it
  bool from_dict = false;
  std::size_t obs_dim = 0, act_dim = 0;    // of a dict only
  [[nodiscard]] ConstMatrixRef<double> view() const {
    if (built) return *built;
    return matrix_view(*given, "features");
  }
};

// Any mapping of D4RL keys (a dict, numpy.load's NpzFile, an h5py.File) is read like a dict.
bool is_mapping(const pyb::handle& x) {
  return PyDict_Check(x.ptr()) || pyb::isinstance(x, pyb::module_::import("collections.abc").attr("Mapping"));
}

FloatArray dict_matrix(const pyb::object& d, const char* key, const std::string& what) {
  if (!d.contains(key)) throw pyb::value_error(what + ": missing key '" + key + "'");
  FloatArray a = pyb::cast<FloatArray>(d[key]);
  if (a.ndim() != 2) throw pyb::value_error(what + ": '" + key + "' must be 2-D, got " + std::to_string(a.ndim()) + " dimensions");
  return a;
}

ConstMatrixMap<float> float_view(const FloatArray& a) {
  return {a.data(), static_cast<Index>(a.shape(0)), static_cast<Index>(a.shape(1))};
}

// A dict's (N,) or (N, 1) column as float32.
xt::xtensor<float, 1> dict_column(const pyb::object& d, const char* key, const std::string& what) {
  if (!d.contains(key))
    throw pyb::value_error(what + ": missing key '" + key + "' (needed by the qlearning conversion of next_obs '" +
                           "official', the default, or 'qlearning'; next_obs='stored' takes the dict's " +
                           "next_observations as they are)");
  const FloatArray a = pyb::cast<FloatArray>(d[key]);
  if (!(a.ndim() == 1 || (a.ndim() == 2 && a.shape(1) == 1)))
    throw pyb::value_error(what + ": '" + key + "' must have shape (N,) or (N, 1)");
  xt::xtensor<float, 1> t = xt::empty<float>({static_cast<std::size_t>(a.shape(0))});
  std::copy(a.data(), a.data() + t.size(), t.begin());
  return t;
}

// As the program's loaders (data::require_episode_order): a dict that stores next_observations
// must follow its episodes before s' = observations[i+1] replaces them (without terminals, every
// row but the last counts as inside an episode).
void require_dict_episode_order(const pyb::object& x, const FloatArray& obs, const FloatArray& act,
                                const std::string& what) {
  if (!x.contains("next_observations")) return;
  const FloatArray next = dict_matrix(x, "next_observations", what);
  const auto n = static_cast<std::size_t>(obs.shape(0));
  const auto column = [&](const char* key) {
    xt::xtensor<float, 1> c = x.contains(key) ? dict_column(x, key, what) : xt::zeros<float>({n});
    if (c.size() != n)
      throw pyb::value_error(what + ": '" + key + "' has " + std::to_string(c.size()) + " rows, 'observations' has " +
                             std::to_string(n));
    return c;
  };
  const xt::xtensor<float, 1> terminals = column("terminals"), timeouts = column("timeouts");
  const auto rows = static_cast<Index>(n);
  const data::TransitionView view(float_view(obs), float_view(act), ConstVectorMap<float>(terminals.data(), rows),
                                  float_view(next), ConstVectorMap<float>(terminals.data(), rows));
  view.check_shapes(what);
  data::require_episode_order(view, timeouts.data(), what, "pass next_obs=\"stored\"");
}

// The dict's rows as d4rl.qlearning_dataset makes them (the official source loader: time-limit
// rows and the last row dropped, s' = observations[i+1]), the same conversion as the program's
// loaders (data::LoadOptions::qlearning). A copy.
data::TransitionDataset qlearning_rows(const pyb::object& x, const FloatArray& obs, const FloatArray& act,
                                       const std::string& what) {
  data::TransitionDataset d;
  const auto n = static_cast<std::size_t>(obs.shape(0));
  d.observations = xt::empty<float>({n, static_cast<std::size_t>(obs.shape(1))});
  d.actions = xt::empty<float>({static_cast<std::size_t>(act.shape(0)), static_cast<std::size_t>(act.shape(1))});
  std::copy(obs.data(), obs.data() + d.observations.size(), d.observations.begin());
  std::copy(act.data(), act.data() + d.actions.size(), d.actions.begin());
  d.next_observations = d.observations;
  d.rewards = xt::zeros<float>({n});  // not a feature
  d.terminals = dict_column(x, "terminals", what);
  if (x.contains("timeouts")) d.timeouts = dict_column(x, "timeouts", what);
  d.check_shapes(what);
  if (n < 2) throw pyb::value_error(what + ": the qlearning conversion (s' = observations[i+1]) needs at least 2 rows");
  data::detail::convert_qlearning(d, data::LoadOptions{}.max_episode_steps);
  if (d.size() == 0) throw pyb::value_error(what + ": no transitions left after the qlearning conversion");
  return d;
}

Features features_of(const pyb::object& x, data::DomainReading reading, const std::string& what) {
  const data::NextObs mode = reading.mode;
  Features f;
  if (!is_mapping(x)) {
    // A path would otherwise fail as "could not convert string to float".
    if (pyb::isinstance<pyb::str>(x) || pyb::isinstance<pyb::bytes>(x) ||
        pyb::isinstance(x, pyb::module_::import("os").attr("PathLike")))
      throw pyb::type_error(what + " is a path: pass otdf.load_d4rl(path) (a D4RL dict) or an (N, d) feature matrix");
    f.given = pyb::cast<DoubleArray>(x);
    (void)matrix_view(*f.given, what);
    return f;
  }
  const FloatArray obs = dict_matrix(x, "observations", what), act = dict_matrix(x, "actions", what);
  if (reading.qlearning || mode == data::NextObs::shifted) require_dict_episode_order(x, obs, act, what);
  if (reading.qlearning) {
    const data::TransitionDataset q = qlearning_rows(x, obs, act, what);
    f.built = data::transition_features(q, data::NextObs::stored);
    f.from_dict = true;
    f.obs_dim = q.obs_dim();
    f.act_dim = q.act_dim();
    return f;
  }
  const FloatArray next = mode == data::NextObs::stored ? dict_matrix(x, "next_observations", what) : obs;
  const auto n = static_cast<Index>(obs.shape(0));
  const std::vector<float> unused(static_cast<std::size_t>(n), 0.0f);  // rewards, terminals: not features
  const data::TransitionView view(float_view(obs), float_view(act), ConstVectorMap<float>(unused.data(), n),
                                  float_view(next), ConstVectorMap<float>(unused.data(), n));
  view.check_shapes(what);
  f.built = data::transition_features(view, mode);
  f.from_dict = true;
  f.obs_dim = view.obs_dim();
  f.act_dim = view.act_dim();
  return f;
}

cli::ScoreSettings score_settings(const std::string& rule, const std::optional<std::string>& cost,
                                  const std::optional<std::string>& solver, const pyb::object& scale,
                                  std::optional<double> epsilon, std::optional<bool> relative_epsilon,
                                  const pyb::object& max_iterations, std::optional<double> threshold,
                                  std::optional<double> tau_a, std::optional<double> tau_b, const pyb::object& chunk,
                                  const pyb::object& threads, const std::string& kernel_precision) {
  // As `otdf score`: the rule picks the defaults (otdf: make_otdf_cost.py's, uotdf: UOTDF's)
  // and each keyword given (not None) overrides one.
  auto s = cli::ScoreSettings::defaults(cli::parse_flag<ot::ScoreRule>("--rule", rule));
  if (cost) s.cost = cli::parse_flag<cli::CostKind>("--cost", *cost);
  if (solver) s.solver = cli::parse_flag<cli::SolverKind>("--solver", *solver);
  if (!scale.is_none())
    s.scale = pyb::isinstance<pyb::str>(scale) ? cli::parse_scale_flag(pyb::cast<std::string>(scale))
                                               : cli::parse_scale_flag(pyb::str(scale).cast<std::string>());
  if (epsilon) s.epsilon = epsilon;
  if (relative_epsilon) s.relative_epsilon = *relative_epsilon;
  if (epsilon && s.rule == ot::ScoreRule::uotdf) s.taus_follow_epsilon(tau_a.has_value(), tau_b.has_value());
  if (!max_iterations.is_none()) s.max_iterations = integer_arg<int>(max_iterations, "max_iterations");
  if (threshold) s.threshold = *threshold;
  if (tau_a) s.tau_a = *tau_a;
  if (tau_b) s.tau_b = *tau_b;
  s.chunk = integer_arg<long long>(chunk, "chunk");
  s.threads = integer_arg<int>(threads, "threads");
  s.kernel_precision = cli::parse_flag<ot::KernelPrecision>("--kernel-precision", kernel_precision);
  return s;
}

pyb::object score(const pyb::object& source, const pyb::object& target, const std::optional<std::string>& cost,
                  const pyb::object& scale, std::optional<double> epsilon, std::optional<bool> relative_epsilon,
                  const pyb::object& max_iterations, std::optional<double> threshold, const pyb::object& chunk,
                  const std::string& rule, const std::optional<std::string>& solver, std::optional<double> tau_a,
                  std::optional<double> tau_b, const pyb::object& threads, const std::string& kernel_precision,
                  const std::string& next_obs, const pyb::object& mask_dims, bool quiet, bool log) {
  cli::ScoreSettings s = score_settings(rule, cost, solver, scale, epsilon, relative_epsilon, max_iterations,
                                        threshold, tau_a, tau_b, chunk, threads, kernel_precision);
  // `otdf score` has no mask flag: the Ant's 13 dims or half the columns, by the data.
  if (!mask_dims.is_none() && s.rule != ot::ScoreRule::uotdf)
    throw pyb::value_error("mask_dims applies to rule='uotdf' only");
  const auto plan = cli::parse_flag<data::TransitionsPlan>("--next-obs", next_obs);
  const Features xs = features_of(source, data::source_reading(plan), "source"),
                 xt = features_of(target, data::target_reading(plan), "target");
  // As `otdf score` (cmd_score.cpp): equal column totals are not enough.
  if (xs.from_dict && xt.from_dict && (xs.obs_dim != xt.obs_dim || xs.act_dim != xt.act_dim))
    throw pyb::value_error("source has (obs " + std::to_string(xs.obs_dim) + ", act " + std::to_string(xs.act_dim) +
                           ") dims but target has (obs " + std::to_string(xt.obs_dim) + ", act " +
                           std::to_string(xt.act_dim) + ")");
  if (!mask_dims.is_none()) {
    s.mask_dims = integer_arg<long long>(mask_dims, "mask_dims");
  } else if (s.rule == ot::ScoreRule::uotdf) {
    // The program takes the mask from the source file's obs_dim (uotdf_mask_dims); a feature
    // matrix does not say which robot it is, so the mask comes from a dict beside it or the user.
    if (!xs.from_dict && !xt.from_dict)
      throw pyb::value_error("rule='uotdf' with feature matrices needs mask_dims (13 for the Ant, 0 = half the columns)");
    s.mask_dims = cli::uotdf_mask_dims(s, xs.from_dict ? xs.obs_dim : xt.obs_dim);
  }
  s.validate();
  const ConstMatrixRef<double> vs = xs.view(), vt = xt.view();
  ot::ScoreResult r;
  {
    const pyb::gil_scoped_release release;
    Progress progress("score", static_cast<long long>(vs.rows()), !quiet);
    r = cli::compute_scores(s, vs, vt, [&](long long done) {
      progress.update(done);
      check_signals();  // Ctrl-C between chunks (the GIL is released)
    });
    progress.finish();
  }
  pyb::array_t<double> scores = to_numpy_vector(r.score);
  if (!log) return scores;
  pyb::list chunks;
  for (const auto& c : r.chunks)
    chunks.append(pyb::dict(pyb::arg("begin") = c.begin, pyb::arg("rows") = c.rows,
                            pyb::arg("iterations") = c.iterations, pyb::arg("error") = c.error,
                            pyb::arg("converged") = c.converged, pyb::arg("epsilon") = c.epsilon));
  pyb::dict settings;
  for (const auto& kv : s.describe()) std::visit([&](const auto& x) { settings[kv.first.c_str()] = x; }, kv.second);
  return pyb::make_tuple(scores, pyb::dict(pyb::arg("chunks") = chunks, pyb::arg("settings") = settings));
}

// ---- sinkhorn / emd on a cost matrix ---------------------------------------------------------

// A given cost matrix as an ot::Geometry: no scaling (C~ = C), epsilon as given (POT's reg).
class CostMatrix {
 public:
  using scalar_type = double;
  CostMatrix(RowMatrix<double> c, double epsilon, int threads) : c_(std::move(c)), eps_(epsilon), threads_(threads) {
    cmax_ = c_.maxCoeff();
    cmin_ = c_.minCoeff();
  }
  [[nodiscard]] Index n() const { return c_.rows(); }
  [[nodiscard]] Index m() const { return c_.cols(); }
  [[nodiscard]] double epsilon() const { return eps_; }
  [[nodiscard]] double inv_scale() const { return 1.0; }
  [[nodiscard]] double max_scaled_cost() const { return cmax_; }
  [[nodiscard]] double min_scaled_cost() const { return cmin_; }
  [[nodiscard]] int threads() const { return threads_; }
  [[nodiscard]] const RowMatrix<double>* stored_cost() const { return &c_; }
  void cost_rows(Index r0, RowMap<double> out, ot::CostView = ot::CostView::scaled) const {
    out = c_.middleRows(r0, out.rows());
  }

 private:
  RowMatrix<double> c_;
  double eps_, cmax_ = 0, cmin_ = 0;
  int threads_;
};
static_assert(ot::Geometry<CostMatrix>);

// The indices of the positive weights of `w` (named `name` in errors). As otdf.emd: a
// negative or non-finite weight is an error (not a zero), and so is a vector without mass
// (no problem left to solve).
std::vector<Index> positive_entries(const Eigen::Map<const Eigen::VectorXd>& w, const std::string& name) {
  std::vector<Index> keep;
  for (Index i = 0; i < w.size(); ++i) {
    if (!(w[i] >= 0) || !std::isfinite(w[i]))
      throw pyb::value_error("sinkhorn: " + name + "[" + std::to_string(i) + "] = " +
                             pyb::repr(pyb::float_(w[i])).cast<std::string>() +
                             " (weights must be finite and non-negative)");
    if (w[i] > 0) keep.push_back(i);
  }
  if (keep.empty()) throw pyb::value_error("sinkhorn: " + name + " has no positive weight");
  return keep;
}

// Entropic OT with given weights (zero weights are dropped from the solve and get zero plan
// rows / columns, as POT's scalings give them). Returns the raw solver output for the wrapper.
pyb::dict sinkhorn_matrix(const DoubleArray& a_in, const DoubleArray& b_in, const DoubleArray& m_in, double reg,
                          int max_iterations, double threshold, int threads) {
  const ConstMatrixMap<double> cost = matrix_view(m_in, "M");
  const Eigen::Map<const Eigen::VectorXd> a(a_in.data(), a_in.size()), b(b_in.data(), b_in.size());
  if (a.size() != cost.rows() || b.size() != cost.cols())
    throw pyb::value_error("Dimension mismatch: M is " + std::to_string(cost.rows()) + "x" +
                           std::to_string(cost.cols()) + ", a has " + std::to_string(a.size()) + " and b " +
                           std::to_string(b.size()) + " entries");
  if (cost.size() == 0)
    throw pyb::value_error("sinkhorn: cost matrix M is empty (" + std::to_string(cost.rows()) + "x" +
                           std::to_string(cost.cols()) + ")");
  if (!(reg > 0) || !std::isfinite(reg)) throw pyb::value_error("reg must be finite and > 0");
  for (Index i = 0; i < cost.rows(); ++i)  // as otdf.emd: a NaN plan with a warning helps no one
    for (Index j = 0; j < cost.cols(); ++j)
      if (!std::isfinite(cost(i, j)))
        throw pyb::value_error("sinkhorn: M[" + std::to_string(i) + ", " + std::to_string(j) + "] is not finite");
  const std::vector<Index> rows = positive_entries(a, "a"), cols = positive_entries(b, "b");
  RowMatrix<double> plan = RowMatrix<double>::Zero(cost.rows(), cost.cols());
  Eigen::VectorXd f = Eigen::VectorXd::Constant(a.size(), -INFINITY), g = Eigen::VectorXd::Constant(b.size(), -INFINITY);
  std::vector<double> errors;
  std::vector<int> error_iterations;
  int iterations = 0;
  bool converged = false;
  {
    const pyb::gil_scoped_release release;
    const Eigen::VectorXd as = a(rows), bs = b(cols);
    const CostMatrix geom(cost(rows, cols), reg, threads);
    ot::SinkhornOptions o;
    o.max_iterations = max_iterations;
    o.threshold = threshold;
    ot::Sinkhorn solver(o);
    const auto out = solver.solve(ot::LinearProblem<CostMatrix>(geom, as, bs));
    plan(rows, cols) = out.plan();
    f(rows) = out.f;
    g(cols) = out.g;
    errors = out.errors;
    error_iterations = out.error_iterations;
    iterations = out.iterations;
    converged = out.converged();
  }
  return pyb::dict(pyb::arg("plan") = to_numpy_matrix(plan), pyb::arg("f") = to_numpy_vector(f),
                   pyb::arg("g") = to_numpy_vector(g), pyb::arg("errors") = errors,
                   pyb::arg("error_iterations") = error_iterations, pyb::arg("iterations") = iterations,
                   pyb::arg("converged") = converged);
}

pyb::dict emd_matrix(const DoubleArray& a_in, const DoubleArray& b_in, const DoubleArray& m_in,
                     long long max_iterations, bool center_dual) {
  const ConstMatrixMap<double> cost = matrix_view(m_in, "M");
  const Eigen::Map<const Eigen::VectorXd> a(a_in.data(), a_in.size()), b(b_in.data(), b_in.size());
  ot::ExactOutput out;
  {
    const pyb::gil_scoped_release release;
    out = ot::solve_exact(cost, a, b, ot::ExactOptions{max_iterations, center_dual});
  }
  return pyb::dict(pyb::arg("plan") = to_numpy_matrix(out.dense_plan()), pyb::arg("u") = to_numpy_vector(out.u),
                   pyb::arg("v") = to_numpy_vector(out.v), pyb::arg("cost") = out.cost,
                   pyb::arg("iterations") = out.iterations, pyb::arg("status") = std::string(to_string(out.status)));
}

// ---- D4RL dicts ----------------------------------------------------------------------------------


pyb::array numbers_array(const data::ExtraArray& e, const std::string& where) {
  std::vector<pyb::ssize_t> shape(e.shape.begin(), e.shape.end());
  auto fill = [&](auto zero) {
    using T = decltype(zero);
    pyb::array_t<T> a(shape);
    T* p = a.mutable_data();
    for (std::size_t i = 0; i < e.numbers.size(); ++i) p[i] = static_cast<T>(e.numbers[i]);
    return pyb::array(a);
  };
  switch (e.kind) {
    case data::ExtraArray::Kind::float32: return fill(0.0f);
    case data::ExtraArray::Kind::int64:
      // A loader that read the integers as doubles may have rounded these (and a uint64 above
      // INT64_MAX has no int64 to become): refused, never cast.
      for (std::size_t i = 0; i < e.numbers.size(); ++i)
        if (!(std::abs(e.numbers[i]) <= static_cast<double>(data::kMaxExactInteger)))
          throw pyb::value_error(where + " element " + std::to_string(i) + " is the integer " +
                                 pyb::repr(pyb::float_(e.numbers[i])).cast<std::string>() +
                                 " (as read), beyond 2^53: it would not be kept exactly");
      return fill(std::int64_t{0});
    case data::ExtraArray::Kind::boolean: return fill(false);
    default: return fill(0.0);
  }
}

template <std::size_t N>
pyb::array_t<float> xt_to_numpy(const xt::xtensor<float, N>& t) {
  std::vector<pyb::ssize_t> shape(t.shape().begin(), t.shape().end());
  pyb::array_t<float> a(shape);
  std::memcpy(a.mutable_data(), t.data(), t.size() * sizeof(float));
  return a;
}

pyb::array flags_to_numpy(const xt::xtensor<float, 1>& t) {
  pyb::array_t<bool> a(static_cast<pyb::ssize_t>(t.size()));
  for (std::size_t i = 0; i < t.size(); ++i) a.mutable_data()[i] = t(i) != 0.0f;
  return a;
}

pyb::dict load_d4rl(const std::filesystem::path& path) {
  data::TransitionDataset d;
  {
    const pyb::gil_scoped_release release;  // the file read; the arrays are made with the GIL
    d = data::load_d4rl(path);
  }
  pyb::dict out;
  out["observations"] = xt_to_numpy(d.observations);
  out["actions"] = xt_to_numpy(d.actions);
  out["next_observations"] = xt_to_numpy(d.next_observations);
  out["rewards"] = xt_to_numpy(d.rewards);
  out["terminals"] = flags_to_numpy(d.terminals);
  if (d.timeouts) out["timeouts"] = flags_to_numpy(*d.timeouts);
  for (const auto& [key, e] : d.extras)
    out[key.c_str()] = e.kind == data::ExtraArray::Kind::string
                           ? pyb::object(pyb::str(e.text))
                           : numbers_array(e, "'" + path.string() + "': dataset '" + key + "'");
  return out;
}

template <std::size_t N>
xt::xtensor<float, N> numpy_to_xt(const pyb::dict& d, const char* key, const std::string& where) {
  if (!d.contains(key)) throw pyb::value_error(where + ": missing key '" + key + "'");
  const FloatArray a = pyb::cast<FloatArray>(d[key]);
  if (a.ndim() != static_cast<pyb::ssize_t>(N))
    throw pyb::value_error(where + ": '" + key + "' must have " + std::to_string(N) + " dimensions, got " +
                           std::to_string(a.ndim()));
  std::array<std::size_t, N> shape;
  for (std::size_t k = 0; k < N; ++k) shape[k] = static_cast<std::size_t>(a.shape(static_cast<pyb::ssize_t>(k)));
  xt::xtensor<float, N> t(shape);
  std::memcpy(t.data(), a.data(), t.size() * sizeof(float));
  return t;
}

std::string shape_text(const pyb::array& a) {
  std::string s = "(";
  for (pyb::ssize_t k = 0; k < a.ndim(); ++k) s += (k ? ", " : "") + std::to_string(a.shape(k));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

// Rewards and flags: (N,) or (N, 1) (D4RL files of some recipes), nothing else; flags 0/1 as
// the program's loaders require (a 0.5 would otherwise become True on the way out).
xt::xtensor<float, 1> numpy_column(const pyb::dict& d, const char* key, const std::string& where, bool flags) {
  if (!d.contains(key)) throw pyb::value_error(where + ": missing key '" + key + "'");
  const DoubleArray a = pyb::cast<DoubleArray>(d[key]);
  if (!(a.ndim() == 1 || (a.ndim() == 2 && a.shape(1) == 1)))
    throw pyb::value_error(where + ": '" + key + "' must have shape (N,) or (N, 1), got " + shape_text(a));
  xt::xtensor<float, 1> t(std::array<std::size_t, 1>{static_cast<std::size_t>(a.shape(0))});
  for (std::size_t i = 0; i < t.size(); ++i) {
    const double x = a.data()[i];
    if (flags && x != 0.0 && x != 1.0)
      throw pyb::value_error(where + ": '" + key + "' must hold 0/1 flags, row " + std::to_string(i) + " holds " +
                             pyb::repr(pyb::float_(x)).cast<std::string>());
    t(i) = static_cast<float>(x);
  }
  return t;
}

data::ExtraArray extra_of(const pyb::handle& value, const std::string& where) {
  data::ExtraArray e;
  if (pyb::isinstance<pyb::str>(value)) {
    e.kind = data::ExtraArray::Kind::string;
    e.text = pyb::cast<std::string>(value);
    return e;
  }
  const pyb::array a = pyb::array::ensure(value);
  if (!a) throw pyb::value_error(where + " is neither an array nor a string");
  const char kind = a.dtype().kind();
  const std::size_t itemsize = static_cast<std::size_t>(a.dtype().itemsize());
  if (kind == 'b') e.kind = data::ExtraArray::Kind::boolean;
  else if (kind == 'i' || kind == 'u') e.kind = data::ExtraArray::Kind::int64;
  else if (kind == 'f') e.kind = itemsize == 4 ? data::ExtraArray::Kind::float32 : data::ExtraArray::Kind::float64;
  else throw pyb::value_error(where + " has an unsupported dtype (numbers, booleans or a string)");
  for (pyb::ssize_t k = 0; k < a.ndim(); ++k) e.shape.push_back(static_cast<std::size_t>(a.shape(k)));
  if (e.kind == data::ExtraArray::Kind::int64) {
    // Checked as integers: their way into the file goes through doubles (ExtraArray), and a
    // uint64 above INT64_MAX would become a negative int64.
    auto check = [&](auto zero) {
      using T = decltype(zero);
      const auto ints = pyb::cast<pyb::array_t<T, pyb::array::c_style | pyb::array::forcecast>>(a);
      const std::vector<T> v(ints.data(), ints.data() + ints.size());
      data::require_exact_integers(v, where);  // the loaders' rule (DataError: ValueError)
      e.numbers.assign(v.begin(), v.end());
    };
    if (kind == 'u') check(std::uint64_t{0});
    else check(std::int64_t{0});
    return e;
  }
  const DoubleArray values = pyb::cast<DoubleArray>(a);
  e.numbers.assign(values.data(), values.data() + values.size());
  return e;
}

void save_d4rl(const std::filesystem::path& path, const pyb::dict& d) {
  const std::string where = "dataset for '" + path.string() + "'";
  data::TransitionDataset ds;
  ds.observations = numpy_to_xt<2>(d, "observations", where);
  ds.actions = numpy_to_xt<2>(d, "actions", where);
  ds.next_observations = numpy_to_xt<2>(d, "next_observations", where);
  ds.rewards = numpy_column(d, "rewards", where, false);
  ds.terminals = numpy_column(d, "terminals", where, true);
  if (d.contains("timeouts")) ds.timeouts = numpy_column(d, "timeouts", where, true);
  static const char* core[] = {"observations", "actions", "next_observations", "rewards", "terminals", "timeouts"};
  for (const auto& [k, v] : d) {
    const std::string key = pyb::cast<std::string>(k);
    if (std::find(std::begin(core), std::end(core), key) == std::end(core))
      ds.extras[key] = extra_of(v, where + ": key '" + key + "'");
  }
  const pyb::gil_scoped_release release;
  data::save_d4rl(ds, path);
}

}  // namespace

void bind_ot(pyb::module_& m) {
  using pyb::arg;
  m.def("score", &score, arg("source"), arg("target"), pyb::kw_only(), arg("cost") = pyb::none(),
        arg("scale") = pyb::none(), arg("epsilon") = pyb::none(), arg("relative_epsilon") = pyb::none(),
        arg("max_iterations") = pyb::none(), arg("threshold") = pyb::none(), arg("chunk") = 10000,
        arg("rule") = "otdf", arg("solver") = pyb::none(), arg("tau_a") = pyb::none(), arg("tau_b") = pyb::none(),
        arg("threads") = 0, arg("kernel_precision") = "float", arg("next_obs") = to_string(data::default_transitions_plan),
        arg("mask_dims") = pyb::none(), arg("quiet") = true, arg("log") = false,
        R"doc(OT deviation score of every source transition against the target data, as ``otdf score``.
source / target: D4RL dicts or other mappings (numpy.load of an .npz, an h5py.File) with
observations, actions, next_observations (float32 read in place; two dicts must have the same
obs and act dims), or (N, d) feature matrices [s, a, s'] (float64 C-contiguous: no copy). Keywords left at None
take the rule's defaults, exactly as the flags of ``otdf score``: rule "otdf" = the official
make_otdf_cost.py (cost cosine, scale max_cost, epsilon 0.05 x mean scaled cost,
max_iterations 100, threshold 1e-9, solver sinkhorn, tau 1); rule "uotdf" = UOTDF's. The kernel
is stored in float by default, as by ``otdf score`` (kernel_precision="double": the official
formulas exactly in double; the official script rounds its features to float16). next_obs
takes the values of ``--next-obs`` with its default "official" (the official code's loaders:
source through d4rl.qlearning_dataset, which needs the dict's terminals, target s' =
observations[i+1]); "stored" takes the dicts' next_observations as they are. mask_dims (rule "uotdf" only): the feature columns UOTDF keeps, 0 = half;
by default 13 for the Ant's dicts (obs_dim 111) and half otherwise, as ``otdf score``; feature
matrices alone do not say which robot they are, so with both inputs matrices it must be given.
Returns float64 scores (one per source row); with log=True (scores, {"chunks", "settings"}).
Bad arguments raise ValueError with the library's message. The GIL is released while solving;
Ctrl-C raises KeyboardInterrupt after the chunk in progress.)doc");
  m.def("_sinkhorn", &sinkhorn_matrix, arg("a"), arg("b"), arg("M"), arg("reg"), arg("max_iterations"),
        arg("threshold"), arg("threads") = 0);
  m.def("_emd", &emd_matrix, arg("a"), arg("b"), arg("M"), arg("max_iterations"), arg("center_dual"));
}

void bind_data(pyb::module_& m) {
  m.def("load_d4rl", &load_d4rl, pyb::arg("path"),
        "A D4RL HDF5 file as a dict of numpy arrays (d4rl's get_dataset / qlearning_dataset keys)");
  m.def("save_d4rl", &save_d4rl, pyb::arg("path"), pyb::arg("dataset"),
        "Writes a dict of D4RL arrays as a D4RL HDF5 file (atomically)");
}

}  // namespace otdf::py
