#!/bin/sh
# signlocd on a replayed recording (no hardware): the replay camera + encoders + visual odometry
# play `signloc simulate`'s log.mcap through the sensor threads at twice its pace.
#   run_replay_tests.sh simulate SIGNLOC SIGNLOCD WORK SOURCE_DIR  (fixture: writes WORK/run)
#   run_replay_tests.sh localize ...  live localization with two cameras (signs + ground, the
#                                     visual odometry computed from the ground frames; at the
#                                     recorded pace); the
#                                     final estimate is checked against ground truth (<= 0.30 m,
#                                     <= 0.15 rad; odometry alone is 0.86 m off at the end), and
#                                     bad localization and camera inputs
#   run_replay_tests.sh kill9 ...     recording live, kill -9 after ~3 s: every chunk but the
#                                     last is readable (log-info) and the log replays (localize)
#   run_replay_tests.sh slam ...      localization mode slam: the map is written periodically
#                                     and on SIGTERM (mid-replay), localize reads it, and the
#                                     north sign is mapped within 0.3 m; bad slam inputs
# Host builds only (the detector under qemu-user would not keep up with the recorded pace).
set -u
mode=$1 signloc=$2 daemon=$3 work=$4 src=$5
run=$work/run
fail=0
check() { if eval "$2"; then echo "ok   $1"; else echo "FAIL $1"; fail=1; fi; }

config() {  # config FILE EXTRA...: the replay backends (+ extra YAML lines)
  f=$1; shift
  {
    echo "camera: {backend: replay}"
    echo "encoders:"
    echo "  - {name: left, backend: replay}"
    echo "  - {name: right, backend: replay}"
    echo "visual_odometry: {backend: replay}"
    echo "replay: {path: $run/log.mcap, speed: 2}"
    echo "status_period_s: 1"
    echo "merge_hold_ms: 100"
    for line in "$@"; do echo "$line"; done
  } > "$f"
}
localization() {  # the localization section, with $1 substituted for the map path
  printf 'localization:\n  map: %s\n  calib: %s\n  robot: %s\n  sign: %s\n  weights: %s\n' \
    "$1" "$run/calib.yaml" "$run/robot.yaml" "$src/data/signs/parking-e.yaml" \
    "$src/data/detector/perceptron.txt"
}

case $mode in
simulate)
  rm -rf "$work"; mkdir -p "$work"
  "$signloc" simulate "$src/tests/data/signlocd/replay.yaml" --renderer sign --seed 3 -q -o "$run"
  exit $?
  ;;
