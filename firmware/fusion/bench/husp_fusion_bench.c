/* Workload for `husp bench fusion`: N dual-EKF updates on a fixed table of synthetic
 * 30 Hz samples (a slow tumble with noise), R times. Prints the wall time of each repeat
 * in ns per update; bench/fusion.py runs it under callgrind for N and 2N updates so that
 * the constant start-up (table, init) cancels in the difference.
 *
 * usage: husp_fusion_bench N [R]   (R = 0: no timing, for callgrind) */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <math.h>
#include <time.h>

#include "fusion/husp_euler.h"
#include "fusion/husp_fusion.h"

#define TABLE 256

static float gyr[TABLE][3], acc[TABLE][3], mag[TABLE][3];

static void make_table(void)
{
    uint32_t s = 12345u;
    const float ref[3] = {25.483f, 0.0f, 37.297f};
    for (int k = 0; k < TABLE; k++) {
        const float t = (float)k / 30.0f;
        const float e[3] = {0.5f * sinf(0.3f * t), 0.4f * sinf(0.2f * t), 1.5f * sinf(0.1f * t)};
        float E[9];
        husp_euler_to_matrix(e, E);
        for (int i = 0; i < 3; i++) {
            s = s * 1664525u + 1013904223u;
            const float n = (float)(s >> 8) / 16777216.0f - 0.5f;
            gyr[k][i] = 0.2f * cosf(0.3f * t + (float)i) + 1e-3f * n;
            acc[k][i] = -9.80665f * E[3 * i + 2] + 0.03f * n;
            mag[k][i] = E[3 * i] * ref[0] + E[3 * i + 1] * ref[1] + E[3 * i + 2] * ref[2] + 0.6f * n;
        }
    }
}

static double now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

static float run(HuspFusion *f, long n)
{
    float acc_sum = 0.0f;
    int k = 0;
    for (long i = 0; i < n; i++) {
        husp_fusion_update(f, gyr[k], acc[k], mag[k], 1.0f / 30.0f);
        acc_sum += f->core.heading.psi;
        if (++k == TABLE)
            k = 0;
    }
    return acc_sum;
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "usage: %s N [R]\n", argv[0]);
        return 2;
    }
    const long n = atol(argv[1]);
    const int reps = argc > 2 ? atoi(argv[2]) : 5;
    if (n <= 0 || reps < 0) {
        fprintf(stderr, "N must be > 0 and R >= 0\n");
        return 2;
    }
    make_table();
    HuspFusionParams p;
    husp_fusion_default_params(&p);
    HuspFusion f;
    husp_fusion_init(&f, &p);
    husp_fusion_start(&f, acc[0], mag[0]);
    float check = 0.0f;
    if (reps == 0) {
        check = run(&f, n);
    } else {
        for (int r = 0; r < reps; r++) {
            const double t0 = now_ns();
            check += run(&f, n);
            const double t1 = now_ns();
            printf("ns_per_update %.2f\n", (t1 - t0) / (double)n);
        }
    }
    printf("updates %ld\nchecksum %.6f\n", n, (double)check);
    return 0;
}
