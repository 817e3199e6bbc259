// Offline sign SLAM: pose graph + max-mixture P3P factors + hypothesis tests per track
// (sign_slam.hpp, docs/slam.md).
#include "signloc/sim/sign_slam.hpp"

#include <Eigen/Core>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <limits>

#include "signloc/geometry/pose.hpp"

namespace signloc::sim {

namespace {

using Mat3 = Eigen::Matrix3d;
using Vec3 = Eigen::Vector3d;

/// A run of detections of one sign (consecutive frames, odometry frame).
struct Track {
  std::vector<std::size_t> members;  ///< observation indices, time order
  std::vector<int> solution;         ///< the solution each member joined with
  std::size_t last_keyframe = 0;
  std::size_t first_keyframe = 0;
  int sign = -1;
};

/// Relative motion between two keyframes and its information.
struct OdometryFactor {
  Vec3 delta;  ///< pose of j in i
  Vec3 info;   ///< diagonal information
};

/// Everything the optimiser looks at; copied per hypothesis.
struct GraphState {
  std::vector<Pose2> x;     ///< keyframes 0 .. size-1 in the graph
  std::vector<Pose2> sign;  ///< sign poses (x, y, yaw)
  Vec3 bias = Vec3::Zero(); ///< systematic odometry error (s, w, k): SignSlamConfig
  double range_bias = 0.0;  ///< q, 1/m: SignSlamConfig::obs_range_bias_per_m
};

struct Problem {
  const SignSlamConfig* cfg = nullptr;
  Pose2 start;
  std::vector<OdometryFactor> odo;  ///< odo[i]: keyframe i -> i+1
  const std::vector<SignObservation>* obs = nullptr;
  std::vector<Mat3> obs_info;     ///< per observation: information of (x, y, yaw) in the robot frame
  std::vector<int> obs_sign;      ///< per observation: sign index, -1 = not in the graph
  std::vector<Pose2> odometry;    ///< dead-reckoned keyframes
  bool estimate_bias = false;           ///< (s, w, k) are graph parameters (else held at zero)
  Vec3 bias_prior_info = Vec3::Zero();  ///< information of the zero-mean priors on (s, w, k)
  bool estimate_range_bias = false;     ///< q is a graph parameter (else held at its config value)
  double range_bias_prior_info = 0.0;   ///< information of q's prior about its config value
};

/// The motion of odometry step `f` corrected by the systematic error `bias` = (s, w, k).
Vec3 correctedDelta(const OdometryFactor& f, const Vec3& bias) {
  const Vec3& d = f.delta;
  return Vec3((1.0 + bias(0)) * d(0), (1.0 + bias(0)) * d(1), (1.0 + bias(1)) * d(2) + bias(2) * d(0));
}

/// d correctedDelta / d bias.
Mat3 correctedDeltaJacobian(const OdometryFactor& f) {
  const Vec3& d = f.delta;
  Mat3 J;
  J << d(0), 0.0, 0.0,  //
      d(1), 0.0, 0.0,   //
      0.0, d(2), d(0);
  return J;
}

Vec3 relative(const Pose2& a, const Pose2& b) {
  const double c = std::cos(a.yaw_rad), s = std::sin(a.yaw_rad);
  const double dx = b.x_m - a.x_m, dy = b.y_m - a.y_m;
  return Vec3(c * dx + s * dy, -s * dx + c * dy, wrapAngle(b.yaw_rad - a.yaw_rad));
}

/// Residual of "b seen from a is m" and its Jacobians w.r.t. a and b (x, y, yaw each).
void residualAndJacobians(const Pose2& a, const Pose2& b, const Vec3& m, Vec3* r, Mat3* Ja,
                          Mat3* Jb) {
  const double c = std::cos(a.yaw_rad), s = std::sin(a.yaw_rad);
  const double dx = b.x_m - a.x_m, dy = b.y_m - a.y_m;
  const Vec3 p = relative(a, b);
  *r = p - m;
  (*r)(2) = wrapAngle((*r)(2));
  *Ja << -c, -s, -s * dx + c * dy,  //
      s, -c, -c * dx - s * dy,      //
      0.0, 0.0, -1.0;
  *Jb << c, s, 0.0,  //
      -s, c, 0.0,    //
      0.0, 0.0, 1.0;
}

}  // namespace

Eigen::Matrix3d signObservationInformation(const SignSlamConfig& c, const SignObservation& o) {
  const double r = o.range_m, r2 = r * r;
  const double s_range = c.obs_sigma_range_m + c.obs_sigma_range_per_m2 * r2;
  const double s_bearing = c.obs_sigma_bearing_m + c.obs_sigma_bearing_per_m * r;
  const double s_yaw = c.obs_sigma_yaw_rad + c.obs_sigma_yaw_rad_per_m2 * r2;
  const SignInRobot& first = o.solutions.front();
  const double los = std::atan2(first.y_m, first.x_m);  // line of sight, robot frame
  Eigen::Matrix2d R;
  R << std::cos(los), -std::sin(los), std::sin(los), std::cos(los);
  const Eigen::Vector2d inv_var(1.0 / (s_range * s_range), 1.0 / (s_bearing * s_bearing));
  Mat3 info = Mat3::Zero();
  info.topLeftCorner<2, 2>() = R * inv_var.asDiagonal() * R.transpose();
  info(2, 2) = 1.0 / (s_yaw * s_yaw);
  return info;
}

namespace {

Vec3 asVec(const SignInRobot& s) { return Vec3(s.x_m, s.y_m, s.yaw_rad); }

/// Solution k of `o` with the range bias q taken out: its line of sight from the camera divided
/// by (1 + q r).
Vec3 unbiased(const SignObservation& o, std::size_t k, double q) {
  const SignInRobot& s = o.solutions[k];
  const double f = 1.0 / (1.0 + q * o.range_m);
  return Vec3(o.camera_x_m + f * (s.x_m - o.camera_x_m), o.camera_y_m + f * (s.y_m - o.camera_y_m),
              s.yaw_rad);
}

/// d unbiased / d q.
Vec3 unbiasedJacobian(const SignObservation& o, std::size_t k, double q) {
  const SignInRobot& s = o.solutions[k];
  const double d = 1.0 + q * o.range_m;
  const double f = -o.range_m / (d * d);
  return Vec3(f * (s.x_m - o.camera_x_m), f * (s.y_m - o.camera_y_m), 0.0);
}

/// The solution of observation `o` the sign explains best (max-mixture), its whitened residual.
int bestSolution(const Problem& P, std::size_t o, const Pose2& x, const Pose2& sign, double q,
                 double* whitened_sq) {
  const SignObservation& ob = (*P.obs)[o];
  const Vec3 pred = relative(x, sign);
  int best = 0;
  double best_sq = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < ob.solutions.size(); ++k) {
    Vec3 r = pred - unbiased(ob, k, q);
    r(2) = wrapAngle(r(2));
    const double sq = r.dot(P.obs_info[o] * r);
    if (sq < best_sq) {
      best_sq = sq;
      best = static_cast<int>(k);
    }
  }
  *whitened_sq = best_sq;
  return best;
}

double huberCost(double sq, double k) {
  const double e = std::sqrt(sq);
  return e <= k ? sq : 2.0 * k * e - k * k;
}

/// Total cost of the graph at `g` (odometry chi-square + robust observation costs).
double cost(const Problem& P, const GraphState& g) {
  double total = 0.0;
  for (std::size_t i = 0; i + 1 < g.x.size(); ++i) {
    Vec3 r = relative(g.x[i], g.x[i + 1]) - correctedDelta(P.odo[i], g.bias);
    r(2) = wrapAngle(r(2));
    total += r.cwiseProduct(r).dot(P.odo[i].info);
  }
  total += g.bias.cwiseProduct(g.bias).dot(P.bias_prior_info);
  if (P.estimate_range_bias) {
    const double dq = g.range_bias - P.cfg->obs_range_bias_per_m;
    total += P.range_bias_prior_info * dq * dq;
  }
  for (std::size_t o = 0; o < P.obs_sign.size(); ++o) {
    const int s = P.obs_sign[o];
    const std::size_t kf = (*P.obs)[o].keyframe;
    if (s < 0 || kf >= g.x.size()) continue;
    double sq = 0.0;
    (void)bestSolution(P, o, g.x[kf], g.sign[static_cast<std::size_t>(s)], g.range_bias, &sq);
    total += huberCost(sq, P.cfg->huber_k);
  }
  return total;
}

/// Index of the range bias q in the state: after the keyframes, signs and (s, w, k).
std::size_t rangeBiasIndex(const Problem& P, const GraphState& g) {
  return 3 * (g.x.size() + g.sign.size()) + (P.estimate_bias ? 3 : 0);
}

/// Normal equations at `g`; H is (3 n_x + 3 n_sign (+ 3) (+ 1)) square, the systematic odometry
/// error and then the range bias last when they are estimated.
void buildNormalEquations(const Problem& P, const GraphState& g, Eigen::SparseMatrix<double>* H,
                          Eigen::VectorXd* b) {
  const std::size_t nx = g.x.size();
  const std::size_t kb = 3 * (nx + g.sign.size());  // the bias block
  const std::size_t kq = rangeBiasIndex(P, g);  // the range bias
  const std::size_t n = kq + (P.estimate_range_bias ? 1 : 0);
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(9 * 9 * nx + 9 * 4 * P.obs_sign.size() + 12);
  b->setZero(static_cast<Eigen::Index>(n));
  auto addBlock = [&](std::size_t r0, std::size_t c0, const Mat3& m) {
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c)
        if (m(r, c) != 0.0)
          trip.emplace_back(static_cast<int>(r0) + r, static_cast<int>(c0) + c, m(r, c));
  };
  auto addFactor = [&](std::size_t ia, std::size_t ib, const Vec3& r, const Mat3& Ja,
                       const Mat3& Jb, const Mat3& W) {
    addBlock(ia, ia, Ja.transpose() * W * Ja);
    addBlock(ib, ib, Jb.transpose() * W * Jb);
    addBlock(ia, ib, Ja.transpose() * W * Jb);
    addBlock(ib, ia, Jb.transpose() * W * Ja);
    b->segment<3>(static_cast<Eigen::Index>(ia)) += Ja.transpose() * W * r;
    b->segment<3>(static_cast<Eigen::Index>(ib)) += Jb.transpose() * W * r;
  };
  // Prior: keyframe 0 is the start pose (defines the map frame).
  {
    Vec3 r(g.x[0].x_m - P.start.x_m, g.x[0].y_m - P.start.y_m,
           wrapAngle(g.x[0].yaw_rad - P.start.yaw_rad));
    const double w = 1e6;
    addBlock(0, 0, Mat3::Identity() * w);
    b->segment<3>(0) += w * r;
  }
  for (std::size_t i = 0; i + 1 < nx; ++i) {
    Vec3 r;
    Mat3 Ja, Jb;
    residualAndJacobians(g.x[i], g.x[i + 1], correctedDelta(P.odo[i], g.bias), &r, &Ja, &Jb);
    const Mat3 W = P.odo[i].info.asDiagonal();
    addFactor(3 * i, 3 * (i + 1), r, Ja, Jb, W);
    if (!P.estimate_bias) continue;
    const Mat3 Jk = -correctedDeltaJacobian(P.odo[i]);
    addBlock(kb, kb, Jk.transpose() * W * Jk);
    addBlock(3 * i, kb, Ja.transpose() * W * Jk);
    addBlock(kb, 3 * i, Jk.transpose() * W * Ja);
    addBlock(3 * (i + 1), kb, Jb.transpose() * W * Jk);
    addBlock(kb, 3 * (i + 1), Jk.transpose() * W * Jb);
    b->segment<3>(static_cast<Eigen::Index>(kb)) += Jk.transpose() * W * r;
  }
  if (P.estimate_bias) {
    addBlock(kb, kb, Mat3(P.bias_prior_info.asDiagonal()));
    b->segment<3>(static_cast<Eigen::Index>(kb)) += P.bias_prior_info.cwiseProduct(g.bias);
  }
  const auto iq = static_cast<Eigen::Index>(kq);
  double hqq = 0.0;  // H(q, q)
  if (P.estimate_range_bias) {
    hqq += P.range_bias_prior_info;
    (*b)(iq) += P.range_bias_prior_info * (g.range_bias - P.cfg->obs_range_bias_per_m);
  }
  for (std::size_t o = 0; o < P.obs_sign.size(); ++o) {
    const int s = P.obs_sign[o];
    const std::size_t kf = (*P.obs)[o].keyframe;
    if (s < 0 || kf >= nx) continue;
    const Pose2& sp = g.sign[static_cast<std::size_t>(s)];
    double sq = 0.0;
    const auto k = static_cast<std::size_t>(bestSolution(P, o, g.x[kf], sp, g.range_bias, &sq));
    Vec3 r;
    Mat3 Ja, Jb;
    residualAndJacobians(g.x[kf], sp, unbiased((*P.obs)[o], k, g.range_bias), &r, &Ja, &Jb);
    const double e = std::sqrt(sq);
    const double w = e <= P.cfg->huber_k ? 1.0 : P.cfg->huber_k / e;  // IRLS Huber weight
    const Mat3 W = w * P.obs_info[o];
    const std::size_t ia = 3 * kf, ib = 3 * (nx + static_cast<std::size_t>(s));
    addFactor(ia, ib, r, Ja, Jb, W);
    if (!P.estimate_range_bias) continue;
    const Vec3 Jq = -unbiasedJacobian((*P.obs)[o], k, g.range_bias);  // d r / d q
    const Vec3 WJq = W * Jq;
    hqq += Jq.dot(WJq);
    (*b)(iq) += WJq.dot(r);
    const Vec3 ha = Ja.transpose() * WJq, hb = Jb.transpose() * WJq;
    for (int c = 0; c < 3; ++c) {
      trip.emplace_back(static_cast<int>(ia) + c, static_cast<int>(kq), ha(c));
      trip.emplace_back(static_cast<int>(kq), static_cast<int>(ia) + c, ha(c));
      trip.emplace_back(static_cast<int>(ib) + c, static_cast<int>(kq), hb(c));
      trip.emplace_back(static_cast<int>(kq), static_cast<int>(ib) + c, hb(c));
    }
  }
  if (P.estimate_range_bias) trip.emplace_back(static_cast<int>(kq), static_cast<int>(kq), hqq);
  H->resize(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(n));
  H->setFromTriplets(trip.begin(), trip.end());
}