localize)
  w=$work/localize; rm -rf "$w"; mkdir -p "$w"
  two_cameras="cameras: [{role: signs, backend: replay}, {name: floor, role: ground, backend: replay, width: 160, height: 120, frame_pool: 32}]"
  config "$w/onboard.yaml" "$(localization map.yaml)" "$two_cameras"
  # At the recorded pace: at twice it, a loaded ASan host's loop (detector ~1 s per frame) held
  # every ground slot, lost half the ground frames and the estimate (docs/visual-odometry.md).
  sed -i -e '/^camera: /d' -e '/^visual_odometry: /d' -e 's/speed: 2/speed: 1/' "$w/onboard.yaml"
  cp "$run/map.yaml" "$w/map.yaml"  # a relative path: resolved against the config's directory
  "$daemon" --config "$w/onboard.yaml" > "$w/run.out" 2>&1; rc=$?
  check "replay runs to its end, exit 0 (got $rc)" \
    '[ $rc -eq 0 ] && grep -q "shutdown (end of replay)" "$w/run.out"'
  check "status lines carry the estimate" \
    'grep -q "^status .*localizer detections=[0-9]* .*| estimate t=[0-9.]*s x=" "$w/run.out"'
  # Both cameras stream (the ground one at 2 x 30 fps), and the ground frames give odometry.
  check "status lines show both cameras' rates" \
    'grep -Eq "^status t=[0-9.]+s camera signs [0-9.]+ fps frames=[1-9][0-9]* .* \| camera floor [0-9]{2,}\.[0-9] fps frames=[1-9][0-9]* dropped=0 " "$w/run.out"'
  check "most ground frames gave visual odometry" \
    'grep "^signlocd: localizer: " "$w/run.out" | awk "{ for (i = 1; i <= NF; ++i) if (\$i == \"ground\") { n = \$(i - 1); u = \$(i + 2) } } END { exit !(n > 300 && u > 0.9 * n) }"'
  grep "^signlocd: localizer: " "$w/run.out"
  final=$(grep "^signlocd: final estimate" "$w/run.out")
  echo "$final"
  # The ground-truth pose nearest the estimate's time; position and heading errors.
  errs=$(echo "$final" | sed 's/.*t=\([-0-9.]*\)s x=\([-0-9.]*\)m y=\([-0-9.]*\)m theta=\([-0-9.]*\)rad.*/\1 \2 \3 \4/' |
    awk -v gt="$run/groundtruth.tum" '{
      t = $1; x = $2; y = $3; th = $4; best = 1e9
      while ((getline line < gt) > 0) {
        if (line ~ /^#/) continue
        split(line, f, " "); d = f[1] - t; if (d < 0) d = -d
        if (d < best) { best = d; gx = f[2]; gy = f[3]; gyaw = 2 * atan2(f[7], f[8]) }
      }
      dth = th - gyaw; pi = 3.14159265358979
      while (dth > pi) dth -= 2 * pi; while (dth < -pi) dth += 2 * pi; if (dth < 0) dth = -dth
      printf "%.4f %.4f %.3f\n", sqrt((x - gx) ^ 2 + (y - gy) ^ 2), dth, best }')
  echo "final estimate error: position $(echo "$errs" | cut -d' ' -f1) m, heading $(echo "$errs" | cut -d' ' -f2) rad (ground truth $(echo "$errs" | cut -d' ' -f3) s away)"
  check "final position error <= 0.30 m" \
    '[ -n "$errs" ] && echo "$errs" | awk "{ exit !(\$1 <= 0.30 && \$3 <= 0.05) }"'
  check "final heading error <= 0.15 rad" \
    '[ -n "$errs" ] && echo "$errs" | awk "{ exit !(\$2 <= 0.15) }"'

  # Bad localization inputs: exit 2 before any device is opened, the message names the file.
  config "$w/nomap.yaml" "$(localization "$w/missing-map.yaml")"
  "$daemon" --config "$w/nomap.yaml" > "$w/nomap.out" 2>&1; rc=$?
  check "missing map: exit 2 naming it (got $rc)" '[ $rc -eq 2 ] && grep -q "missing-map.yaml" "$w/nomap.out"'
  printf 'wheels: {radius_left_m: -1}\n' > "$w/bad_robot.yaml"
  config "$w/badrobot.yaml" "$(localization "$run/map.yaml" | sed "s|$run/robot.yaml|$w/bad_robot.yaml|")"
  "$daemon" --config "$w/badrobot.yaml" > "$w/badrobot.out" 2>&1; rc=$?
  check "malformed robot.yaml: exit 2 naming it (got $rc)" \
    '[ $rc -eq 2 ] && grep -q "localization: .*bad_robot.yaml" "$w/badrobot.out"'
  config "$w/size.yaml" "camera: {backend: replay, width: 320, height: 240}" "$(localization "$run/map.yaml")"
  sed -i '1d' "$w/size.yaml"  # the replay camera line with the calibration's size goes
  "$daemon" --config "$w/size.yaml" --check > "$w/size.out" 2>&1; rc=$?
  check "camera size differs from the calibration: exit 2 naming both (got $rc)" \
    '[ $rc -eq 2 ] && grep -q "size.yaml: camera.width/height 320x240 differ from the image size 640x480 of the calibration $run/calib.yaml" "$w/size.out"'
  config "$w/gsize.yaml" "$(localization "$run/map.yaml")" \
    "cameras: [{role: signs, backend: replay}, {role: ground, backend: replay, width: 80, height: 60}]"
  sed -i -e '/^camera: /d' -e '/^visual_odometry: /d' "$w/gsize.yaml"
  "$daemon" --config "$w/gsize.yaml" --check > "$w/gsize.out" 2>&1; rc=$?
  check "ground camera size differs from robot.yaml's ground_camera: exit 2 naming both (got $rc)" \
    '[ $rc -eq 2 ] && grep -q "gsize.yaml: cameras\[1\].width/height 80x60 differ from ground_camera.s 160x120 in $run/robot.yaml" "$w/gsize.out"'
  awk '/^ground_camera:/ { skip = 1; next } /^[^ #]/ { skip = 0 } !skip' "$run/robot.yaml" > "$w/robot_noground.yaml"
  config "$w/noground.yaml" "$(localization "$run/map.yaml" | sed "s|$run/robot.yaml|$w/robot_noground.yaml|")" \
    "$two_cameras"
  sed -i -e '/^camera: /d' -e '/^visual_odometry: /d' "$w/noground.yaml"
  "$daemon" --config "$w/noground.yaml" --check > "$w/noground.out" 2>&1; rc=$?
  check "ground camera without robot.yaml ground_camera: exit 2 (got $rc)" \
    '[ $rc -eq 2 ] && grep -q "noground.yaml: cameras\[1\]: a ground camera, but .*robot_noground.yaml has no ground_camera block" "$w/noground.out"'
  config "$w/nokey.yaml" "localization: {map: $run/map.yaml}"
  "$daemon" --config "$w/nokey.yaml" > "$w/nokey.out" 2>&1; rc=$?
  check "localization without calib: exit 2 (got $rc)" \
    '[ $rc -eq 2 ] && grep -q "nokey.yaml: localization.calib: required" "$w/nokey.out"'
  sed "s|$run/log.mcap|$w/no-such-log.mcap|" "$w/onboard.yaml" > "$w/nolog.yaml"
  "$daemon" --config "$w/nolog.yaml" > "$w/nolog.out" 2>&1; rc=$?
  check "missing recording: exit 1 naming it (got $rc)" \
    '[ $rc -eq 1 ] && grep -q "replay: .*no-such-log.mcap" "$w/nolog.out"'
  printf 'camera: {backend: replay}\nencoders: [{name: l, backend: gpiod, line_a: 0, line_b: 1}]\nreplay: {path: x.mcap}\n' > "$w/mixed.yaml"
  "$daemon" --config "$w/mixed.yaml" > "$w/mixed.out" 2>&1; rc=$?
  check "replay mixed with gpiod: exit 2 (got $rc)" '[ $rc -eq 2 ] && grep -q "cannot be mixed" "$w/mixed.out"'
  ;;
slam)
  w=$work/slam; rm -rf "$w"; mkdir -p "$w"
  config "$w/onboard.yaml" "$(localization "$w/slam-map.yaml")" "  mode: slam" "  map_period_s: 1"
  "$daemon" --config "$w/onboard.yaml" > "$w/run.out" 2>&1 &
  pid=$!
  # Until the north sign is in the periodic map (or the replay's end), then SIGTERM.
  for i in $(seq 1 80); do
    grep -q "signs=[1-9]" "$w/run.out" 2>/dev/null && break
    sleep 0.1
  done
  kill -TERM $pid; wait $pid; rc=$?
  check "SIGTERM: exit 0 (got $rc)" '[ $rc -eq 0 ] && grep -q "shutdown (SIGTERM)" "$w/run.out"'
  check "status lines carry the slam state" \
    'grep -q "^status .*| slam detections=[0-9]* signs=[0-9]* map_writes=[0-9]* | estimate t=" "$w/run.out"'
  check "map written periodically and on SIGTERM" \
    'grep -Eq "signlocd: slam: .* signs written to $w/slam-map.yaml \(([2-9]|[1-9][0-9]+) writes\)" "$w/run.out"'
  check "no temporary file left" '[ ! -e "$w/slam-map.yaml.tmp" ]'
  "$signloc" localize "$run/log.mcap" --map "$w/slam-map.yaml" --calib "$run/calib.yaml" \
    --robot "$run/robot.yaml" --weights "$src/data/detector/perceptron.txt" --no-progress \
    -o "$w/out" > "$w/localize.out" 2>&1; rc=$?
  check "localize reads the slam map (exit 0, got $rc)" '[ $rc -eq 0 ]'
  # The north sign (7.5, 13.0), facing south: the one the route G -> C looks at.
  near=$(sed -n 's/.*x_m: \([-0-9.e]*\), y_m: \([-0-9.e]*\),.*/\1 \2/p' "$w/slam-map.yaml" |
    awk '{ if (sqrt(($1 - 7.5) ^ 2 + ($2 - 13.0) ^ 2) < 0.3) n++ } END { print n + 0 }')
  check "the north sign mapped within 0.3 m (found $near)" '[ "$near" -ge 1 ]'
  config "$w/noinit.yaml" "$(localization "$w/m.yaml" | sed "s|$run/robot.yaml|$w/noinit-robot.yaml|")" "  mode: slam"
  awk '/^initial_pose:/ { skip = 1; next } skip && /^  / { next } { skip = 0; print }' \
    "$run/robot.yaml" > "$w/noinit-robot.yaml"
  "$daemon" --config "$w/noinit.yaml" --check > "$w/noinit.out" 2>&1; rc=$?
  check "slam without robot.yaml's initial_pose: exit 2 naming it (got $rc)" \
    '[ $rc -eq 2 ] && grep -q "noinit-robot.yaml: slam needs initial_pose" "$w/noinit.out"'
  config "$w/nodir.yaml" "$(localization "$w/no/such/dir/map.yaml")" "  mode: slam"
  "$daemon" --config "$w/nodir.yaml" --check > "$w/nodir.out" 2>&1; rc=$?
  check "slam map in a missing directory: exit 2 naming it (got $rc)" \
    '[ $rc -eq 2 ] && grep -q "map (the slam output): .*no/such/dir/map.yaml" "$w/nodir.out"'
  ;;
