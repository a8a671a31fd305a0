/* A whole recording through the dual EKF (either variant, its parameters in p) in one call: the loop stays in C, so the Python
 * binding (and anything else) processes long recordings at C speed. */
#include <stddef.h>

#include "fusion/husp_euler.h"
#include "fusion/husp_fusion.h"

uint32_t husp_fusion_run(const HuspFusionParams *p, size_t n, const float *gyr,
                         const float *acc, const float *mag, const uint8_t *mag_valid,
                         const float *dt, size_t n_dt, const float *init_euler,
                         float *euler_out, float *quat_out, float *bias_out,
                         uint32_t *flags_out)
{
    if (!p || !gyr || !acc || !dt || (n_dt != 1 && n_dt != n))
        return HUSP_FLAG_BAD_ARG;
    HuspFusion f;
    if (husp_fusion_init(&f, p) != 0)
        return HUSP_FLAG_BAD_ARG;
    if (init_euler)
        husp_fusion_start_euler(&f, init_euler);
    uint32_t all = 0;
    for (size_t k = 0; k < n; k++) {
        const float *m = (mag && (!mag_valid || mag_valid[k])) ? &mag[3 * k] : NULL;
        const uint32_t fl =
            husp_fusion_update(&f, &gyr[3 * k], &acc[3 * k], m, dt[n_dt == 1 ? 0 : k]);
        all |= fl;
        if (flags_out)
            flags_out[k] = fl;
        float e[3];
        husp_fusion_get_euler(&f, e);
        if (euler_out)
            euler_out[3 * k] = e[0], euler_out[3 * k + 1] = e[1], euler_out[3 * k + 2] = e[2];
        if (quat_out)
            husp_euler_to_quat(e, &quat_out[4 * k]); /* = husp_fusion_get_quat */
        if (bias_out)
            bias_out[k] = p->variant == HUSP_VARIANT_IMPROVED
                              ? husp_improved_yaw_bias(&f.imp, &f.core)
                              : f.core.heading.bias;
    }
    return all;
}
