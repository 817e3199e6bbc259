#!/bin/sh
# Fault injection into a running signlocd (docs/platform.md, fault table). Each mode plays the
# recording of the signlocd_replay_simulate fixture (WORK/run/log.mcap, 14 s) through the replay
# backends with one fault of `replay.faults` (or a signal, or a broken disk) while recording,
# and asserts (1) the fault's named counter in the status line, (2) survival: the daemon plays
# to the end of the replay without a restart, (3) no loss: every message the recorder reports
# durable is readable from the file.
#   run_fault_tests.sh MODE SIGNLOC SIGNLOCD WORK SOURCE_DIR
# MODE: camera_unplug camera_stall encoder_stop tick_wrap32 tick_wrap64 stamps nonfinite
#       disk_full read_only sigkill sighup
# disk_full / read_only mount a tmpfs in a private mount namespace (unshare -rm); without
# user namespaces they exit 77 (skipped).
set -u
mode=$1 signloc=$2 daemon=$3 work=$4 src=$5
run=$work/run
w=$work/fault_$mode
rm -rf "$w"; mkdir -p "$w"
fail=0
check() { if eval "$2"; then echo "ok   $1"; else echo "FAIL $1"; fail=1; fi; }

config() {  # config FILE SPEED FAULTS EXTRA...: replay backends, recording to $w/rec.mcap
  f=$1 speed=$2 faults=$3; shift 3
  {
    echo "camera: {backend: replay}"
    echo "encoders:"
    echo "  - {name: left, backend: replay}"
    echo "  - {name: right, backend: replay}"
    echo "visual_odometry: {backend: replay}"
    echo "replay: {path: $run/log.mcap, speed: $speed, faults: {$faults}}"
    echo "status_period_s: 0.25"
    echo "merge_hold_ms: 100"
    echo "recording: {enabled: true, path: ${REC:-$w/rec.mcap}, frame_decimation: 1}"
    for line in "$@"; do echo "$line"; done
  } > "$f"
}
localization() {  # the localization section (odometry only: frames are too old to detect)
  printf 'localization:\n  map: %s\n  calib: %s\n  robot: %s\n  sign: %s\n  weights: %s\n' \
    "$run/map.yaml" "$run/calib.yaml" "$1" "$src/data/signs/parking-e.yaml" \
    "$src/data/detector/perceptron.txt"
  printf '  particles: 200\n  max_frame_age_ms: 1\n'
}
counter() {  # counter NAME: its last value (status lines, then the final counters at shutdown)
  grep -E "^(status|signlocd: final counters) .* $1=" "$w/run.out" | tail -1 |
    sed -n "s/.* $1=\([0-9]*\).*/\1/p"
}
survived() {
  check "survived: played to the end of the replay, exit ${1:-0} (got $rc)" \
    "[ $rc -eq ${1:-0} ] && grep -q 'shutdown (end of replay)' '$w/run.out'"
}
# Messages in a recording (sum over its topics, log-info) and the recorder's durable count.
recorded() { "$signloc" log-info "$1" 2>/dev/null | awk '/^  \// { n += $2 } END { print n + 0 }'; }
no_loss() {  # no_loss [DURABLE]: every durable message is in the file, which reads cleanly
  durable=${1:-$(counter durable)}
  got=$(recorded "$w/rec.mcap")
  "$signloc" log-info "$w/rec.mcap" > "$w/info.out" 2>&1
  check "no loss: $got messages readable, $durable durable" \
    "[ -n '$durable' ] && [ '$durable' -gt 0 ] && [ '$got' -ge '$durable' ]"
  [ $# -gt 0 ] && return  # a crash or a broken disk: the durable part is what counts
  kept=$(sed -n 's/.* frames, \([0-9]*\) recorded.*/\1/p' "$w/run.out")
  in_file=$(sed -n 's|^  /camera/image  *\([0-9]*\) .*|\1|p' "$w/info.out")
  check "every frame the daemon recorded is in the file ($kept, file $in_file), read without issues" \
    "[ -n '$kept' ] && [ '$kept' = '$in_file' ] && grep -Eq 'issues +0$' '$w/info.out'"
}
daemon() { "$daemon" --config "$w/onboard.yaml" > "$w/run.out" 2>&1; rc=$?; }

case $mode in
camera_unplug)  # unplugged for 0.6 s of every 3 s: at 3, 6, 9, 12 s (the 14 s recording)
  config "$w/onboard.yaml" 8 "camera_unplug_every_s: 3, camera_unplug_for_s: 0.6"
  daemon; survived
  check "4 disconnects, 4 reopens (got $(counter disconnects), $(counter reopens))" \
    '[ "$(counter disconnects)" = 4 ] && [ "$(counter reopens)" = 4 ]'
  check "frames after the replugs (>= 10 of 15)" '[ "$(counter frames)" -ge 10 ]'
  no_loss
  ;;
