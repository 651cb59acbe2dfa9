// The scoring of the `otdf` program and the Python module (declared in score_dispatch.hpp),
// compiled once: every cost x solver composition instantiates the chunked Sinkhorn / network
// simplex code, which is most of what scoring costs to compile.
#include "score_dispatch.hpp"

namespace otdf::cli {

ot::ScoreResult compute_scores(const ScoreSettings& s, const ConstMatrixRef<double>& xs, const ConstMatrixRef<double>& xt,
                               const ot::ScoreProgress& progress, const Distribution& dist) {
  s.validate();
  const ot::ScoreOptions opt = s.score_options();
  auto with_cost = [&](const auto& cost) -> ot::ScoreResult {
    if (s.solver == SolverKind::exact)
      return ot::deviation_scores(xs, xt, cost, ot::NetworkSimplex{}, opt, progress, dist);
    return ot::deviation_scores(xs, xt, cost, ot::Sinkhorn(s.sinkhorn_options()), opt, progress, dist);
  };
  switch (s.cost) {
    case CostKind::cosine: return with_cost(ot::Cosine{});
    case CostKind::sqeuclidean: return with_cost(ot::SqEuclidean{});
    case CostKind::euclidean: return with_cost(ot::Euclidean{});
  }
  throw InvalidArgument("unknown --cost");
}

ot::ScoreResult score_and_write(ScoreSettings s, const data::TransitionDataset& source,
                                const data::TransitionDataset& target, data::TransitionsPlan plan,
                                const std::string& source_file, const std::string& target_file,
                                const std::string& out_file, bool quiet, const Distribution& dist,
                                const std::function<void()>& between_chunks) {
  s.mask_dims = uotdf_mask_dims(s, source.obs_dim());
  s.validate();
  const auto features = ot::agreed(dist, [&] {  // one process out of memory fails them all
    return std::pair{data::transition_features(source, data::source_reading(plan).mode),
                     data::transition_features(target, data::target_reading(plan).mode)};
  });
  const RowMatrix<double>&xs = features.first, &xt = features.second;
  const Index chunk = ot::chunk_rows(xs.rows(), s.chunk);
  const Index local_rows = ot::rows_in(dist.local_chunks(ot::chunk_count(xs.rows(), chunk)), xs.rows(), chunk);
  Progress progress("score", static_cast<long long>(local_rows), !quiet && dist.is_root());
  auto result = compute_scores(s, xs, xt, [&](long long rows_done) {
    progress.update(rows_done);
    if (between_chunks) between_chunks();
  }, dist);
  progress.finish();

  ot::agreed(dist, [&] {
    if (!dist.is_root()) return;
    data::ScoreFile file;
    file.cost = result.score;
    file.chunks = result.chunks;
    file.settings = s.describe();
    file.settings["next_obs"] = std::string(data::to_string(plan));
    file.settings["source_file"] = source_file;
    file.settings["target_file"] = target_file;
    file.source_rows = xs.rows();
    file.target_rows = xt.rows();
    file.source_hash = data::feature_hash(xs);
    file.target_hash = data::feature_hash(xt);
    data::write_score_file(file, out_file);
  });
  return result;
}

}  // namespace otdf::cli
