// bench_sift — speed and quality of signloc's SIFT against OpenCV's on real photos.
//
//   build/host-release/benchmarks/bench_sift [--repeats N] [--data DIR] [--quick]
//       [--extra-layers N]   (SiftParams::first_octave_extra_layers, default 1)
//       [--contrast T]       (SiftParams::contrast_threshold, default 0.03)
//       [--ori-radius R]     (SiftParams::orientation_radius_sigmas, default 2.5)
//       [--ori-half-res-sigma S] (SiftParams::orientation_half_resolution_sigma, default 100 = off)
//       [--desc-samples N]   (SiftParams::descriptor_samples_per_cell, default 2)
//       [--decimation centred|every-second] (SiftParams::centred_decimation, default centred)
//       (the settings the detector's perceptron was trained with, trainedDetectorSiftParams():
//        --extra-layers 0 --contrast 0.04 --ori-radius 3 --desc-samples 3
//        --decimation every-second)
//       [--speed-only]       (skip the quality part)
//       [--quality-three]    (quality over aero1, board, graf1 only;
//                             default: all nine photos)
//
// Photos: Debian's opencv-doc sample images (/usr/share/doc/opencv-doc/examples/data, installed
// by scripts/setup; never committed), cropped to 4:3 and resized to 640x480 gray here. For each
// photo: median wall time of detect+describe on one thread for signloc and (if built with
// OpenCV) cv::SIFT::detectAndCompute with default parameters and cv::setNumThreads(1), in the
// same run, and the speed ratio. Quality, under known synthetic homographies (rotation, scale
// 0.5..2, viewpoint): repeatability = number of one-to-one point correspondences (a keypoint
// of one image and a keypoint of the other within 1.5 px of its projection, each keypoint used
// at most once, closest pairs first) in the region both images see; matching score = number of
// nearest-neighbour descriptor matches (Lowe ratio 0.8) that land within 1.5 px of the
// projection, each keypoint of the second image counted at most once. Both normalised by the
// smaller keypoint count in the common region, as in Mikolajczyk et al., "A comparison of affine
// region detectors" (IJCV 2005), whose correspondences are one-to-one. Many-to-one counts
// (every keypoint with any keypoint near its projection; they can exceed the smaller count, are
// capped at 1, and favour the denser detector) are printed second, for comparison.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

#include "signloc/features/sift.hpp"
#include "signloc/platform/clock.hpp"
#include "signloc/platform/image_io.hpp"

#ifdef SIGNLOC_HAVE_OPENCV
#include <opencv2/core.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/features2d.hpp>
#endif

