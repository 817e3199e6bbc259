// Difference-of-Gaussian keypoints with SIFT descriptors (Lowe 2004), fixed memory, heap-free.
//
//   auto sift = std::make_unique<signloc::SiftDetector>(signloc::SiftParams{}, &perf);  // init
//   auto keypoints = std::make_unique<signloc::KeypointVector>();                        // init
//   ...
//   signloc::Status s = sift->detect(gray, *keypoints);   // per frame: no heap allocation
//
// Pipeline per octave o (image halved each octave, no 2x upsampling unless asked):
//   Gaussian scale space G_0..G_{s+2} (separable float kernels, incremental blurs), DoG
//   D_i = G_{i+1} - G_i, 3x3x3 extrema of D_1..D_s above a preliminary threshold, quadratic
//   subpixel refinement (spatial re-centring, bounded iterations; the scale offset is
//   interpolated, as in VLFeat), contrast threshold, edge rejection (Hessian ratio r), a 36-bin
//   orientation histogram (smoothed; every peak >= 80 % of the highest gives its own keypoint),
//   and a 4x4x8 descriptor (trilinear interpolation, Gaussian weighting, normalise, clamp 0.2,
//   renormalise, quantise to uint8 as 512 * value, saturated).
// The next octave's base is the 2 x 2 block means of G_{s-1}, blurred to exactly sigma0
// (SiftParams::centred_decimation; or G_s taken every second pixel, as Lowe).
//
// Memory: the object holds four 16-bit images of limits::kMaxImageWidth x kMaxImageHeight (a
// ring of Gaussian levels in 8.8 fixed point; DoG values are formed on the fly) plus row
// scratch, ~2.5 MB at 640x480, and 0.31 MB of orientation-window scratch sized for the largest
// window, of which only ~33 kB is touched with the default parameters. Create it once with
// std::make_unique. detect() never allocates.
//
// Determinism: the same float operations in the same order on every target (no FMA contraction,
// own atan2 polynomial), so x86-64, aarch64 and armhf give the same keypoints.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "signloc/fixed_vector.hpp"
#include "signloc/image.hpp"
#include "signloc/limits.hpp"
#include "signloc/profiling.hpp"
#include "signloc/status.hpp"

