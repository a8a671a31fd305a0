/* The IMPROVED variant's parameters: defaults, check, set by name (husp_improved_params.h). */
#include "fusion/husp_improved_params.h"

#include <errno.h>
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define DEG 0.0174532925199433f

void husp_improved_default_params(HuspImprovedParams *p)
{
    if (!p)
        return;
    memset(p, 0, sizeof *p);
    /* On by default: the steps that lower the error on BROAD's undisturbed trials at 30 Hz
     * (the tuning set) without raising it on the disturbed ones (docs/accuracy.md,
     * ablation). The others stay available for the ablation and other sensors. */
    p->features = HUSP_IMP_DEFAULT;
    /* Rest detector: VQF's defaults (Laidig & Seel 2023, restThGyr 2 deg/s, restThAcc
     * 0.5 m/s^2, restMinT 1.5 s, restFilterTau 0.5 s). */
    p->rest_gyro_th = 2.0f * DEG;
    p->rest_acc_th = 0.5f;
    p->rest_time = 1.5f;
    p->rest_tau = 0.5f;
    p->bias_tau = 2.0f;
    p->bias_max = 5.0f * DEG; /* MPU-9150 datasheet: +-20 deg/s initial ZRO; after the
                                 driver's calibration a few deg/s at most */
    /* Dynamic acceleration (ACC_ADAPT, off by default): a hand-held probe's linear
     * accelerations are ~0.5-2 m/s^2. Off because a norm test selects the samples whose
     * linear acceleration is horizontal (| |a| - g | small) and so biases the tilt; ACC_LPF
     * averages them out instead. */
    p->acc_sd_min = 0.5f;
    p->acc_k_norm = 2.0f;
    p->acc_k_gyro = 0.5f;
    /* Magnetic disturbance (MAG_GATE): the Earth field's norm and dip are constant in a
     * room to a few percent and about a degree; iron and magnets change them more. Tuned on
     * BROAD's undisturbed trials at 30 Hz (docs/accuracy.md): 4 % and 1.5 deg. */
    p->mag_norm_th = 0.04f;
    p->mag_dip_th = 1.5f * DEG;
    /* Compass heading sd on top of the field noise (soft iron, residual disturbance). */
    p->heading_sd = 3.0f * DEG;
    /* GYRO_ERR: a rate error floor of 0.15 deg/s (bias left over after the rest estimate,
     * scale-factor error at moderate rates; tuned on the undisturbed trials); no part
     * proportional to |w| (it makes the tilt trust the accelerometer most in the fastest,
     * most accelerated movements). */
    p->gyro_sd_min = 0.15f * DEG;
    p->gyro_k_rate = 0.0f;
    p->yaw_rate_sd = 0.0f;
    /* ACC_LPF: 1 s, between a hand's back-and-forth (~1 Hz) and the gyro's drift. */
    p->acc_lpf_tau = 1.0f;
    /* The per-sample variances (the paper's MPU-9150 defaults, the floors above) are those
     * of 30 Hz samples, each an average over its interval: at f Hz a sample averages
     * 30/f as many raw readings, so its variance is f/30 times larger. */
    p->rate_ref = 30.0f;
}

/* Every float parameter by name, for huspd's options and the calibration file. */
static const struct {
    const char *name;
    size_t offset;
} float_params[] = {
#define P(n) {#n, offsetof(HuspImprovedParams, n)}
    P(rest_gyro_th), P(rest_acc_th), P(rest_time),  P(rest_tau),    P(bias_tau),
    P(bias_max),     P(acc_sd_min),  P(acc_k_norm), P(acc_k_gyro),  P(mag_norm_th),
    P(mag_dip_th),   P(heading_sd),  P(gyro_sd_min), P(gyro_k_rate), P(acc_lpf_tau),
    P(yaw_rate_sd),  P(rate_ref),
#undef P
};
#define N_FLOAT_PARAMS (sizeof float_params / sizeof float_params[0])

static float *field(HuspImprovedParams *p, size_t k)
{
    return (float *)(void *)((char *)p + float_params[k].offset);
}

const char *husp_improved_param_name(unsigned k)
{
    if (k == 0)
        return "features";
    return k - 1 < N_FLOAT_PARAMS ? float_params[k - 1].name : NULL;
}

int husp_improved_param_set(HuspImprovedParams *p, const char *name, float value)
{
    if (!p || !name || !isfinite(value))
        return -1;
    if (strcmp(name, "features") == 0) {
        if (!(value >= 0.0f && value <= (float)HUSP_IMP_ALL) || value != floorf(value))
            return -1;
        p->features = (uint32_t)value;
        return 0;
    }
    for (size_t k = 0; k < N_FLOAT_PARAMS; k++)
        if (strcmp(name, float_params[k].name) == 0) {
            *field(p, k) = value;
            return 0;
        }
    return -1;
}

const char *husp_improved_params_check(const HuspImprovedParams *p)
{
    static const char *const names[] = {
#define P(n) "improved." #n
        P(rest_gyro_th), P(rest_acc_th), P(rest_time),  P(rest_tau),    P(bias_tau),
        P(bias_max),     P(acc_sd_min),  P(acc_k_norm), P(acc_k_gyro),  P(mag_norm_th),
        P(mag_dip_th),   P(heading_sd),  P(gyro_sd_min), P(gyro_k_rate), P(acc_lpf_tau),
        P(yaw_rate_sd),  P(rate_ref),
#undef P
    };
    if (!p)
        return "improved";
    if (p->features & ~(uint32_t)HUSP_IMP_ALL)
        return "improved.features";
    HuspImprovedParams q = *p;
    for (size_t k = 0; k < N_FLOAT_PARAMS; k++) {
        const float v = *field(&q, k);
        if (!(v >= 0.0f) || !isfinite(v))
            return names[k];
    }
    /* Divided by (a low-pass's tau + dt is fine at 0, a threshold of 0 is "never"). */
    if (!(p->mag_norm_th > 0.0f))
        return "improved.mag_norm_th";
    return NULL;
}

size_t husp_improved_sizeof_params(void) { return sizeof(HuspImprovedParams); }

int husp_improved_params_parse(HuspImprovedParams *p, const char *text, char *err, size_t nerr)
{
    if (!p || !text)
        return -1;
    const char *q = text;
    for (;;) {
        while (*q == ' ' || *q == ',' || *q == '\t')
            q++;
        if (!*q)
            return 0;
        const char *item = q;
        size_t len = strcspn(q, " ,\t");
        q += len;
        char buf[64];
        if (len >= sizeof buf) {
            snprintf(err, nerr, "improved parameter '%.20s...' too long", item);
            return -1;
        }
        memcpy(buf, item, len);
        buf[len] = '\0';
        char *eq = strchr(buf, '=');
        if (!eq) {
            snprintf(err, nerr, "improved parameter '%s': expected NAME=VALUE", buf);
            return -1;
        }
        *eq = '\0';
        char *end;
        errno = 0;
        const float v = strtof(eq + 1, &end);
        if (end == eq + 1 || *end || errno == ERANGE) {
            snprintf(err, nerr, "improved parameter %s: '%s' is not a number", buf, eq + 1);
            return -1;
        }
        if (husp_improved_param_set(p, buf, v) != 0) {
            snprintf(err, nerr,
                     husp_improved_param_name(0) && strcmp(buf, "features") == 0
                         ? "improved parameter features: '%s' is not a set of HUSP_IMP_* bits"
                         : "unknown improved parameter '%s'",
                     strcmp(buf, "features") == 0 ? eq + 1 : buf);
            return -1;
        }
    }
}