namespace {

using signloc::platform::GrayImage;

constexpr int kW = 640;
constexpr int kH = 480;

struct Feature {
  double u, v;
  std::array<std::uint8_t, 128> d;
};

double nowMs() {
  return static_cast<double>(signloc::platform::monotonicNowNs()) * 1e-6;
}

/// CPU time of this thread: on a shared machine it is what the code costs, while wall time also
/// counts the time other processes held the core.
std::int64_t threadCpuNs() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}
double cpuMs() {
  return static_cast<double>(threadCpuNs()) * 1e-6;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

double sample(const GrayImage& img, double u, double v, bool* inside) {
  if (u < 0.0 || v < 0.0 || u > img.width - 1.0 || v > img.height - 1.0) {
    *inside = false;
    return 0.0;
  }
  *inside = true;
  const int x0 = std::min(static_cast<int>(u), img.width - 2);
  const int y0 = std::min(static_cast<int>(v), img.height - 2);
  const double fx = u - x0, fy = v - y0;
  const auto p = [&](int x, int y) {
    return static_cast<double>(img.pixels[static_cast<std::size_t>(y) * img.width + x]);
  };
  return (1 - fy) * ((1 - fx) * p(x0, y0) + fx * p(x0 + 1, y0)) +
         fy * ((1 - fx) * p(x0, y0 + 1) + fx * p(x0 + 1, y0 + 1));
}

/// Centre crop to 4:3, then resize to 640x480 (box-averaged when shrinking, bilinear otherwise).
GrayImage toVga(const GrayImage& src) {
  int cw = src.width, ch = src.height;
  if (cw * 3 > ch * 4)
    cw = ch * 4 / 3;
  else
    ch = cw * 3 / 4;
  const int x0 = (src.width - cw) / 2, y0 = (src.height - ch) / 2;
  GrayImage out{kW, kH, std::vector<std::uint8_t>(static_cast<std::size_t>(kW) * kH)};
  const double s = static_cast<double>(cw) / kW;
  const int taps = std::max(1, static_cast<int>(std::ceil(s)));
  for (int v = 0; v < kH; ++v)
    for (int u = 0; u < kW; ++u) {
      double sum = 0.0;
      int n = 0;
      for (int j = 0; j < taps; ++j)
        for (int i = 0; i < taps; ++i) {
          bool in = false;
          const double su = x0 + (u + (i + 0.5) / taps) * s - 0.5;
          const double sv = y0 + (v + (j + 0.5) / taps) * s - 0.5;
          const double val = sample(src, std::clamp(su, 0.0, src.width - 1.0),
                                    std::clamp(sv, 0.0, src.height - 1.0), &in);
          sum += val;
          ++n;
        }
      out.pixels[static_cast<std::size_t>(v) * kW + u] =
          static_cast<std::uint8_t>(std::lround(sum / n));
    }
  return out;
}

struct Homography {
  double h[9];
  bool apply(double u, double v, double* ou, double* ov) const {
    const double w = h[6] * u + h[7] * v + h[8];
    if (std::fabs(w) < 1e-12) return false;
    *ou = (h[0] * u + h[1] * v + h[2]) / w;
    *ov = (h[3] * u + h[4] * v + h[5]) / w;
    return true;
  }
  Homography inverse() const {
    const double* m = h;
    const double det = m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6]) +
                       m[2] * (m[3] * m[7] - m[4] * m[6]);
    Homography r{};
    r.h[0] = (m[4] * m[8] - m[5] * m[7]) / det;
    r.h[1] = (m[2] * m[7] - m[1] * m[8]) / det;
    r.h[2] = (m[1] * m[5] - m[2] * m[4]) / det;
    r.h[3] = (m[5] * m[6] - m[3] * m[8]) / det;
    r.h[4] = (m[0] * m[8] - m[2] * m[6]) / det;
    r.h[5] = (m[2] * m[3] - m[0] * m[5]) / det;
    r.h[6] = (m[3] * m[7] - m[4] * m[6]) / det;
    r.h[7] = (m[1] * m[6] - m[0] * m[7]) / det;
    r.h[8] = (m[0] * m[4] - m[1] * m[3]) / det;
    return r;
  }
};

Homography mul(const Homography& a, const Homography& b) {
  Homography r{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) r.h[i * 3 + j] += a.h[i * 3 + k] * b.h[k * 3 + j];
  return r;
}

/// Similarity about the image centre: rotate by deg, scale by s.
Homography similarity(double deg, double s) {
  const double a = deg * 3.14159265358979323846 / 180.0;
  const double c = s * std::cos(a), sn = s * std::sin(a);
  const double cx = (kW - 1) / 2.0, cy = (kH - 1) / 2.0;
  Homography t1{{1, 0, -cx, 0, 1, -cy, 0, 0, 1}};
  Homography r{{c, -sn, 0, sn, c, 0, 0, 0, 1}};
  Homography t2{{1, 0, cx, 0, 1, cy, 0, 0, 1}};
  return mul(t2, mul(r, t1));
}

