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
# are rejected.
bad=$work/foxglove-bad
mkdir -p "$bad"
node "$here/make_bad_mcap.js" "$bad"
for f in missing_field wrong_schema bad_image; do
  if node "$here/decode_mcap.js" "$bad/$f.mcap" >"$bad/$f.log" 2>&1; then
    echo "FAIL: decode_mcap.js accepted $bad/$f.mcap"
    exit 1
  fi
  grep -q "decode_mcap: FAIL" "$bad/$f.log" || { cat "$bad/$f.log"; exit 1; }
done
echo "decode_mcap.js rejects the three bad files"
exec node "$here/decode_mcap.js" \
  "$work/out/result.mcap" --expect /camera/image,/odometry/wheel_ticks,/odometry/visual,/events/control_point,/groundtruth/pose,/localization/estimate,/localization/truth,/localization/particles,/localization/detections,/tf,/map/signs,/camera/annotations,/camera/calibration,/log \
  --layout "$src/data/foxglove/signloc-layout.json" \
  "$work/run/log.mcap" --expect /camera/image,/odometry/wheel_ticks,/odometry/visual,/events/control_point,/groundtruth/pose
