// `signloc map LOG --poses POSES.tum [--calib C] [--robot R] [--compare TRUE_MAP] -o MAP.yaml` —
// maps the signs "using the visual system itself" (paper §5.1): every camera frame of the log is
// run through the detector (SIFT -> perceptron -> corners -> NCC -> P3P); each P3P solution,
// composed with the robot's known pose at the frame's time (POSES, e.g. groundtruth.tum or a
// surveyed run) and the camera extrinsics (robot.yaml), is a candidate pose of a sign in the map.
//
// The signs are identical and unlabelled and P3P is ambiguous, so:
//   1. candidates that are not an upright sign (its y_E axis more than 0.25 rad from the map's
//      vertical) are dropped — the same geometric gate localize applies;
//   2. clustering: the candidate with the most detections agreeing within 0.5 m and 0.35 rad seeds
//      a sign; each detection contributes the ONE solution nearest the cluster (the consistent
//      ambiguity); the cluster's centre is re-estimated (median) and re-gathered twice; its
//      detections are removed and the next sign is sought, while a cluster has >= --min-detections;
//   3. robust average: members farther than 3 MAD from the median are dropped, the rest averaged
//      with weights 1 / range^2 (P3P's error grows with the range), yaw as a circular mean.
// calib.yaml / robot.yaml default to the files beside the log. --compare prints each true sign's
// error (position 3-D, yaw) against the nearest mapped one.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "replay_common.hpp"
#include "signloc/geometry/pose.hpp"
#include "signloc/platform/recording.hpp"
#include "tool.hpp"

