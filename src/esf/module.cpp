// The Python face of the ESF extractor: toolsub._esf. Validation and messages live in Python
// (toolsub/features/esf.py); this module only moves arrays in and out and releases the GIL.
#include <cstdint>

#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>

#include "seeded_esf.hpp"

namespace nb = nanobind;

using Points = nb::ndarray<const float, nb::shape<-1, 3>, nb::c_contig, nb::device::cpu>;
using Output = nb::ndarray<float, nb::shape<toolsub::kEsfLength>, nb::c_contig, nb::device::cpu>;

NB_MODULE(_esf, m) {
  m.doc() = "PCL's Ensemble of Shape Functions: seeded (thread-safe) and stock";
  nb::exception<toolsub::DegenerateCloud>(m, "DegenerateCloud", PyExc_ValueError);

  m.def(
      "seeded_into",
      [](Points points, std::uint32_t seed, Output out) {
        toolsub::EsfHistogram hist;
        {
          nb::gil_scoped_release unlocked;
          hist = toolsub::seeded_esf(points.data(), points.shape(0), seed);
        }
        std::copy(hist.begin(), hist.end(), out.data());
      },
      nb::arg("points"), nb::arg("seed"), nb::arg("out"),
      "Write the ESF of `points` ((N, 3) float32) drawn with `seed` into `out` ((640,) float32).");

  m.def(
      "stock_into",
      [](Points points, Output out) {
        // Stock PCL uses the global rand(): keep the GIL held so calls never overlap.
        const toolsub::EsfHistogram hist = toolsub::stock_esf(points.data(), points.shape(0));
        std::copy(hist.begin(), hist.end(), out.data());
      },
      nb::arg("points"), nb::arg("out"),
      "Write stock PCL's ESF of `points` (seeded from the clock, not thread-safe) into `out`.");
}
