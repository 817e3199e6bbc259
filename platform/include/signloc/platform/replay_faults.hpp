// Fault plan of the replay backends (`replay: {faults: {...}}` in onboard.yaml): the sensor
// faults a robot meets, injected into a replayed recording so that signlocd's handling of each
// can be tested without hardware. Times are seconds of recording time since its first message
// (`at_s`, `every_s`, `for_s`), so a plan means the same at any replay speed. The plan is read
// by the replay streams only; live backends never see it (docs/platform.md, fault table).
#pragma once

#include <cstdint>

namespace signloc::platform {

struct ReplayFaultPlan {
  /// Camera unplugged at every multiple of `camera_unplug_every_s` (0 = never) for
  /// `camera_unplug_for_s`: next() reports -ENODEV (the Camera contract of an unplug), frames due while
  /// unplugged are lost, then -EAGAIN once (reopened) and streaming resumes.
  double camera_unplug_every_s = 0.0;
  double camera_unplug_for_s = 0.5;
  /// Camera stalls (delivers nothing, reports no error) from `camera_stall_at_s` for
  /// `camera_stall_for_s` (0 = never); the frames due meanwhile are lost.
  double camera_stall_at_s = 0.0;
  double camera_stall_for_s = 0.0;
  /// Encoder `encoder_stop_index` (0 = left, 1 = right; -1 = none) publishes nothing from
  /// `encoder_stop_at_s` for `encoder_stop_for_s`; afterwards its counts continue (absolute).
  int encoder_stop_index = -1;
  double encoder_stop_at_s = 0.0;
  double encoder_stop_for_s = 0.0;
  /// Tick counters as a `tick_counter_bits`-bit register (2..64) starting at `tick_offset`:
  /// published count = (offset + recorded count) mod 2^bits (64: two's-complement int64 wrap).
  int tick_counter_bits = 64;
  std::int64_t tick_offset = 0;
  /// Left-encoder stamps: every Nth sample stamped before the previous one (out of order),
  /// every Mth stamped equal to it (duplicate); one sample at `stamp_jump_at_s` stamped
  /// `stamp_jump_s` later than its true time (a clock jump). 0 = off.
  int stamp_backwards_every = 0;
  int stamp_duplicate_every = 0;
  double stamp_jump_at_s = 0.0;
  double stamp_jump_s = 0.0;
  /// Every Nth visual-odometry sample carries NaN, +inf or -inf (in turn), and every Nth frame
  /// a NaN analogue gain. 0 = off.
  int nonfinite_every = 0;
};

/// Pure decisions of the plan (unit-tested; the replay streams call them).
bool cameraUnpluggedAt(const ReplayFaultPlan& plan, double t_s) noexcept;
bool cameraStalledAt(const ReplayFaultPlan& plan, double t_s) noexcept;
bool encoderStoppedAt(const ReplayFaultPlan& plan, int index, double t_s) noexcept;
/// The recorded count as the plan's register publishes it.
std::int64_t tickRegister(const ReplayFaultPlan& plan, std::int64_t recorded_ticks) noexcept;
/// The stamp the left encoder publishes for its `n`th sample (1-based) due at `due_ns`, given
/// the stamp it published before (`previous_ns`). `jump_due` is true once, for the first sample
/// at or after stamp_jump_at_s (the caller tracks it).
std::int64_t encoderStamp(const ReplayFaultPlan& plan, std::uint64_t n, std::int64_t due_ns,
                          std::int64_t previous_ns, bool jump_due, double speed) noexcept;
/// NaN, +inf, -inf in turn for the `n`th faulty value (n >= 1).
double nonfiniteValue(std::uint64_t n) noexcept;

}  // namespace signloc::platform
