// P3P accuracy and speed on the two seeded problem sets (tests/support/p3p_problems.hpp):
// (a) general and (b) sign. Prints, per set: ground-truth rate (some returned solution has
// rotation error < 1e-6 rad and relative translation error < 1e-6), mean number of solutions,
// empty-return rate, and the median time per solve. With OpenCV (SIGNLOC_WITH_OPENCV_BENCH and
// libopencv-dev), also cv::solveP3P (SOLVEPNP_P3P and SOLVEPNP_AP3P) on the first problems of the
// same sets, and the speed ratio.
//
//   build/host-release/benchmarks/bench_p3p [--problems N] [--opencv-problems M] [--seed S]
//                                           [--show-failures K]
//
// Timing: problems are solved in batches of 256 consecutive calls timed with steady_clock; the
// reported figure is the median over batches of (batch time / 256), which is robust against the
// other processes of a shared machine; the 10th percentile (p10) is printed too, as the figure an
// otherwise idle core gives. Generation and checking are outside the timed region.
#include <algorithm>
#include <array>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "p3p_problems.hpp"
#include "signloc/geometry/p3p.hpp"

#if defined(SIGNLOC_HAVE_OPENCV)
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#endif

namespace {

using signloc::CameraPose;
using signloc::test::P3PProblem;
using signloc::test::P3PProblemGenerator;

constexpr int kBatch = 256;

struct Options {
  long problems = 1000000;
  long opencv_problems = 100000;
  unsigned long long seed = 20261214ULL;
  int show_failures = 0;
};

struct Result {
  long problems = 0;
  long found = 0;
  long empty = 0;
  long solutions = 0;
  double median_ns = 0.0;
  double p10_ns = 0.0;  // 10th percentile: what an otherwise idle core gives on a shared machine
  // FNV-1a over every returned count and the bits of every solution's R and t, in problem
  // order: equal hashes = bit-identical output (across targets, builds or CPU dispatch).
  std::uint64_t hash = 1469598103934665603ULL;
  bool hashed = false;  // only signloc's runs hash their output (OpenCV's rows print "-")
};

std::uint64_t mixBits(std::uint64_t h, const void* data, std::size_t bytes) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < bytes; ++i) h = (h ^ p[i]) * 1099511628211ULL;
  return h;
}

double quantileOf(std::vector<double>& v, double q) {
  if (v.empty()) return 0.0;
  const std::size_t k = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
}

bool anyMatches(const P3PProblem& p, const CameraPose* sols, int n) {
  for (int i = 0; i < n; ++i)
    if (signloc::test::matchesGroundTruth(sols[i].R, sols[i].t, p)) return true;
  return false;
}

void printFailure(const char* set, long index, const P3PProblem& p, const CameraPose* sols, int n) {
  std::printf("  failure %s #%ld: %d solutions; truth t = (%.6g %.6g %.6g)\n", set, index, n,
              p.t.x(), p.t.y(), p.t.z());
  for (int i = 0; i < n; ++i)
    std::printf("    sol %d: rot err %.3g rad, rel t err %.3g\n", i,
                signloc::test::rotationError(sols[i].R, p.R),
                (sols[i].t - p.t).norm() / p.t.norm());
}

