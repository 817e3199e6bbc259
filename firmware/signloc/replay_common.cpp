#include "replay_common.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "signloc/geometry/pose.hpp"

namespace signloc::tool {

std::vector<SignInRobotFrame> uprightSignsInRobot(const Detection& detection,
                                                  const CameraExtrinsics& extrinsics,
                                                  std::size_t* not_upright) {
  std::vector<SignInRobotFrame> out;
  for (int k = 0; k < detection.pose.count; ++k) {
    const PoseSolution& p = detection.pose.solutions[static_cast<std::size_t>(k)];
    RigidTransform T_CE;
    T_CE.R = p.R;
    T_CE.t = p.t;
    const RigidTransform T_RE = extrinsics.robot_from_camera * T_CE;
    if (!(std::acos(std::clamp(T_RE.R(2, 1), -1.0, 1.0)) <= 0.25)) {
      ++*not_upright;
      continue;
    }
    out.push_back({T_RE.t.x(), T_RE.t.y(), T_RE.t.z(), std::atan2(T_RE.R(1, 2), T_RE.R(0, 2)),
                   p.t.norm()});
  }
  return out;
}

std::string besideLog(const std::string& log, const char* name) {
  return (std::filesystem::path(log).parent_path() / name).string();
}

std::string orBesideLog(const std::string& path, const std::string& log, const char* name) {
  return path.empty() ? besideLog(log, name) : path;
}

std::string makeOutputDir(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  return ec ? dir + ": cannot create the output directory: " + ec.message() : std::string();
}

std::string writeControlPointErrors(const std::string& path,
                                    const std::vector<platform::ControlPointRecord>& points,
                                    const std::vector<ErrorColumn>& columns) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) return path + ": cannot create";
  std::fprintf(f, "name,t");
  for (const ErrorColumn& c : columns) std::fprintf(f, ",%s", c.name.c_str());
  std::fprintf(f, "\n");
  for (std::size_t i = 0; i < points.size(); ++i) {
    std::fprintf(f, "%s,%.3f", points[i].name.c_str(), points[i].t_s);
    for (const ErrorColumn& c : columns) std::fprintf(f, ",%.4f", c.error_m[i]);
    std::fprintf(f, "\n");
  }
  return std::fclose(f) == 0 ? std::string() : path + ": write failed";
}

void printControlPointErrors(const std::vector<platform::ControlPointRecord>& points,
                             const std::vector<ErrorColumn>& columns) {
  std::printf("  %-6s %9s", "point", "t_s");
  for (const ErrorColumn& c : columns) std::printf(" %18s", c.name.c_str());
  std::printf("\n");
  for (std::size_t i = 0; i < points.size(); ++i) {
    std::printf("  %-6s %9.2f", points[i].name.c_str(), points[i].t_s);
    for (const ErrorColumn& c : columns) std::printf(" %18.3f", c.error_m[i]);
    std::printf("\n");
  }
}

sim::ErrorSeries errorSeries(const std::string& label, const std::string& colour,
                             const std::vector<platform::ControlPointRecord>& points,
                             const std::vector<double>& error_m) {
  sim::ErrorSeries s{label, colour, {}, error_m, {}};
  for (const platform::ControlPointRecord& c : points) {
    s.t_s.push_back(c.t_s);
    s.names.push_back(c.name);
  }
  return s;
}

void checkDetection(const std::vector<Pose2>& beacons, const PolarPose* solutions,
                    std::size_t count, const Pose2& truth, DetectionCheck* out) {
  double best = 1e300;
  out->solutions = count;
  for (std::size_t j = 0; j < beacons.size(); ++j) {
    const PolarPose tp = toPolar(compose(inverse(beacons[j]), truth));
    for (std::size_t k = 0; k < count; ++k) {
      const double dr = solutions[k].range_m - tp.range_m;
      const double db = wrapAngle(solutions[k].bearing_rad - tp.bearing_rad);
      const double dh = wrapAngle(solutions[k].heading_rad - tp.heading_rad);
      // Nearest in units of the filter's default sigmas (0.2 m, 0.1 rad, 0.1 rad).
      const double q = dr * dr / 0.04 + db * db / 0.01 + dh * dh / 0.01;
      if (q < best) {
        best = q;
        out->sign = static_cast<int>(j);
        out->range_m = tp.range_m;
        out->best_solution = static_cast<int>(k);
        out->dr_m = dr;
        out->dbearing_rad = db;
        out->dheading_rad = dh;
      }
    }
  }
}

std::string writeDetectionChecks(const std::string& path, const std::vector<DetectionCheck>& rows) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) return path + ": cannot create";
  std::fprintf(f,
               "t,sign,range_m,solutions,best_solution,dr_m,dbearing_rad,dheading_rad,"
               "error_before_m,error_after_m\n");
  for (const DetectionCheck& r : rows)
    std::fprintf(f, "%.3f,%d,%.3f,%zu,%d,%.4f,%.4f,%.4f,%.3f,%.3f\n", r.t_s, r.sign, r.range_m,
                 r.solutions, r.best_solution, r.dr_m, r.dbearing_rad, r.dheading_rad,
                 r.error_before_m, r.error_after_m);
  return std::fclose(f) == 0 ? std::string() : path + ": write failed";
}

KidnapRecovery kidnapRecovery(const std::vector<platform::StampedPose>& truth,
                              const std::vector<platform::StampedPose>& trajectory,
                              const std::vector<DetectionCheck>& detections, double threshold_m) {
  KidnapRecovery r;
  for (std::size_t i = 1; i < truth.size() && !r.kidnapped; ++i) {
    const double dt = truth[i].t_s - truth[i - 1].t_s;
    const double d = std::hypot(truth[i].pose.x_m - truth[i - 1].pose.x_m,
                                truth[i].pose.y_m - truth[i - 1].pose.y_m);
    if (dt > 0.0 && d > 5.0 * dt) {
      r.kidnapped = true;
      r.t_s = truth[i].t_s;
      r.jump_m = d;
    }
  }
  if (!r.kidnapped) return r;
  // The last time the trajectory was off by threshold_m or more.
  double last_bad_t_s = r.t_s;
  for (const platform::StampedPose& p : trajectory) {
    if (p.t_s < r.t_s) continue;
    const Pose2 g = sim::poseAt(truth, p.t_s);
    if (std::hypot(p.pose.x_m - g.x_m, p.pose.y_m - g.y_m) >= threshold_m) last_bad_t_s = p.t_s;
  }
  int n = 0;
  for (const DetectionCheck& c : detections) {
    if (c.t_s < r.t_s) continue;
    ++n;
    if (r.detections < 0 && c.error_after_m < threshold_m) {
      r.detections = n;
      r.recovered_t_s = c.t_s;
    }
    if (r.stable_detections < 0 && c.t_s >= last_bad_t_s && c.error_after_m < threshold_m) {
      r.stable_detections = n;
      r.stable_t_s = c.t_s;
    }
  }
  return r;
}

}  // namespace signloc::tool