/// A plane seen from a camera turned by `deg` about the vertical axis (viewpoint change).
Homography viewpoint(double deg) {
  const double a = deg * 3.14159265358979323846 / 180.0;
  const double f = 600.0, cx = (kW - 1) / 2.0, cy = (kH - 1) / 2.0;
  // H = K R K^-1 with R about the y axis, followed by a zoom-out so the view stays inside.
  const double c = std::cos(a), s = std::sin(a);
  Homography k{{f, 0, cx, 0, f, cy, 0, 0, 1}};
  Homography ki{{1 / f, 0, -cx / f, 0, 1 / f, -cy / f, 0, 0, 1}};
  Homography r{{c, 0, s, 0, 1, 0, -s, 0, c}};
  return mul(similarity(0, 0.8), mul(k, mul(r, ki)));
}

/// dst(p) = src(H^-1 p), bilinear; outside -> 0 (and outside the common region anyway).
GrayImage warp(const GrayImage& src, const Homography& h) {
  const Homography hi = h.inverse();
  GrayImage out{kW, kH, std::vector<std::uint8_t>(static_cast<std::size_t>(kW) * kH, 0)};
  for (int v = 0; v < kH; ++v)
    for (int u = 0; u < kW; ++u) {
      double su = 0, sv = 0;
      bool in = false;
      if (!hi.apply(u, v, &su, &sv)) continue;
      const double val = sample(src, su, sv, &in);
      if (in)
        out.pixels[static_cast<std::size_t>(v) * kW + u] =
            static_cast<std::uint8_t>(std::lround(val));
    }
  return out;
}

// ---- detectors ----------------------------------------------------------------------------

struct SignlocRunner {
  /// Stage counters (monotonic clock) only when asked: timing each keypoint's stages costs
  /// clock reads, so the speed figures come from an unprofiled detector.
  explicit SignlocRunner(const signloc::SiftParams& params, bool profiled = false)
      : perf(std::make_unique<signloc::PerfRegistry>(&signloc::platform::monotonicNowNs)),
        sift(std::make_unique<signloc::SiftDetector>(params, profiled ? perf.get() : nullptr)) {}
  std::unique_ptr<signloc::PerfRegistry> perf;
  std::unique_ptr<signloc::SiftDetector> sift;
  std::unique_ptr<signloc::KeypointVector> kps = std::make_unique<signloc::KeypointVector>();
  std::vector<Feature> run(const GrayImage& img) {
    if (!sift->detect(img.view(), *kps).isOk()) {
      std::fprintf(stderr, "signloc detect failed\n");
      std::exit(1);
    }
    std::vector<Feature> f;
    for (const auto& k : *kps) f.push_back({k.u, k.v, k.descriptor});
    return f;
  }
};