namespace signloc {

/// All tunables of the detector. The defaults are Lowe's / OpenCV's except where a field says
/// otherwise (tuned against OpenCV on nine photos without upsampling, docs/sift.md; the sign
/// detector keeps its own, trainedDetectorSiftParams()). Intensities are
/// on the [0, 1] scale (a uint8 image is divided by 255) so thresholds match the literature.
struct SiftParams {
  /// Intervals per octave, s (Lowe: 3). Each octave builds s + 3 Gaussian levels. [1, 6]
  int intervals = 3;
  /// Blur of the first level of each octave, in that octave's pixels (Lowe: 1.6). (0, 8]
  float sigma0 = 1.6f;
  /// Blur the camera is assumed to have applied already, input pixels (Lowe: 0.5). [0, sigma0)
  float assumed_blur = 0.5f;
  /// Double the image first (Lowe's octave -1): more small keypoints, 4x the pixels. Only for
  /// images of at most half the build's maximum size in each direction (memory is fixed).
  bool upsample = false;
  /// Octaves to build; 0 = as many as fit (round(log2(min(w, h))) - 2, like OpenCV). [0, 12]
  int max_octaves = 0;
  /// Minimum |D| at the refined extremum, divided by `intervals` as in OpenCV (0.03 -> 0.01
  /// for s = 3; Lowe / OpenCV 0.04, which without upsampling finds too few keypoints under
  /// strong viewpoint change). Candidates below half of that are not even refined.
  float contrast_threshold = 0.03f;
  /// Edge rejection: keep only if trace^2 / det of the 2x2 DoG Hessian < (r + 1)^2 / r.
  float edge_threshold = 10.0f;
  /// Subpixel refinement: at most this many re-centring steps; offsets must end below 1.5 px.
  int max_refine_iterations = 5;
  /// Keypoints closer than this many octave pixels to the border are not searched.
  int border_px = 5;
  /// Extra DoG layers below layer 1 in the first octave: its scale ladder starts at
  /// sigma0 * 2^(-n / intervals) instead of sigma0, so keypoints down to that scale are found
  /// without upsampling (and without its memory). Costs one blur and one DoG layer each.
  /// Lowe / OpenCV: 0 (they upsample instead). [0, 2]
  int first_octave_extra_layers = 1;
  /// How the next octave's base is made. true: the mean of each 2 x 2 block of G_{s-1}, blurred
  /// to exactly sigma0 (the box adds 1/16 new pixels^2 of variance, the blur the rest), so
  /// sample x of octave o + 1 lies at 2x + 0.5 of octave o, midway between the pixels it
  /// averages; the pyramid's grids then map onto each other under 90-degree rotations and
  /// mirror images of the image, whatever its size's parity. false: G_s at every second pixel
  /// (Lowe, OpenCV), whose grid depends on the parity: after an exact 90-degree rotation of a
  /// 640 x 480 image even columns become odd rows, so octaves >= 1 sample other points.
  bool centred_decimation = true;
  /// Which extrema become keypoints: 0 = both; +1 = DoG maxima only (dark blobs on a lighter
  /// surround, e.g. the sign's black E); -1 = minima only (bright blobs). Filtered before
  /// refinement, so the others cost nothing beyond the vectorised pre-filter.
  int polarity = 0;
  /// Orientation histogram: Gaussian window sigma = this x keypoint sigma; radius
  /// orientation_radius_sigmas x that.
  float orientation_sigma_factor = 1.5f;
  /// Orientation window radius in units of its Gaussian sigma (VLFeat: 3; the weight at the
  /// edge is e^-4.5). [1, 4]
  float orientation_radius_sigmas = 2.5f;
  /// Keypoints whose sigma (octave pixels) is at least this take their orientation histogram
  /// from a half-resolution copy of the window: [1 2 1] x [1 2 1] / 16 at every second pixel
  /// of the level, centred on the keypoint's pixel (a low-pass, so it does not alias; it adds a
  /// blur of 0.7 level pixels to a window blurred by >= 2 already). A quarter of the gradients
  /// and votes for the larger windows, which dominate the cost (the vote count grows with
  /// sigma^2). Values above 2 x sigma0 turn it off. (0, 100]
  float orientation_half_resolution_sigma = 100.0f;
  /// Histogram peaks at least this fraction of the highest become keypoints of their own.
  float orientation_peak_ratio = 0.8f;
  /// Descriptor cell width = this x keypoint sigma (Lowe: 3).
  float descriptor_magnification = 3.0f;
  /// Descriptor sampling: samples per histogram cell and axis, on a grid in the keypoint's
  /// frame bilinearly interpolated from the level (spacing = cell width / this = 3 sigma / this).
  /// 3: spacing sigma; 2: spacing 1.5 sigma, 100 instead of 225 samples (the descriptor's cost
  /// halves; matching score against OpenCV -0.002 .. -0.007, docs/sift.md). {2, 3}
  int descriptor_samples_per_cell = 2;
  /// Descriptor entries are clamped to this after the first normalisation (Lowe: 0.2).
  float descriptor_clamp = 0.2f;
  /// Gaussian kernels are truncated at this many sigmas (then renormalised). OpenCV uses 4 for
  /// float images; 3 keeps 99.7 % of the mass and is ~25 % faster. [2, 6]
  float kernel_radius_sigmas = 3.0f;
};

/// One keypoint. Position in input-image pixels: u = column, v = row, the centre of the
/// top-left pixel is (0, 0) (signloc/image.hpp).
struct Keypoint {
  float u = 0.0f;
  float v = 0.0f;
  /// Blur sigma of the keypoint's scale, in input pixels (Lowe's "scale").
  float scale = 0.0f;
  /// Dominant gradient direction in the image frame, radians in [-pi, pi): 0 = +u (right),
  /// +pi/2 = +v (down), i.e. clockwise as seen on screen.
  float orientation_rad = 0.0f;
  /// |D| at the refined extremum, [0, 1] intensity scale. Larger = stronger (overflow keeps
  /// the largest).
  float response = 0.0f;
  /// Octave (0 = input resolution, -1 = the 2x upsampled image) and integer DoG layer [1, s]
  /// (down to 1 - first_octave_extra_layers in the first octave).
  std::int16_t octave = 0;
  std::int16_t layer = 0;
  /// Descriptor: 4x4 cells (row-major, rows along the keypoint's +v axis after rotation) x 8
  /// orientation bins, each 0..255.
  std::array<std::uint8_t, limits::kDescriptorLength> descriptor{};
};

/// Default-capacity keypoint list (limits::kMaxKeypoints; ~655 kB: create at init).
using KeypointVector = FixedVector<Keypoint, limits::kMaxKeypoints>;

/// What the last detect() did.
struct SiftStats {
  int octaves = 0;
  std::uint32_t extrema = 0;            ///< 3x3x3 extrema above the preliminary threshold
  std::uint32_t rejected_unstable = 0;  ///< refinement left the image or did not converge
  std::uint32_t rejected_contrast = 0;
  std::uint32_t rejected_edge = 0;
  std::uint32_t rejected_filter = 0;  ///< refused by the keypoint filter (setKeypointFilter)
  std::uint32_t keypoints = 0;        ///< in the output (incl. extra orientations)
  /// Keypoints that did not fit into the output's capacity; the weakest were the ones dropped.
  std::uint32_t overflow = 0;
  /// Work budget (SiftBudget): refined keypoints not described (beyond the describe budget),
  /// and octaves not searched because the deadline had passed.
  std::uint32_t budget_skipped_keypoints = 0;
  std::uint32_t budget_skipped_octaves = 0;
  /// Refined keypoints (after the filter) given orientations and descriptors.
  std::uint32_t described = 0;
};

/// Bounded work per frame (SiftDetector::setBudget). Off by default: every refined keypoint is
/// described and every octave searched.
struct SiftBudget {
  /// At most this many refined keypoints per frame get orientations and descriptors (each of
  /// their dominant orientations one descriptor); 0 = no limit. Within a DoG layer the largest
  /// |response| go first; a layer may use the budget left minus a reserve of
  /// max_described / (2 x layers) for each layer still to come, so coarse scales keep a share.
  int max_described = 0;
  /// With max_described: at most this many refined keypoints per frame are passed to the
  /// keypoint filter, the most promising first, the same shares per layer; 0 = no limit. The
  /// filter runs after each layer's search, until the layer's describe share has passed it.
  int max_filtered = 0;
  /// Monotonic time (ns, the clock of the PerfRegistry given to the constructor) after which the
  /// remaining octaves (the coarsest: largest scales, fewest pixels) are skipped, checked
  /// before each octave after the first, and a layer's remaining selected keypoints are not
  /// described, checked after each batch of kPendingBatch. 0 = no deadline; ignored without a
  /// clock.
  std::int64_t deadline_ns = 0;
};

/// Optional keypoint filter (SiftDetector::setKeypointFilter): called once per refined keypoint
/// that passed the contrast and edge tests, with u, v, scale, response, octave and layer set
/// (orientation and descriptor not yet computed). Returns false to drop the keypoint before its
/// orientations and descriptors are computed. Must not allocate.
using SiftKeypointFilter = bool (*)(void* context, const Keypoint& keypoint) noexcept;

class SiftDetector {
 public:
  /// Largest blur kernel radius supported (pixels); sizes the row scratch.
  static constexpr int kMaxKernelRadius = 64;
  static constexpr int kOrientationBins = 36;
  /// Descriptor sampling: at most this many samples per histogram cell and axis
  /// (SiftParams::descriptor_samples_per_cell; see sift.cpp); sizes the descriptor tables.
  static constexpr int kMaxSamplesPerCell = 3;
  static constexpr int kMaxDescGrid = (4 + 1) * kMaxSamplesPerCell;