void applyStep(const Problem& P, GraphState* g, const Eigen::VectorXd& dx) {
  const std::size_t nx = g->x.size();
  for (std::size_t i = 0; i < nx + g->sign.size(); ++i) {
    Pose2& p = i < nx ? g->x[i] : g->sign[i - nx];
    p.x_m += dx(static_cast<Eigen::Index>(3 * i));
    p.y_m += dx(static_cast<Eigen::Index>(3 * i + 1));
    p.yaw_rad = wrapAngle(p.yaw_rad + dx(static_cast<Eigen::Index>(3 * i + 2)));
  }
  if (P.estimate_bias) g->bias += dx.segment<3>(static_cast<Eigen::Index>(3 * (nx + g->sign.size())));
  if (P.estimate_range_bias) g->range_bias += dx(static_cast<Eigen::Index>(rangeBiasIndex(P, *g)));
}

/// Gauss-Newton; returns the final cost (infinity when the system could not be solved).
double optimise(const Problem& P, GraphState* g, int iterations, std::size_t* solves) {
  Eigen::SparseMatrix<double> H;
  Eigen::VectorXd b;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt;
  for (int it = 0; it < iterations; ++it) {
    buildNormalEquations(P, *g, &H, &b);
    // A sign seen from one keyframe only has no yaw-free direction problem, but a tiny
    // damping keeps the system positive definite whatever the geometry.
    for (Eigen::Index i = 0; i < H.rows(); ++i) H.coeffRef(i, i) += 1e-9;
    ldlt.compute(H);
    ++*solves;
    if (ldlt.info() != Eigen::Success) return std::numeric_limits<double>::infinity();
    const Eigen::VectorXd dx = ldlt.solve(-b);
    if (!dx.allFinite()) return std::numeric_limits<double>::infinity();
    applyStep(P, g, dx);
    if (dx.lpNorm<Eigen::Infinity>() < 1e-7) break;
  }
  return cost(P, *g);
}