#ifdef SIGNLOC_HAVE_OPENCV
struct OpenCvRunner {
  cv::Ptr<cv::SIFT> sift = cv::SIFT::create();
  /// max_n > 0: keep only the max_n strongest keypoints (|DoG| response, the same measure
  /// signloc keeps on overflow), for a comparison at equal keypoint density.
  std::vector<Feature> run(const GrayImage& img, std::size_t max_n = 0) {
    cv::Mat m(img.height, img.width, CV_8UC1, const_cast<std::uint8_t*>(img.pixels.data()));
    std::vector<cv::KeyPoint> kps;
    cv::Mat desc;
    sift->detectAndCompute(m, cv::noArray(), kps, desc);
    std::vector<std::size_t> order(kps.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    if (max_n > 0 && max_n < kps.size()) {
      std::stable_sort(order.begin(), order.end(), [&kps](std::size_t a, std::size_t b) {
        return kps[a].response > kps[b].response;
      });
      order.resize(max_n);
    }
    std::vector<Feature> f(order.size());
    for (std::size_t n = 0; n < order.size(); ++n) {
      const std::size_t i = order[n];
      f[n].u = kps[i].pt.x;
      f[n].v = kps[i].pt.y;
      for (int j = 0; j < 128; ++j)
        f[n].d[static_cast<std::size_t>(j)] = static_cast<std::uint8_t>(
            std::clamp(std::lround(desc.at<float>(static_cast<int>(i), j)), 0L, 255L));
    }
    return f;
  }
};
#endif

// ---- quality --------------------------------------------------------------------------------

struct Quality {
  double repeatability = 0.0;       ///< one-to-one correspondences / smaller common count
  double matching_score = 0.0;      ///< correct matches, each second-image keypoint once
  double repeatability_many = 0.0;  ///< many-to-one, capped at 1
  double matching_many = 0.0;       ///< many-to-one, capped at 1
  std::size_t common = 0;
};

bool insideMargin(double u, double v) {
  return u >= 0 && v >= 0 && u <= kW - 1 && v <= kH - 1;
}

std::int32_t dist2(const Feature& a, const Feature& b) {
  std::int32_t s = 0;
  for (int i = 0; i < 128; ++i) {
    const std::int32_t d = static_cast<std::int32_t>(a.d[static_cast<std::size_t>(i)]) -
                           static_cast<std::int32_t>(b.d[static_cast<std::size_t>(i)]);
    s += d * d;
  }
  return s;
}

Quality evaluate(const std::vector<Feature>& a, const std::vector<Feature>& b,
                 const Homography& h) {
  const Homography hi = h.inverse();
  std::vector<std::size_t> ca, cb;  // keypoints in the common region
  std::vector<double> pu, pv;       // projections of a into b
  for (std::size_t i = 0; i < a.size(); ++i) {
    double u, v;
    if (h.apply(a[i].u, a[i].v, &u, &v) && insideMargin(u, v)) {
      ca.push_back(i);
      pu.push_back(u);
      pv.push_back(v);
    }
  }
  for (std::size_t j = 0; j < b.size(); ++j) {
    double u, v;
    if (hi.apply(b[j].u, b[j].v, &u, &v) && insideMargin(u, v)) cb.push_back(j);
  }
  Quality q;
  q.common = std::min(ca.size(), cb.size());
  if (q.common == 0) return q;
  constexpr double kTol2 = 1.5 * 1.5;
  // One-to-one correspondences: every pair within the tolerance, closest first, each keypoint
  // taken at most once (greedy bipartite matching, as vlbenchmarks does for repeatability).
  struct Pair {
    double d2;
    std::uint32_t n, j;
  };
  std::vector<Pair> pairs;
  for (std::size_t n = 0; n < ca.size(); ++n)
    for (std::size_t j : cb) {
      const double du = b[j].u - pu[n], dv = b[j].v - pv[n];
      const double d2 = du * du + dv * dv;
      if (d2 <= kTol2)
        pairs.push_back({d2, static_cast<std::uint32_t>(n), static_cast<std::uint32_t>(j)});
    }
  std::stable_sort(pairs.begin(), pairs.end(),
                   [](const Pair& x, const Pair& y) { return x.d2 < y.d2; });
  std::vector<char> used_a(ca.size(), 0), used_b(b.size(), 0), matched_b(b.size(), 0);
  std::size_t one_to_one = 0;
  for (const Pair& pr : pairs)
    if (!used_a[pr.n] && !used_b[pr.j]) {
      used_a[pr.n] = used_b[pr.j] = 1;
      ++one_to_one;
    }
  std::size_t repeated = 0, correct = 0, correct_distinct = 0;
  for (std::size_t n = 0; n < ca.size(); ++n) {
    bool rep = false;
    std::int32_t best = INT32_MAX, second = INT32_MAX;
    std::size_t best_j = 0;
    for (std::size_t j : cb) {
      const double du = b[j].u - pu[n], dv = b[j].v - pv[n];
      if (du * du + dv * dv <= kTol2) rep = true;
      const std::int32_t d = dist2(a[ca[n]], b[j]);
      if (d < best) {
        second = best;
        best = d;
        best_j = j;
      } else if (d < second) {
        second = d;
      }
    }
    if (rep) ++repeated;
    if (best != INT32_MAX &&
        static_cast<double>(best) < 0.64 * static_cast<double>(second)) {  // ratio 0.8
      const double du = b[best_j].u - pu[n], dv = b[best_j].v - pv[n];
      if (du * du + dv * dv <= kTol2) {
        ++correct;
        if (!matched_b[best_j]) {
          matched_b[best_j] = 1;
          ++correct_distinct;
        }
      }
    }
  }
  const double common = static_cast<double>(q.common);
  q.repeatability = static_cast<double>(one_to_one) / common;
  q.matching_score = static_cast<double>(correct_distinct) / common;
  q.repeatability_many = std::min(1.0, static_cast<double>(repeated) / common);
  q.matching_many = std::min(1.0, static_cast<double>(correct) / common);
  return q;
}

}  // namespace