camera_stall)  # no frame for 10 s of recording time (1.25 s at speed 8; the limit is 1 s)
  config "$w/onboard.yaml" 8 "camera_stall_at_s: 3, camera_stall_for_s: 10"
  daemon; survived
  check "1 camera stall (got $(counter camera_stalls))" '[ "$(counter camera_stalls)" = 1 ]'
  check "frames again after the stall (15 - 10 lost)" '[ "$(counter frames)" -ge 5 ]'
  no_loss
  ;;
encoder_stop)  # the right encoder publishes nothing from 3 s to 13 s (1.25 s at speed 8)
  config "$w/onboard.yaml" 8 "encoder_stop_index: 1, encoder_stop_at_s: 3, encoder_stop_for_s: 10"
  daemon; survived
  check "1 encoder stall (got $(counter encoder_stalls))" '[ "$(counter encoder_stalls)" = 1 ]'
  check "no camera stall (got $(counter camera_stalls))" '[ "$(counter camera_stalls)" = 0 ]'
  check "the right wheel's count continues after the stop" \
    'grep "^status " "$w/run.out" | tail -1 | grep -Eq "right [0-9]+ edges/s ticks=[1-9][0-9]{3}"'
  no_loss
  ;;
tick_wrap32|tick_wrap64)  # the wheel registers pass their end during the drive
  if [ $mode = tick_wrap32 ]; then
    sed 's/^wheels:.*/wheels:\n  tick_counter_bits: 32/' "$run/robot.yaml" > "$w/robot.yaml"
    faults="tick_counter_bits: 32, tick_offset: 4294960000"
  else
    cp "$run/robot.yaml" "$w/robot.yaml"
    faults="tick_offset: 9223372036854770000"
  fi
  config "$w/onboard.yaml" 4 "$faults" "$(localization "$w/robot.yaml")"
  daemon; survived
  check "tick wraps counted (left and right: 2, got $(counter tick_wraps))" '[ "$(counter tick_wraps)" = 2 ]'
  # Odometry through the wrap: the final estimate stays near the route's end (10, 10); odometry
  # alone ends 0.9 m off, a wrap taken the long way round would be kilometres off.
  final=$(grep "^signlocd: final estimate" "$w/run.out")
  echo "$final"
  check "final estimate within 1.5 m of the route's end" \
    'echo "$final" | sed "s/.*estimate t=[^ ]* x=\([-0-9.]*\)m y=\([-0-9.]*\)m.*/\1 \2/" | awk "{ exit !((\$1 - 10) ^ 2 + (\$2 - 10) ^ 2 <= 2.25) }"'
  no_loss
  ;;
stamps)  # left-encoder stamps: every 7th out of order, every 5th duplicated, one 30 s jump
  config "$w/onboard.yaml" 8 \
    "stamp_backwards_every: 7, stamp_duplicate_every: 5, stamp_jump_at_s: 6, stamp_jump_s: 30"
  daemon; survived
  check "stamps out of order counted (> 40, got $(counter stamps_backwards))" '[ "$(counter stamps_backwards)" -gt 40 ]'
  check "duplicate stamps counted (> 40, got $(counter stamps_duplicate))" '[ "$(counter stamps_duplicate)" -gt 40 ]'
  check "the jump counted once (got $(counter stamps_future))" '[ "$(counter stamps_future)" = 1 ]'
  check "no encoder queue overflowed behind the jumped stamp" \
    '! grep "^status " "$w/run.out" | tail -1 | grep -Eq "left .* queue_full=[1-9]"'
  no_loss
  ;;
nonfinite)  # every 4th visual-odometry sample and frame gain NaN / inf
  config "$w/onboard.yaml" 4 "nonfinite_every: 4" "$(localization "$run/robot.yaml")"
  daemon; survived
  check "non-finite values counted (147 / 4 VO + 15 / 4 frames = 39, got $(counter nonfinite))" \
    '[ "$(counter nonfinite)" = 39 ]'
  check "the estimate stays finite" \
    'grep "^signlocd: final estimate" "$w/run.out" | grep -vqi "nan\|inf"'
  no_loss
  ;;
