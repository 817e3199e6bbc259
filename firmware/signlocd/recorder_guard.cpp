#include "recorder_guard.hpp"

#include <cerrno>
#include <cstdio>

namespace signloc::firmware {

void GuardedRecorder::fail(const std::string& message) {
  ++errors_;
  if (failed_) return;
  failed_ = true;
  error_ = message;
}

platform::DeviceStatus GuardedRecorder::open(const platform::RecorderConfig& config) {
  platform::DeviceStatus s = recorder_->open(config);
  if (!s) {
    fail(s.message);
    reported_ = true;  // the caller reports it as the start-up warning
  }
  return s;
}

void GuardedRecorder::write(const platform::SensorSample& sample, const GrayView* image) {
  if (failed_) {
    ++lost_;
    return;
  }
  if (const platform::DeviceStatus s = recorder_->write(sample, image); !s) {
    fail(s.message);
    ++lost_;
  }
}

platform::DeviceStatus GuardedRecorder::flush() {
  if (failed_) return platform::DeviceStatus::error(EIO, error_);
  platform::DeviceStatus s = recorder_->flush();
  if (!s) fail(s.message);
  return s;
}

void GuardedRecorder::close() { recorder_->close(); }

std::string GuardedRecorder::takeNewError() {
  if (!failed_ || reported_) return "";
  reported_ = true;
  return error_;
}

std::string GuardedRecorder::status() const {
  char line[160];
  if (!enabled_) return " | recorder off";
  if (failed_)
    std::snprintf(line, sizeof line, " | recorder failed errors=%llu lost=%llu durable=%llu",
                  static_cast<unsigned long long>(errors_), static_cast<unsigned long long>(lost_),
                  static_cast<unsigned long long>(recorder_->durableMessages()));
  else
    std::snprintf(line, sizeof line, " | recorder ok durable=%llu",
                  static_cast<unsigned long long>(recorder_->durableMessages()));
  return line;
}

}  // namespace signloc::firmware