template <typename Make>
Result runSignloc(const char* set, const Options& opt, Make make) {
  P3PProblemGenerator gen(opt.seed);
  std::vector<P3PProblem> batch(kBatch);
  std::vector<std::array<CameraPose, 4>> sols(kBatch);
  std::vector<int> counts(kBatch);
  std::vector<double> batch_ns;
  batch_ns.reserve(static_cast<std::size_t>(opt.problems / kBatch + 1));
  Result r;
  r.hashed = true;
  int shown = 0;
  // Warm-up (caches, branch predictors, CPU frequency).
  for (int k = 0; k < kBatch; ++k) batch[static_cast<std::size_t>(k)] = make(gen);
  for (int w = 0; w < 20; ++w)
    for (int k = 0; k < kBatch; ++k)
      counts[static_cast<std::size_t>(k)] = signloc::solveP3P(
          batch[static_cast<std::size_t>(k)].bearings, batch[static_cast<std::size_t>(k)].points,
          sols[static_cast<std::size_t>(k)]);
  gen = P3PProblemGenerator(opt.seed);
  for (long done = 0; done < opt.problems;) {
    const int n = static_cast<int>(std::min<long>(kBatch, opt.problems - done));
    for (int k = 0; k < n; ++k) batch[static_cast<std::size_t>(k)] = make(gen);
    const auto t0 = std::chrono::steady_clock::now();
    for (int k = 0; k < n; ++k)
      counts[static_cast<std::size_t>(k)] = signloc::solveP3P(
          batch[static_cast<std::size_t>(k)].bearings, batch[static_cast<std::size_t>(k)].points,
          sols[static_cast<std::size_t>(k)]);
    const auto t1 = std::chrono::steady_clock::now();
    if (n == kBatch)
      batch_ns.push_back(
          static_cast<double>(
              std::chrono::duration_cast<std::chrono::nanoseconds>(t1 - t0).count()) /
          kBatch);
    for (int k = 0; k < n; ++k) {
      const P3PProblem& p = batch[static_cast<std::size_t>(k)];
      const int c = counts[static_cast<std::size_t>(k)];
      const bool ok = anyMatches(p, sols[static_cast<std::size_t>(k)].data(), c);
      r.found += ok ? 1 : 0;
      r.empty += c == 0 ? 1 : 0;
      r.solutions += c;
      r.hash = mixBits(r.hash, &c, sizeof c);
      for (int i = 0; i < c; ++i) {
        const CameraPose& pose = sols[static_cast<std::size_t>(k)][static_cast<std::size_t>(i)];
        r.hash = mixBits(r.hash, pose.R.data(), sizeof(double) * 9);
        r.hash = mixBits(r.hash, pose.t.data(), sizeof(double) * 3);
      }
      if (!ok && shown < opt.show_failures) {
        printFailure(set, done + k, p, sols[static_cast<std::size_t>(k)].data(), c);
        ++shown;
      }
    }
    r.problems += n;
    done += n;
  }
  r.median_ns = quantileOf(batch_ns, 0.5);
  r.p10_ns = quantileOf(batch_ns, 0.1);
  return r;
}

void printResult(const char* solver, const char* set, const Result& r) {
  const double np = static_cast<double>(r.problems);
  char hash[20] = "-";
  if (r.hashed)
    std::snprintf(hash, sizeof hash, "%016llx", static_cast<unsigned long long>(r.hash));
  std::printf(
      "%-22s %-8s problems %8ld  ground truth %9.5f %% (%ld missed)  mean solutions %.3f  "
      "empty %.5f %%  median %8.1f ns/solve (p10 %8.1f)  output hash %s\n",
      solver, set, r.problems, 100.0 * static_cast<double>(r.found) / np, r.problems - r.found,
      static_cast<double>(r.solutions) / np, 100.0 * static_cast<double>(r.empty) / np, r.median_ns,
      r.p10_ns, hash);
}

#if defined(SIGNLOC_HAVE_OPENCV)
// cv::solveP3P with normalised image coordinates (K = I, no distortion) from the same bearings.
template <typename Make>
Result runOpenCV(int flags, const Options& opt, Make make) {
  P3PProblemGenerator gen(opt.seed);
  const cv::Mat K = cv::Mat::eye(3, 3, CV_64F);
  const cv::Mat dist;
  std::vector<double> call_ns;
  call_ns.reserve(static_cast<std::size_t>(opt.opencv_problems));
  Result r;
  std::vector<cv::Point3d> obj(3);
  std::vector<cv::Point2d> img(3);
  std::vector<cv::Mat> rvecs, tvecs;
  for (long k = 0; k < opt.opencv_problems; ++k) {
    const P3PProblem p = make(gen);
    for (int i = 0; i < 3; ++i) {
      const auto& P = p.points[static_cast<std::size_t>(i)];
      const auto& f = p.bearings[static_cast<std::size_t>(i)];
      obj[static_cast<std::size_t>(i)] = cv::Point3d(P.x(), P.y(), P.z());
      img[static_cast<std::size_t>(i)] = cv::Point2d(f.x() / f.z(), f.y() / f.z());
    }
    const auto t0 = std::chrono::steady_clock::now();
    const int n = cv::solveP3P(obj, img, K, dist, rvecs, tvecs, flags);
    const auto t1 = std::chrono::steady_clock::now();
    call_ns.push_back(
        static_cast<double>(std::chrono::duration_cast<std::chrono::nanoseconds>(t1 - t0).count()));
    std::array<CameraPose, 4> sols;
    const int m = std::min(n, 4);
    for (int i = 0; i < m; ++i) {
      cv::Mat R;
      cv::Rodrigues(rvecs[static_cast<std::size_t>(i)], R);
      for (int a = 0; a < 3; ++a) {
        for (int b = 0; b < 3; ++b) sols[static_cast<std::size_t>(i)].R(a, b) = R.at<double>(a, b);
        sols[static_cast<std::size_t>(i)].t(a) = tvecs[static_cast<std::size_t>(i)].at<double>(a);
      }
    }
    const bool ok = anyMatches(p, sols.data(), m);
    r.found += ok ? 1 : 0;
    r.empty += n == 0 ? 1 : 0;
    r.solutions += n;
    ++r.problems;
  }
  r.median_ns = quantileOf(call_ns, 0.5);
  r.p10_ns = quantileOf(call_ns, 0.1);
  return r;
}
#endif

