// PCL's Ensemble of Shape Functions with the random generator passed in, not global.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <stdexcept>

namespace toolsub {

constexpr int kEsfLength = 640;
using EsfHistogram = std::array<float, kEsfLength>;

// Raised when the cloud is so degenerate that ESF cannot draw its 20000 non-degenerate point
// triples (stock PCL loops forever on such clouds).
struct DegenerateCloud : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// ESF of `count` points stored as x, y, z floats (row-major, count * 3 values), drawing the
// random point triples from glibc's rand() sequence seeded with `seed`. The result equals stock
// PCL 1.13 `ESFEstimation::compute` after `srand(seed)`. Pure function: safe to call from several
// threads at once.
EsfHistogram seeded_esf(const float* xyz, std::size_t count, std::uint32_t seed);

// Stock PCL 1.13 `pcl::ESFEstimation<pcl::PointXYZ>::compute`, as shipped in libpcl_features:
// seeded from the wall clock and not thread-safe. For comparisons and benchmarks only.
EsfHistogram stock_esf(const float* xyz, std::size_t count);

}  // namespace toolsub
