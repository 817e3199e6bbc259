#!/usr/bin/env bash
# aarch64 VM (`qemu-system-aarch64 -M virt`, Debian's arm64 kernel, PL061 GPIO built in): boots
# `signloc_vm_probe encoders` (gpiod encoder backend + sensor threads + merger) while
# tests/vm/pl061_drive.py drives the PL061 inputs from the host through the qtest socket and
# checks the decoded tick counts are exact.
#   run-pl061.sh PROBE WORKDIR        exit 0 pass, 1 fail, 77 skipped
set -euo pipefail
source "$(dirname "$0")/lib.sh"
probe=$1 work=$2
need_tool qemu-system-aarch64 "package qemu-system-arm"
need_tool cpio "package cpio"
need_tool python3 "package python3"
load_kernels
kernel=$VM_CACHE/k-arm64/boot/vmlinuz-$KVER_ARM64
[ -r "$kernel" ] || skip "kernel $kernel missing (run scripts/fetch-kernels)"
bb=$VM_CACHE/busybox-arm64/bin/busybox
[ -x "$bb" ] || skip "arm64 busybox missing in $VM_CACHE (run scripts/fetch-kernels)"
[ -x "$probe" ] || { echo "FAIL: probe $probe not built" >&2; exit 1; }

rm -rf "$work"; mkdir -p "$work/root"/{bin,dev,proc,sys,tmp}
root=$work/root
cp "$bb" "$root/bin/busybox"
for a in sh mount cat echo sleep ls; do ln -s busybox "$root/bin/$a"; done
cp "$probe" "$root/bin/signloc_vm_probe"
cat > "$root/init" <<'INIT'
#!/bin/sh
mount -t proc proc /proc; mount -t sysfs sys /sys; mount -t devtmpfs dev /dev
/bin/signloc_vm_probe encoders gpiochip0; rc=$?
/bin/signloc_vm_probe poweroff $rc
INIT
chmod +x "$root/init"
pack_initramfs "$root" "$work/initramfs.cpio.gz"

log=$work/serial.log qt=$work/qtest.sock qmp=$work/qmp.sock
rm -f "$log" "$qt" "$qmp"
start=$(date +%s.%N)
timeout 180 qemu-system-aarch64 -M virt -cpu cortex-a57 -smp 2 -m 512 -accel tcg,thread=multi \
  -kernel "$kernel" -initrd "$work/initramfs.cpio.gz" \
  -append "console=ttyAMA0 quiet loglevel=4 panic=-1" \
  -display none -monitor none -serial "file:$log" -no-reboot \
  -qtest "unix:$qt,server=on,wait=off" -qtest-log /dev/null -qmp "unix:$qmp,server=on,wait=off" &
qpid=$!
set +e
python3 "$here/pl061_drive.py" "$qt" "$qmp" "$log"
drive_rc=$?
wait "$qpid"; q=$?
set -e
grep -aE '^(CHECK|FIGURE|GPIOTEST|ENCODER|TEST_EXIT_CODE|  )' "$log" | tr -d '\r' || true
echo "vm: boot + test $(awk -v a="$start" -v b="$(date +%s.%N)" 'BEGIN{printf "%.1f", b - a}') s, qemu status $q"
rc=$(tr -d '\r' < "$log" | sed -n 's/^TEST_EXIT_CODE=\([0-9]*\).*/\1/p' | tail -1)
[ -n "$rc" ] || { echo "FAIL: the guest did not report TEST_EXIT_CODE (see $log)"; exit 1; }
[ "$rc" = 0 ] || { echo "FAIL: guest test exit code $rc"; exit 1; }
[ "$drive_rc" = 0 ] || { echo "FAIL: tick counts differ from the driven sequence"; exit 1; }
echo "PASS"
