#!/bin/sh
# ctest foxglove_decode_mcap: the real npm clients (decode_mcap.js) decode every message of the
# result MCAP and of the simulated log that tool_localize (tests/firmware/localize.cmake) wrote,
# after rejecting three broken files (make_bad_mcap.js).
#   run_decode.sh SOURCE_DIR LOCALIZE_WORK_DIR
# Exit 77 (ctest SKIP) when node or the npm packages are missing: `scripts/setup` installs both
# (`npm ci` in tests/foxglove).
set -eu
src=$1 work=$2
here=$src/tests/foxglove
if ! command -v node >/dev/null 2>&1; then
  echo "SKIP: node is not installed (scripts/setup installs it)"
  exit 77
fi
if [ ! -d "$here/node_modules/@mcap/core" ]; then
  echo "SKIP: $here/node_modules is missing (scripts/setup runs npm ci there)"
  exit 77
fi
# The check can fail: files with a missing field, a schema of another shape and a short image
# (make_bad_mcap.js) must be rejected.
bad=$work/foxglove-bad
mkdir -p "$bad"
node "$here/make_bad_mcap.js" "$bad"
exec node "$here/decode_mcap.js" \
  --must-fail "$bad/missing_field.mcap" --must-fail "$bad/wrong_schema.mcap" \
  --must-fail "$bad/bad_image.mcap" \
  "$work/out/result.mcap" --expect /camera/image,/odometry/wheel_ticks,/odometry/visual,/events/control_point,/groundtruth/pose,/localization/estimate,/localization/truth,/localization/particles,/localization/detections,/tf,/map/signs,/camera/annotations,/camera/calibration,/log \
  --layout "$src/data/foxglove/signloc-layout.json" \
  "$work/trunc/result.mcap" --expect-text /log:truncated.mcap \
  "$work/run/log.mcap" --expect /camera/image,/odometry/wheel_ticks,/odometry/visual,/events/control_point,/groundtruth/pose