int main(int argc, char** argv) {
  int repeats = 31;
  bool quick = false;
  bool speed_only = false;     // skip the quality part (for A/B timing runs)
  bool quality_three = false;  // quality over aero1, board, graf1 only
  signloc::SiftParams params;
  std::string dir = "/usr/share/doc/opencv-doc/examples/data";
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--repeats") && i + 1 < argc)
      repeats = std::max(1, std::atoi(argv[++i]));
    else if (!std::strcmp(argv[i], "--data") && i + 1 < argc)
      dir = argv[++i];
    else if (!std::strcmp(argv[i], "--quick"))
      quick = true;
    else if (!std::strcmp(argv[i], "--speed-only"))
      speed_only = true;
    else if (!std::strcmp(argv[i], "--quality-three"))
      quality_three = true;
    else if (!std::strcmp(argv[i], "--extra-layers") && i + 1 < argc)
      params.first_octave_extra_layers = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--contrast") && i + 1 < argc)
      params.contrast_threshold = static_cast<float>(std::atof(argv[++i]));
    else if (!std::strcmp(argv[i], "--ori-radius") && i + 1 < argc)
      params.orientation_radius_sigmas = static_cast<float>(std::atof(argv[++i]));
    else if (!std::strcmp(argv[i], "--ori-half-res-sigma") && i + 1 < argc)
      params.orientation_half_resolution_sigma = static_cast<float>(std::atof(argv[++i]));
    else if (!std::strcmp(argv[i], "--desc-samples") && i + 1 < argc)
      params.descriptor_samples_per_cell = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--decimation") && i + 1 < argc) {
      const char* v = argv[++i];
      if (std::strcmp(v, "centred") && std::strcmp(v, "every-second")) {
        std::fprintf(stderr, "bench_sift: --decimation is centred or every-second\n");
        return 2;
      }
      params.centred_decimation = !std::strcmp(v, "centred");
    } else {
      std::fprintf(stderr,
                   "usage: bench_sift [--repeats N] [--data DIR] [--quick] [--extra-layers N] "
                   "[--contrast T] [--ori-radius R] [--ori-half-res-sigma S]\n"
                   "                  [--desc-samples 2|3] [--decimation centred|every-second] "
                   "[--speed-only] [--quality-three]\n");
      return 2;
    }
  }
  const char* speed_names[] = {"aero1.jpg",    "aero3.jpg",  "board.jpg",
                               "building.jpg", "graf1.png",  "home.jpg",
                               "fruits.jpg",   "baboon.jpg", "box_in_scene.png"};
  const std::vector<const char*> quality_names =
      quality_three ? std::vector<const char*>{"aero1.jpg", "board.jpg", "graf1.png"}
                    : std::vector<const char*>(std::begin(speed_names), std::end(speed_names));
  std::printf("bench_sift: 640x480 gray photos from %s, one thread\n", dir.c_str());
