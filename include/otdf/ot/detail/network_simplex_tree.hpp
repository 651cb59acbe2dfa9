#pragma once
// Primal network simplex on the implicit complete bipartite graph of a dense cost matrix.
//
// Graph: source nodes 0..n-1 (supply a_i > 0), sink nodes n..n+m-1 (demand b_j > 0) and an
// artificial root n+m. Real arc (i, j) goes i -> n+j, id i*m + j, cost C(i, j) read from the
// matrix; no per-arc array is stored. Artificial arcs i -> root (cost 0) and root -> n+j
// (cost ART = (max|C| + 1)(n + m)) form the strongly feasible starting tree, as in LEMON's
// NetworkSimplex and POT's ot.emd; LEMON's heuristic initial pivots follow, then block
// search pivots until no reduced cost is below -10 eps max(|pi_s|, |pi_t|, |c|).
//
// Spanning tree: the augmented threaded index (parent, preorder thread, reverse thread,
// depth) plus, per node u, the flow and potential of the tree arc joining u to parent[u].
// Because real arcs always run source -> sink, the direction of that arc is implied by the
// node type (a source node points up, a sink node is pointed at), and the arc itself is
// implied by the pair (u, parent[u]). Memory is O(n + m) beyond the cost matrix.
//
// Potentials follow LEMON's sign convention: reduced cost rc(i, j) = C_ij + pi_i - pi_{n+j},
// zero on tree arcs, pi_root = 0. Optimality: rc >= 0 on every real arc.

#include "otdf/core/eigen.hpp"
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

namespace otdf::ot::detail {

class BipartiteNetworkSimplex {
 public:
  enum class Result { optimal, max_iterations };

  // `cost` points at an n x m row-major matrix with row stride `stride` (in doubles); it must
  // outlive the solver. a (n) and b (m) must be positive with equal sums.
  BipartiteNetworkSimplex(const double* cost, std::ptrdiff_t stride, int n, int m,
                          const double* a, const double* b)
      : cost_(cost), stride_(stride), n_(n), m_(m), root_(n + m),
        arcs_(static_cast<std::int64_t>(n) * m) {
    art_cost_ = (max_abs_cost() + 1.0) * static_cast<double>(n + m);
    init_tree(a, b);
    init_search();
  }

  // Runs to optimality; max_pivots = 0 means no cap.
  Result run(std::int64_t max_pivots) {
    auto capped = [&] { return max_pivots > 0 && pivots_ >= max_pivots; };
    for (const auto& [i, j] : initial_candidates()) {
      const double rc = reduced_cost(i, j);
      if (!admissible(i, j, rc)) continue;
      if (capped()) return Result::max_iterations;
      pivot(i, j, rc);
    }
    int i = 0, j = 0;
    double rc = 0.0;
    while (find_entering_arc(i, j, rc)) {
      if (capped()) return Result::max_iterations;
      pivot(i, j, rc);
    }
    return Result::optimal;
  }

  [[nodiscard]] std::int64_t pivots() const { return pivots_; }
  [[nodiscard]] int root() const { return root_; }
  [[nodiscard]] int parent(int u) const { return parent_[u]; }
  [[nodiscard]] double potential(int u) const { return pi_[u]; }
  // Flow of the tree arc joining u to parent[u] (its direction is implied by u's type).
  [[nodiscard]] double tree_flow(int u) const { return flow_[u]; }

  // Recomputes the flows of all tree arcs from the node supplies (the tree determines them
  // uniquely) and the potentials from the tree arc costs. This removes the rounding drift of
  // many incremental updates, so plan marginals and complementary slackness hold to a few
  // ulps. supply: a_i for sources, -b_j for sinks.
  void refresh_from_tree(const double* a, const double* b) {
    std::vector<double> subtree(static_cast<std::size_t>(root_) + 1, 0.0);
    for (int i = 0; i < n_; ++i) subtree[i] = a[i];
    for (int j = 0; j < m_; ++j) subtree[n_ + j] = -b[j];
    for (int u = rev_thread_[root_]; u != root_; u = rev_thread_[u]) {  // children first
      subtree[parent_[u]] += subtree[u];
      flow_[u] = is_source(u) ? subtree[u] : -subtree[u];
    }
    pi_[root_] = 0.0;
    for (int u = thread_[root_]; u != root_; u = thread_[u]) {  // parents first
      pi_[u] = is_source(u) ? pi_[parent_[u]] - pred_cost(u) : pi_[parent_[u]] + pred_cost(u);
    }
  }

