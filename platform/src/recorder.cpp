#include "signloc/platform/recorder.hpp"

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

}  // namespace

std::unique_ptr<Recorder> makeNullRecorder() {
  return std::make_unique<NullRecorder>("disabled");
}

std::unique_ptr<Recorder> makeRecorder(const RecorderConfig& config) {
  if (!config.enabled) return makeNullRecorder();
  return std::make_unique<NullRecorder>(
      "recording.enabled is set but this build has no MCAP "
      "recorder yet; samples are not stored");
}

}  // namespace signloc::platform