  /// `perf` (optional, may be null) gets counters "sift.total", "sift.pyramid" (blurs and
  /// downsampling), "sift.extrema" (search, refinement, thresholds), "sift.orientation" and
  /// "sift.descriptor", one sample per frame each. Parameters are checked by detect().
  explicit SiftDetector(const SiftParams& params = SiftParams{},
                        PerfRegistry* perf = nullptr) noexcept;
  SiftDetector(const SiftDetector&) = delete;
  SiftDetector& operator=(const SiftDetector&) = delete;

  /// Checks a parameter set (the contract of each field above).
  [[nodiscard]] static Status checkParams(const SiftParams& params) noexcept;

  /// Finds keypoints of `image` and writes them to `out` (cleared first). The keypoint budget is
  /// min(out.capacity(), limits::kMaxKeypoints): when more are found the strongest |response|
  /// are kept and the rest counted in stats().overflow. Order: by octave and layer, then
  /// row-major (replacements after an overflow take the evicted slot). Errors: invalid
  /// parameters, empty image, image above the build's maximum (or above half of it with
  /// upsampling), image smaller than 16 x 16 px. No heap allocation.
  [[nodiscard]] Status detect(const GrayView& image, IVector<Keypoint>& out) noexcept;

  /// Installs (or, with nullptr, removes) the keypoint filter; `context` is passed to it. Off by
  /// default. A dropped keypoint costs no orientation or descriptor and is not in the output
  /// (nor in the overflow budget).
  void setKeypointFilter(SiftKeypointFilter filter, void* context) noexcept {
    filter_ = filter;
    filter_context_ = context;
  }