/// Keyframes up to `upto` (exclusive): new ones chained from the last one by odometry.
void extendKeyframes(const Problem& P, GraphState* g, std::size_t upto) {
  while (g->x.size() < upto) {
    const std::size_t i = g->x.size() - 1;
    const Vec3 d = correctedDelta(P.odo[i], g->bias);
    g->x.push_back(compose(g->x[i], Pose2{d(0), d(1), d(2)}));
  }
}

Pose2 signInMap(const Pose2& robot, const SignInRobot& s) {
  return compose(robot, Pose2{s.x_m, s.y_m, s.yaw_rad});
}

/// The track's sign pose in the map at the keyframes' estimates: circular/arith. mean.
Pose2 trackSign(const Problem& P, const Track& t, const GraphState& g) {
  double sx = 0.0, sy = 0.0, ss = 0.0, sc = 0.0;
  for (std::size_t m = 0; m < t.members.size(); ++m) {
    const SignObservation& o = (*P.obs)[t.members[m]];
    const Pose2 p = signInMap(g.x[o.keyframe], o.solutions[static_cast<std::size_t>(t.solution[m])]);
    sx += p.x_m;
    sy += p.y_m;
    ss += std::sin(p.yaw_rad);
    sc += std::cos(p.yaw_rad);
  }
  const double n = static_cast<double>(t.members.size());
  return Pose2{sx / n, sy / n, std::atan2(ss, sc)};
}

