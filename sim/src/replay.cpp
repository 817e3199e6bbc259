// Dead reckoning, control-point errors and SVG plots (see replay.hpp).
#include "signloc/sim/replay.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <sstream>

namespace signloc::sim {

namespace {

constexpr double kPi = 3.14159265358979323846;

std::string xmlEscape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '&')
      out += "&amp;";
    else if (c == '<')
      out += "&lt;";
    else if (c == '>')
      out += "&gt;";
    else if (c == '"')
      out += "&quot;";
    else
      out += c;
  }
  return out;
}

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", v);
  return buf;
}

/// A "nice" tick step (1, 2, 5 x 10^k) giving at most ~max_ticks ticks over `span`.
double niceStep(double span, int max_ticks) {
  if (!(span > 0.0)) return 1.0;
  const double raw = span / max_ticks;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * p >= raw) return m * p;
  return 10.0 * p;
}

std::string saveText(const std::string& path, const std::string& text) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) return path + ": cannot create: " + std::strerror(errno);
  const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  if (std::fclose(f) != 0 || !ok) return path + ": write failed: " + std::strerror(errno);
  return "";
}

struct Box {
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  void add(double x, double y) {
    if (!std::isfinite(x) || !std::isfinite(y)) return;
    x0 = std::min(x0, x);
    x1 = std::max(x1, x);
    y0 = std::min(y0, y);
    y1 = std::max(y1, y);
  }
  bool valid() const { return x0 <= x1 && y0 <= y1; }
};

}  // namespace

Pose2 advanceDeadReckoning(const Pose2& pose, const platform::WheelTicks& from,
                           const platform::WheelTicks& to,
                           const platform::RobotDescription& robot) {
  const double per_tick = 2.0 * kPi / static_cast<double>(robot.ticks_per_revolution);
  const double dl =
      static_cast<double>(to.left_ticks - from.left_ticks) * per_tick * robot.wheel_radius_left_m;
  const double dr = static_cast<double>(to.right_ticks - from.right_ticks) * per_tick *
                    robot.wheel_radius_right_m;
  const double ds = 0.5 * (dl + dr);
  const double dth = (dr - dl) / robot.track_width_m;
  Pose2 p = pose;
  p.x_m += ds * std::cos(p.yaw_rad + 0.5 * dth);
  p.y_m += ds * std::sin(p.yaw_rad + 0.5 * dth);
  p.yaw_rad = std::remainder(p.yaw_rad + dth, 2.0 * kPi);
  return p;
}

std::vector<platform::StampedPose> deadReckonWheelTicks(
    const std::vector<platform::WheelTicks>& ticks, const platform::RobotDescription& robot,
    const Pose2& start) {
  std::vector<platform::StampedPose> out;
  if (ticks.empty()) return out;
  Pose2 p = start;
  out.push_back({static_cast<double>(ticks[0].stamp_ns) * 1e-9, p});
  for (std::size_t i = 1; i < ticks.size(); ++i) {
    p = advanceDeadReckoning(p, ticks[i - 1], ticks[i], robot);
    out.push_back({static_cast<double>(ticks[i].stamp_ns) * 1e-9, p});
  }
  return out;
}

Pose2 poseAt(const std::vector<platform::StampedPose>& tr, double t) {
  if (tr.empty()) return Pose2{};
  if (t <= tr.front().t_s) return tr.front().pose;
  if (t >= tr.back().t_s) return tr.back().pose;
  const auto it = std::lower_bound(
      tr.begin(), tr.end(), t, [](const platform::StampedPose& p, double v) { return p.t_s < v; });
  const platform::StampedPose& b = *it;
  const platform::StampedPose& a = *(it - 1);
  const double f = (b.t_s > a.t_s) ? (t - a.t_s) / (b.t_s - a.t_s) : 0.0;
  Pose2 p;
  p.x_m = a.pose.x_m + f * (b.pose.x_m - a.pose.x_m);
  p.y_m = a.pose.y_m + f * (b.pose.y_m - a.pose.y_m);
  p.yaw_rad = a.pose.yaw_rad + f * std::remainder(b.pose.yaw_rad - a.pose.yaw_rad, 2.0 * kPi);
  return p;
}