  /// Installs the work budget for the following detect() calls (SiftBudget{} = unbounded).
  /// Fails on a negative max_described.
  [[nodiscard]] Status setBudget(const SiftBudget& budget) noexcept;
  /// The clock given by the constructor's PerfRegistry (null without one).
  MonotonicClockFn clock() const noexcept { return clock_; }

  const SiftParams& params() const noexcept { return params_; }
  const SiftStats& stats() const noexcept { return stats_; }

  // Implementation details (public for the .cpp's free functions; not part of the contract).
  struct Octave;
  struct Timers {
    std::int64_t pyramid_ns = 0;
    std::int64_t extrema_ns = 0;
    std::int64_t orientation_ns = 0;
    std::int64_t descriptor_ns = 0;
  };

 private:
  static constexpr int kLevels = 4;  ///< ring of Gaussian levels G_{i-1} .. G_{i+2}
  /// Gaussian levels are stored as 8.8 fixed point (intensity x 256, rounded; 0 .. 65280):
  /// half the memory of float at 1/256 grey-level resolution, far below any threshold. All
  /// arithmetic is in float.
  using Pixel = std::uint16_t;
  static constexpr float kPixelScale = 256.0f;
  static constexpr std::size_t kRowScratch =
      static_cast<std::size_t>(2 * limits::kMaxImageWidth) + 2 * kMaxKernelRadius + 16;

  Pixel* level(int slot) noexcept { return levels_[static_cast<std::size_t>(slot)].data(); }
  void blur(const Pixel* src, Pixel* dst, int width, int height, float sigma) noexcept;
  struct Layer;
  /// `quota`: refined keypoints this layer may describe (with a describe budget).
  void detectLayer(int octave, int layer, int width, int height, int base_slot,
                   std::size_t quota, std::size_t filter_quota, IVector<Keypoint>& out) noexcept;
  void refine(Layer& layer, int x, int y, float v, IVector<Keypoint>& out) noexcept;
  void flushPending(Layer& layer, IVector<Keypoint>& out) noexcept;
  void queuePending(Layer& layer, const Keypoint& kp, const Pixel* gauss, float x, float y,
                    float sigma_oct, int cx, int cy, IVector<Keypoint>& out) noexcept;
  struct Deferred;
  /// Budget: filters (at most `filter_quota`) and describes (at most `quota`) the layer's
  /// deferred keypoints, by |response|.
  void flushDeferred(Layer& layer, std::size_t quota, std::size_t filter_quota,
                     IVector<Keypoint>& out) noexcept;
  static Keypoint keypointOf(const Deferred& d) noexcept;
  void addKeypoint(const Keypoint& kp, IVector<Keypoint>& out) noexcept;
  bool wouldKeep(float response, const IVector<Keypoint>& out) const noexcept;
  static std::size_t budget(const IVector<Keypoint>& out) noexcept;
  void siftDown(std::size_t i, const IVector<Keypoint>& out) noexcept;
  void describe(const Pixel* gauss, int width, int height, float x, float y, float sigma_oct,
                Keypoint& kp) const noexcept;
  int orientations(const Pixel* gauss, int width, int height, int x, int y, float sigma_oct,
                   float* angles_rad) noexcept;
  std::int64_t now() const noexcept;
  void initDescriptorTables() noexcept;

