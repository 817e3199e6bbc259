// Every fixed capacity of signloc::core, in one place.
//
// Core never allocates after initialisation: each buffer is sized from these constants, and every
// place that can run out of room counts the overflow and reports it (never silently drops or
// writes past the end). The image size is a build option (-DSIGNLOC_MAX_IMAGE_WIDTH=...).
#pragma once

#include <cstddef>

#include "signloc/build_config.hpp"

namespace signloc::limits {

/// Largest image the core accepts, pixels (build option; 640x480 by default, as in the paper).
inline constexpr int kMaxImageWidth = SIGNLOC_MAX_IMAGE_WIDTH;
inline constexpr int kMaxImageHeight = SIGNLOC_MAX_IMAGE_HEIGHT;
inline constexpr std::size_t kMaxImagePixels =
    static_cast<std::size_t>(kMaxImageWidth) * static_cast<std::size_t>(kMaxImageHeight);

/// SIFT keypoints kept per frame; when more are found the strongest |DoG| responses are kept
/// and the rest counted as overflow. The paper sees "a few hundreds" per 640x480 frame.
inline constexpr std::size_t kMaxKeypoints = 4096;
/// Descriptor length of a SIFT keypoint (4x4 spatial cells x 8 orientation bins).
inline constexpr std::size_t kDescriptorLength = 128;

/// Particles of the filter (runtime N <= this).
inline constexpr std::size_t kMaxParticles = 20000;
/// Cells of the particle filter's mode clustering (open-addressing table; >= kMaxParticles so a
/// full particle set always fits, a power of two).
inline constexpr std::size_t kMaxClusterCells = 32768;
/// Beacons (signs) in one map.
inline constexpr std::size_t kMaxBeacons = 256;
/// P3P returns at most four solutions (Fischler & Bolles 1981).
inline constexpr std::size_t kMaxP3PSolutions = 4;
/// Particles of the online SLAM (slam/fastslam.hpp; runtime N <= this). Each carries its own
/// sign map, so the state is about 2 x N x (kMaxSlamSigns x 128 B): ~4.2 MB at this capacity.
inline constexpr std::size_t kMaxSlamParticles = 512;
/// Signs in one particle's map of the online SLAM, tentative ones (seen once) included; a sign
/// that does not fit is counted (FastSlamCounters::sign_overflow) and not mapped.
inline constexpr std::size_t kMaxSlamSigns = 32;
/// Keyframes of the online map's smoother (slam/slam_smoother.hpp): one per camera frame with a
/// detection used, ~14 min of continuous sightings at 5 Hz (~400 B each). Later keyframes are
/// counted (SlamSmootherCounters::keyframe_overflow) and the filter's map is exported unsmoothed.
inline constexpr std::size_t kMaxSlamKeyframes = 4096;
/// Detections the smoother keeps (~230 B each); overflow counted likewise.
inline constexpr std::size_t kMaxSlamGraphObservations = 6144;
/// Verified signs reported for one frame.
inline constexpr std::size_t kMaxDetectionsPerFrame = 8;
/// Candidate "centre of E" keypoints examined per frame before giving up.
inline constexpr std::size_t kMaxCandidatesPerFrame = 64;

/// Side of the square region of interest in which the detector grows the E blob, pixels (caps the
/// E's size in the image at about this many pixels; larger blobs touch the ROI edge and are
/// rejected). The blob queue holds every ROI pixel, so it cannot overflow.
inline constexpr int kMaxBlobRoiSide = 256;
/// Side of the resampled verification patch (the paper's 64 x 64).
inline constexpr int kPatchSide = 64;

/// Largest frame of the ground-facing visual-odometry camera, pixels (160x120 mono: the
/// estimator reads two kGroundPatchSide squares from it, odometry/ground_visual_odometry.hpp).
inline constexpr int kMaxGroundImageWidth = 160;
inline constexpr int kMaxGroundImageHeight = 120;
/// Side of the ground visual odometry's phase-correlation patches (the FFT size: a power of two).
inline constexpr int kGroundPatchSide = 64;

/// Named profiling counters in one registry, and samples kept per counter for percentiles.
inline constexpr std::size_t kMaxPerfCounters = 64;
inline constexpr std::size_t kPerfSamplesPerCounter = 1024;

}  // namespace signloc::limits