std::vector<double> errorsAtControlPoints(const std::vector<platform::StampedPose>& tr,
                                          const std::vector<platform::ControlPointRecord>& cps) {
  std::vector<double> e;
  for (const platform::ControlPointRecord& c : cps) {
    const Pose2 p = poseAt(tr, c.t_s);
    e.push_back(std::hypot(p.x_m - c.x_m, p.y_m - c.y_m));
  }
  return e;
}

std::string writeFig7Svg(const std::string& path, const Fig7Data& d) {
  Box box;
  for (const PlotPath& p : d.paths)
    for (const platform::StampedPose& s : p.poses) box.add(s.pose.x_m, s.pose.y_m);
  for (const platform::MapSign& s : d.signs) box.add(s.x_m, s.y_m);
  for (const platform::ControlPointRecord& c : d.control_points) box.add(c.x_m, c.y_m);
  if (!box.valid()) box = Box{0.0, 1.0, 0.0, 1.0};
  const double pad = 1.5;
  box.x0 -= pad, box.x1 += pad, box.y0 -= pad, box.y1 += pad;
  const double left = 70, right = 230, top = 50, bottom = 60;
  double plot_w = 640;
  double scale = plot_w / (box.x1 - box.x0);
  double plot_h = (box.y1 - box.y0) * scale;
  if (plot_h > 700) {
    plot_h = 700;
    scale = plot_h / (box.y1 - box.y0);
    plot_w = (box.x1 - box.x0) * scale;
  }
  const double W = left + plot_w + right, H = top + plot_h + bottom;
  auto X = [&](double x) { return left + (x - box.x0) * scale; };
  auto Y = [&](double y) { return top + (box.y1 - y) * scale; };

  std::ostringstream s;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << num(W) << "\" height=\"" << num(H)
    << "\" viewBox=\"0 0 " << num(W) << " " << num(H)
    << "\" font-family=\"sans-serif\" font-size=\"12\">\n"
    << "<defs><marker id=\"arrow\" viewBox=\"0 0 10 10\" refX=\"9\" refY=\"5\" markerWidth=\"6\" "
       "markerHeight=\"6\" orient=\"auto-start-reverse\"><path d=\"M0,0 L10,5 L0,10 z\" "
       "fill=\"context-stroke\"/></marker></defs>\n"
    << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    << "<text x=\"" << num(left) << "\" y=\"25\" font-size=\"15\">" << xmlEscape(d.title)
    << "</text>\n";
  // Grid, ticks and axis titles.
  const double step = niceStep(std::max(box.x1 - box.x0, box.y1 - box.y0), 10);
  for (double x = std::ceil(box.x0 / step) * step; x <= box.x1; x += step)
    s << "<line x1=\"" << num(X(x)) << "\" y1=\"" << num(top) << "\" x2=\"" << num(X(x))
      << "\" y2=\"" << num(top + plot_h) << "\" stroke=\"#e6e6e6\"/><text x=\"" << num(X(x))
      << "\" y=\"" << num(top + plot_h + 16) << "\" text-anchor=\"middle\">" << num(x)
      << "</text>\n";
  for (double y = std::ceil(box.y0 / step) * step; y <= box.y1; y += step)
    s << "<line x1=\"" << num(left) << "\" y1=\"" << num(Y(y)) << "\" x2=\"" << num(left + plot_w)
      << "\" y2=\"" << num(Y(y)) << "\" stroke=\"#e6e6e6\"/><text x=\"" << num(left - 6)
      << "\" y=\"" << num(Y(y) + 4) << "\" text-anchor=\"end\">" << num(y) << "</text>\n";
  s << "<rect x=\"" << num(left) << "\" y=\"" << num(top) << "\" width=\"" << num(plot_w)
    << "\" height=\"" << num(plot_h) << "\" fill=\"none\" stroke=\"black\"/>\n"
    << "<text x=\"" << num(left + plot_w / 2) << "\" y=\"" << num(H - 15)
    << "\" text-anchor=\"middle\">x [m]</text>\n"
    << "<text x=\"18\" y=\"" << num(top + plot_h / 2)
    << "\" text-anchor=\"middle\" transform=\"rotate(-90 18 " << num(top + plot_h / 2)
    << ")\">y [m]</text>\n";
  // Signs: the planar frame {B} (x = facing direction, y = left of it), 1 m arrows.
  for (std::size_t i = 0; i < d.signs.size(); ++i) {
    const platform::MapSign& g = d.signs[i];
    const double c = std::cos(g.yaw_rad), sn = std::sin(g.yaw_rad);
    s << "<line x1=\"" << num(X(g.x_m)) << "\" y1=\"" << num(Y(g.y_m)) << "\" x2=\""
      << num(X(g.x_m + c)) << "\" y2=\"" << num(Y(g.y_m + sn))
      << "\" stroke=\"#c0392b\" stroke-width=\"2\" marker-end=\"url(#arrow)\"/>\n"
      << "<line x1=\"" << num(X(g.x_m)) << "\" y1=\"" << num(Y(g.y_m)) << "\" x2=\""
      << num(X(g.x_m - sn)) << "\" y2=\"" << num(Y(g.y_m + c))
      << "\" stroke=\"#27ae60\" stroke-width=\"2\" marker-end=\"url(#arrow)\"/>\n"
      << "<text x=\"" << num(X(g.x_m) + 6) << "\" y=\"" << num(Y(g.y_m) + 14) << "\">E" << i + 1
      << "</text>\n";
  }
  // Control points (surveyed).
  for (const platform::ControlPointRecord& c : d.control_points)
    s << "<circle cx=\"" << num(X(c.x_m)) << "\" cy=\"" << num(Y(c.y_m))
      << "\" r=\"6\" fill=\"none\" stroke=\"#999999\" stroke-width=\"1.5\"/><text x=\""
      << num(X(c.x_m) - 14) << "\" y=\"" << num(Y(c.y_m) - 8) << "\" font-weight=\"bold\">"
      << xmlEscape(c.name) << "</text>\n";
  // Paths, with a square where each path is at each control-point time.
  for (std::size_t k = 0; k < d.paths.size(); ++k) {
    const PlotPath& p = d.paths[k];
    s << "<polyline fill=\"none\" stroke=\"" << p.colour << "\" stroke-width=\"1.5\""
      << (p.dashed ? " stroke-dasharray=\"5,3\"" : "") << " points=\"";
    double lx = 1e300, ly = 1e300;
    for (std::size_t i = 0; i < p.poses.size(); ++i) {
      const double x = X(p.poses[i].pose.x_m), y = Y(p.poses[i].pose.y_m);
      if (i + 1 < p.poses.size() && std::hypot(x - lx, y - ly) < 1.0) continue;
      s << num(x) << "," << num(y) << " ";
      lx = x, ly = y;
    }
    s << "\"/>\n";
    for (const platform::ControlPointRecord& c : d.control_points) {
      const Pose2 q = poseAt(p.poses, c.t_s);
      s << "<rect x=\"" << num(X(q.x_m) - 3) << "\" y=\"" << num(Y(q.y_m) - 3)
        << "\" width=\"6\" height=\"6\" fill=\"" << p.colour << "\"/>\n";
    }
  }
  if (d.detection_path >= 0 && d.detection_path < static_cast<int>(d.paths.size())) {
    for (double t : d.detection_times_s) {
      const Pose2 q = poseAt(d.paths[static_cast<std::size_t>(d.detection_path)].poses, t);
      s << "<circle cx=\"" << num(X(q.x_m)) << "\" cy=\"" << num(Y(q.y_m))
        << "\" r=\"2.5\" fill=\"black\"/>\n";
    }
  }
  // Legend.
  double ly = top + 10;
  const double lx = left + plot_w + 20;
  for (const PlotPath& p : d.paths) {
    s << "<line x1=\"" << num(lx) << "\" y1=\"" << num(ly) << "\" x2=\"" << num(lx + 30)
      << "\" y2=\"" << num(ly) << "\" stroke=\"" << p.colour << "\" stroke-width=\"2\""
      << (p.dashed ? " stroke-dasharray=\"5,3\"" : "") << "/><text x=\"" << num(lx + 38)
      << "\" y=\"" << num(ly + 4) << "\">" << xmlEscape(p.label) << "</text>\n";
    ly += 20;
  }
  s << "<circle cx=\"" << num(lx + 15) << "\" cy=\"" << num(ly)
    << "\" r=\"6\" fill=\"none\" "
       "stroke=\"#999999\"/><text x=\""
    << num(lx + 38) << "\" y=\"" << num(ly + 4) << "\">control point (surveyed)</text>\n";
  ly += 20;
  s << "<rect x=\"" << num(lx + 12) << "\" y=\"" << num(ly - 3)
    << "\" width=\"6\" height=\"6\" fill=\"#555555\"/><text x=\"" << num(lx + 38) << "\" y=\""
    << num(ly + 4) << "\">estimate at the button press</text>\n";
  ly += 20;
  s << "<line x1=\"" << num(lx) << "\" y1=\"" << num(ly) << "\" x2=\"" << num(lx + 25) << "\" y2=\""
    << num(ly) << "\" stroke=\"#c0392b\" stroke-width=\"2\" marker-end=\"url(#arrow)\"/><text x=\""
    << num(lx + 38) << "\" y=\"" << num(ly + 4) << "\">sign frame x (facing), 1 m</text>\n";
  ly += 20;
  s << "<line x1=\"" << num(lx) << "\" y1=\"" << num(ly) << "\" x2=\"" << num(lx + 25) << "\" y2=\""
    << num(ly) << "\" stroke=\"#27ae60\" stroke-width=\"2\" marker-end=\"url(#arrow)\"/><text x=\""
    << num(lx + 38) << "\" y=\"" << num(ly + 4) << "\">sign frame y, 1 m</text>\n";
  if (!d.detection_times_s.empty()) {
    ly += 20;
    s << "<circle cx=\"" << num(lx + 15) << "\" cy=\"" << num(ly)
      << "\" r=\"2.5\" fill=\"black\"/><text x=\"" << num(lx + 38) << "\" y=\"" << num(ly + 4)
      << "\">sign detection</text>\n";
  }
  s << "</svg>\n";
  return saveText(path, s.str());
}

