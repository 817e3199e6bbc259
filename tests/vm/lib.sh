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
# pack_initramfs ROOT OUT: newc cpio, gzip -1 (fast; the kernel unpacks it in well under a second)
pack_initramfs() { (cd "$1" && find . | cpio -o -H newc --quiet) | gzip -1 > "$2"; }
