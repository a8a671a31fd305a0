#include "calib/husp_rest_stats.h"

#include <string.h>

void husp_rest_init(HuspRestStats *r) { memset(r, 0, sizeof *r); }

void husp_rest_add(HuspRestStats *r, const float gyr[3], const float acc[3], const float mag[3],
                   float temp_c)
{
    husp_stat_add(&r->gyr, gyr);
    husp_stat_add(&r->acc, acc);
    if (mag) husp_stat_add(&r->mag, mag);
    const float t[3] = {temp_c, 0.0f, 0.0f};
    husp_stat_add(&r->temp, t);
}
