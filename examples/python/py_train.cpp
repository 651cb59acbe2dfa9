// otdf.train: the trainer of `otdf train` (run_train, cmd_train.cpp) with Ctrl-C checked between
// steps; otdf.load_policy: a run's newest checkpoint as a callable deterministic actor.
#include <memory>
#include <mutex>
#include <string>

#include "otdf/algo/checked_scores.hpp"
#include "otdf/core/error.hpp"
#include "otdf/core/parallel.hpp"
#include "py_common.hpp"
#include "train_run.hpp"
#include "run_policy.hpp"

namespace otdf::py {

namespace fs = std::filesystem;

namespace {

// Returns the run directory; otdf.train (__init__.py) reads its summary.json.
std::string train(const std::string& out, const std::string& config_file, const std::string& config_text,
                  bool resume, bool quiet, bool accept_foreign_scores) {
  cli::TrainArgs a;
  a.out = out;
  a.config = config_file;
  a.config_text = config_text;
  a.config_name = "config dict";
  a.resume = resume;
  a.quiet = quiet;
  a.accept_foreign_scores = accept_foreign_scores;
  a.print_result = false;
  a.check_interrupt = check_signals;  // KeyboardInterrupt between steps; the run stays resumable
  try {
    const pyb::gil_scoped_release release;
    cli::run_train(a);
  } catch (const DataError& e) {
    // The refusal of a foreign score file names the program's flag; here it is the keyword.
    std::string m = e.what();
    const std::string flag = algo::accept_foreign_flag;
    for (auto at = m.find(flag); at != std::string::npos; at = m.find(flag, at))
      m.replace(at, flag.size(), "accept_foreign_scores=True");
    throw DataError(m);
  }
  return fs::absolute(out).lexically_normal().string();
}

// A run's agent (its type hidden: run_policy.hpp); the data stay alive with it.
class RunNativePolicy final : public NativePolicy {
 public:
  // The newest checkpoint that loads (r.step and r.checkpoint are set to it).
  explicit RunNativePolicy(cli::RunCheckpoint& r)
      : config_(r.config),
        data_(cli::load_existing_run_data(r.run, config_, "load_policy")),
        agent_(cli::load_run_policy(r, data_, "load_policy")) {}
  RowMatrix<double> act(const RowMatrix<double>& obs) override {
    const std::lock_guard lock(mutex_);  // the agent's forward pass reuses its buffers
    const ThreadScope threads(static_cast<int>(config_.threads));
    return agent_->act(obs);
  }

 private:
  io::TrainConfig config_;
  cli::RunData data_;
  std::unique_ptr<cli::RunPolicy> agent_;
  std::mutex mutex_;
};

std::shared_ptr<NativePolicy> load_policy(const std::string& run_dir, pyb::object& info) {
  cli::RunCheckpoint r = cli::open_run(run_dir, "load_policy");
  const fs::path& run = r.run;
  const io::TrainConfig& c = r.config;
  std::shared_ptr<NativePolicy> p;
  {
    const pyb::gil_scoped_release release;
    p = std::make_shared<RunNativePolicy>(r);
  }
  const long long step = r.step;
  info = pyb::dict(pyb::arg("run_dir") = run.string(), pyb::arg("step") = step, pyb::arg("robot") = c.robot,
                   pyb::arg("shift") = c.shift, pyb::arg("algo") = c.algo, pyb::arg("backbone") = c.backbone,
                   pyb::arg("seed") = c.seed, pyb::arg("eval_horizon") = c.eval_horizon,
                   pyb::arg("threads") = c.threads);
  return p;
}

}  // namespace

void bind_train(pyb::module_& m) {
  using pyb::arg;
  m.def("_train", &train, arg("out"), arg("config_file"), arg("config_text"), arg("resume"), arg("quiet"),
        arg("accept_foreign_scores") = false);
  pyb::class_<NativePolicy, std::shared_ptr<NativePolicy>>(m, "_Policy")
      .def("act", [](NativePolicy& p, const DoubleArray& obs) {
        const RowMatrix<double> o = matrix_view(obs, "obs");
        RowMatrix<double> a;
        {
          const pyb::gil_scoped_release release;
          a = p.act(o);
        }
        return to_numpy_matrix(a);
      });
  m.def("_load_policy", [](const std::string& run_dir) {
    pyb::object info;
    auto p = load_policy(run_dir, info);
    return pyb::make_tuple(p, info);
  }, arg("run_dir"));
}

}  // namespace otdf::py