 private:
  [[nodiscard]] bool is_source(int u) const { return u < n_; }
  [[nodiscard]] double c(int i, int j) const { return cost_[i * stride_ + j]; }
  [[nodiscard]] double reduced_cost(int i, int j) const {
    return (c(i, j) - pi_[n_ + j]) + pi_[i];  // same rounding as the block search
  }
  // POT's rule: a reduced cost counts as negative only below -10 eps max(|pi_s|, |pi_t|, |c|),
  // i.e. beyond the rounding error of computing it.
  static bool clearly_negative(double rc, double pi_s, double pi_t, double cost) {
    return rc < -kEps * std::max({std::abs(pi_s), std::abs(pi_t), std::abs(cost)});
  }
  // Whether arc (i, j) with reduced cost rc may enter the basis.
  [[nodiscard]] bool admissible(int i, int j, double rc) const {
    return clearly_negative(rc, pi_[i], pi_[n_ + j], c(i, j)) && !is_tree_arc(i, j);
  }
  [[nodiscard]] bool is_tree_arc(int i, int j) const {
    return parent_[i] == n_ + j || parent_[n_ + j] == i;
  }
  // Cost of the tree arc joining u to parent[u].
  [[nodiscard]] double pred_cost(int u) const {
    const int p = parent_[u];
    if (p == root_) return is_source(u) ? 0.0 : art_cost_;
    return is_source(u) ? c(u, p - n_) : c(p, u - n_);
  }

  [[nodiscard]] double max_abs_cost() const {
    using View = Eigen::Map<const Eigen::Array<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>, 0,
                            Eigen::OuterStride<>>;
    return View(cost_, n_, m_, Eigen::OuterStride<>(stride_)).abs().maxCoeff();
  }

  void init_tree(const double* a, const double* b) {
    const auto nodes = static_cast<std::size_t>(root_) + 1;
    parent_.assign(nodes, root_);
    thread_.resize(nodes);
    rev_thread_.resize(nodes);
    depth_.assign(nodes, 1);
    flow_.resize(nodes);
    pi_.resize(nodes);
    for (int u = 0; u <= root_; ++u) {
      thread_[u] = u == root_ ? 0 : u + 1;
      rev_thread_[u] = u == 0 ? root_ : u - 1;
    }
    parent_[root_] = -1;
    depth_[root_] = 0;
    flow_[root_] = 0.0;
    pi_[root_] = 0.0;
    for (int i = 0; i < n_; ++i) {
      flow_[i] = a[i];
      pi_[i] = 0.0;  // arc i -> root of cost 0
    }
    for (int j = 0; j < m_; ++j) {
      flow_[n_ + j] = b[j];
      pi_[n_ + j] = art_cost_;  // arc root -> n+j of cost ART
    }
    stem_.reserve(nodes);
  }

  // ---- Block search pivot rule -------------------------------------------------------------
  // Arcs are scanned in row-major order, so the search streams through the cost matrix.
  // (POT's arc mixing visits arcs with a stride of sqrt(#arcs); on an implicit graph that
  // makes nearly every cost read a cache and TLB miss, and on the benchmark input it even
  // needs more pivots than the plain order.)
  void init_search() {
    block_ = std::max<std::int64_t>(static_cast<std::int64_t>(std::sqrt(static_cast<double>(arcs_))), 10);
    cur_i_ = 0;
    cur_j_ = 0;
  }

