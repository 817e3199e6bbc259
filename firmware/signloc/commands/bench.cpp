// `signloc bench <what>` — micro-benchmarks that print figures (never pass/fail on speed).
//
// A subcommand group: each benchmark is a sub-subcommand `bench <name>`. To add one, write
// `void registerBench<Name>Command(CLI::App& bench, ToolContext& ctx)` (e.g. in
// commands/bench_<name>.cpp), declare it in tool.hpp next to registerBenchPfCommand, and add it
// to kBenchCommands below.
//
// `bench pf`: the particle filter's full step (predict + correct + ESS + resample) on a
// synthetic scene, printed as nanoseconds per particle per step (median over the timed steps,
// so other load on a shared core inflates it less; mean and min are printed too).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <vector>

#include "signloc/filter/particle_filter.hpp"
#include "signloc/math/deterministic_math.hpp"
#include "signloc/platform/clock.hpp"
#include "tool.hpp"

namespace signloc::tool {

namespace {

struct PfBenchOptions {
  int particles = 2000;
  int steps = 200;
  int beacons = 5;
  int solutions = 4;
  double ess_fraction = 1.0;
  bool systematic = false;
  bool table = false;
  std::uint64_t seed = 1;
};

struct PfBenchResult {
  double ns_per_particle_step = 0.0;  ///< median step (robust against other load on the core)
  double mean_ns = 0.0;
  double min_ns = 0.0;
  std::uint64_t resamples = 0;
  std::size_t candidate_beacons = 0;
  std::uint64_t hash = 0;
};

// Synthetic scene: beacons on a ring of radius 6 m facing its centre; the robot drives a circle
// of radius 1 m inside it. Every beacon stays within max_range of the cloud, so each is a
// candidate for every particle (the full B x K cost is measured).
bool runPfBench(const PfBenchOptions& o, ParticleFilter& pf, PerfRegistry* perf,
                PfBenchResult* out) {
  ParticleFilterConfig cfg;
  cfg.num_particles = static_cast<std::size_t>(o.particles);
  cfg.seed = o.seed;
  cfg.resample_ess_fraction = o.ess_fraction;
  cfg.resample_method = o.systematic ? ResampleMethod::kSystematic : ResampleMethod::kMultinomial;
  cfg.likelihood_floor = 1e-6;
  if (Status s = pf.configure(cfg); !s) {
    std::fprintf(stderr, "bench pf: %s\n", s.message());
    return false;
  }
  pf.attachProfiling(perf);
  std::vector<Pose2> beacons(static_cast<std::size_t>(o.beacons));
  for (int b = 0; b < o.beacons; ++b) {
    const double a = det::kTwoPi * static_cast<double>(b) / static_cast<double>(o.beacons);
    double s;
    double c;
    det::detSinCos(a, &s, &c);
    beacons[static_cast<std::size_t>(b)] = Pose2{6.0 * c, 6.0 * s, det::wrapAngle(a + det::kPi)};
  }
  Pose2 truth{1.0, 0.0, det::kHalfPi};
  if (Status s = pf.initAtPose(truth, 0.3, 0.1); !s) {
    std::fprintf(stderr, "bench pf: %s\n", s.message());
    return false;
  }
  const double v = 0.5;
  const double w = 0.5;  // circle of radius 1 m
  const double dt = 0.05;
  const int warmup = 5;
  std::vector<std::int64_t> step_ns;
  step_ns.reserve(static_cast<std::size_t>(o.steps));
  PolarPose sol[4];
  for (int step = 0; step < warmup + o.steps; ++step) {
    double s;
    double c;
    det::detSinCos(truth.yaw_rad, &s, &c);
    truth.x_m += v * dt * c;
    truth.y_m += v * dt * s;
    truth.yaw_rad = det::wrapAngle(truth.yaw_rad + w * dt);
    // The detection: the beacon nearest to the robot's optical axis, with its true polar pose
    // plus mirror-like alternative solutions (prepared outside the timed step).
    std::size_t seen = 0;
    double best_view = 1e9;
    for (std::size_t b = 0; b < beacons.size(); ++b) {
      const PolarPose p = detPolarOf(truth, beacons[b]);
      const double view = std::fabs(det::wrapAngle(p.bearing_rad + det::kPi - p.heading_rad));
      if (view < best_view) best_view = view, seen = b;
    }
    const PolarPose p = detPolarOf(truth, beacons[seen]);
    sol[0] = p;
    sol[1] = PolarPose{p.range_m * 1.02, -p.bearing_rad, -p.heading_rad};
    sol[2] = PolarPose{p.range_m * 0.97, p.bearing_rad + 0.2, p.heading_rad - 0.3};
    sol[3] = PolarPose{p.range_m * 1.05, -p.bearing_rad - 0.1, -p.heading_rad + 0.2};

    const std::int64_t t0 = platform::monotonicNowNs();
    if (!pf.predictDt(v, w, dt, OdometrySource::kWheel)) return false;
    const auto r = pf.correct(Span<const Pose2>(beacons.data(), beacons.size()),
                              Span<const PolarPose>(sol, static_cast<std::size_t>(o.solutions)));
    if (!r) {
      std::fprintf(stderr, "bench pf: %s\n", r.status().message());
      return false;
    }
    (void)pf.resampleIfNeeded();
    const std::int64_t t1 = platform::monotonicNowNs();
    if (step >= warmup) step_ns.push_back(t1 - t0);
    out->candidate_beacons = r.value().candidate_beacons;
  }
  std::sort(step_ns.begin(), step_ns.end());
  const double per = 1.0 / static_cast<double>(o.particles);
  double sum = 0.0;
  for (std::int64_t t : step_ns) sum += static_cast<double>(t);
  out->ns_per_particle_step = static_cast<double>(step_ns[step_ns.size() / 2]) * per;
  out->mean_ns = sum / static_cast<double>(step_ns.size()) * per;
  out->min_ns = static_cast<double>(step_ns.front()) * per;
  out->resamples = pf.counters().resamples;
  out->hash = pf.stateHash();
  return true;
}

int runPf(ToolContext& ctx, const PfBenchOptions& o) {
  auto pf = std::make_unique<ParticleFilter>();
  std::printf(
      "bench pf: full step = predict + correct + ESS + resample (%s), %d beacons x %d "
      "solutions, %d steps\n",
      o.systematic ? "systematic" : "multinomial", o.beacons, o.solutions, o.steps);
  if (!o.table) {
    PfBenchResult r;
    if (!runPfBench(o, *pf, ctx.perf, &r)) return kExitFailure;
    std::printf(
        "particles %d  ns/particle/step %.1f  resamples %llu  candidate beacons %zu  "
        "state hash %016llx\n",
        o.particles, r.ns_per_particle_step, static_cast<unsigned long long>(r.resamples),
        r.candidate_beacons, static_cast<unsigned long long>(r.hash));
    return kExitOk;
  }
  static constexpr int kSizes[] = {500, 1000, 2000, 5000, 10000, 20000};
  std::printf("%10s %18s %10s %10s %14s %10s\n", "particles", "ns/particle/step", "mean", "min",
              "us/step", "resamples");
  for (int n : kSizes) {
    if (static_cast<std::size_t>(n) > limits::kMaxParticles) break;
    PfBenchOptions oi = o;
    oi.particles = n;
    PfBenchResult r;
    if (!runPfBench(oi, *pf, nullptr, &r)) return kExitFailure;
    std::printf("%10d %18.1f %10.1f %10.1f %14.1f %10llu\n", n, r.ns_per_particle_step, r.mean_ns,
                r.min_ns, r.ns_per_particle_step * static_cast<double>(n) * 1e-3,
                static_cast<unsigned long long>(r.resamples));
  }
  return kExitOk;
}

}  // namespace

void registerBenchPfCommand(CLI::App& bench, ToolContext& ctx) {
  auto* cmd = bench.add_subcommand("pf", "Particle filter full step: ns per particle per step");
  static PfBenchOptions o;
  cmd->add_option("--particles", o.particles, "Particles N")
      ->check(CLI::Range(1, static_cast<int>(limits::kMaxParticles)));
  cmd->add_option("--steps", o.steps, "Timed steps")->check(CLI::PositiveNumber);
  cmd->add_option("--beacons", o.beacons, "Beacons in the map")
      ->check(CLI::Range(1, static_cast<int>(limits::kMaxBeacons)));
  cmd->add_option("--solutions", o.solutions, "P3P solutions per detection")
      ->check(CLI::Range(1, static_cast<int>(limits::kMaxP3PSolutions)));
  cmd->add_option("--ess-fraction", o.ess_fraction,
                  "Resample when ESS < fraction * N (1 = practically every step)")
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_flag("--systematic", o.systematic, "Systematic instead of multinomial resampling");
  cmd->add_flag("--table", o.table, "Print a table for N = 500 .. 20000 (linearity)");
  cmd->add_option("--seed", o.seed, "RNG seed");
  cmd->callback([&ctx] { ctx.exit_code = runPf(ctx, o); });
}

void registerBenchCommand(CLI::App& app, ToolContext& ctx) {
  auto* bench = app.add_subcommand("bench", "Micro-benchmarks that print figures");
  bench->require_subcommand(1);
  static constexpr RegisterCommandFn kBenchCommands[] = {
      registerBenchPfCommand,
  };
  for (RegisterCommandFn add : kBenchCommands) add(*bench, ctx);
}

}  // namespace signloc::tool
