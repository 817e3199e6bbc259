#!/usr/bin/env bash
# x86-64 VM with Debian's kernel and the vivid driver: runs `signloc_vm_probe camera` (the V4L2
# backend: YUYV + GREY 640x480 streaming, unplug by sysfs unbind, reopen after bind) and
# `signloc_vm_probe pipeline` (capture thread -> merger latency) as the guest's init.
# vivid is loaded with two devices (n_devs=2). With SIGNLOCD, also runs the daemon (dynamically
# linked; its libraries are copied from the host with ldd) on both at once for a few seconds:
# two cameras (signs on /dev/video0, ground on /dev/video1), each in its own capture thread,
# both rates checked in the status lines, clean stop; then again with the ground camera's
# max_unavailable_s and vivid unbound under it (its one platform device vivid.0 holds both
# instances): signlocd must exit 3 naming the ground camera.
#   run-vivid.sh PROBE WORKDIR [SIGNLOCD]     exit 0 pass, 1 fail, 77 skipped
set -euo pipefail
source "$(dirname "$0")/lib.sh"
probe=$1 work=$2 daemon=${3:-}
need_x86_vm
[ -x "$probe" ] || { echo "FAIL: probe $probe not built" >&2; exit 1; }

rm -rf "$work"; mkdir -p "$work/root"/{bin,dev,proc,sys,mods,tmp}
root=$work/root
cp /bin/busybox "$root/bin/busybox"
for a in sh mount insmod cat echo sleep ls; do ln -s busybox "$root/bin/$a"; done
i=0
for m in $(modprobe -d "$kroot" -S "$kver" --show-depends vivid | awk '$1 == "insmod" {print $2}'); do
  i=$((i + 1)); cp "$m" "$root/mods/$(printf %02d $i)-$(basename "$m")"
done
[ "$i" -gt 0 ] || { echo "FAIL: vivid module chain not found under $kroot" >&2; exit 1; }
cp "$probe" "$root/bin/signloc_vm_probe"
run_daemon=0
if [ -n "$daemon" ] && [ -x "$daemon" ]; then
  run_daemon=1
  cp "$daemon" "$root/bin/signlocd"
  copy_libs "$root" "$daemon"
  cat > "$root/vivid.yaml" <<'YAML'
cameras:
  - {role: signs, backend: v4l2, device: /dev/video0, format: YUYV, fps: 25, thread: {fifo_priority: 10}}
  - {role: ground, backend: v4l2, device: /dev/video1, format: GREY, width: 320, height: 180, fps: 60}
status_period_s: 1.0
YAML
  sed 's/fps: 60}/fps: 60, max_unavailable_s: 1}/' "$root/vivid.yaml" > "$root/vivid-unplug.yaml"
fi
echo "$run_daemon" > "$root/run_daemon"
cat > "$root/init" <<'INIT'
#!/bin/sh
mount -t proc proc /proc; mount -t sysfs sys /sys; mount -t devtmpfs dev /dev
for m in /mods/*.ko; do
  case $m in *vivid.ko) insmod $m n_devs=2 node_types=0x1,0x1 ;; *) insmod $m ;; esac || echo "insmod $m failed"
done
/bin/signloc_vm_probe camera /dev/video0 /sys/bus/platform/drivers/vivid vivid.0; r1=$?
/bin/signloc_vm_probe pipeline /dev/video0; r2=$?
r3=0
if [ "$(cat /run_daemon)" = 1 ]; then
  /bin/signlocd --config /vivid.yaml --duration-s 4 > /tmp/daemon.out 2>&1; r3=$?
  sed 's/^/DAEMON /' /tmp/daemon.out
  echo "DAEMON_EXIT=$r3"
  (sleep 2; echo vivid.0 > /sys/bus/platform/drivers/vivid/unbind) &
  /bin/signlocd --config /vivid-unplug.yaml --duration-s 10 > /tmp/unplug.out 2>&1
  echo "UNPLUG_EXIT=$?"
  sed 's/^/UNPLUG /' /tmp/unplug.out
fi
/bin/signloc_vm_probe poweroff $((r1 | r2 | r3))
INIT
chmod +x "$root/init"
pack_initramfs "$root" "$work/initramfs.cpio.gz"

log=$work/serial.log
run_x86_vm "$kernel" "$work/initramfs.cpio.gz" "$log"
grep -aE '^(CHECK|FIGURE|V4L2TEST|PIPELINETEST|DAEMON|UNPLUG|TEST_EXIT_CODE|  )' "$log" | tr -d '\r' || true
rc=$guest_rc
[ -n "$rc" ] || { echo "FAIL: the guest did not report an exit code (qemu status $qemu_status; see $log)"; exit 1; }
grep -aq '^V4L2TEST PASS' "$log" || { echo "FAIL: no V4L2TEST PASS in $log"; exit 1; }
grep -aq '^PIPELINETEST PASS' "$log" || { echo "FAIL: no PIPELINETEST PASS in $log"; exit 1; }
[ "$rc" = 0 ] || { echo "FAIL: guest test exit code $rc"; exit 1; }
if [ "$run_daemon" = 1 ]; then
  # Both cameras stream at once, each at its own rate (vivid's webcam input: 1/25 s at 640x480,
  # 1/60 s at 320x180): every status line after the first shows both streaming (>= 2 fps) and
  # the ground camera at > 1.3 x the signs camera's rate (2.4 x nominal: two independent
  # streams). Absolute rates are not checked: TCG on a loaded host skips frames (counted as
  # dropped), 16-27 / 28-49 fps at load 14, 6-7 / 10-13 fps at load 27. Then a clean stop.
  tr -d '\r' < "$log" | grep -a '^DAEMON status ' | sed 1d | awk '
    { for (i = 1; i < NF; ++i) if ($i == "camera") rate[$(i + 1)] = $(i + 2); n++
      if (rate["signs"] >= 2 && rate["ground"] > 1.3 * rate["signs"]) ok++
      printf "FIGURE signlocd_two_cameras %s signs %s fps ground %s fps\n", $3, rate["signs"], rate["ground"] }
    END { exit !(n >= 2 && ok == n) }' ||
    { echo "FAIL: signlocd status does not show both cameras >= 2 fps and ground > 1.3 x signs in every line"; exit 1; }
  tr -d '\r' < "$log" | grep -aq '^DAEMON signlocd: shutdown (duration reached)' ||
    { echo "FAIL: signlocd did not shut down cleanly"; exit 1; }
  tr -d '\r' < "$log" | grep -aq '^UNPLUG_EXIT=3' ||
    { echo "FAIL: signlocd did not exit 3 with its ground camera unplugged"; exit 1; }
  tr -d '\r' < "$log" | grep -aqE '^UNPLUG signlocd: camera ground unavailable for [0-9.]+ s \(max_unavailable_s 1\): /dev/video1: .*exiting so that the service manager restarts signlocd' ||
    { echo "FAIL: no clear message naming the unavailable camera"; exit 1; }
fi
echo "PASS"
