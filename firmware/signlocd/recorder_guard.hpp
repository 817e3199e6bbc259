// signlocd's recorder behind a guard: a recorder that cannot open (read-only or full disk) or
// whose write fails (ENOSPC, EROFS, EFBIG, EIO) stops recording and the daemon runs on. What is
// already in the file stays readable (the MCAP writer never rewrites written chunks and keeps
// its first error); the samples offered after the failure are counted as lost.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "signloc/platform/recorder.hpp"

namespace signloc::firmware {

class GuardedRecorder {
 public:
  /// `enabled`: recording.enabled (the status says "off" otherwise).
  GuardedRecorder(std::unique_ptr<platform::Recorder> recorder, bool enabled)
      : recorder_(std::move(recorder)), enabled_(enabled) {}
  /// A failure is returned (for a warning) and kept: recording is off from then on.
  platform::DeviceStatus open(const platform::RecorderConfig& config);
  void write(const platform::SensorSample& sample, const GrayView* image);
  /// The recorder's flush, or the first failure if recording stopped.
  platform::DeviceStatus flush();
  void close();
  std::string describe() const { return recorder_->describe(); }
  bool failed() const noexcept { return failed_; }
  /// The failure, once (for a log line when it happens); "" otherwise.
  std::string takeNewError();
  /// " | recorder ok durable=N", " | recorder failed errors=N lost=N durable=N" or
  /// " | recorder off".
  std::string status() const;

 private:
  void fail(const std::string& message);
  std::unique_ptr<platform::Recorder> recorder_;
  bool enabled_;
  bool failed_ = false, reported_ = false;
  std::string error_;
  std::uint64_t errors_ = 0, lost_ = 0;
};

}  // namespace signloc::firmware
