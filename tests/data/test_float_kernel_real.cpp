// The float Sinkhorn kernel (the `otdf score` default) on real data: OTDF scores of one real
// dataset against another (official defaults: cosine cost, max_cost scaling, default ε, 100
// iterations, threshold 1e-9) within 1e-6 relative of the double kernel, row by row. Measured
// here with the float-arithmetic sweep of ISA builds (8-row column updates, float row costs):
// 5.3e-8 .. 1.0e-7 on six pairs (docs/performance.md, eighth round). Skips without ../shared.
#include <doctest/doctest.h>

#include <filesystem>
#include <string>

#include "otdf/data/features.hpp"
#include "otdf/data/hdf5.hpp"
#include "otdf/ot/deviation_scores.hpp"

namespace data_test_float_kernel_real {

namespace fs = std::filesystem;
using namespace otdf;

TEST_CASE("float kernel: real-data OTDF scores within 1e-6 relative of the double kernel") {
  const fs::path dir = fs::path(OTDF_SHARED_DEFAULT) / "data" / "otdf-target";
  if (!fs::is_directory(dir)) {
    MESSAGE("skipped: " << dir.string() << " is absent");
    return;
  }
  // one robot of each observation size (17 and 11), different shifts and qualities
  const char* pairs[][2] = {{"walker2d_kinematic_expert.hdf5", "walker2d_morph_medium.hdf5"},
                            {"hopper_morph_medium_expert.hdf5", "hopper_gravity_0.5_medium.hdf5"}};
  for (const auto& [src, tar] : pairs) {
    CAPTURE(src);
    const auto xs = data::transition_features(data::load_d4rl(dir / src).view());
    const auto xt = data::transition_features(data::load_d4rl(dir / tar).view());
    ot::Sinkhorn dbl({.kernel_precision = ot::KernelPrecision::scalar});
    ot::Sinkhorn flt({.kernel_precision = ot::KernelPrecision::single});
    const auto d = ot::deviation_scores(xs, xt, ot::Cosine{}, dbl, {});
    const auto f = ot::deviation_scores(xs, xt, ot::Cosine{}, flt, {});
    const double worst = ((f.score - d.score).array().abs() / d.score.array().abs()).maxCoeff();
    MESSAGE(std::string(src) << ": max row relative deviation " << worst);
    CHECK(worst < 1e-6);
    CHECK(worst > 0);  // the float kernel really ran
  }
}

}  // namespace data_test_float_kernel_real
