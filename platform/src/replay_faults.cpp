#include "signloc/platform/replay_faults.hpp"

#include <cmath>
#include <limits>

namespace signloc::platform {

bool cameraUnpluggedAt(const ReplayFaultPlan& plan, double t_s) noexcept {
  if (!(plan.camera_unplug_every_s > 0.0) || t_s < plan.camera_unplug_every_s) return false;
  return std::fmod(t_s, plan.camera_unplug_every_s) < plan.camera_unplug_for_s;
}

bool cameraStalledAt(const ReplayFaultPlan& plan, double t_s) noexcept {
  return plan.camera_stall_for_s > 0.0 && t_s >= plan.camera_stall_at_s &&
         t_s < plan.camera_stall_at_s + plan.camera_stall_for_s;
}

bool encoderStoppedAt(const ReplayFaultPlan& plan, int index, double t_s) noexcept {
  return index == plan.encoder_stop_index && plan.encoder_stop_for_s > 0.0 &&
         t_s >= plan.encoder_stop_at_s && t_s < plan.encoder_stop_at_s + plan.encoder_stop_for_s;
}

std::int64_t tickRegister(const ReplayFaultPlan& plan, std::int64_t recorded_ticks) noexcept {
  // Unsigned arithmetic: the register wraps, it never overflows.
  std::uint64_t v = static_cast<std::uint64_t>(plan.tick_offset) +
                    static_cast<std::uint64_t>(recorded_ticks);
  if (plan.tick_counter_bits < 64) v &= (std::uint64_t{1} << plan.tick_counter_bits) - 1u;
  return static_cast<std::int64_t>(v);
}

std::int64_t encoderStamp(const ReplayFaultPlan& plan, std::uint64_t n, std::int64_t due_ns,
                          std::int64_t previous_ns, bool jump_due, double speed) noexcept {
  if (jump_due && plan.stamp_jump_s != 0.0)
    return due_ns + static_cast<std::int64_t>(std::llround(plan.stamp_jump_s * 1e9 / speed));
  if (n > 1 && plan.stamp_backwards_every > 0 &&
      n % static_cast<std::uint64_t>(plan.stamp_backwards_every) == 0)
    return previous_ns - 1'000'000;  // 1 ms before the sample published before it
  if (n > 1 && plan.stamp_duplicate_every > 0 &&
      n % static_cast<std::uint64_t>(plan.stamp_duplicate_every) == 0)
    return previous_ns;
  return due_ns;
}

double nonfiniteValue(std::uint64_t n) noexcept {
  switch (n % 3) {
    case 1:
      return std::numeric_limits<double>::quiet_NaN();
    case 2:
      return std::numeric_limits<double>::infinity();
    default:
      return -std::numeric_limits<double>::infinity();
  }
}

}  // namespace signloc::platform
