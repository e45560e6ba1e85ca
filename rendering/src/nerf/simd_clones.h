#pragma once
// Run-time SIMD dispatch for the CPU kernels of the NeRF field: a function marked
// VC3D_SIMD_CLONES is compiled twice by GCC, for x86-64-v3 (AVX2, FMA) and for the baseline
// x86-64, and the loader picks the clone the CPU supports (an ifunc). The Release build thus
// needs no -march flag and runs on any x86-64. Loops written over fixed-size float arrays
// (always_inline helpers inlined into a clone) are vectorised by the compiler for each target.
// Other compilers and architectures get one baseline version.

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define VC3D_SIMD_CLONES __attribute__((target_clones("arch=x86-64-v3", "default")))
#else
#define VC3D_SIMD_CLONES
#endif
