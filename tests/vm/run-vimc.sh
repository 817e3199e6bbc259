#!/usr/bin/env bash
# x86-64 VM with Debian's kernel and the vimc driver (built out of tree by scripts/fetch-kernels):
# runs signloc_vm_libcamera_probe, i.e. signloc's libcamera backend through libcamera's own Vimc
# pipeline handler (streaming through the sensor-thread path, stop/start, unbind -> -ENODEV ->
# bind -> reopen). The guest has no udevd; `signloc_vm_probe udev-bridge` does the part of its
# job libcamera needs (device database entries, hot-plug events; see vm_probe_udev.cpp).
# The probe is dynamically linked: it, libcamera's vimc IPA module and proxy and all their
# shared libraries are copied from the host (ldd).
#   run-vimc.sh PROBE LIBCAMERA_PROBE WORKDIR     exit 0 pass, 1 fail, 77 skipped
set -euo pipefail
source "$(dirname "$0")/lib.sh"
probe=$1 lcprobe=$2 work=$3
need_x86_vm
[ -e "$kroot/lib/modules/$kver/extra/vimc.ko" ] ||
  skip "vimc.ko missing in $kroot/lib/modules/$kver/extra (scripts/fetch-kernels builds it from linux-source-6.1)"
[ -x "$probe" ] && [ -x "$lcprobe" ] || { echo "FAIL: probes $probe / $lcprobe not built" >&2; exit 1; }
libcamera_so=$(ldd "$lcprobe" | awk '/libcamera\.so/ {print $3}')
# Where libcamera looks for IPA modules (its build-time libdir: the real path, not /lib).
ipa_dir=$(dirname "$(readlink -f "$libcamera_so")")/libcamera
[ -e "$ipa_dir/ipa_vimc.so" ] || skip "libcamera's vimc IPA missing in $ipa_dir (package libcamera-ipa)"

rm -rf "$work"; mkdir -p "$work/root"/{bin,dev,proc,sys,mods,tmp,run}
root=$work/root
cp /bin/busybox "$root/bin/busybox"
for a in sh mount insmod cat echo sleep ls kill tee grep sed; do ln -s busybox "$root/bin/$a"; done
i=0
for m in $(modprobe -d "$kroot" -S "$kver" --show-depends vimc | awk '$1 == "insmod" {print $2}'); do
  i=$((i + 1)); cp "$m" "$root/mods/$(printf %02d $i)-$(basename "$m")"
done
cp "$probe" "$root/bin/signloc_vm_probe"
cp "$lcprobe" "$root/bin/signloc_vm_libcamera_probe"
mkdir -p "$root$ipa_dir" "$root/usr/share/libcamera/ipa"
cp -a "$ipa_dir"/ipa_vimc.so* "$ipa_dir/vimc_ipa_proxy" "$root$ipa_dir/"
cp -a /usr/share/libcamera/ipa/vimc "$root/usr/share/libcamera/ipa/" 2>/dev/null || true
copy_libs "$root" "$lcprobe" "$ipa_dir/ipa_vimc.so" "$ipa_dir/vimc_ipa_proxy"
cat > "$root/init" <<'INIT'
#!/bin/sh
mount -t proc proc /proc; mount -t sysfs sys /sys; mount -t devtmpfs dev /dev
mkdir -p /dev/shm; mount -t tmpfs tmpfs /dev/shm; mount -t tmpfs tmpfs /tmp; mount -t tmpfs tmpfs /run
for m in /mods/*.ko; do insmod $m || echo "insmod $m failed"; done
/bin/signloc_vm_probe udev-bridge > /tmp/udev.log 2>&1 &
bridge=$!
while ! grep -q UDEV_BRIDGE_READY /tmp/udev.log; do sleep 0.1; done
# On the console as it runs (a slow guest still shows how far it got), and kept for BIND_NS.
{ /bin/signloc_vm_libcamera_probe /sys/bus/platform/drivers/vimc vimc.0 2>&1; echo $? > /tmp/r1; } |
  tee /tmp/probe.out
r1=$(cat /tmp/r1)
bind_ns=$(sed -n 's/^BIND_NS=//p' /tmp/probe.out)
/bin/signloc_vm_libcamera_probe reopen "${bind_ns:-0}"; r2=$?
rc=$((r1 | r2))
kill $bridge
echo "  udev events bridged: $(grep -c '^UDEV_BRIDGE [a-z]' /tmp/udev.log)"
/bin/signloc_vm_probe poweroff $rc
INIT
chmod +x "$root/init"
pack_initramfs "$root" "$work/initramfs.cpio.gz"

log=$work/serial.log
run_x86_vm "$kernel" "$work/initramfs.cpio.gz" "$log"
grep -aE '^(CHECK|FIGURE|LIBCAMERATEST|TEST_EXIT_CODE|  )' "$log" | tr -d '\r' || true
[ -n "$guest_rc" ] || { echo "FAIL: the guest did not report an exit code (qemu status $qemu_status; see $log)"; exit 1; }
grep -aq '^LIBCAMERATEST PASS' "$log" || { echo "FAIL: no LIBCAMERATEST PASS in $log"; exit 1; }
grep -aq '^LIBCAMERAREOPENTEST PASS' "$log" || { echo "FAIL: no LIBCAMERAREOPENTEST PASS in $log"; exit 1; }
[ "$guest_rc" = 0 ] || { echo "FAIL: guest test exit code $guest_rc"; exit 1; }
echo "PASS"