namespace signloc::tool {

namespace {

constexpr double kPi = 3.14159265358979323846;

struct MapOptions {
  std::string log, poses, calib, robot, out, compare;
  std::string spec = kSourceDirSignSpec;
  std::string weights = kSourceDirPerceptron;
  int min_detections = 5;
  double cluster_radius_m = 0.5;
  double cluster_yaw_rad = 0.35;
};

struct Candidate {
  std::size_t detection = 0;  ///< index of the detection it came from
  double x_m = 0.0, y_m = 0.0, z_m = 0.0, yaw_rad = 0.0;
  double range_m = 0.0;  ///< camera to sign
  bool used = false;
};

bool near(const Candidate& c, const platform::MapSign& s, const MapOptions& o) {
  return std::hypot(c.x_m - s.x_m, c.y_m - s.y_m) <= o.cluster_radius_m &&
         std::fabs(wrapAngle(c.yaw_rad - s.yaw_rad)) <= o.cluster_yaw_rad;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

/// For each detection, its candidate nearest `centre` (among those near it).
std::vector<const Candidate*> gather(const std::vector<Candidate>& cands,
                                     const platform::MapSign& centre, const MapOptions& o) {
  std::vector<const Candidate*> best;
  for (const Candidate& c : cands) {
    if (c.used || !near(c, centre, o)) continue;
    const double d = std::hypot(c.x_m - centre.x_m, c.y_m - centre.y_m);
    if (!best.empty() && best.back()->detection == c.detection) {
      if (d < std::hypot(best.back()->x_m - centre.x_m, best.back()->y_m - centre.y_m))
        best.back() = &c;
    } else {
      best.push_back(&c);  // candidates are stored detection by detection
    }
  }
  return best;
}

platform::MapSign medianOf(const std::vector<const Candidate*>& m) {
  std::vector<double> x, y, z, dyaw;
  for (const Candidate* c : m) {
    x.push_back(c->x_m);
    y.push_back(c->y_m);
    z.push_back(c->z_m);
  }
  platform::MapSign s;
  s.x_m = median(x);
  s.y_m = median(y);
  s.z_m = median(z);
  const double ref = m.front()->yaw_rad;
  for (const Candidate* c : m) dyaw.push_back(wrapAngle(c->yaw_rad - ref));
  s.yaw_rad = wrapAngle(ref + median(dyaw));
  return s;
}

/// Robust weighted average of a cluster (see the file comment); *kept = members averaged.
platform::MapSign robustAverage(const std::vector<const Candidate*>& m, std::size_t* kept) {
  const platform::MapSign med = medianOf(m);
  std::vector<double> dist, dyaw;
  for (const Candidate* c : m) {
    dist.push_back(std::hypot(c->x_m - med.x_m, c->y_m - med.y_m, c->z_m - med.z_m));
    dyaw.push_back(std::fabs(wrapAngle(c->yaw_rad - med.yaw_rad)));
  }
  const double gate_m = std::max(0.02, 3.0 * 1.4826 * median(dist));
  const double gate_rad = std::max(0.01, 3.0 * 1.4826 * median(dyaw));
  double sw = 0.0, sx = 0.0, sy = 0.0, sz = 0.0, ss = 0.0, sc = 0.0;
  *kept = 0;
  for (std::size_t i = 0; i < m.size(); ++i) {
    if (dist[i] > gate_m || dyaw[i] > gate_rad) continue;
    const double w = 1.0 / std::max(0.25, m[i]->range_m * m[i]->range_m);
    sw += w;
    sx += w * m[i]->x_m;
    sy += w * m[i]->y_m;
    sz += w * m[i]->z_m;
    ss += w * std::sin(m[i]->yaw_rad);
    sc += w * std::cos(m[i]->yaw_rad);
    ++*kept;
  }
  if (*kept == 0) return med;
  platform::MapSign s;
  s.x_m = sx / sw;
  s.y_m = sy / sw;
  s.z_m = sz / sw;
  s.yaw_rad = std::atan2(ss, sc);
  return s;
}

int runMap(ToolContext& ctx, const MapOptions& o) {
  platform::RobotDescription robot;
  std::vector<platform::StampedPose> poses;
  const std::string robot_path = orBesideLog(o.robot, o.log, "robot.yaml");
  std::string err = platform::loadRobotDescription(robot_path, &robot);
  if (err.empty()) err = platform::loadTum(o.poses, &poses);
  if (err.empty() && poses.size() < 2) err = o.poses + ": fewer than two poses";
  platform::SignMap truth;
  if (err.empty() && !o.compare.empty()) err = platform::loadSignMap(o.compare, &truth);
  std::unique_ptr<Detector> detector;
  if (err.empty())
    detector =
        makeDetector(orBesideLog(o.calib, o.log, "calib.yaml"), o.spec, o.weights, ctx.perf, &err);
  platform::RecordingReader reader;
  if (err.empty()) {
    const platform::McapResult opened = reader.open(o.log);
    if (!opened.ok()) err = opened.error;
  }
  if (!err.empty()) {
    std::fprintf(stderr, "map: %s\n", err.c_str());
    return kExitBadInput;
  }
  const CameraExtrinsics extr = CameraExtrinsics::fromMounting(
      robot.camera_x_m, robot.camera_y_m, robot.camera_z_m, robot.camera_yaw_rad,
      robot.camera_pitch_rad, robot.camera_roll_rad);

  // ---- Candidates: every P3P solution of every detection, as a sign pose in the map.
  auto found = std::make_unique<FixedVector<Detection, limits::kMaxDetectionsPerFrame>>();
  std::vector<Candidate> cands;
  std::size_t frames = 0, detections = 0, outside = 0, tilted = 0;
  platform::RecordingEvent ev;
  while (reader.next(&ev)) {
    if (ev.kind != platform::RecordingEvent::Kind::kFrame) continue;
    ++frames;
    const double t_s = static_cast<double>(ev.stamp_ns) * 1e-9;
    if (t_s < poses.front().t_s || t_s > poses.back().t_s) {
      ++outside;  // no known robot pose at this time
      continue;
    }
    if (!detector->detect(ev.frame.view(), *found)) continue;
    const Pose2 robot_pose = sim::poseAt(poses, t_s);
    for (const Detection& d : *found) {
      bool any = false;
      // Upright signs only (the map's vertical is the robot's: T_MR turns about z).
      for (const SignInRobotFrame& e : uprightSignsInRobot(d, extr, &tilted)) {
        const Pose2 in_map = compose(robot_pose, Pose2{e.x_m, e.y_m, e.yaw_rad});
        Candidate cand;
        cand.detection = detections;
        cand.x_m = in_map.x_m;
        cand.y_m = in_map.y_m;
        cand.z_m = e.z_m;
        cand.yaw_rad = in_map.yaw_rad;
        cand.range_m = e.range_m;
        cands.push_back(cand);
        any = true;
      }
      if (any) ++detections;
    }
  }
  const std::vector<std::string> issues = reader.issues();
  for (const std::string& i : issues) std::fprintf(stderr, "map: warning: %s\n", i.c_str());

  // ---- Clustering (file comment).
  platform::SignMap out;
  std::vector<std::size_t> support;
  for (;;) {
    std::size_t best_count = 0;
    const Candidate* seed = nullptr;
    for (const Candidate& c : cands) {
      if (c.used) continue;
      platform::MapSign at{0, c.x_m, c.y_m, c.z_m, c.yaw_rad};
      const std::size_t n = gather(cands, at, o).size();
      if (n > best_count) {
        best_count = n;
        seed = &c;
      }
    }
    if (!seed || best_count < static_cast<std::size_t>(std::max(1, o.min_detections))) break;
    platform::MapSign centre{0, seed->x_m, seed->y_m, seed->z_m, seed->yaw_rad};
    std::vector<const Candidate*> members = gather(cands, centre, o);
    for (int it = 0; it < 2; ++it) {
      centre = medianOf(members);
      std::vector<const Candidate*> again = gather(cands, centre, o);
      if (again.empty()) break;
      members = again;
    }
    std::size_t kept = 0;
    platform::MapSign sign = robustAverage(members, &kept);
    sign.id = static_cast<int>(out.signs.size());
    out.signs.push_back(sign);
    support.push_back(kept);
    std::vector<bool> taken(detections, false);
    for (const Candidate* m : members) taken[m->detection] = true;
    for (Candidate& c : cands)
      if (taken[c.detection]) c.used = true;
  }

  err = platform::writeSignMap(o.out, out);
  if (!err.empty()) {
    std::fprintf(stderr, "map: %s\n", err.c_str());
    return kExitFailure;
  }
  std::printf(
      "map: %s: %zu frames, %zu sign detections (%zu P3P solutions kept, %zu not upright), %zu "
      "frames outside the poses' time span -> %zu signs\n",
      o.log.c_str(), frames, detections, cands.size(), tilted, outside, out.signs.size());
  for (std::size_t i = 0; i < out.signs.size(); ++i) {
    const platform::MapSign& s = out.signs[i];
    std::printf("  sign %zu: x %.3f m, y %.3f m, z %.3f m, yaw %.2f deg (%zu detections)\n", i,
                s.x_m, s.y_m, s.z_m, s.yaw_rad * 180.0 / kPi, support[i]);
  }
  int status = issues.empty() ? kExitOk : kExitFailure;
  if (!o.compare.empty()) {
    double worst_m = 0.0, worst_deg = 0.0;
    bool all = out.signs.size() == truth.signs.size();
    for (std::size_t i = 0; i < truth.signs.size(); ++i) {
      const platform::MapSign& t = truth.signs[i];
      const platform::MapSign* best = nullptr;
      for (const platform::MapSign& s : out.signs)
        if (!best || std::hypot(s.x_m - t.x_m, s.y_m - t.y_m) <
                         std::hypot(best->x_m - t.x_m, best->y_m - t.y_m))
          best = &s;
      if (!best || std::hypot(best->x_m - t.x_m, best->y_m - t.y_m) > 1.0) {
        std::printf(
            "  true sign %zu (%.2f, %.2f, %.2f m, %.1f deg): not mapped (no sign within 1 m)\n", i,
            t.x_m, t.y_m, t.z_m, t.yaw_rad * 180.0 / kPi);
        all = false;
        continue;
      }
      const double e_m = std::hypot(best->x_m - t.x_m, best->y_m - t.y_m, best->z_m - t.z_m);
      const double e_deg = std::fabs(wrapAngle(best->yaw_rad - t.yaw_rad)) * 180.0 / kPi;
      std::printf(
          "  true sign %zu (%.2f, %.2f, %.2f m, %.1f deg): mapped as sign %d, error %.3f "
          "m, %.2f deg\n",
          i, t.x_m, t.y_m, t.z_m, t.yaw_rad * 180.0 / kPi, best->id, e_m, e_deg);
      worst_m = std::max(worst_m, e_m);
      worst_deg = std::max(worst_deg, e_deg);
    }
    all = all && worst_m <= 0.05 && worst_deg <= 2.0;
    std::printf(
        "  against %s: %zu true, %zu mapped; worst %.3f m, %.2f deg (target 0.05 m, 2 "
        "deg): %s\n",
        o.compare.c_str(), truth.signs.size(), out.signs.size(), worst_m, worst_deg,
        all ? "met" : "NOT met");
  }
  std::printf("  wrote %s\n", o.out.c_str());
  return status;
}

}  // namespace

void registerMapCommand(CLI::App& app, ToolContext& ctx) {
  auto* cmd = app.add_subcommand(
      "map", "Map the signs from detections taken at known robot poses (writes map.yaml)");
  static MapOptions o;
  cmd->add_option("log", o.log, "Recording (.mcap)")->required();
  cmd->add_option("--poses", o.poses, "Robot poses (TUM), e.g. groundtruth.tum")->required();
  cmd->add_option("-o,--out", o.out, "Output map.yaml")->required();
  cmd->add_option("--calib", o.calib, "calib.yaml (default: beside LOG)");
  cmd->add_option("--robot", o.robot,
                  "robot.yaml, for the camera extrinsics (default: beside LOG)");
  cmd->add_option("--compare", o.compare, "A true map.yaml: print each sign's error against it");
  cmd->add_option("--min-detections", o.min_detections, "Fewest detections that make a sign")
      ->check(CLI::Range(1, 100000));
  cmd->add_option("--sign", o.spec, "Sign spec YAML");
  cmd->add_option("--weights", o.weights, "Perceptron weights file");
  cmd->callback([&ctx] { ctx.exit_code = runMap(ctx, o); });
}

}  // namespace signloc::tool