std::vector<Track> buildTracks(const Problem& P, const std::vector<double>& t_s) {
  const SignSlamConfig& c = *P.cfg;
  std::vector<Track> tracks;
  std::vector<Pose2> last;  // per track: its last member's sign in the odometry frame
  const auto& obs = *P.obs;
  for (std::size_t o = 0; o < obs.size(); ++o) {
    const SignObservation& ob = obs[o];
    int best_track = -1, best_sol = 0;
    double best_d = std::numeric_limits<double>::infinity();
    for (std::size_t t = 0; t < tracks.size(); ++t) {
      Track& tr = tracks[t];
      if (tr.last_keyframe == ob.keyframe) continue;  // one member per frame
      if (t_s[ob.keyframe] - t_s[tr.last_keyframe] > c.track_max_gap_s) continue;
      for (std::size_t k = 0; k < ob.solutions.size(); ++k) {
        const Pose2 p = signInMap(P.odometry[ob.keyframe], ob.solutions[k]);
        const double d = std::hypot(p.x_m - last[t].x_m, p.y_m - last[t].y_m);
        if (d <= c.track_radius_m &&
            std::fabs(wrapAngle(p.yaw_rad - last[t].yaw_rad)) <= c.track_yaw_rad && d < best_d) {
          best_d = d;
          best_track = static_cast<int>(t);
          best_sol = static_cast<int>(k);
        }
      }
    }
    if (best_track < 0) {
      Track tr;
      tr.first_keyframe = ob.keyframe;
      tracks.push_back(tr);
      last.push_back(Pose2{});
      best_track = static_cast<int>(tracks.size() - 1);
      best_sol = 0;  // solutions are sorted by the detector's p3 reprojection
    }
    Track& tr = tracks[static_cast<std::size_t>(best_track)];
    tr.members.push_back(o);
    tr.solution.push_back(best_sol);
    tr.last_keyframe = ob.keyframe;
    last[static_cast<std::size_t>(best_track)] =
        signInMap(P.odometry[ob.keyframe], ob.solutions[static_cast<std::size_t>(best_sol)]);
  }
  return tracks;
}

