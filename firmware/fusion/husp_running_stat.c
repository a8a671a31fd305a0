/* Welford's running mean and variance (husp_running_stat.h). */
#include "fusion/husp_running_stat.h"

#include <string.h>

void husp_stat_init(HuspRunningStat *s) { memset(s, 0, sizeof *s); }

void husp_stat_add(HuspRunningStat *s, const float v[3])
{
    s->n++;
    for (int i = 0; i < 3; i++) {
        const double x = (double)v[i];
        const double d = x - s->mean[i];
        s->mean[i] += d / (double)s->n;
        s->m2[i] += d * (x - s->mean[i]);
    }
}

void husp_stat_mean(const HuspRunningStat *s, float mean[3])
{
    for (int i = 0; i < 3; i++)
        mean[i] = (float)s->mean[i];
}

void husp_stat_var(const HuspRunningStat *s, float var[3])
{
    for (int i = 0; i < 3; i++)
        var[i] = s->n > 1 ? (float)(s->m2[i] / (double)(s->n - 1)) : 0.0f;
}
