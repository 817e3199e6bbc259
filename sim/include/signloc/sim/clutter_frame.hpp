// A worst-case frame for the detector's work budget (DetectorConfig::frame_budget_ms): a blocky
// random texture strewn with thousands of small dark and bright dots (thousands of DoG extrema)
// and a grid of sign-like figures (black Es in dark rings on white discs, Es without a ring,
// rings without an E) at many sizes, so that SIFT, the prefilter, the perceptron and the
// verifier all get far more work than on a normal frame. Deterministic for a seed.
#pragma once

#include <cstdint>

#include "signloc/sim/image.hpp"

namespace signloc::sim {

struct ClutterFrameParams {
  int width = 640;
  int height = 480;
  int dot_spacing_px = 8;  ///< dots of radius 2 .. 3.5 px on a jittered grid, dark and bright
  int grid_columns = 8;   ///< sign-like figures, one per grid cell
  int grid_rows = 6;
  std::uint64_t seed = 1;
};

/// Renders the clutter frame (2 x 2 supersampled coverage for the figures).
Gray8Image clutterFrame(const ClutterFrameParams& params);

}  // namespace signloc::sim
