/* Statistics of the probe lying still: gyro bias and the noise variance of each input.
 * The paper sets the filter's covariances from exactly these (variance of each sensor
 * axis over a rest period). Welford's running mean/variance, no storage. */
#ifndef HUSP_REST_STATS_H
#define HUSP_REST_STATS_H

#include <stdint.h>

#include "fusion/husp_running_stat.h" /* the one mean/variance, shared with the filter */

typedef struct HuspRestStats {
    HuspRunningStat gyr, acc, mag, temp;
} HuspRestStats;

void husp_rest_init(HuspRestStats *r);
/* mag may be NULL (no new magnetometer sample this time). */
void husp_rest_add(HuspRestStats *r, const float gyr[3], const float acc[3], const float mag[3],
                   float temp_c);

#endif
