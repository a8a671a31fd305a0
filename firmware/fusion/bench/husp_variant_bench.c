/* Instructions per update of either variant (docs/accuracy.md, ARM budget): N updates of
 * one variant on synthetic 30 Hz samples (a slow tumble), no timing, no output but a
 * checksum. Count executed ARM instructions under qemu for N and 2N and take the
 * difference (reference/embedded-notes: start-up cancels).
 *
 * usage: husp_variant_bench paper|improved|none N   ("none": the sample generator alone,
 * whose count is subtracted) */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fusion/husp_euler.h"
#include "fusion/husp_fusion.h"

int main(int argc, char **argv)
{
    const int none = argc >= 2 && strcmp(argv[1], "none") == 0;
    if (argc < 3 ||
        (!none && strcmp(argv[1], "paper") != 0 && strcmp(argv[1], "improved") != 0)) {
        fprintf(stderr, "usage: %s paper|improved|none N\n", argv[0]);
        return 2;
    }
    const long n = atol(argv[2]);
    HuspFusionParams p;
    husp_fusion_default_params(&p);
    p.variant = strcmp(argv[1], "paper") == 0 ? HUSP_VARIANT_PAPER : HUSP_VARIANT_IMPROVED;
    const float ref[3] = {25.483f, 0.0f, 37.297f};
    HuspFusion f;
    husp_fusion_init(&f, &p);
    float check = 0.0f;
    for (long k = 0; k < n; k++) {
        const float t = (float)k / 30.0f;
        const float e[3] = {0.5f * sinf(0.3f * t), 0.4f * sinf(0.2f * t), 1.5f * sinf(0.1f * t)};
        float E[9], gyr[3], acc[3], mag[3];
        husp_euler_to_matrix(e, E);
        for (int i = 0; i < 3; i++) {
            gyr[i] = 0.2f * cosf(0.3f * t + (float)i);
            acc[i] = -9.80665f * E[3 * i + 2];
            mag[i] = E[3 * i] * ref[0] + E[3 * i + 1] * ref[1] + E[3 * i + 2] * ref[2];
        }
        if (none)
            check += gyr[0] + acc[0] + mag[0];
        else
            husp_fusion_update(&f, gyr, acc, mag, 1.0f / 30.0f);
        check += f.core.heading.psi;
    }
    printf("%s updates %ld checksum %.6f\n", argv[1], n, (double)check);
    return 0;
}
