/* LD_PRELOAD allocation counter for a running daemon (scripts/memory-budget): counts malloc,
 * calloc, realloc, aligned_alloc, posix_memalign and memalign calls (operator new is malloc in
 * libstdc++) made between SIGUSR1 (sent once the daemon's start-up is over) and SIGUSR2, per
 * thread name
 * (pthread_setname_np; signlocd's sensor threads are named, the main loop is "signlocd"). On
 * SIGUSR2 it writes one line per thread that allocated, then the total,
 *   alloc-trace: thread NAME: N allocations (B bytes) since SIGUSR1
 *   alloc-trace: N allocations (B bytes) since SIGUSR1
 * to stderr (async-signal-safe: write only), so the count covers the live loop up to the
 * signal, not the shutdown, and the call stacks of the first kTraces allocations counted,
 *   alloc-trace: backtrace K: B bytes, thread NAME
 * followed by backtrace_symbols_fd() lines (binary(+offset): addr2line -e BINARY offset).
 * The counters are atomic; nothing here allocates (backtrace() is loaded at start). */
#define _GNU_SOURCE
#include <execinfo.h>
#include <signal.h>
#include <stdatomic.h>
#include <stddef.h>
#include <string.h>
#include <sys/prctl.h>
#include <unistd.h>

extern void* __libc_malloc(size_t);
extern void* __libc_calloc(size_t, size_t);
extern void* __libc_realloc(void*, size_t);
extern void* __libc_memalign(size_t, size_t);

static atomic_int g_started;
static atomic_ulong g_count;
static atomic_ulong g_bytes;

/* Per thread name: a fixed table; a thread finds its slot once (cached in initial-exec TLS, which
 * needs no allocation). */
enum { kSlots = 32 };
static char g_names[kSlots][16];
static atomic_ulong g_slot_count[kSlots];
static atomic_ulong g_slot_bytes[kSlots];
static atomic_int g_slots_used;
static atomic_flag g_table_lock = ATOMIC_FLAG_INIT;
/* Call stacks of the first allocations counted. */
enum { kTraces = 4, kTraceFrames = 24 };
static void* g_trace[kTraces][kTraceFrames];
static int g_trace_frames[kTraces];
static size_t g_trace_bytes[kTraces];
static int g_trace_slot[kTraces];
static atomic_int g_traces_claimed;
static atomic_int g_traces_done[kTraces];

static __thread int tls_slot __attribute__((tls_model("initial-exec"))) = -1;

static int slotOfThisThread(void) {
  if (tls_slot >= 0) return tls_slot;
  char name[16] = {0};
  prctl(PR_GET_NAME, name, 0, 0, 0);
  while (atomic_flag_test_and_set(&g_table_lock)) {
  }
  int n = atomic_load(&g_slots_used), i = 0;
  while (i < n && strncmp(g_names[i], name, 16) != 0) ++i;
  if (i == n && n < kSlots) {
    memcpy(g_names[n], name, 16);
    atomic_store(&g_slots_used, n + 1);
  }
  atomic_flag_clear(&g_table_lock);
  tls_slot = i < kSlots ? i : kSlots - 1;
  return tls_slot;
}

static void note(size_t n) {
  if (atomic_load_explicit(&g_started, memory_order_relaxed)) {
    atomic_fetch_add_explicit(&g_count, 1, memory_order_relaxed);
    atomic_fetch_add_explicit(&g_bytes, n, memory_order_relaxed);
    const int k = slotOfThisThread();
    atomic_fetch_add_explicit(&g_slot_count[k], 1, memory_order_relaxed);
    atomic_fetch_add_explicit(&g_slot_bytes[k], n, memory_order_relaxed);
    /* Claimed before backtrace() runs: an allocation inside it cannot recurse past kTraces. */
    const int t = atomic_fetch_add(&g_traces_claimed, 1);
    if (t < kTraces) {
      g_trace_bytes[t] = n;
      g_trace_slot[t] = k;
      g_trace_frames[t] = backtrace(g_trace[t], kTraceFrames);
      atomic_store(&g_traces_done[t], 1);
    }
  }
}

void* malloc(size_t n) { note(n); return __libc_malloc(n); }
void* calloc(size_t a, size_t b) { note(a * b); return __libc_calloc(a, b); }
void* realloc(void* p, size_t n) { note(n); return __libc_realloc(p, n); }
void* memalign(size_t a, size_t n) { note(n); return __libc_memalign(a, n); }
void* aligned_alloc(size_t a, size_t n) { note(n); return __libc_memalign(a, n); }
int posix_memalign(void** out, size_t a, size_t n) {
  note(n);
  void* p = __libc_memalign(a, n);
  if (p == NULL) return 12; /* ENOMEM */
  *out = p;
  return 0;
}

static char* putNumber(char* q, unsigned long v) {
  char tmp[24];
  int k = 0;
  do {
    tmp[k++] = (char)('0' + v % 10);
    v /= 10;
  } while (v != 0);
  while (k > 0) *q++ = tmp[--k];
  return q;
}

static char* putText(char* q, const char* t) {
  while (*t != 0) *q++ = *t++;
  return q;
}

static void reportLine(const char* thread, unsigned long count, unsigned long bytes) {
  char line[160];
  char* q = putText(line, "alloc-trace: ");
  if (thread != NULL) {
    q = putText(q, "thread ");
    q = putText(q, thread);
    q = putText(q, ": ");
  }
  q = putNumber(q, count);
  q = putText(q, " allocations (");
  q = putNumber(q, bytes);
  q = putText(q, " bytes) since SIGUSR1\n");
  if (write(2, line, (size_t)(q - line)) < 0) return;
}

static void report(int sig) {
  (void)sig;
  const int n = atomic_load(&g_slots_used);
  for (int i = 0; i < n; ++i) {
    char name[17];
    memcpy(name, g_names[i], 16);
    name[16] = 0;
    reportLine(name, atomic_load(&g_slot_count[i]), atomic_load(&g_slot_bytes[i]));
  }
  reportLine(NULL, atomic_load(&g_count), atomic_load(&g_bytes));
  for (int t = 0; t < kTraces; ++t) {
    if (!atomic_load(&g_traces_done[t])) continue;
    char line[96], name[17];
    memcpy(name, g_names[g_trace_slot[t]], 16);
    name[16] = 0;
    char* q = putText(line, "alloc-trace: backtrace ");
    q = putNumber(q, (unsigned long)t + 1);
    q = putText(q, ": ");
    q = putNumber(q, (unsigned long)g_trace_bytes[t]);
    q = putText(q, " bytes, thread ");
    q = putText(q, name);
    q = putText(q, "\n");
    if (write(2, line, (size_t)(q - line)) < 0) return;
    backtrace_symbols_fd(g_trace[t], g_trace_frames[t], 2);
  }
}

static void start(int sig) {
  (void)sig;
  atomic_store(&g_started, 1);
}

__attribute__((constructor)) static void installHandlers(void) {
  void* warm[2];
  (void)backtrace(warm, 2); /* loads the unwinder (it allocates once) before counting starts */
  struct sigaction sa;
  memset(&sa, 0, sizeof sa);
  sa.sa_flags = SA_RESTART;
  sa.sa_handler = start;
  sigaction(SIGUSR1, &sa, NULL);
  sa.sa_handler = report;
  sigaction(SIGUSR2, &sa, NULL);
}
