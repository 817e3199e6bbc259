#!/bin/sh
# Builds the .deb with CPack and installs it into a clean, empty root with dpkg --root (no
# maintainer scripts, no dependencies present: --force-depends; foreign architecture:
# --force-architecture). Checks the daemon, the unit file and the example configuration land
# where the unit expects them, and that the packaged daemon runs (through $EMULATOR).
#   deb_install.sh BUILD_DIR WORK_DIR DEB_ARCH
set -eu
build=$1 work=$2 arch=$3
emu=${EMULATOR:-}
rm -rf "$work"; mkdir -p "$work/root/var/lib/dpkg/info" "$work/root/var/lib/dpkg/updates"
touch "$work/root/var/lib/dpkg/status" "$work/root/var/lib/dpkg/available"
(cd "$work" && cpack --config "$build/CPackConfig.cmake" -B "$work/pkg" > cpack.log 2>&1) ||
  { cat "$work/cpack.log"; exit 1; }
deb=$(ls "$work"/pkg/*.deb | head -1)
echo "package: $(basename "$deb")"
dpkg-deb -f "$deb" Package Architecture Depends
[ "$(dpkg-deb -f "$deb" Architecture)" = "$arch" ] || { echo "FAIL: architecture is not $arch"; exit 1; }
dpkg --root="$work/root" --log=/dev/null --force-depends --force-architecture --force-not-root \
  -i "$deb"
r=$work/root
for f in usr/bin/signlocd usr/bin/signloc usr/lib/systemd/system/signlocd.service \
         usr/share/signloc/onboard.yaml etc/signloc/onboard.yaml \
         usr/share/signloc/signs/parking-e.yaml usr/share/signloc/detector/perceptron.txt; do
  [ -e "$r/$f" ] || [ -e "$r/${f#usr/}" ] || { echo "FAIL: $f not installed"; exit 1; }
done
dpkg --root="$r" -s signloc | grep -q '^Status: install ok installed' || { echo "FAIL: dpkg status"; exit 1; }
grep -q '^ExecStart=/usr/bin/signlocd --config /etc/signloc/onboard.yaml' \
  "$r/usr/lib/systemd/system/signlocd.service"
# The configuration the unit reads is the package's conffile, and it is a valid configuration.
dpkg --root="$r" -s signloc | grep -q '^ /etc/signloc/onboard.yaml [0-9a-f]' ||
  { echo "FAIL: /etc/signloc/onboard.yaml is not a conffile"; dpkg --root="$r" -s signloc; exit 1; }
file "$r/usr/bin/signlocd"
$emu "$r/usr/bin/signlocd" --version
$emu "$r/usr/bin/signlocd" --config "$r/etc/signloc/onboard.yaml" --check
echo "PASS: $(basename "$deb") installed into a clean root"
