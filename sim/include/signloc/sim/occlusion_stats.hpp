// How often a scenario's occluders (camera_defects.hpp's posts and people) cover its signs in the
// frames of one simulated run: the "paper-5-real's values" of the detector's occlusion rows
// (bench_detector --defects, docs/camera-defects.md). Host-side: allocates freely.
#pragma once

#include <array>

#include <Eigen/Core>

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

/// One sign in one frame: its E corners projected with the lens at the frame's T_map_cam, and
/// the places a nearer occluder covers (as SignViewOcclusion). `counted`: the four corners in
/// the image, within `max_view_rad` of frontal and an E at least 10 px tall.
struct SignView {
  bool in_image = false;  ///< the four E corners inside the image
  bool counted = false;
  double e_height_px = 0.0;
  std::array<Eigen::Vector2d, 4> corners_px{};
  bool over_disc = false, over_e = false, over_corner = false;
};

SignView classifySignView(const SignSpec& spec, const Scenario& scenario, const FrameSample& frame,
                          const SignInCamera& sign, double max_view_rad);

/// Counts over the frames of `run` (simulate(scenario, seed)); views beyond `max_view_rad` from
/// frontal or with an E shorter than 10 px are left out. Occluders are placed at each frame's
/// exposure start (FrameSample::exposure_start_s) as the renderer places them.
SignViewOcclusionStats countSignViewOcclusion(const SignSpec& spec, const Scenario& scenario,
                                              const SimulationResult& run, double max_view_rad);

}  // namespace signloc::sim
