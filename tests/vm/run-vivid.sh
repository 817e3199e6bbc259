#!/usr/bin/env bash
# x86-64 VM with Debian's kernel and the vivid driver: runs `signloc_vm_probe camera` (the V4L2
# backend: YUYV + GREY 640x480 streaming, unplug by sysfs unbind, reopen after bind) and
# `signloc_vm_probe pipeline` (capture thread -> merger latency) as the guest's init.
# With SIGNLOCD, also runs the daemon (dynamically linked; its libraries are copied from the
# host with ldd) on vivid for a few seconds: live capture thread, status lines, clean stop.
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
camera: {backend: v4l2, device: /dev/video0, format: YUYV, fps: 30, thread: {fifo_priority: 10}}
status_period_s: 1.0
YAML
fi
echo "$run_daemon" > "$root/run_daemon"
cat > "$root/init" <<'INIT'
#!/bin/sh
mount -t proc proc /proc; mount -t sysfs sys /sys; mount -t devtmpfs dev /dev
for m in /mods/*.ko; do
  case $m in *vivid.ko) insmod $m n_devs=1 node_types=0x1 ;; *) insmod $m ;; esac || echo "insmod $m failed"
done
/bin/signloc_vm_probe camera /dev/video0 /sys/bus/platform/drivers/vivid vivid.0; r1=$?
/bin/signloc_vm_probe pipeline /dev/video0; r2=$?
r3=0
if [ "$(cat /run_daemon)" = 1 ]; then
  /bin/signlocd --config /vivid.yaml --duration-s 4 > /tmp/daemon.out 2>&1; r3=$?
  sed 's/^/DAEMON /' /tmp/daemon.out
  echo "DAEMON_EXIT=$r3"
fi
/bin/signloc_vm_probe poweroff $((r1 | r2 | r3))
INIT
chmod +x "$root/init"
pack_initramfs "$root" "$work/initramfs.cpio.gz"

log=$work/serial.log
run_x86_vm "$kernel" "$work/initramfs.cpio.gz" "$log"
grep -aE '^(CHECK|FIGURE|V4L2TEST|PIPELINETEST|DAEMON|TEST_EXIT_CODE|  )' "$log" | tr -d '\r' || true
rc=$guest_rc
[ -n "$rc" ] || { echo "FAIL: the guest did not report an exit code (qemu status $qemu_status; see $log)"; exit 1; }
grep -aq '^V4L2TEST PASS' "$log" || { echo "FAIL: no V4L2TEST PASS in $log"; exit 1; }
grep -aq '^PIPELINETEST PASS' "$log" || { echo "FAIL: no PIPELINETEST PASS in $log"; exit 1; }
[ "$rc" = 0 ] || { echo "FAIL: guest test exit code $rc"; exit 1; }
if [ "$run_daemon" = 1 ]; then
  # At least one status line with frames counted, and a clean stop.
  tr -d '\r' < "$log" | grep -aqE '^DAEMON status .* frames=[1-9]' ||
    { echo "FAIL: signlocd status shows no frames"; exit 1; }
  tr -d '\r' < "$log" | grep -aq '^DAEMON signlocd: shutdown (duration reached)' ||
    { echo "FAIL: signlocd did not shut down cleanly"; exit 1; }
fi
echo "PASS"
