// Function multi-versioning for the hot kernels of core (private header).
//
// On x86-64 with GCC and ELF, a function marked with one of these macros is compiled several
// times and the best version for the running CPU is chosen once at load time (ifunc); elsewhere
// (aarch64, armhf, other compilers) the macros are empty and the portable baseline is built.
// Why this is safe for the cross-target determinism the project relies on: the project builds
// with -ffp-contract=off and without -ffast-math, so a wider instruction set changes neither
// the operations nor their order (no FMA contraction, no reassociation): every version returns
// the same bits as the baseline.
#pragma once

// -DSIGNLOC_NO_TARGET_CLONES builds the baseline only (A/B comparisons, output-hash checks).
// ThreadSanitizer builds have none: the ifunc resolvers run during relocation, before the TSan
// runtime is initialised, and its instrumentation of them crashes the program at load.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && defined(__ELF__) && \
    !defined(SIGNLOC_NO_TARGET_CLONES) && !defined(__SANITIZE_THREAD__)
#define SIGNLOC_HAVE_TARGET_CLONES 1
#else
#define SIGNLOC_HAVE_TARGET_CLONES 0
#endif

#if SIGNLOC_HAVE_TARGET_CLONES
/// Scalar double-precision code with long dependency chains (P3P, the quartic): the
/// x86-64-v3 build uses VEX three-operand encodings (no register copies before each
/// destructive SSE2 operation), the x86-64-v4 (AVX-512) build also 32 vector registers (fewer
/// spills). bench_p3p, 4 alternated pairs on an idle AMD EPYC: v4 186-201 ns, v3 189-230 ns.
#define SIGNLOC_SCALAR_KERNEL \
  __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
/// SIFT's loops over short window rows (orientation histogram): AVX2 doubles the SSE2 lanes;
/// AVX-512 does not pay off on rows that short.
#define SIGNLOC_ROW_KERNEL __attribute__((target_clones("avx2", "default")))
/// SIFT's loops over whole image rows (blur, DoG, extremum pre-filter): AVX-512 and AVX2.
#define SIGNLOC_IMAGE_KERNEL __attribute__((target_clones("arch=x86-64-v4", "avx2", "default")))
#else
#define SIGNLOC_SCALAR_KERNEL
#define SIGNLOC_ROW_KERNEL
#define SIGNLOC_IMAGE_KERNEL
#endif
