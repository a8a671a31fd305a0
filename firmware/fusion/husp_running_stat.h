/* Running mean and variance of 3-axis samples (Welford, in double, no storage): the one
 * implementation of the noise variance at rest, used by the calibration's rest step
 * (calib/husp_rest_stats.h) and by the filter's husp_fusion_noise_from_rest, so both give
 * the same variances for the same samples. */
#ifndef HUSP_RUNNING_STAT_H
#define HUSP_RUNNING_STAT_H

#include <stdint.h>

typedef struct HuspRunningStat {
    uint32_t n;
    double mean[3], m2[3];
} HuspRunningStat;

void husp_stat_init(HuspRunningStat *s);
void husp_stat_add(HuspRunningStat *s, const float v[3]);
void husp_stat_mean(const HuspRunningStat *s, float mean[3]);
/* Unbiased sample variance (n - 1); 0 with fewer than two samples. */
void husp_stat_var(const HuspRunningStat *s, float var[3]);

#endif