bool parse(int argc, char** argv, Options& opt) {
  for (int i = 1; i < argc; ++i) {
    const bool has_value = i + 1 < argc;
    if (std::strcmp(argv[i], "--problems") == 0 && has_value) {
      opt.problems = std::strtol(argv[++i], nullptr, 10);
    } else if (std::strcmp(argv[i], "--opencv-problems") == 0 && has_value) {
      opt.opencv_problems = std::strtol(argv[++i], nullptr, 10);
    } else if (std::strcmp(argv[i], "--seed") == 0 && has_value) {
      opt.seed = std::strtoull(argv[++i], nullptr, 10);
    } else if (std::strcmp(argv[i], "--show-failures") == 0 && has_value) {
      opt.show_failures = static_cast<int>(std::strtol(argv[++i], nullptr, 10));
    } else {
      std::fprintf(stderr,
                   "usage: bench_p3p [--problems N] [--opencv-problems M] [--seed S] "
                   "[--show-failures K]\n");
      return false;
    }
  }
  if (opt.problems <= 0 || opt.opencv_problems < 0) {
    std::fprintf(stderr, "bench_p3p: --problems must be > 0 and --opencv-problems >= 0\n");
    return false;
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  Options opt;
  if (!parse(argc, argv, opt)) return 2;
  std::printf(
      "bench_p3p: seed %llu, %ld problems per set (ground truth: rotation error < 1e-6 "
      "rad and relative translation error < 1e-6)\n",
      opt.seed, opt.problems);
  auto general = [](P3PProblemGenerator& g) { return g.general(); };
  auto sign = [](P3PProblemGenerator& g) { return g.sign(); };
  const Result sg = runSignloc("general", opt, general);
  printResult("signloc::solveP3P", "general", sg);
  const Result ss = runSignloc("sign", opt, sign);
  printResult("signloc::solveP3P", "sign", ss);
#if defined(SIGNLOC_HAVE_OPENCV)
  if (opt.opencv_problems > 0) {
    Options o = opt;
    o.opencv_problems = std::min(opt.opencv_problems, opt.problems);
    struct Flag {
      int flags;
      const char* name;
    };
    for (const Flag fl : {Flag{cv::SOLVEPNP_P3P, "cv::solveP3P P3P"},
                          Flag{cv::SOLVEPNP_AP3P, "cv::solveP3P AP3P"}}) {
      const Result cg = runOpenCV(fl.flags, o, general);
      printResult(fl.name, "general", cg);
      const Result cs = runOpenCV(fl.flags, o, sign);
      printResult(fl.name, "sign", cs);
      std::printf("%-22s speed ratio (OpenCV median / signloc median): general %.1fx, sign %.1fx\n",
                  fl.name, cg.median_ns / sg.median_ns, cs.median_ns / ss.median_ns);
    }
  }
#else
  std::printf(
      "(OpenCV comparison not built: configure with SIGNLOC_WITH_OPENCV_BENCH=ON and "
      "libopencv-dev installed)\n");
#endif
  return 0;
}