void chooseTrackSolutions(const Problem& P, Track* t) {
  std::vector<Pose2> poses;
  std::vector<SignObservation> members;
  for (std::size_t m : t->members) {
    members.push_back((*P.obs)[m]);
    poses.push_back(P.odometry[members.back().keyframe]);
  }
  t->solution = chooseTrackSolutions(*P.cfg, poses, members);
}

/// Attaches track `t` to sign `s` (or a new sign when s < 0) in `g`, initialising the new
/// keyframes (index >= graph_keyframes) by the rigid correction that brings the track onto the
/// sign; returns the sign index used.
int attach(Problem* P, const Track& t, int s, std::size_t graph_keyframes, GraphState* g) {
  extendKeyframes(*P, g, t.last_keyframe + 1);
  if (s < 0) {
    g->sign.push_back(trackSign(*P, t, *g));
    s = static_cast<int>(g->sign.size() - 1);
  } else if (t.first_keyframe >= graph_keyframes) {
    // Rigid correction C with C o trackSign = sign, applied to the keyframes not yet constrained.
    const Pose2 seen = trackSign(*P, t, *g);
    const Pose2 C = compose(g->sign[static_cast<std::size_t>(s)], inverse(seen));
    for (std::size_t i = graph_keyframes; i < g->x.size(); ++i) g->x[i] = compose(C, g->x[i]);
  }
  for (std::size_t m : t.members) P->obs_sign[m] = s;
  return s;
}

void detach(Problem* P, const Track& t) {
  for (std::size_t m : t.members) P->obs_sign[m] = -1;
}

}  // namespace

std::vector<int> chooseTrackSolutions(const SignSlamConfig& config,
                                      const std::vector<Pose2>& robot_poses,
                                      const std::vector<SignObservation>& detections) {
  const std::size_t n = std::min(robot_poses.size(), detections.size());
  std::vector<Mat3> info(n);
  std::vector<std::size_t> by_range(n);
  for (std::size_t m = 0; m < n; ++m) {
    info[m] = signObservationInformation(config, detections[m]);
    by_range[m] = m;
  }
  std::sort(by_range.begin(), by_range.end(), [&](std::size_t a, std::size_t b) {
    return detections[a].range_m < detections[b].range_m;
  });
  by_range.resize(std::min<std::size_t>(n, config.track_solution_candidates));
  double best_cost = std::numeric_limits<double>::infinity();
  std::vector<int> choice(n, 0), trial(n, 0);
  for (std::size_t c : by_range) {
    for (const SignInRobot& candidate : detections[c].solutions) {
      const Pose2 ref = signInMap(robot_poses[c], candidate);
      double total = 0.0;
      for (std::size_t m = 0; m < n; ++m) {
        const Vec3 pred = relative(robot_poses[m], ref);
        double best_sq = std::numeric_limits<double>::infinity();
        for (std::size_t k = 0; k < detections[m].solutions.size(); ++k) {
          Vec3 r = pred - asVec(detections[m].solutions[k]);
          r(2) = wrapAngle(r(2));
          const double sq = r.dot(info[m] * r);
          if (sq < best_sq) {
            best_sq = sq;
            trial[m] = static_cast<int>(k);
          }
        }
        total += std::min(best_sq, config.outlier_whitened_sq);
      }
      if (total < best_cost) {
        best_cost = total;
        choice = trial;
      }
    }
  }
  return choice;
}