kill9)
  w=$work/kill9; rm -rf "$w"; mkdir -p "$w"
  config "$w/onboard.yaml" "recording: {enabled: true, path: $w/rec.mcap, frame_decimation: 1}"
  "$daemon" --config "$w/onboard.yaml" > "$w/run.out" 2>&1 &
  pid=$!
  sleep 3.5
  kill -9 $pid; wait $pid 2>/dev/null; rc=$?
  check "killed by SIGKILL (got $rc)" '[ $rc -eq 137 ]'
  "$signloc" log-info "$w/rec.mcap" > "$w/info.out" 2>&1; rc=$?
  cat "$w/info.out"
  check "log-info reads it: exit 1 (damaged: not closed), got $rc" '[ $rc -eq 1 ]'
  check "no summary (the writer never closed)" 'grep -q "summary *absent" "$w/info.out"'
  check "every chunk before the last readable: >= 2 chunks, 0 skipped" \
    'grep -Eq "chunks +([2-9]|[1-9][0-9]+) \(0 skipped as damaged\)" "$w/info.out"'
  check "the only issue is the missing end of the file" \
    'grep -Eq "issues +1$" "$w/info.out" && grep -q "not closed" "$w/info.out"'
  check "frames, ticks and visual odometry recorded" \
    'grep -Eq "/camera/image +[1-9]" "$w/info.out" && grep -Eq "/odometry/wheel_ticks +[1-9][0-9]" "$w/info.out" && grep -Eq "/odometry/visual +[1-9]" "$w/info.out"'
  "$signloc" localize "$w/rec.mcap" --map "$run/map.yaml" --calib "$run/calib.yaml" \
    --robot "$run/robot.yaml" --weights "$src/data/detector/perceptron.txt" --no-progress \
    -o "$w/out" > "$w/localize.out" 2>&1; rc=$?
  cat "$w/localize.out"
  check "localize replays the killed recording (exit 1: damaged, readable part replayed; got $rc)" \
    '[ $rc -eq 1 ] && grep -q "readable part was replayed" "$w/localize.out"'
  check "trajectory written" '[ "$(wc -l < "$w/out/trajectory.tum")" -gt 50 ]'
  ;;
*) echo "unknown mode $mode"; exit 2 ;;
esac
[ $fail -eq 0 ] || { echo "--- outputs"; for f in "$w"/*.out; do echo "== $f"; cut -c1-400 "$f"; done; }
exit $fail
