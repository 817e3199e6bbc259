#include "signloc/platform/recorder.hpp"

#include <algorithm>
#include <cerrno>

#include "signloc/platform/recording.hpp"

namespace signloc::platform {
namespace {

class NullRecorder final : public Recorder {
 public:
  explicit NullRecorder(std::string why) : why_(std::move(why)) {}
  DeviceStatus open(const RecorderConfig&) override { return DeviceStatus::success(); }
  DeviceStatus write(const SensorSample&, const GrayView*) override {
    return DeviceStatus::success();
  }
  DeviceStatus flush() override { return DeviceStatus::success(); }
  void close() override {}
  std::string describe() const override { return "not recording (" + why_ + ")"; }

 private:
  std::string why_;
};

/// Live MCAP recorder (docs/recording.md): frames on /camera/image, encoder samples on
/// /odometry/wheel_ticks, visual odometry on /odometry/visual. Encoder source 1 is the left
/// wheel and source 2 the right (the order of `encoders` in onboard.yaml). The wheels publish
/// separately; their latest counts are written as one message per distinct timestamp (when a
/// later sample arrives, or at flush), so a replayed recording is written back as it was.
/// Chunks are closed every <= 2 s of log time and fsync()ed, so after a crash (kill -9) every
/// chunk but the one being filled is readable (the reader scans files that have no footer).
class McapRecorder final : public Recorder {
 public:
  DeviceStatus open(const RecorderConfig& config) override {
    path_ = config.path;
    McapWriterOptions options;
    options.fsync_each_chunk = true;
    options.chunk_duration_ns = 1'000'000'000ull;
    const McapResult r = writer_.open(path_, options);
    if (!r.ok()) return DeviceStatus::error(-EIO, r.error);
    open_ = true;
    return DeviceStatus::success();
  }
  DeviceStatus write(const SensorSample& sample, const GrayView* image) override {
    if (!open_) return DeviceStatus::error(-EBADF, path_ + ": recorder is not open");
    const std::uint64_t stamp_ns = sample.t_ns > 0 ? static_cast<std::uint64_t>(sample.t_ns) : 0;
    McapResult r;
    if (ticks_pending_ && (sample.kind != SampleKind::kEncoder || stamp_ns > ticks_.stamp_ns))
      r = writePendingTicks();
    if (!r.ok()) return DeviceStatus::error(-EIO, r.error);
    if (sample.kind == SampleKind::kFrame) {
      if (image == nullptr) return DeviceStatus::success();  // decimated away
      r = writer_.writeFrame(stamp_ns, *image, "camera", sample.exposure_us, sample.analogue_gain);
    } else if (sample.kind == SampleKind::kVisualOdometry) {
      r = writer_.write(VisualOdometry{stamp_ns, sample.v_mps, sample.omega_radps});
    } else {
      if (sample.source == 1) ticks_.left_ticks = sample.ticks;
      if (sample.source == 2) ticks_.right_ticks = sample.ticks;
      // A late (out-of-order) sample does not move the log time backwards.
      ticks_.stamp_ns = ticks_pending_ ? std::max(ticks_.stamp_ns, stamp_ns) : stamp_ns;
      ticks_pending_ = true;
    }
    // The writer keeps its first error and never rewrites what is already on disk.
    return r.ok() ? DeviceStatus::success() : DeviceStatus::error(-EIO, r.error);
  }
  DeviceStatus flush() override {
    if (!open_) return DeviceStatus::success();
    McapResult r = ticks_pending_ ? writePendingTicks() : McapResult{};
    if (r.ok()) r = writer_.flush();
    return r.ok() ? DeviceStatus::success() : DeviceStatus::error(-EIO, r.error);
  }
  void close() override {
    if (open_ && ticks_pending_) (void)writePendingTicks();
    if (open_) (void)writer_.close();
    open_ = false;
  }
  std::string describe() const override { return "recording MCAP to " + path_; }
  std::uint64_t durableMessages() const override {
    return writer_.mcap().durableMessageCount();
  }

 private:
  McapResult writePendingTicks() {
    ticks_pending_ = false;
    return writer_.write(ticks_);
  }

  RecordingWriter writer_;
  WheelTicks ticks_;
  bool ticks_pending_ = false;
  std::string path_;
  bool open_ = false;
};

}  // namespace

std::unique_ptr<Recorder> makeNullRecorder() {
  return std::make_unique<NullRecorder>("disabled");
}

std::unique_ptr<Recorder> makeRecorder(const RecorderConfig& config) {
  if (!config.enabled) return makeNullRecorder();
  return std::make_unique<McapRecorder>();
}

}  // namespace signloc::platform