  SiftParams params_;
  SiftStats stats_;
  Timers timers_;
  MonotonicClockFn clock_ = nullptr;
  PerfCounter* perf_total_ = nullptr;
  PerfCounter* perf_pyramid_ = nullptr;
  PerfCounter* perf_extrema_ = nullptr;
  PerfCounter* perf_orientation_ = nullptr;
  PerfCounter* perf_descriptor_ = nullptr;
  /// Keypoints of the current layer that passed refinement (and the filter), waiting for their
  /// orientations and descriptors: processed kPendingBatch at a time (and at the end of each
  /// layer) so that the stage timers read the clock three times per batch, not per keypoint.
  /// Why: the profiling clock may be the thread CPU clock, a system call (~1.4 us on the
  /// development VM), and three reads per keypoint added ~1.6 ms to a profiled frame.
  static constexpr int kPendingBatch = 32;
  struct Pending {
    Keypoint kp;
    const Pixel* gauss;  ///< the Gaussian level nearest the refined scale
    float x, y;          ///< refined position, octave pixels
    float sigma_oct;     ///< refined scale, octave pixels
    int cx, cy;          ///< orientation window centre, octave pixels (clamped)
    int n_ori;
    float angles[kOrientationBins];
  };
  std::array<Pending, kPendingBatch> pending_{};
  int n_pending_ = 0;
  /// Budget: a layer's refined keypoints wait here until the layer is searched, then the most
  /// promising are filtered and described (flushDeferred). Unused without a describe budget.
  struct Deferred {
    float u, v, scale, response;  ///< the Keypoint's fields (input pixels)
    std::int16_t octave, layer;
    const Pixel* gauss;
    float x, y, sigma_oct;
    int cx, cy;
    bool selected;  ///< passed the filter within the layer's quotas
  };
  SiftBudget budget_{};
  std::size_t described_ = 0;  ///< detect(): refined keypoints described so far
  std::size_t filtered_ = 0;   ///< detect(): refined keypoints passed to the filter so far
  SiftKeypointFilter filter_ = nullptr;
  void* filter_context_ = nullptr;
  float octave_offset_ = 0.0f;  ///< detect(): input pixel of the current octave's pixel 0
  bool heap_built_ = false;     ///< overflow min-heap over `out` (by response) is valid
  static constexpr int kDescPatch = (kMaxDescGrid + 2) * (kMaxDescGrid + 2);  ///< + 1-sample border
  std::array<float, kDescPatch> desc_off_u_{};   ///< patch sample offset from the centre, samples
  std::array<float, kDescPatch> desc_off_v_{};   ///< (along the keypoint's +u and +v axes)
  std::array<float, kDescPatch> desc_weight_{};  ///< Gaussian weight, sigma d/2; 0 on the border

  // Large buffers last and NOT value-initialised (pages stay untouched until used).
  std::array<std::uint32_t, limits::kMaxKeypoints> heap_;
  FixedVector<Deferred, limits::kMaxKeypoints> deferred_;
  std::array<std::uint32_t, limits::kMaxKeypoints> deferred_order_;  ///< selection scratch
  std::array<float, kRowScratch> row_a_;
  std::array<float, kRowScratch> row_b_;
  /// Extremum scan: D rows y, y + 1 and two of the six 3-wide row extreme rows (detectLayer).
  std::array<std::array<float, limits::kMaxImageWidth>, 4> dog_rows_;
  std::array<std::uint8_t, limits::kMaxImageWidth + 64> mask_;  ///< extremum candidates
  /// x of the candidates of one row, then (overwritten in place) of its 3x3x3 extrema.
  std::array<std::uint16_t, limits::kMaxImageWidth> scan_x_;
  /// Orientation window with a one-pixel border, its gradient magnitudes, vote fractions and
  /// the two nearest bins (only the first (2r + 3)^2 entries are touched for radius r).
  static constexpr std::size_t kOriPatch = (2 * kMaxKernelRadius + 3) * (2 * kMaxKernelRadius + 3);
  std::array<Pixel, kOriPatch> ori_patch_;
  std::array<float, kOriPatch> ori_mag_;
  std::array<float, kOriPatch> ori_frac_;
  std::array<std::int32_t, kOriPatch> ori_bin0_;
  std::array<std::int32_t, kOriPatch> ori_bin1_;
  std::array<std::array<Pixel, limits::kMaxImagePixels>, kLevels> levels_;
};

}  // namespace signloc