void SignSlamConfig::scaleSigmas(double odometry, double observation) {
  odom_sigma_xy_per_sqrt_m *= odometry;
  odom_sigma_yaw_per_sqrt_m *= odometry;
  odom_sigma_yaw_per_sqrt_rad *= odometry;
  obs_sigma_range_m *= observation;
  obs_sigma_range_per_m2 *= observation;
  obs_sigma_bearing_m *= observation;
  obs_sigma_bearing_per_m *= observation;
  obs_sigma_yaw_rad *= observation;
  obs_sigma_yaw_rad_per_m2 *= observation;
}

void SignSlamConfig::estimateOdometryBias(double scale) {
  odom_scale_prior_sigma = 0.02 * scale;
  odom_turn_scale_prior_sigma = 0.03 * scale;
  odom_heading_per_m_prior_sigma = 0.02 * scale;
}

std::string runSignSlam(const std::vector<Pose2>& odometry, const std::vector<double>& keyframe_t_s,
                        const Pose2& start, const std::vector<SignObservation>& observations,
                        const SignSlamConfig& config, SignSlamResult* result,
                        const std::vector<double>& visual_s) {
  *result = SignSlamResult{};
  if (odometry.empty() || odometry.size() != keyframe_t_s.size())
    return "slam: no keyframes (or keyframe times do not match the poses)";
  if (!visual_s.empty() && visual_s.size() + 1 != odometry.size())
    return "slam: visual odometry seconds do not match the keyframe steps";
  for (const Pose2& p : odometry)
    if (!std::isfinite(p.x_m) || !std::isfinite(p.y_m) || !std::isfinite(p.yaw_rad))
      return "slam: a non-finite odometry pose";
  for (const SignObservation& o : observations) {
    if (o.keyframe >= odometry.size()) return "slam: an observation names no keyframe";
    if (o.solutions.empty()) return "slam: an observation without solutions";
    for (const SignInRobot& s : o.solutions)
      if (!std::isfinite(s.x_m) || !std::isfinite(s.y_m) || !std::isfinite(s.yaw_rad) ||
          !std::isfinite(o.range_m))
        return "slam: a non-finite sign observation";
  }
  Problem P;
  P.cfg = &config;
  P.start = start;
  P.obs = &observations;
  P.odometry = odometry;
  for (std::size_t i = 0; i + 1 < odometry.size(); ++i) {
    OdometryFactor f;
    f.delta = relative(odometry[i], odometry[i + 1]);
    const double d = std::hypot(f.delta(0), f.delta(1));
    const double turn = std::fabs(f.delta(2));
    double var_xy = config.odom_sigma_xy_per_sqrt_m * config.odom_sigma_xy_per_sqrt_m * d + 1e-6;
    double var_yaw =
        config.odom_sigma_yaw_per_sqrt_m * config.odom_sigma_yaw_per_sqrt_m * d +
        config.odom_sigma_yaw_per_sqrt_rad * config.odom_sigma_yaw_per_sqrt_rad * turn + 1e-8;
    const double t_vis = visual_s.empty() ? 0.0 : std::max(0.0, visual_s[i]);
    const double c = config.odom_visual_sigma_xy_per_sqrt_s, e = config.odom_visual_sigma_yaw_per_sqrt_s;
    var_xy += c * c * t_vis;
    var_yaw += e * e * t_vis;
    f.info = Vec3(1.0 / var_xy, 1.0 / var_xy, 1.0 / var_yaw);
    P.odo.push_back(f);
  }
  for (const SignObservation& o : observations) {
    P.obs_info.push_back(signObservationInformation(config, o));
  }
  P.obs_sign.assign(observations.size(), -1);
  {
    const double sigma[3] = {config.odom_scale_prior_sigma, config.odom_turn_scale_prior_sigma,
                             config.odom_heading_per_m_prior_sigma};
    for (int k = 0; k < 3; ++k) {
      P.estimate_bias = P.estimate_bias || sigma[k] > 0.0;
      P.bias_prior_info(k) = sigma[k] > 0.0 ? 1.0 / (sigma[k] * sigma[k]) : 1e12;  // 0: held
    }
    const double sq = config.obs_range_bias_prior_sigma_per_m;
    P.estimate_range_bias = sq > 0.0;
    P.range_bias_prior_info = P.estimate_range_bias ? 1.0 / (sq * sq) : 0.0;
  }

  std::vector<Track> tracks = buildTracks(P, keyframe_t_s);
  std::vector<Track> kept;
  for (Track& t : tracks) {
    if (t.members.size() >= config.min_track_detections) {
      chooseTrackSolutions(P, &t);
      kept.push_back(t);
    }
    else
      ++result->tracks_dropped;
  }
  std::sort(kept.begin(), kept.end(),
            [](const Track& a, const Track& b) { return a.last_keyframe < b.last_keyframe; });
  result->tracks = kept.size();

  GraphState g;
  g.x.push_back(start);
  g.range_bias = config.obs_range_bias_per_m;
  double current_cost = 0.0;
  for (Track& t : kept) {
    const std::size_t graph_keyframes = g.x.size();
    // Hypothesis: a new sign.
    GraphState best = g;
    int best_sign = attach(&P, t, -1, graph_keyframes, &best);
    double new_cost = optimise(P, &best, config.iterations, &result->optimisations);
    detach(&P, t);
    // Hypotheses: each compatible known sign.
    GraphState probe = g;
    extendKeyframes(P, &probe, t.last_keyframe + 1);
    const Pose2 seen = trackSign(P, t, probe);
    double best_known_cost = std::numeric_limits<double>::infinity();
    double second_known_cost = std::numeric_limits<double>::infinity();
    GraphState best_known;
    int known = -1;
    for (std::size_t s = 0; s < g.sign.size(); ++s) {
      const Pose2& sp = g.sign[s];
      if (std::hypot(sp.x_m - seen.x_m, sp.y_m - seen.y_m) > config.candidate_radius_m ||
          std::fabs(wrapAngle(sp.yaw_rad - seen.yaw_rad)) > config.candidate_yaw_rad)
        continue;
      GraphState h = g;
      attach(&P, t, static_cast<int>(s), graph_keyframes, &h);
      const double c = optimise(P, &h, config.iterations, &result->optimisations);
      detach(&P, t);
      if (c < best_known_cost) {
        second_known_cost = best_known_cost;
        best_known_cost = c;
        best_known = std::move(h);
        known = static_cast<int>(s);
      } else {
        second_known_cost = std::min(second_known_cost, c);
      }
    }
    TrackDecision dec;
    dec.t_s = keyframe_t_s[t.last_keyframe];
    dec.detections = t.members.size();
    dec.best_known = known;
    dec.cost_increase = best_known_cost - new_cost;
    // Two known signs both within the gate: the track cannot tell them apart (identical signs
    // facing the same way); it is left out of the graph rather than guessed.
    if (known >= 0 && second_known_cost - new_cost < config.association_gate) {
      dec.ambiguous = true;
      result->decisions.push_back(dec);
      ++result->tracks_ambiguous;
      continue;
    }
    if (known >= 0 && best_known_cost - new_cost < config.association_gate) {
      best = std::move(best_known);
      best_sign = known;
      new_cost = best_known_cost;
      ++result->loop_closures;
    }
    for (std::size_t m : t.members) P.obs_sign[m] = best_sign;
    t.sign = best_sign;
    dec.sign = best_sign;
    result->decisions.push_back(dec);
    g = std::move(best);
    current_cost = new_cost;
  }
  extendKeyframes(P, &g, odometry.size());

  // Two signs cannot stand within merge_radius_m of each other: such a pair is one sign seen
  // through two P3P solutions; the smaller joins the larger (its observations then use the
  // solution that fits, or are rejected as outliers below).
  {
    std::vector<std::size_t> n(g.sign.size(), 0);
    for (int s : P.obs_sign)
      if (s >= 0) ++n[static_cast<std::size_t>(s)];
    std::vector<int> into(g.sign.size(), -1);
    for (std::size_t a = 0; a < g.sign.size(); ++a)
      for (std::size_t b = a + 1; b < g.sign.size(); ++b) {
        if (into[a] >= 0 || into[b] >= 0) continue;
        if (std::hypot(g.sign[a].x_m - g.sign[b].x_m, g.sign[a].y_m - g.sign[b].y_m) >
            config.merge_radius_m)
          continue;
        const std::size_t small = n[a] < n[b] ? a : b, large = small == a ? b : a;
        into[small] = static_cast<int>(large);
        ++result->signs_merged;
      }
    for (int& s : P.obs_sign)
      if (s >= 0 && into[static_cast<std::size_t>(s)] >= 0) s = into[static_cast<std::size_t>(s)];
    for (Track& t : kept)
      if (t.sign >= 0 && into[static_cast<std::size_t>(t.sign)] >= 0)
        t.sign = into[static_cast<std::size_t>(t.sign)];
    if (result->signs_merged > 0)
      (void)optimise(P, &g, config.final_iterations, &result->optimisations);
  }
  // Outliers: an observation no solution of which the optimised graph explains.
  for (std::size_t o = 0; o < observations.size(); ++o) {
    const int s = P.obs_sign[o];
    if (s < 0) continue;
    double sq = 0.0;
    (void)bestSolution(P, o, g.x[observations[o].keyframe], g.sign[static_cast<std::size_t>(s)],
                       g.range_bias,
                       &sq);
    if (sq > config.outlier_whitened_sq) {
      P.obs_sign[o] = -1;
      ++result->outliers;
    }
  }

  // Signs with too few observations are phantoms: their observations leave the graph and the
  // remaining signs are renumbered.
  std::vector<std::size_t> count(g.sign.size(), 0);
  for (int s : P.obs_sign)
    if (s >= 0) ++count[static_cast<std::size_t>(s)];
  std::vector<int> renumber(g.sign.size(), -1);
  std::vector<Pose2> signs;
  for (std::size_t s = 0; s < g.sign.size(); ++s) {
    if (count[s] < config.min_sign_observations) {
      ++result->signs_dropped;
      continue;
    }
    renumber[s] = static_cast<int>(signs.size());
    signs.push_back(g.sign[s]);
  }
  for (int& s : P.obs_sign)
    if (s >= 0) s = renumber[static_cast<std::size_t>(s)];
  g.sign = signs;
  current_cost = optimise(P, &g, config.final_iterations, &result->optimisations);
  if (!std::isfinite(current_cost)) return "slam: the final optimisation failed";
  result->final_cost = current_cost;

  // Marginal covariances of the signs: columns of H^-1.
  Eigen::SparseMatrix<double> H;
  Eigen::VectorXd b;
  buildNormalEquations(P, g, &H, &b);
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(H);
  const std::size_t nx = g.x.size();
  result->odom_scale = g.bias(0);
  result->odom_turn_scale = g.bias(1);
  result->odom_heading_per_m = g.bias(2);
  if (P.estimate_bias && ldlt.info() == Eigen::Success) {
    double* sigma[3] = {&result->odom_scale_sigma, &result->odom_turn_scale_sigma,
                        &result->odom_heading_per_m_sigma};
    const auto kb = static_cast<Eigen::Index>(3 * (nx + g.sign.size()));
    for (int k = 0; k < 3; ++k) {
      Eigen::VectorXd e = Eigen::VectorXd::Zero(H.rows());
      e(kb + k) = 1.0;
      *sigma[k] = std::sqrt(std::max(0.0, ldlt.solve(e)(kb + k)));
    }
  }
  result->range_bias_per_m = g.range_bias;
  if (P.estimate_range_bias && ldlt.info() == Eigen::Success) {
    const auto kq = static_cast<Eigen::Index>(rangeBiasIndex(P, g));
    Eigen::VectorXd e = Eigen::VectorXd::Zero(H.rows());
    e(kq) = 1.0;
    result->range_bias_per_m_sigma = std::sqrt(std::max(0.0, ldlt.solve(e)(kq)));
  }
  result->signs.resize(g.sign.size());
  for (std::size_t s = 0; s < g.sign.size(); ++s) {
    SlamSign& out = result->signs[s];
    out.x_m = g.sign[s].x_m;
    out.y_m = g.sign[s].y_m;
    out.yaw_rad = g.sign[s].yaw_rad;
    if (ldlt.info() == Eigen::Success) {
      for (int c = 0; c < 3; ++c) {
        Eigen::VectorXd e = Eigen::VectorXd::Zero(H.rows());
        e(static_cast<Eigen::Index>(3 * (nx + s)) + c) = 1.0;
        const Eigen::VectorXd col = ldlt.solve(e);
        for (int r = 0; r < 3; ++r)
          out.covariance[3 * r + c] = col(static_cast<Eigen::Index>(3 * (nx + s)) + r);
      }
    }
  }
  // Height and counts: the observations' chosen solutions, weighted 1 / range^2.
  std::vector<double> zw(g.sign.size(), 0.0), zs(g.sign.size(), 0.0);
  for (std::size_t o = 0; o < observations.size(); ++o) {
    const int s = P.obs_sign[o];
    if (s < 0) continue;
    const auto si = static_cast<std::size_t>(s);
    double sq = 0.0;
    const int k = bestSolution(P, o, g.x[observations[o].keyframe], g.sign[si], g.range_bias, &sq);
    const double w = 1.0 / std::max(0.25, observations[o].range_m * observations[o].range_m);
    zs[si] += w * observations[o].solutions[static_cast<std::size_t>(k)].z_m;
    zw[si] += w;
    ++result->signs[si].observations;
  }
  for (const Track& t : kept)
    if (t.sign >= 0 && renumber[static_cast<std::size_t>(t.sign)] >= 0)
      ++result->signs[static_cast<std::size_t>(renumber[static_cast<std::size_t>(t.sign)])].tracks;
  for (std::size_t s = 0; s < g.sign.size(); ++s)
    result->signs[s].z_m = zw[s] > 0.0 ? zs[s] / zw[s] : 0.0;
  result->keyframes = g.x;
  return "";
}

}  // namespace signloc::sim