disk_full|read_only)
  unshare -rm true 2>/dev/null || { echo "skipped: no user namespaces (unshare -rm)"; exit 77; }
  mkdir -p "$w/disk"
  REC=$w/disk/rec.mcap config "$w/onboard.yaml" 8 ""
  # disk_full: a 700 kB tmpfs holds the first few 1 s chunks (~140 kB per 640x480 frame).
  opts=size=700k; [ $mode = read_only ] && opts=ro,size=700k
  unshare -rm sh -c "mount -t tmpfs -o $opts tmpfs '$w/disk' &&
    '$daemon' --config '$w/onboard.yaml' > '$w/run.out' 2>&1; rc=\$?;
    cp '$w/disk/rec.mcap' '$w/rec.mcap' 2>/dev/null; exit \$rc"
  rc=$?
  survived 1  # exit 1: the recording is incomplete
  if [ $mode = disk_full ]; then
    check "the write failure named (No space left on device)" \
      'grep -q "recording stopped: .*No space left on device" "$w/run.out"'
    check "counted: recorder failed errors>=1 lost>0" \
      'grep "^status " "$w/run.out" | tail -1 | grep -Eq "recorder failed errors=[1-9][0-9]* lost=[1-9]"'
    no_loss "$(counter durable)"
  else
    check "the open failure named (Read-only file system), not recording" \
      'grep -q "warning: recording: .*Read-only file system (not recording)" "$w/run.out"'
    check "counted: recorder failed, every sample lost (> 800)" \
      'grep "^status " "$w/run.out" | tail -1 | grep -Eq "recorder failed errors=1 lost=[0-9]{3,}"'
    check "localization inputs still flowed (frames >= 14)" '[ "$(counter frames)" -ge 14 ]'
  fi
  ;;
sigkill)  # SIGKILL after the recorder reported durable chunks
  config "$w/onboard.yaml" 4 ""
  "$daemon" --config "$w/onboard.yaml" > "$w/run.out" 2>&1 &
  pid=$!
  for _ in $(seq 100); do
    [ "$(grep '^status ' "$w/run.out" | tail -1 | sed -n 's/.* durable=\([0-9]*\).*/\1/p')" -gt 300 ] 2>/dev/null && break
    sleep 0.1
  done
  durable=$(grep '^status ' "$w/run.out" | tail -1 | sed -n 's/.* durable=\([0-9]*\).*/\1/p')
  kill -9 $pid; wait $pid 2>/dev/null; rc=$?
  check "killed by SIGKILL (got $rc)" '[ $rc -eq 137 ]'
  no_loss "$durable"
  ;;
sighup)  # reload with a shorter status period, then a broken file (refused), play on
  config "$w/onboard.yaml" 4 ""
  "$daemon" --config "$w/onboard.yaml" > "$w/run.out" 2>&1 &
  pid=$!
  sleep 1
  sed 's/^status_period_s: .*/status_period_s: 0.1/' "$w/onboard.yaml" > "$w/new.yaml"
  cp "$w/onboard.yaml" "$w/orig.yaml"; cp "$w/new.yaml" "$w/onboard.yaml"
  kill -HUP $pid; sleep 1.2
  sed 's/^status_period_s: .*/status_period_s: .nan/' "$w/orig.yaml" > "$w/onboard.yaml"
  kill -HUP $pid
  wait $pid; rc=$?
  survived
  check "reload applied (status_period_s 0.1)" 'grep -q "reloaded: status_period_s 0.1," "$w/run.out"'
  check "broken file refused, naming the key" \
    'grep -q "reload refused, the running configuration stays: .*status_period_s: expected a finite number" "$w/run.out"'
  check "counted: reloads=1 reload_errors=1" '[ "$(counter reloads)" = 1 ] && [ "$(counter reload_errors)" = 1 ]'
  check "status lines every 0.1 s after the reload (>= 6 within 1 s; 4 before)" \
    '[ "$(grep "^status " "$w/run.out" | awk "{ sub(/t=/, \"\", \$2); sub(/s/, \"\", \$2); if (\$2 > 1.2 && \$2 <= 2.2) n++ } END { print n + 0 }")" -ge 6 ]'
  no_loss
  ;;
*) echo "unknown mode $mode"; exit 2 ;;
esac
[ $fail -eq 0 ] || { echo "--- outputs"; for f in "$w"/*.out; do echo "== $f"; cut -c1-600 "$f" | tail -40; done; }
exit $fail
