# Shared by the VM test scripts (sourced). Exit code 77 = skipped (ctest SKIP_RETURN_CODE).
here=$(cd "$(dirname "$0")" && pwd)
src=$(cd "$here/../.." && pwd)
source "$here/cache-dir.sh"
VM_CACHE=$(signloc_vm_cache_dir "$src")

skip() { echo "SKIP: $*" >&2; exit 77; }
need_tool() { command -v "$1" >/dev/null 2>&1 || skip "$1 not installed ($2; scripts/setup installs it)"; }
load_kernels() {
  [ -r "$VM_CACHE/kernels.env" ] || skip "no Debian kernels in $VM_CACHE (run scripts/fetch-kernels)"
  # shellcheck disable=SC1091
  source "$VM_CACHE/kernels.env"
}
# need_x86_vm: skips unless QEMU, cpio, kmod, busybox and the amd64 kernel are there; sets
# kroot (the extracted kernel package), kver and kernel.
need_x86_vm() {
  need_tool qemu-system-x86_64 "package qemu-system-x86"
  need_tool cpio "package cpio"
  need_tool modprobe "package kmod"
  [ -x /bin/busybox ] || skip "/bin/busybox missing (package busybox-static)"
  load_kernels
  kroot=$VM_CACHE/k-amd64 kver=$KVER_AMD64
  kernel=$kroot/boot/vmlinuz-$kver
  [ -r "$kernel" ] || skip "kernel $kernel missing (run scripts/fetch-kernels)"
}
# pack_initramfs ROOT OUT: newc cpio, gzip -1 (fast; the kernel unpacks it in well under a second)
pack_initramfs() { (cd "$1" && find . | cpio -o -H newc --quiet) | gzip -1 > "$2"; }
# copy_libs ROOT FILE...: copies the shared libraries FILE needs (host ldd) into ROOT.
copy_libs() {
  local root=$1; shift
  for f in "$@"; do ldd "$f"; done | awk '/=>/ {print $3} /ld-linux/ {print $1}' | sort -u |
    while read -r l; do [ -e "$l" ] && cp -L --parents "$l" "$root/"; done
}
# run_x86_vm KERNEL INITRAMFS LOG: boots the x86-64 guest under TCG; sets $qemu_status and
# $guest_rc (the guest's TEST_EXIT_CODE, or the isa-debug-exit status: QEMU exits with
# (rc << 1) | 1; 124 = timeout). Prints the boot + test time. no_timer_check: on a starved host
# the kernel's IO-APIC timer check under TCG can fail and panic the boot ("IO-APIC + timer
# doesn't work").
run_x86_vm() {
  local kernel=$1 initrd=$2 log=$3 start
  start=$(date +%s.%N)
  set +e
  timeout 180 qemu-system-x86_64 -accel tcg,thread=multi -cpu max -smp 2 -m 512 \
    -kernel "$kernel" -initrd "$initrd" \
    -append "console=ttyS0 quiet loglevel=4 panic=-1 no_timer_check" \
    -display none -monitor none -serial "file:$log" -no-reboot \
    -device isa-debug-exit,iobase=0xf4,iosize=0x04
  qemu_status=$?
  set -e
  echo "vm: boot + test $(awk -v a="$start" -v b="$(date +%s.%N)" 'BEGIN{printf "%.1f", b - a}') s, qemu status $qemu_status"
  guest_rc=$(tr -d '\r' < "$log" | sed -n 's/^TEST_EXIT_CODE=\([0-9]*\).*/\1/p' | tail -1)
  if [ -z "$guest_rc" ] && [ $((qemu_status & 1)) -eq 1 ] && [ "$qemu_status" -lt 124 ]; then
    guest_rc=$((qemu_status >> 1))
  fi
}