std::string writeFig8Svg(const std::string& path, const Fig8Data& d) {
  double t_max = 1.0, e_max = 0.1;
  for (const ErrorSeries& e : d.series) {
    for (double t : e.t_s) t_max = std::max(t_max, t);
    for (double v : e.error_m)
      if (std::isfinite(v)) e_max = std::max(e_max, v);
  }
  for (double t : d.detection_times_s) t_max = std::max(t_max, t);
  e_max *= 1.1;
  const double left = 70, right = 200, top = 50, bottom = 60, plot_w = 700, plot_h = 320;
  const double W = left + plot_w + right, H = top + plot_h + bottom;
  auto X = [&](double t) { return left + t / t_max * plot_w; };
  auto Y = [&](double e) { return top + plot_h - e / e_max * plot_h; };
  std::ostringstream s;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << num(W) << "\" height=\"" << num(H)
    << "\" viewBox=\"0 0 " << num(W) << " " << num(H)
    << "\" font-family=\"sans-serif\" font-size=\"12\">\n"
    << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    << "<text x=\"" << num(left) << "\" y=\"25\" font-size=\"15\">" << xmlEscape(d.title)
    << "</text>\n";
  const double ts = niceStep(t_max, 10), es = niceStep(e_max, 8);
  for (double t = 0.0; t <= t_max + 1e-9; t += ts)
    s << "<line x1=\"" << num(X(t)) << "\" y1=\"" << num(top) << "\" x2=\"" << num(X(t))
      << "\" y2=\"" << num(top + plot_h) << "\" stroke=\"#e6e6e6\"/><text x=\"" << num(X(t))
      << "\" y=\"" << num(top + plot_h + 16) << "\" text-anchor=\"middle\">" << num(t)
      << "</text>\n";
  for (double e = 0.0; e <= e_max + 1e-12; e += es)
    s << "<line x1=\"" << num(left) << "\" y1=\"" << num(Y(e)) << "\" x2=\"" << num(left + plot_w)
      << "\" y2=\"" << num(Y(e)) << "\" stroke=\"#e6e6e6\"/><text x=\"" << num(left - 6)
      << "\" y=\"" << num(Y(e) + 4) << "\" text-anchor=\"end\">" << num(e) << "</text>\n";
  s << "<rect x=\"" << num(left) << "\" y=\"" << num(top) << "\" width=\"" << num(plot_w)
    << "\" height=\"" << num(plot_h) << "\" fill=\"none\" stroke=\"black\"/>\n"
    << "<text x=\"" << num(left + plot_w / 2) << "\" y=\"" << num(H - 15)
    << "\" text-anchor=\"middle\">time [s]</text>\n"
    << "<text x=\"18\" y=\"" << num(top + plot_h / 2)
    << "\" text-anchor=\"middle\" transform=\"rotate(-90 18 " << num(top + plot_h / 2)
    << ")\">error [m]</text>\n";
  double ly = top + 10;
  const double lx = left + plot_w + 20;
  for (const ErrorBand& b : d.bands) {
    // Clipped at the plot's top: the band can be far wider than the errors (a global start).
    s << "<polygon fill=\"" << b.colour << "\" fill-opacity=\"0.25\" stroke=\"none\" points=\"";
    const std::size_t n = std::min(b.t_s.size(), b.upper_m.size());
    if (n > 0) s << num(X(b.t_s[0])) << "," << num(Y(0.0)) << " ";
    for (std::size_t i = 0; i < n; ++i)
      s << num(X(b.t_s[i])) << "," << num(Y(std::min(b.upper_m[i], e_max))) << " ";
    if (n > 0) s << num(X(b.t_s[n - 1])) << "," << num(Y(0.0));
    s << "\"/>\n<rect x=\"" << num(lx) << "\" y=\"" << num(ly - 5) << "\" width=\"30\" height=\"10\" fill=\""
      << b.colour << "\" fill-opacity=\"0.25\"/><text x=\"" << num(lx + 38) << "\" y=\""
      << num(ly + 4) << "\">" << xmlEscape(b.label) << "</text>\n";
    ly += 20;
  }
  for (double t : d.detection_times_s)
    s << "<line x1=\"" << num(X(t)) << "\" y1=\"" << num(top + plot_h) << "\" x2=\"" << num(X(t))
      << "\" y2=\"" << num(top + plot_h - 8) << "\" stroke=\"black\" stroke-width=\"1.5\"/>\n";
  for (const ErrorSeries& e : d.series) {
    s << "<polyline fill=\"none\" stroke=\"" << e.colour << "\" stroke-width=\"1.5\" points=\"";
    for (std::size_t i = 0; i < e.t_s.size() && i < e.error_m.size(); ++i)
      s << num(X(e.t_s[i])) << "," << num(Y(e.error_m[i])) << " ";
    s << "\"/>\n";
    for (std::size_t i = 0; i < e.t_s.size() && i < e.error_m.size(); ++i) {
      s << "<circle cx=\"" << num(X(e.t_s[i])) << "\" cy=\"" << num(Y(e.error_m[i]))
        << "\" r=\"3.5\" fill=\"" << e.colour << "\"/>\n";
      if (i < e.names.size())
        s << "<text x=\"" << num(X(e.t_s[i]) + 4) << "\" y=\"" << num(Y(e.error_m[i]) - 6)
          << "\" font-size=\"10\">" << xmlEscape(e.names[i]) << "</text>\n";
    }
    s << "<line x1=\"" << num(lx) << "\" y1=\"" << num(ly) << "\" x2=\"" << num(lx + 30)
      << "\" y2=\"" << num(ly) << "\" stroke=\"" << e.colour << "\" stroke-width=\"2\"/><text x=\""
      << num(lx + 38) << "\" y=\"" << num(ly + 4) << "\">" << xmlEscape(e.label) << "</text>\n";
    ly += 20;
  }
  if (!d.detection_times_s.empty())
    s << "<line x1=\"" << num(lx + 15) << "\" y1=\"" << num(ly + 4) << "\" x2=\"" << num(lx + 15)
      << "\" y2=\"" << num(ly - 4) << "\" stroke=\"black\" stroke-width=\"1.5\"/><text x=\""
      << num(lx + 38) << "\" y=\"" << num(ly + 4) << "\">sign detection</text>\n";
  s << "</svg>\n";
  return saveText(path, s.str());
}

}  // namespace signloc::sim
