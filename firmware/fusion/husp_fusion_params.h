/* The dual EKF's parameters: which variant, the sensors' noise and ranges, the reference
 * field, the initial uncertainties, and the IMPROVED variant's own (member improved).
 * Defaults, checks and the noise from samples at rest. See docs/fusion.md. */
#ifndef HUSP_FUSION_PARAMS_H
#define HUSP_FUSION_PARAMS_H

#include <stddef.h>
#include <stdint.h>

#include "fusion/husp_improved_params.h"

/* Which filter: PAPER reproduces the published dual EKF; IMPROVED is the
 * variant tuned on BROAD (husp_improved_params.h; its parameters are p.improved). */
enum { HUSP_VARIANT_PAPER = 0, HUSP_VARIANT_IMPROVED = 1 };

/* Parameters. Defaults (husp_fusion_default_params) in brackets; see docs/fusion.md for
 * where each comes from. Variances are per sample and per axis, as measured at rest. */
typedef struct {
    int32_t variant;       /* HUSP_VARIANT_* [PAPER] */
    float gyro_var[3];     /* gyro white-noise variance, (rad/s)^2 [(0.028 deg/s)^2 each] */
    float acc_var[3];      /* accelerometer variance, (m/s^2)^2 [(0.022 m/s^2)^2 each] */
    float mag_var[3];      /* magnetometer variance, uT^2 [(0.6 uT)^2 each] */
    float bias_var_rate;   /* random walk of the yaw-rate bias, (rad/s)^2/s [1e-9] */
    float gravity;         /* m/s^2 [9.80665] */
    float ref_field[3];    /* reference field H_n = [H_N, H_E, H_D], uT [Salamanca 2026] */
    uint32_t learn_ref_samples; /* 0: use ref_field; N > 0: learn H_n from the start sample
                                   and N more samples at rest, H_E = 0 [0] */
    float init_tilt_var;   /* initial variance of each component of x [(0.05)^2] */
    float init_yaw_var;    /* initial yaw variance, rad^2 [(10 deg)^2] */
    float init_bias;       /* initial yaw-rate bias, rad/s [0] */
    float init_bias_var;   /* its variance, (rad/s)^2 [(2 deg/s)^2] */
    float gyro_range;      /* |component| >= this is saturated, rad/s [0.99 * 250 deg/s] */
    float acc_range;       /* m/s^2 [0.99 * 2 g] */
    float mag_range;       /* uT [0.99 * 1229 uT] */
    float dt_max;          /* longest accepted step, s [1.0] */
    float gimbal_cos;      /* gimbal zone: cos(pitch) < this [cos(82 deg) = 0.139] */
    HuspImprovedParams improved; /* the IMPROVED variant's own parameters (used only by it)
                                    [husp_improved_default_params] */
} HuspFusionParams;

/* The defaults of the PAPER variant (documented field by field above). */
void husp_fusion_default_params(HuspFusionParams *p);
/* The defaults of a variant: the single source of every default, also for the Python
 * binding. An unknown variant gets PAPER's values with its variant number kept. */
void husp_fusion_variant_params(HuspFusionParams *p, int32_t variant);
/* Per-axis variances from n samples recorded at rest (the paper's method); any of the
 * arrays (n x 3, row-major) may be NULL to keep that sensor's variance. Needs n >= 2.
 * Returns 0, or -1 when n < 2 or a sample is not finite (p untouched then). */
int husp_fusion_noise_from_rest(HuspFusionParams *p, size_t n, const float *gyr,
                                const float *acc, const float *mag);

/* NULL when p is usable, else the name of the first bad field (a variance that is
 * negative, zero where it is divided by, or not finite; a range <= 0; gimbal_cos outside
 * [0, 1); an unknown variant; a reference field without a horizontal part). */
const char *husp_fusion_params_check(const HuspFusionParams *p);
#endif
