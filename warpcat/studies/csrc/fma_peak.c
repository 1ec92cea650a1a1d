/*
 * fp64 fused multiply-add throughput of one core.
 *
 * NACC independent chains acc <- acc * b + c on vectors of the widest width the compiler
 * targets (-march=native): 8 doubles with AVX-512 (32 zmm registers, 16 chains), 4 with
 * AVX/AVX2 (16 ymm registers, 12 chains), 2 otherwise (SSE2, 16 xmm registers, 12 chains).
 * Every chain stays in a register: a vector wider than the registers would be split by the
 * compiler into more chains than there are registers, and spilled to memory. 12 chains cover
 * an FMA latency of up to 6 cycles on 2 pipes, 16 up to 8 (the processors seen have 4 or 5).
 * b is just below 1 and c small, so the values stay normal (no denormal slow path).
 * Flops: 2 per FMA per lane.
 */
#define _POSIX_C_SOURCE 199309L  /* clock_gettime under -std=c99 */
#include <time.h>

#if defined(__AVX512F__)
#define WIDTH 8
#define NACC 16
#define ISA "avx512f"
#elif defined(__AVX__)
#define WIDTH 4
#define NACC 12
#if defined(__FMA__)
#define ISA "avx2+fma"
#else
#define ISA "avx (no fma)"
#endif
#else
#define WIDTH 2
#define NACC 12
#define ISA "sse2"
#endif

typedef double vd __attribute__((vector_size(8 * WIDTH)));

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* The instruction set the measurement was built for, its vector width [doubles] and its
 * number of chains. */
const char *fma_peak_isa(void) { return ISA; }
int fma_peak_width(void) { return WIDTH; }
int fma_peak_chains(void) { return NACC; }

/* Run `iters` rounds of NACC vector FMAs; returns GFLOP/s and stores a checksum in *sink
 * (which keeps the chains alive). */
double fma_peak_gflops(long iters, double *sink)
{
    vd acc[NACC], b, c;
    for (int l = 0; l < WIDTH; ++l) {
        b[l] = 0.999999999 - 1e-9 * l;
        c[l] = 1e-9 * (l + 1);
    }
    for (int k = 0; k < NACC; ++k)
        for (int l = 0; l < WIDTH; ++l)
            acc[k][l] = 1.0 + 0.01 * k + 0.001 * l;
    double t0 = now();
    for (long it = 0; it < iters; ++it) {
        /* the chains are independent; the compiler keeps them in registers */
        for (int k = 0; k < NACC; ++k)
            acc[k] = acc[k] * b + c;
    }
    double t1 = now();
    vd s = acc[0];
    for (int k = 1; k < NACC; ++k)
        s += acc[k];
    double tot = 0.0;
    for (int l = 0; l < WIDTH; ++l)
        tot += s[l];
    *sink = tot;
    return 2.0 * WIDTH * NACC * (double)iters / (t1 - t0) * 1e-9;
}