  // Scans blocks from where the last search stopped; returns the most negative admissible
  // reduced cost of the first block that has one, false if a whole sweep finds none.
  bool find_entering_arc(int& in_i, int& in_j, double& in_rc) {
    Candidate best;
    std::int64_t left_in_block = block_;
    int i = cur_i_, j = cur_j_;
    for (std::int64_t scanned = 0; scanned < arcs_;) {
      const int len = static_cast<int>(std::min({static_cast<std::int64_t>(m_ - j), left_in_block, arcs_ - scanned}));
      scan_row_segment(i, j, len, best);
      scanned += len;
      left_in_block -= len;
      j += len;
      if (j == m_) {
        j = 0;
        i = i + 1 == n_ ? 0 : i + 1;
      }
      if (left_in_block == 0) {
        if (best.found) break;
        left_in_block = block_;
      }
    }
    cur_i_ = i;
    cur_j_ = j;
    in_i = best.i;
    in_j = best.j;
    in_rc = best.rc;
    return best.found;
  }

  struct Candidate {
    double rc = 0.0;
    int i = 0, j = 0;
    bool found = false;
  };

  // Arcs (i, j0 .. j0+len-1), in chunks: a vectorised minimum first rules out chunks without
  // a better candidate (most of them: the best value so far only improves a few times per
  // block), so the scalar admissibility checks run on few chunks.
  void scan_row_segment(int i, int j0, int len, Candidate& best) const {
    const double* row = cost_ + i * stride_ + j0;
    const double* pit = pi_.data() + n_ + j0;
    const double pis = pi_[i];
    using Seg = Eigen::Map<const Eigen::ArrayXd>;
    for (int k0 = 0; k0 < len; k0 += kChunk) {
      const int k1 = std::min(len, k0 + kChunk);
      if ((Seg(row + k0, k1 - k0) - Seg(pit + k0, k1 - k0)).minCoeff() + pis >= best.rc) continue;
      for (int k = k0; k < k1; ++k) {
        const double rc = (row[k] - pit[k]) + pis;
        if (rc < best.rc && admissible(i, j0 + k, rc)) best = {rc, i, j0 + k, true};
      }
    }
  }

  // LEMON's heuristic start: for every sink the cheapest incoming arc.
  [[nodiscard]] std::vector<std::pair<int, int>> initial_candidates() const {
    std::vector<double> best(static_cast<std::size_t>(m_), std::numeric_limits<double>::infinity());
    std::vector<int> arg(static_cast<std::size_t>(m_), 0);
    for (int i = 0; i < n_; ++i) {
      const double* row = cost_ + i * stride_;
      for (int j = 0; j < m_; ++j) {
        if (row[j] < best[j]) {
          best[j] = row[j];
          arg[j] = i;
        }
      }
    }
    std::vector<std::pair<int, int>> arcs(static_cast<std::size_t>(m_));
    for (int j = 0; j < m_; ++j) arcs[j] = {arg[j], j};
    return arcs;
  }

  // ---- One pivot ---------------------------------------------------------------------------
  void pivot(int i, int j, double rc) {
    ++pivots_;
    const int s = i, t = n_ + j;
    const int join = join_node(s, t);

    // Leaving arc: the blocking arc met last when the cycle is traversed from the join in the
    // direction of the entering arc (strict < on the source side, <= on the sink side). This
    // tie rule keeps the tree strongly feasible, which prevents cycling on degenerate pivots.
    double delta = std::numeric_limits<double>::infinity();
    int u_out = -1;
    bool out_on_source_side = true;
    for (int u = s; u != join; u = parent_[u]) {
      if (is_source(u) && flow_[u] < delta) {  // arc u -> parent loses flow
        delta = flow_[u];
        u_out = u;
      }
    }
    for (int u = t; u != join; u = parent_[u]) {
      if (!is_source(u) && flow_[u] <= delta) {  // arc parent -> u loses flow
        delta = flow_[u];
        u_out = u;
        out_on_source_side = false;
      }
    }
    // A cycle always has a blocking arc: sinks have no outgoing real arcs.

    if (delta > 0.0) {
      for (int u = s; u != join; u = parent_[u]) flow_[u] += is_source(u) ? -delta : delta;
      for (int u = t; u != join; u = parent_[u]) flow_[u] += is_source(u) ? delta : -delta;
    }

    // The subtree below the leaving arc is re-hung at the entering arc.
    const int u_in = out_on_source_side ? s : t;
    const int v_in = out_on_source_side ? t : s;
    const double sigma = out_on_source_side ? -rc : rc;  // makes rc(entering) zero
    rehang(u_in, v_in, u_out, delta, sigma);
  }

