#include "slam_mode.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>

namespace signloc::firmware {

namespace {

std::string errnoText(const std::string& path, const char* what) {
  return path + ": " + what + ": " + std::strerror(errno);
}

bool fsyncPath(const std::string& path, int flags) {
  const int fd = ::open(path.c_str(), flags | O_CLOEXEC);
  if (fd < 0) return false;
  const bool ok = ::fsync(fd) == 0;
  return ::close(fd) == 0 && ok;
}

}  // namespace

std::string writeSignMapAtomically(const std::string& path, const platform::SignMap& map) {
  const std::string tmp = path + ".tmp";
  if (std::string err = platform::writeSignMap(tmp, map); !err.empty()) return err;
  if (!fsyncPath(tmp, O_RDONLY)) return errnoText(tmp, "fsync failed");
  if (std::rename(tmp.c_str(), path.c_str()) != 0) return errnoText(path, "rename failed");
  std::string dir = std::filesystem::path(path).parent_path().string();
  if (dir.empty()) dir = ".";
  if (!fsyncPath(dir, O_RDONLY | O_DIRECTORY)) return errnoText(dir, "fsync of the directory failed");
  return "";
}

std::string SlamMode::configure(const platform::OnboardLocalization& l, PerfRegistry* perf) {
  config_ = l;
  mapper_ = std::make_unique<SlamMapper>();
  SlamMapperOptions o;
  o.particles = l.particles;
  o.seed = static_cast<std::uint64_t>(l.seed);
  o.noise_scale = l.noise_scale;
  o.calibrate_odometry = l.odometry_calibration;
  std::string err = mapper_->configure({l.calib, l.robot, l.sign, l.weights}, o, perf);
  if (!err.empty()) return err;
  // The map's directory must be writable now, not at the first periodic write (an existing
  // map stays until the first write replaces it).
  const std::string probe = l.map + ".tmp";
  err = platform::writeSignMap(probe, platform::SignMap{});
  (void)std::remove(probe.c_str());
  return err.empty() ? "" : "map (the slam output): " + err;
}

void SlamMode::feedWheels() {
  (void)mapper_->onWheelTicks(wheel_t_ns_, left_, right_);
  fed_ns_ = wheel_t_ns_;
  pending_ = false;
}

void SlamMode::onSample(const platform::SensorSample& s, GrayView image) {
  const auto period_ns = static_cast<std::int64_t>(config_.wheel_period_ms * 1e6);
  last_sensor_ns_ = s.t_ns;
  if (s.kind == platform::SampleKind::kEncoder) {
    if (pending_ && s.t_ns > wheel_t_ns_ && wheel_t_ns_ - fed_ns_ >= period_ns) feedWheels();
    if (s.source == 1) left_ = s.ticks;
    if (s.source == 2) right_ = s.ticks;
    wheel_t_ns_ = std::max(wheel_t_ns_, s.t_ns);
    pending_ = true;
  } else {
    if (pending_ && s.t_ns >= wheel_t_ns_) feedWheels();  // odometry up to this sample first
    if (s.kind == platform::SampleKind::kFrame)
      (void)mapper_->onFrame(s.t_ns, image);
    else
      mapper_->onVisualOdometry(s.t_ns, s.v_mps, s.omega_radps);
  }
  if (config_.map_period_s > 0.0) {
    const auto write_period_ns = static_cast<std::int64_t>(config_.map_period_s * 1e9);
    if (next_write_ns_ == INT64_MIN) next_write_ns_ = s.t_ns + write_period_ns;
    if (s.t_ns >= next_write_ns_) {
      (void)writeMap("periodic");
      next_write_ns_ = s.t_ns + write_period_ns;
    }
  }
}

bool SlamMode::writeMap(const char* why) {
  const platform::SignMap map = mapper_->map();
  if (mapper_->lastSmoothError() != last_smooth_error_) {
    last_smooth_error_ = mapper_->lastSmoothError();
    if (!last_smooth_error_.empty())
      std::printf("signlocd: slam: %s map not smoothed (the filter's map is written): %s\n", why,
                  last_smooth_error_.c_str());
  }
  const std::string err = writeSignMapAtomically(config_.map, map);
  if (!err.empty()) {
    if (err != last_error_) std::printf("signlocd: slam: %s map write failed: %s\n", why, err.c_str());
    last_error_ = err;
    return false;
  }
  last_error_.clear();
  ++writes_;
  written_signs_ = map.signs.size();
  return true;
}

void SlamMode::printStatus() const {
  const SlamMapperCounters& c = mapper_->counters();
  const Pose2 p = mapper_->pose();
  std::printf(" | slam detections=%zu signs=%zu map_writes=%zu%s | estimate t=%.3fs x=%.3fm "
              "y=%.3fm theta=%.4frad\n",
              c.detections, mapper_->filterSignCount(), writes_,
              last_error_.empty() ? "" : " (last write FAILED)",
              static_cast<double>(last_sensor_ns_) / 1e9, p.x_m, p.y_m, p.yaw_rad);
}

bool SlamMode::finish() {
  if (pending_) feedWheels();
  const bool ok = writeMap("final");
  const SlamMapperCounters& c = mapper_->counters();
  std::printf("signlocd: slam: %zu frames, %zu detections, %zu wheel readings; %zu signs written "
              "to %s (%zu writes)%s\n",
              c.frames, c.detections, c.wheel_readings, written_signs_,
              config_.map.c_str(), writes_, ok ? "" : " -- the final write FAILED");
  return ok;
}

}  // namespace signloc::firmware
