#include "alloc_counter.hpp"

#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <new>

#include <Eigen/Core>

#if defined(__SANITIZE_ADDRESS__)
#define SIGNLOC_ALLOC_VIA_SANITIZER 1
// From <sanitizer/allocator_interface.h> (not shipped with GCC's runtime on Debian 12).
extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*malloc_hook)(const volatile void*,
                                                                             std::size_t),
                                                         void (*free_hook)(const volatile void*));
#else
#define SIGNLOC_ALLOC_VIA_SANITIZER 0
#endif

namespace {
std::atomic<std::uint64_t> g_allocations{0};
std::atomic<bool> g_active{false};
inline void countOne() noexcept {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace

#if SIGNLOC_ALLOC_VIA_SANITIZER

namespace {
void onMalloc(const volatile void*, std::size_t) {
  countOne();
}
void onFree(const volatile void*) {}
struct InstallHooks {
  InstallHooks() {
    __sanitizer_install_malloc_and_free_hooks(onMalloc, onFree);
    g_active = true;
  }
} g_install_hooks;
}  // namespace

#else  // replace the allocator entry points, forwarding to glibc

extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void __libc_free(void*);

void* malloc(std::size_t n) {
  countOne();
  return __libc_malloc(n);
}
void* calloc(std::size_t count, std::size_t n) {
  countOne();
  return __libc_calloc(count, n);
}
void* realloc(void* p, std::size_t n) {
  countOne();
  return __libc_realloc(p, n);
}
void free(void* p) {
  __libc_free(p);
}
}

namespace {
void* allocateOrNull(std::size_t n, std::size_t alignment) noexcept {
  if (n == 0) n = 1;
  countOne();
  return alignment <= alignof(std::max_align_t) ? __libc_malloc(n) : __libc_memalign(alignment, n);
}
void* allocateOrThrow(std::size_t n, std::size_t alignment) {
  void* p = allocateOrNull(n, alignment);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
struct MarkActive {
  MarkActive() { g_active = true; }
} g_mark_active;
}  // namespace

void* operator new(std::size_t n) {
  return allocateOrThrow(n, 0);
}
void* operator new[](std::size_t n) {
  return allocateOrThrow(n, 0);
}
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  return allocateOrNull(n, 0);
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  return allocateOrNull(n, 0);
}
void* operator new(std::size_t n, std::align_val_t a) {
  return allocateOrThrow(n, static_cast<std::size_t>(a));
}
void* operator new[](std::size_t n, std::align_val_t a) {
  return allocateOrThrow(n, static_cast<std::size_t>(a));
}
void* operator new(std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  return allocateOrNull(n, static_cast<std::size_t>(a));
}
void* operator new[](std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  return allocateOrNull(n, static_cast<std::size_t>(a));
}
void operator delete(void* p) noexcept {
  __libc_free(p);
}
void operator delete[](void* p) noexcept {
  __libc_free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  __libc_free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  __libc_free(p);
}
void operator delete(void* p, std::align_val_t) noexcept {
  __libc_free(p);
}
void operator delete[](void* p, std::align_val_t) noexcept {
  __libc_free(p);
}
void operator delete(void* p, std::size_t, std::align_val_t) noexcept {
  __libc_free(p);
}
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept {
  __libc_free(p);
}
void operator delete(void* p, const std::nothrow_t&) noexcept {
  __libc_free(p);
}
void operator delete[](void* p, const std::nothrow_t&) noexcept {
  __libc_free(p);
}

#endif

namespace signloc::test {

std::uint64_t allocationCount() noexcept {
  return g_allocations.load(std::memory_order_relaxed);
}
bool allocationCountingActive() noexcept {
  return g_active.load();
}

AllocationScope::AllocationScope() noexcept
    : start_(allocationCount()), eigen_was_allowed_(Eigen::internal::is_malloc_allowed()) {
  Eigen::internal::set_is_malloc_allowed(false);
}

AllocationScope::~AllocationScope() {
  Eigen::internal::set_is_malloc_allowed(eigen_was_allowed_);
}

}  // namespace signloc::test