#ifdef SIGNLOC_HAVE_OPENCV
  cv::setNumThreads(1);
  std::printf("OpenCV %s: cv::SIFT::create() defaults, cv::setNumThreads(1)\n", CV_VERSION);
  OpenCvRunner ocv;
#else
  std::printf(
      "OpenCV: not built in (configure with SIGNLOC_WITH_OPENCV_BENCH=ON and libopencv-dev)\n");
#endif
  if (!signloc::SiftDetector::checkParams(params).isOk()) {
    std::fprintf(stderr, "bench_sift: bad SIFT parameters\n");
    return 2;
  }
  std::printf(
      "signloc: first_octave_extra_layers = %d, contrast_threshold = %g, decimation = %s, "
      "orientation_radius_sigmas = %g, orientation_half_resolution_sigma = %g, "
      "descriptor_samples_per_cell = %d\n",
      params.first_octave_extra_layers, static_cast<double>(params.contrast_threshold),
      params.centred_decimation ? "centred" : "every-second",
      static_cast<double>(params.orientation_radius_sigmas),
      static_cast<double>(params.orientation_half_resolution_sigma),
      params.descriptor_samples_per_cell);
  SignlocRunner sl(params);
  SignlocRunner profiled(params, true);

  std::printf("\n== speed: detect + describe, median of %d (signloc) / %d (OpenCV) runs ==\n",
              repeats, std::max(3, repeats / 4));
  std::printf("(wall = elapsed time; cpu = this thread's CPU time, unaffected by other load)\n");
  std::printf("%-18s %8s %10s %8s %8s %10s %8s %8s %8s\n", "image", "sl_kp", "sl_wall_ms", "sl_cpu",
              "cv_kp", "cv_wall_ms", "cv_cpu", "ratio", "ratio_cpu");
  std::vector<double> all_sl, all_sl_cpu, all_sl_min, all_ratio, all_ratio_cpu, all_ratio_min;
  const auto minOf = [](const std::vector<double>& v) {
    return *std::min_element(v.begin(), v.end());
  };
  std::vector<GrayImage> vga_by_name;
  int loaded = 0;
  for (const char* name : speed_names) {
    GrayImage raw;
    std::string err;
    if (!signloc::platform::loadGrayImage(dir + "/" + name, raw, err, 8192, 8192)) {
      std::printf("%-18s skipped: %s\n", name, err.c_str());
      continue;
    }
    ++loaded;
    const GrayImage img = toVga(raw);
    std::vector<double> t_sl, c_sl;
    std::size_t n_sl = 0;
    for (int r = 0; r < repeats; ++r) {
      const double t0 = nowMs(), c0 = cpuMs();
      n_sl = sl.run(img).size();
      t_sl.push_back(nowMs() - t0);
      c_sl.push_back(cpuMs() - c0);
    }
    for (int r = 0; r < repeats; ++r) profiled.run(img);
    const double m_sl = median(t_sl);
    all_sl.push_back(m_sl);
    all_sl_cpu.push_back(median(c_sl));
    all_sl_min.push_back(minOf(c_sl));
#ifdef SIGNLOC_HAVE_OPENCV
    std::vector<double> t_cv, c_cv;
    std::size_t n_cv = 0;
    for (int r = 0; r < std::max(3, repeats / 4); ++r) {
      const double t0 = nowMs(), c0 = cpuMs();
      n_cv = ocv.run(img).size();
      t_cv.push_back(nowMs() - t0);
      c_cv.push_back(cpuMs() - c0);
    }
    const double m_cv = median(t_cv);
    all_ratio.push_back(m_cv / m_sl);
    all_ratio_cpu.push_back(median(c_cv) / median(c_sl));
    all_ratio_min.push_back(minOf(c_cv) / minOf(c_sl));
    std::printf("%-18s %8zu %10.2f %8.2f %8zu %10.2f %8.2f %7.1fx %7.1fx\n", name, n_sl, m_sl,
                median(c_sl), n_cv, m_cv, median(c_cv), m_cv / m_sl, median(c_cv) / median(c_sl));
#else
    std::printf("%-18s %8zu %10.2f %8.2f %8s %10s %8s %8s %8s\n", name, n_sl, m_sl, median(c_sl),
                "-", "-", "-", "-", "-");
#endif
    if (quick) break;
  }
  if (loaded == 0) {
    std::printf("no photos found in %s: apt-get install opencv-doc (scripts/setup)\n", dir.c_str());
    return 1;
  }
  std::printf("signloc median over photos: %.2f ms wall, %.2f ms cpu (target <= 4 ms)\n",
              median(all_sl), median(all_sl_cpu));
  std::printf("signloc fastest run (cpu), median over photos: %.2f ms (least disturbed by load)\n",
              median(all_sl_min));
  {
    static char report[8192];
    profiled.perf->writeReport(report, sizeof report);
    std::printf("signloc stages (separate profiled runs, wall clock, us per frame):\n%s", report);
  }
  if (!all_ratio.empty())
    std::printf(
        "speed ratio OpenCV/signloc: wall median %.1fx (min %.1fx), cpu median %.1fx (min "
        "%.1fx) (target >= 15x)\n",
        median(all_ratio), *std::min_element(all_ratio.begin(), all_ratio.end()),
        median(all_ratio_cpu), *std::min_element(all_ratio_cpu.begin(), all_ratio_cpu.end()));
  if (!all_ratio_min.empty())
    std::printf("speed ratio of the fastest runs (cpu): median %.1fx, min %.1fx\n",
                median(all_ratio_min), minOf(all_ratio_min));

  if (speed_only) return 0;
  struct Transform {
    const char* name;
    Homography h;
  };
  const Transform transforms[] = {
      {"rot 15deg", similarity(15, 1.0)}, {"rot 45deg", similarity(45, 1.0)},
      {"rot 90deg", similarity(90, 1.0)}, {"scale 0.5", similarity(0, 0.5)},
      {"scale 0.7", similarity(0, 0.7)},  {"scale 1.4", similarity(0, 1.4)},
      {"scale 2.0", similarity(0, 2.0)},  {"rot 30 + scale 0.8", similarity(30, 0.8)},
      {"view 30deg", viewpoint(30)},      {"view 50deg", viewpoint(50)},
  };
  // Quality sums per transform: [0] signloc, [1] OpenCV, [2] OpenCV at signloc's count (=n).
  struct Row {
    Quality q[3];
    int n = 0;
  };
  std::vector<Row> rows(sizeof transforms / sizeof transforms[0]);
  for (std::size_t ti = 0; ti < rows.size(); ++ti) {
    const Transform& t = transforms[ti];
    Row& row = rows[ti];
    for (const char* name : quality_names) {
      GrayImage raw;
      std::string err;
      if (!signloc::platform::loadGrayImage(dir + "/" + name, raw, err, 8192, 8192)) continue;
      const GrayImage a = toVga(raw);
      const GrayImage b = warp(a, t.h);
      const std::vector<Feature> fa = sl.run(a), fb = sl.run(b);
      Quality qs[3] = {evaluate(fa, fb, t.h), {}, {}};
#ifdef SIGNLOC_HAVE_OPENCV
      qs[1] = evaluate(ocv.run(a), ocv.run(b), t.h);
      qs[2] = evaluate(ocv.run(a, fa.size()), ocv.run(b, fb.size()), t.h);
#endif
      for (int k = 0; k < 3; ++k) {
        row.q[k].repeatability += qs[k].repeatability;
        row.q[k].matching_score += qs[k].matching_score;
        row.q[k].repeatability_many += qs[k].repeatability_many;
        row.q[k].matching_many += qs[k].matching_many;
      }
      ++row.n;
      if (quick) break;
    }
  }
  const auto printTable = [&](bool many) {
    const auto rep = [many](const Quality& q) {
      return many ? q.repeatability_many : q.repeatability;
    };
    const auto ms = [many](const Quality& q) { return many ? q.matching_many : q.matching_score; };
    std::printf("\n== quality under synthetic homographies (1.5 px; mean over %s; %s) ==\n",
                quick ? "aero1" : (quality_three ? "aero1, board, graf1" : "all nine photos"),
                many ? "MANY-TO-ONE counts, capped at 1" : "one-to-one correspondences");
    std::printf(
        "(cv_*=n: OpenCV keeping only its n strongest keypoints, n = signloc's count on each "
        "image,\n the same keypoint density)\n");
    std::printf("%-20s %8s %8s %8s %8s %8s %8s   %8s %8s %8s %8s\n", "transform", "sl_rep",
                "cv_rep", "d_rep", "sl_ms", "cv_ms", "d_ms", "cv_rep=n", "d_rep=n", "cv_ms=n",
                "d_ms=n");
#ifdef SIGNLOC_HAVE_OPENCV
    int worst_rep_ok = 1, worst_ms_ok = 1, worst_rep_eq_ok = 1, worst_ms_eq_ok = 1;
    double sum_drep = 0, sum_dms = 0;
    int n_t = 0;
#endif
    for (std::size_t ti = 0; ti < rows.size(); ++ti) {
      const Row& row = rows[ti];
      if (row.n == 0) continue;
      const double inv = 1.0 / row.n;
      const double rep_sl = rep(row.q[0]) * inv, ms_sl = ms(row.q[0]) * inv;
#ifdef SIGNLOC_HAVE_OPENCV
      const double rep_cv = rep(row.q[1]) * inv, ms_cv = ms(row.q[1]) * inv;
      const double rep_cv_eq = rep(row.q[2]) * inv, ms_cv_eq = ms(row.q[2]) * inv;
      std::printf("%-20s %8.3f %8.3f %+8.3f %8.3f %8.3f %+8.3f   %8.3f %+8.3f %8.3f %+8.3f\n",
                  transforms[ti].name, rep_sl, rep_cv, rep_sl - rep_cv, ms_sl, ms_cv, ms_sl - ms_cv,
                  rep_cv_eq, rep_sl - rep_cv_eq, ms_cv_eq, ms_sl - ms_cv_eq);
      if (rep_sl < rep_cv_eq - 0.05) worst_rep_eq_ok = 0;
      if (ms_sl < ms_cv_eq - 0.05) worst_ms_eq_ok = 0;
      if (rep_sl < rep_cv - 0.05) worst_rep_ok = 0;
      if (ms_sl < ms_cv - 0.05) worst_ms_ok = 0;
      sum_drep += rep_sl - rep_cv;
      sum_dms += ms_sl - ms_cv;
      ++n_t;
#else
      std::printf("%-20s %8.3f %8s %8s %8.3f %8s %8s\n", transforms[ti].name, rep_sl, "-", "-",
                  ms_sl, "-", "-");
#endif
    }
#ifdef SIGNLOC_HAVE_OPENCV
    std::printf("mean difference signloc - OpenCV: repeatability %+.3f, matching score %+.3f\n",
                sum_drep / std::max(1, n_t), sum_dms / std::max(1, n_t));
    std::printf("repeatability within 0.05 of OpenCV (or better) at every transform: %s\n",
                worst_rep_ok ? "yes" : "NO");
    std::printf("matching score within 0.05 of OpenCV (or better) at every transform: %s\n",
                worst_ms_ok ? "yes" : "NO");
    std::printf(
        "at equal keypoint counts (=n): repeatability within 0.05 everywhere: %s, matching "
        "score: %s\n",
        worst_rep_eq_ok ? "yes" : "NO", worst_ms_eq_ok ? "yes" : "NO");
#endif
  };
  printTable(false);
  printTable(true);
  return 0;
}
