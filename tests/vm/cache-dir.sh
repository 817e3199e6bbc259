# Sourced by scripts/fetch-kernels and tests/vm/*.sh: where the Debian kernels for the VM tests
# live. $SIGNLOC_VM_CACHE wins; else /var/cache/signloc-vm when it exists or can be created
# (shared by all checkouts of the machine); else build/vm-cache in the source tree.
signloc_vm_cache_dir() {
  local src=$1
  if [ -n "${SIGNLOC_VM_CACHE:-}" ]; then echo "$SIGNLOC_VM_CACHE"; return; fi
  if [ -w /var/cache/signloc-vm ] || { [ ! -e /var/cache/signloc-vm ] && mkdir -p /var/cache/signloc-vm 2>/dev/null; }; then
    echo /var/cache/signloc-vm; return
  fi
  echo "$src/build/vm-cache"
}
