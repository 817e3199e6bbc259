// How often a scenario's occluders (camera_defects.hpp's posts and people) cover its signs in the
// frames of one simulated run: the "paper-5-real's values" of the detector's occlusion rows
// (bench_detector --defects, docs/camera-defects.md). Host-side: allocates freely.
#pragma once

#include "signloc/detector/sign_spec.hpp"
#include "signloc/sim/scenario.hpp"
#include "signloc/sim/simulator.hpp"

namespace signloc::sim {

/// Sign views of one E-height class and how many of them a nearer occluder covers. A view: a
/// sign in a frame with its four E corners inside the image, within the view-angle limit. An
/// occluder covers a place when its image rectangle (the four corners projected with the lens)
/// overlaps the E's rows and the place's columns: the disc's, the E's box's, or an E corner's
/// (within 0.5 px of its column, on its row).
struct SignViewOcclusion {
  int views = 0;
  int over_disc = 0;
  int over_e = 0;
  int over_corner = 0;
};

struct SignViewOcclusionStats {
  SignViewOcclusion e_ge_16;  ///< E height >= 16 px
  SignViewOcclusion e_10_16;  ///< E height in [10, 16) px
};

/// Counts over the frames of `run` (simulate(scenario, seed)); views beyond `max_view_rad` from
/// frontal or with an E shorter than 10 px are left out. Occluders are placed at each frame's
/// exposure start (FrameSample::exposure_start_s) as the renderer places them.
SignViewOcclusionStats countSignViewOcclusion(const SignSpec& spec, const Scenario& scenario,
                                              const SimulationResult& run, double max_view_rad);

}  // namespace signloc::sim