  [[nodiscard]] int join_node(int u, int v) const {
    while (u != v) {
      if (depth_[u] > depth_[v]) {
        u = parent_[u];
      } else if (depth_[v] > depth_[u]) {
        v = parent_[v];
      } else {
        u = parent_[u];
        v = parent_[v];
      }
    }
    return u;
  }

  // Removes tree arc (u_out, parent[u_out]), adds arc (u_in, v_in) with flow `delta`, where
  // u_in lies in the subtree T of u_out. T is re-rooted at u_in: the stem u_in = s_0, s_1, ...,
  // s_k = u_out reverses. In the new preorder, T is the concatenation of segments
  //   seg_i = old subtree(s_i) minus old subtree(s_{i-1}),
  // each a contiguous run of the old thread with one hole, so one walk over T relinks the
  // thread, shifts depths (uniformly per segment) and shifts potentials by sigma (uniformly).
  void rehang(int u_in, int v_in, int u_out, double delta, double sigma) {
    stem_.clear();
    for (int u = u_in;; u = parent_[u]) {
      stem_.push_back(u);
      if (u == u_out) break;
    }
    const int before_t = rev_thread_[u_out];
    const int old_next_of_v_in = thread_[v_in];
    const int new_depth_u_in = depth_[v_in] + 1;

    int tail = v_in;             // last node of the new thread built so far
    int hole_end = -1;           // last node (old order) of old subtree(s_{i-1})
    int hole_after = -1;         // old thread successor of hole_end
    const int k = static_cast<int>(stem_.size()) - 1;
    for (int i = 0; i <= k; ++i) {
      const int si = stem_[i];
      const int old_depth = depth_[si];
      const int shift = new_depth_u_in + i - old_depth;
      const int hole_root = i > 0 ? stem_[i - 1] : -1;
      int end = si;
      int x = si;
      while (true) {
        const int next = thread_[x];  // read before thread_[x] is rewritten below
        thread_[tail] = x;
        rev_thread_[x] = tail;
        tail = x;
        depth_[x] += shift;
        pi_[x] += sigma;
        end = x;
        x = next;
        if (x == hole_root) {  // skip the already placed block old subtree(s_{i-1})
          end = hole_end;
          x = hole_after;
        }
        if (depth_[x] <= old_depth) break;  // x is outside old subtree(s_i); not yet visited
      }
      hole_end = end;
      hole_after = x;
    }
    const int after_t = hole_after;  // old successor of T in the thread
    if (before_t == v_in) {
      thread_[tail] = after_t;
      rev_thread_[after_t] = tail;
    } else {
      thread_[before_t] = after_t;
      rev_thread_[after_t] = before_t;
      thread_[tail] = old_next_of_v_in;
      rev_thread_[old_next_of_v_in] = tail;
    }

    // The arc between s_i and s_{i+1} becomes the parent arc of s_{i+1}: move its flow.
    for (int i = k; i >= 1; --i) {
      flow_[stem_[i]] = flow_[stem_[i - 1]];
      parent_[stem_[i]] = stem_[i - 1];
    }
    flow_[u_in] = delta;
    parent_[u_in] = v_in;
  }

  static constexpr double kEps = 10.0 * std::numeric_limits<double>::epsilon();
  static constexpr int kChunk = 64;

  const double* cost_;
  std::ptrdiff_t stride_;
  int n_, m_, root_;
  std::int64_t arcs_;
  double art_cost_ = 0.0;

  std::vector<int> parent_, thread_, rev_thread_, depth_;
  std::vector<double> flow_, pi_;
  std::vector<int> stem_;

  std::int64_t block_ = 0;
  int cur_i_ = 0, cur_j_ = 0;  // where the next block search starts
  std::int64_t pivots_ = 0;
};

}  // namespace otdf::ot::detail
