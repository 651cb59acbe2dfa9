// otdf.score (the dispatch of `otdf score`: examples/otdf/score_dispatch.hpp), the POT-shaped
// solvers behind otdf.sinkhorn / otdf.emd, and D4RL dicts <-> HDF5 files.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <optional>
#include <string>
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
  std::size_t obs_dim = 0;                 // 0 when given as a matrix
  [[nodiscard]] ConstMatrixRef<double> view() const {
    if (built) return *built;
    return matrix_view(*given, "features");
  }
};

FloatArray dict_matrix(const pyb::dict& d, const char* key, const std::string& what) {
  if (!d.contains(key)) throw pyb::value_error(what + ": missing key '" + key + "'");
  FloatArray a = pyb::cast<FloatArray>(d[key]);
  if (a.ndim() != 2) throw pyb::value_error(what + ": '" + key + "' must be 2-D, got " + std::to_string(a.ndim()) + " dimensions");
  return a;
}

ConstMatrixMap<float> float_view(const FloatArray& a) {
  return {a.data(), static_cast<Index>(a.shape(0)), static_cast<Index>(a.shape(1))};
}

Features features_of(const pyb::object& x, data::NextObs mode, const std::string& what) {
  Features f;
  if (!pyb::isinstance<pyb::dict>(x)) {
    f.given = pyb::cast<DoubleArray>(x);
    (void)matrix_view(*f.given, what);
    return f;
  }
  const auto d = pyb::reinterpret_borrow<pyb::dict>(x);
  const FloatArray obs = dict_matrix(d, "observations", what), act = dict_matrix(d, "actions", what);
  const FloatArray next = mode == data::NextObs::stored ? dict_matrix(d, "next_observations", what) : obs;
  const auto n = static_cast<Index>(obs.shape(0));
  const std::vector<float> unused(static_cast<std::size_t>(n), 0.0f);  // rewards, terminals: not features
  const data::TransitionView view(float_view(obs), float_view(act), ConstVectorMap<float>(unused.data(), n),
                                  float_view(next), ConstVectorMap<float>(unused.data(), n));
  view.check_shapes(what);
  f.built = data::transition_features(view, mode);
  f.obs_dim = view.obs_dim();
  return f;
}

cli::ScoreSettings score_settings(const std::string& rule, const std::optional<std::string>& cost,
                                  const std::optional<std::string>& solver, const pyb::object& scale,
                                  std::optional<double> epsilon, std::optional<bool> relative_epsilon,
                                  std::optional<int> max_iterations, std::optional<double> threshold,
                                  std::optional<double> tau_a, std::optional<double> tau_b, long long chunk,
                                  int threads, const std::string& kernel_precision) {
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
  if (max_iterations) s.max_iterations = *max_iterations;
  if (threshold) s.threshold = *threshold;
  if (tau_a) s.tau_a = *tau_a;
  if (tau_b) s.tau_b = *tau_b;
  s.chunk = chunk;
  s.threads = threads;
  s.kernel_precision = cli::parse_flag<ot::KernelPrecision>("--kernel-precision", kernel_precision);
  return s;
}

pyb::object score(const pyb::object& source, const pyb::object& target, const std::optional<std::string>& cost,
                  const pyb::object& scale, std::optional<double> epsilon, std::optional<bool> relative_epsilon,
                  std::optional<int> max_iterations, std::optional<double> threshold, long long chunk,
                  const std::string& rule, const std::optional<std::string>& solver, std::optional<double> tau_a,
                  std::optional<double> tau_b, int threads, const std::string& kernel_precision,
                  const std::string& next_obs, std::optional<long long> mask_dims, bool quiet, bool log) {
  cli::ScoreSettings s = score_settings(rule, cost, solver, scale, epsilon, relative_epsilon, max_iterations,
                                        threshold, tau_a, tau_b, chunk, threads, kernel_precision);
  const auto mode = cli::parse_flag<data::NextObs>("--next-obs", next_obs);
  const Features xs = features_of(source, mode, "source"), xt = features_of(target, mode, "target");
  s.mask_dims = mask_dims ? *mask_dims : cli::uotdf_mask_dims(s, xs.obs_dim);
  s.validate();
  const ConstMatrixRef<double> vs = xs.view(), vt = xt.view();
  ot::ScoreResult r;
  {
    const pyb::gil_scoped_release release;
    Progress progress("score", static_cast<long long>(vs.rows()), !quiet);
    r = cli::compute_scores(s, vs, vt, [&](long long done) { progress.update(done); });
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

std::vector<Index> positive_entries(const Eigen::VectorXd& w) {
  std::vector<Index> keep;
  for (Index i = 0; i < w.size(); ++i)
    if (w[i] > 0) keep.push_back(i);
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
  if (!(reg > 0) || !std::isfinite(reg)) throw pyb::value_error("reg must be finite and > 0");
  const std::vector<Index> rows = positive_entries(a), cols = positive_entries(b);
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

pyb::array numbers_array(const data::ExtraArray& e) {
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
    case data::ExtraArray::Kind::int64: return fill(std::int64_t{0});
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
  const data::TransitionDataset d = data::load_d4rl(path);
  pyb::dict out;
  out["observations"] = xt_to_numpy(d.observations);
  out["actions"] = xt_to_numpy(d.actions);
  out["next_observations"] = xt_to_numpy(d.next_observations);
  out["rewards"] = xt_to_numpy(d.rewards);
  out["terminals"] = flags_to_numpy(d.terminals);
  if (d.timeouts) out["timeouts"] = flags_to_numpy(*d.timeouts);
  for (const auto& [key, e] : d.extras)
    out[key.c_str()] = e.kind == data::ExtraArray::Kind::string ? pyb::object(pyb::str(e.text)) : numbers_array(e);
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

// Rewards and flags may come as (N, 1) (D4RL files of some recipes): flattened.
xt::xtensor<float, 1> numpy_column(const pyb::dict& d, const char* key, const std::string& where) {
  if (!d.contains(key)) throw pyb::value_error(where + ": missing key '" + key + "'");
  pyb::dict one;
  one[key] = pyb::module_::import("numpy").attr("ravel")(d[key]).attr("astype")("float32");
  return numpy_to_xt<1>(one, key, where);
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
  ds.rewards = numpy_column(d, "rewards", where);
  ds.terminals = numpy_column(d, "terminals", where);
  if (d.contains("timeouts")) ds.timeouts = numpy_column(d, "timeouts", where);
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
        arg("threads") = 0, arg("kernel_precision") = "float", arg("next_obs") = "stored",
        arg("mask_dims") = pyb::none(), arg("quiet") = true, arg("log") = false,
        R"doc(OT deviation score of every source transition against the target data, as ``otdf score``.
source / target: D4RL dicts (observations, actions, next_observations; float32 read in place)
or (N, d) feature matrices [s, a, s'] (float64 C-contiguous: no copy). Keywords left at None
take the rule's defaults, exactly as the flags of ``otdf score``: rule "otdf" = the official
make_otdf_cost.py (cost cosine, scale max_cost, epsilon 0.05 x mean scaled cost,
max_iterations 100, threshold 1e-9, solver sinkhorn, tau 1); rule "uotdf" = UOTDF's. The kernel
is stored in float by default, as by ``otdf score`` (kernel_precision="double": the official
double computation).
Returns float64 scores (one per source row); with log=True (scores, {"chunks", "settings"}).
Bad arguments raise ValueError with the library's message. The GIL is released while solving.)doc");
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
