/* The dual EKF's parameters: defaults, checks, noise from rest (husp_fusion_params.h). */
#include "fusion/husp_fusion_params.h"

#include <math.h>
#include <stdbool.h>
#include <string.h>

#include "fusion/husp_fusion_imu.h"
#include "fusion/husp_running_stat.h"

#define DEG 0.0174532925199433f

void husp_fusion_default_params(HuspFusionParams *p)
{
    husp_fusion_variant_params(p, HUSP_VARIANT_PAPER);
}

void husp_fusion_variant_params(HuspFusionParams *p, int32_t variant)
{
    if (!p)
        return;
    memset(p, 0, sizeof *p);
    /* The AK8975 datasheet gives no noise figure: 2 LSB (0.6 uT) assumed. */
    const float mag_sd = 0.6f;
    for (int i = 0; i < 3; i++)
        p->mag_var[i] = mag_sd * mag_sd;
    p->bias_var_rate = 1e-9f; /* bias walks ~0.1 deg/s in an hour */
    p->gravity = 9.80665f;
    /* Ranges and gyro/accelerometer noise: those of the paper's chip settings (+-250 deg/s,
     * +-2 g, 20 Hz DLPF: 0.028 deg/s, 0.022 m/s^2). huspd replaces them with its own
     * settings' (husp_fusion_params_for_imu). */
    HuspImuSettings paper;
    husp_imu_settings_paper(&paper);
    husp_fusion_params_for_imu(p, &paper);
    /* Salamanca (40.96 N, 5.66 W), WMM2025 at 2026.0: H 25.483 uT, Z 37.297 uT, D -0.02 deg. */
    p->ref_field[0] = 25.483f;
    p->ref_field[1] = -0.0089f;
    p->ref_field[2] = 37.297f;
    p->learn_ref_samples = 0;
    p->init_tilt_var = 0.05f * 0.05f;
    p->init_yaw_var = (10.0f * DEG) * (10.0f * DEG);
    p->init_bias = 0.0f;
    p->init_bias_var = (2.0f * DEG) * (2.0f * DEG);
    p->mag_range = 0.99f * 1229.0f;
    p->dt_max = 1.0f;
    /* cos(82 deg): nearer the pole eq. 20 amplifies the tilt error into yaw (docs/fusion.md),
     * and the paper's 80 deg holds stay 2 deg outside the zone. */
    p->gimbal_cos = 0.1391731f;
    husp_improved_default_params(&p->improved); /* used by IMPROVED only */
    p->variant = variant;
}

int husp_fusion_noise_from_rest(HuspFusionParams *p, size_t n, const float *gyr,
                                const float *acc, const float *mag)
{
    if (!p || n < 2)
        return -1;
    const float *src[3] = {gyr, acc, mag};
    float var[3][3];
    for (int s = 0; s < 3; s++) {
        if (!src[s])
            continue;
        /* The calibration's own estimator (husp_running_stat.h): same samples, same
         * variances, whether huspcal or a binding computes them. */
        HuspRunningStat st;
        husp_stat_init(&st);
        for (size_t k = 0; k < n; k++)
            husp_stat_add(&st, &src[s][3 * k]);
        husp_stat_var(&st, var[s]);
        for (int a = 0; a < 3; a++)
            if (!isfinite(var[s][a]))
                return -1;
    }
    float *dst[3] = {p->gyro_var, p->acc_var, p->mag_var};
    for (int s = 0; s < 3; s++)
        if (src[s])
            for (int a = 0; a < 3; a++)
                dst[s][a] = var[s][a];
    return 0;
}

static bool nonneg(float v) { return v >= 0.0f && isfinite(v); }
static bool positive(float v) { return v > 0.0f && isfinite(v); }

const char *husp_fusion_params_check(const HuspFusionParams *p)
{
    if (!p)
        return "params";
    if (p->variant != HUSP_VARIANT_PAPER && p->variant != HUSP_VARIANT_IMPROVED)
        return "variant";
    for (int i = 0; i < 3; i++) {
        if (!nonneg(p->gyro_var[i]))
            return "gyro_var";
        if (!positive(p->acc_var[i])) /* R of eq. 12 is inverted */
            return "acc_var";
        if (!positive(p->mag_var[i])) /* R of eq. 22 is inverted */
            return "mag_var";
        if (!isfinite(p->ref_field[i]))
            return "ref_field";
    }
    if (!(p->ref_field[0] * p->ref_field[0] + p->ref_field[1] * p->ref_field[1] > 0.0f))
        return "ref_field"; /* no horizontal field: no heading */
    if (!nonneg(p->bias_var_rate))
        return "bias_var_rate";
    if (!positive(p->gravity))
        return "gravity";
    if (!positive(p->init_tilt_var))
        return "init_tilt_var";
    if (!positive(p->init_yaw_var))
        return "init_yaw_var";
    if (!isfinite(p->init_bias))
        return "init_bias";
    if (!nonneg(p->init_bias_var))
        return "init_bias_var";
    if (!positive(p->gyro_range))
        return "gyro_range";
    if (!positive(p->acc_range))
        return "acc_range";
    if (!positive(p->mag_range))
        return "mag_range";
    if (!positive(p->dt_max))
        return "dt_max";
    if (!(p->gimbal_cos >= 0.0f && p->gimbal_cos < 1.0f))
        return "gimbal_cos";
    if (p->variant == HUSP_VARIANT_IMPROVED && husp_improved_params_check(&p->improved))
        return husp_improved_params_check(&p->improved);
    return NULL;
}

