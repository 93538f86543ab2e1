/* Median-of-samples timing shared by the C and C++ timing programs.
 *
 * A sample is `inner` back-to-back evaluations timed with the monotonic
 * clock; `inner` is doubled until one sample lasts at least min_sample_ns,
 * so clock resolution and loop overhead stay below 0.1%.  The reported figure
 * is the median over `samples` samples of ns per evaluation: the median, not
 * the mean, because the machine is shared and interruptions only ever add
 * time. */
#ifndef KC_BENCH_TIMING_H
#define KC_BENCH_TIMING_H

#include <stdlib.h>
#include <string.h>
#include <time.h>

#ifdef __cplusplus
extern "C" {
#endif

static inline double kc_now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return 1e9 * (double)ts.tv_sec + (double)ts.tv_nsec;
}

/* Keeps the compiler from dropping or merging evaluations whose results
 * are not read inside the loop. */
#define KC_CLOBBER() __asm__ __volatile__("" : : : "memory")

static int kc_cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

typedef void (*kc_eval_fn)(void *ctx);

typedef struct kc_timing {
    double median_ns, min_ns, q1_ns, q3_ns;
    long inner;
    int samples;
} kc_timing;

static kc_timing kc_time(kc_eval_fn eval, void *ctx, int samples, double min_sample_ns)
{
    kc_timing t;
    long inner = 1, k;
    double *per = (double *)malloc(sizeof(double) * (size_t)samples);
    int s;
    for (k = 0; k < 100; ++k) eval(ctx); /* warm caches and branch predictors */
    for (;;) {
        double t0 = kc_now_ns();
        for (k = 0; k < inner; ++k) { eval(ctx); KC_CLOBBER(); }
        if (kc_now_ns() - t0 >= min_sample_ns || inner >= (1L << 30)) break;
        inner *= 2;
    }
    for (s = 0; s < samples; ++s) {
        double t0 = kc_now_ns();
        for (k = 0; k < inner; ++k) { eval(ctx); KC_CLOBBER(); }
        per[s] = (kc_now_ns() - t0) / (double)inner;
    }
    qsort(per, (size_t)samples, sizeof(double), kc_cmp_double);
    t.median_ns = per[samples / 2];
    t.min_ns = per[0];
    t.q1_ns = per[samples / 4];
    t.q3_ns = per[(3 * samples) / 4];
    t.inner = inner;
    t.samples = samples;
    free(per);
    return t;
}

#ifdef __cplusplus
}
#endif

#endif
