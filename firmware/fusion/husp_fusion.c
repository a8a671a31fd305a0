/* The dual EKF: input checks, then the Tilt EKF step, then the Heading EKF step
 * (eq. 20 needs the fresh tilt), then reference-field learning and a state check. Each
 * step is its own function so that a variant can replace one without touching the rest. */
#include "fusion/husp_fusion.h"

#include <math.h>
#include <string.h>

#include "fusion/husp_euler.h"
#include "fusion/husp_fusion_imu.h"
#include "fusion/husp_improved_step.h"
#include "fusion/husp_mat.h"

#define DEG 0.0174532925199433f

const char *husp_fusion_flag_name(unsigned bit)
{
    static const char *const names[] = {
        "NOT_STARTED", "GYRO_INVALID", "ACC_REJECTED", "MAG_REJECTED", "MAG_MISSING",
        "GIMBAL",      "STATE_RESET",  "DT_INVALID",   "LEARNING_REF", "BAD_ARG",
        "YAW_REINIT",  "NUMERIC",
    };
    return bit < sizeof names / sizeof names[0] ? names[bit] : NULL;
}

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
    /* Variant-specific defaults go here (IMPROVED: none yet, it runs as PAPER). */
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
        for (int a = 0; a < 3; a++) {
            /* Two passes (mean, then squared deviations) keep float precision. */
            float mean = 0.0f, ss = 0.0f;
            for (size_t k = 0; k < n; k++)
                mean += src[s][3 * k + a];
            mean /= (float)n;
            for (size_t k = 0; k < n; k++) {
                const float d = src[s][3 * k + a] - mean;
                ss += d * d;
            }
            var[s][a] = ss / (float)(n - 1);
            if (!isfinite(var[s][a]))
                return -1;
        }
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
    return NULL;
}

int husp_fusion_init(HuspFusion *f, const HuspFusionParams *p)
{
    if (!f)
        return -1;
    memset(f, 0, sizeof *f);
    if (p)
        f->params = *p;
    else
        husp_fusion_default_params(&f->params);
    f->params_bad = husp_fusion_params_check(&f->params) != NULL;
    const float down[3] = {0.0f, 0.0f, 1.0f};
    husp_tilt_reset(&f->tilt, down, f->params.init_tilt_var);
    husp_heading_reset(&f->heading, 0.0f, f->params.init_bias, f->params.init_yaw_var,
                       f->params.init_bias_var);
    memcpy(f->ref_field, f->params.ref_field, sizeof f->ref_field);
    f->flags = HUSP_FLAG_NOT_STARTED | (f->params_bad ? HUSP_FLAG_BAD_ARG : 0u);
    husp_improved_init(&f->imp, NULL);
    return f->params_bad ? -1 : 0;
}

/* A reading is usable when finite and inside the sensor's range (saturation). */
static bool sample_ok(const float v[3], float range)
{
    return range > 0.0f && husp_all_below(v, 3, range);
}

/* A field reading must also have a direction: an all-zero vector is a dead sensor. */
static bool vector_ok(const float v[3], float range)
{
    return sample_ok(v, range) && (v[0] != 0.0f || v[1] != 0.0f || v[2] != 0.0f);
}

/* Near pitch +-90 deg: cos(pitch) = sqrt(x2^2 + x3^2) below gimbal_cos (and always when
 * it is ~0, whatever gimbal_cos is, since eq. 20 divides by its square). */
static bool in_gimbal_zone(const HuspFusion *f)
{
    const float c2 = f->tilt.x[1] * f->tilt.x[1] + f->tilt.x[2] * f->tilt.x[2];
    const float g = f->params.gimbal_cos;
    return !(c2 > 1e-6f) || (g > 0.0f && c2 < g * g);
}

/* n-frame field estimate E^T mag at the current attitude, E = R_xy(x) R_z(psi) (for
 * learning H_n): R_z(psi)^T applied to the levelled field. */
static void field_in_n(const HuspFusion *f, const float mag[3], float out[3])
{
    float l[3];
    husp_heading_level_field(f->tilt.x, mag, l);
    const float c = cosf(f->heading.psi), s = sinf(f->heading.psi);
    out[0] = c * l[0] - s * l[1];
    out[1] = s * l[0] + c * l[1];
    out[2] = l[2];
}

/* Yaw (and, when learning, the reference field) at start. mag may be NULL: yaw starts at
 * 0 and is re-seeded from the first field sample (or defined by the learning). */
static void start_heading(HuspFusion *f, const float mag[3])
{
    const HuspFusionParams *p = &f->params;
    f->gimbal = in_gimbal_zone(f);
    const bool use_mag = mag != NULL; /* R_xy(x) is defined at the pole too */
    memcpy(f->ref_field, p->ref_field, sizeof f->ref_field);
    if (p->learn_ref_samples > 0 && use_mag) {
        /* H_E = 0 defines magnetic north: H_n is this sample's levelled field. */
        float l[3];
        husp_heading_level_field(f->tilt.x, mag, l);
        f->ref_field[0] = sqrtf(l[0] * l[0] + l[1] * l[1]);
        f->ref_field[1] = 0.0f;
        f->ref_field[2] = l[2];
    }
    const float psi = use_mag ? husp_heading_from_mag(f->tilt.x, mag, f->ref_field) : 0.0f;
    husp_heading_reset(&f->heading, psi, p->init_bias, p->init_yaw_var, p->init_bias_var);
    f->learn_remaining = p->learn_ref_samples;
    f->learn_count = 0;
    memset(f->learn_sum, 0, sizeof f->learn_sum);
    if (p->learn_ref_samples > 0 && use_mag) {
        field_in_n(f, mag, f->learn_sum);
        f->learn_count = 1;
    }
    /* While learning, the learnt frame defines yaw; otherwise the first field sample. */
    f->yaw_reseed = !use_mag && p->learn_ref_samples == 0;
}

uint32_t husp_fusion_start(HuspFusion *f, const float acc[3], const float mag[3])
{
    if (!f || f->params_bad)
        return HUSP_FLAG_BAD_ARG | HUSP_FLAG_NOT_STARTED;
    uint32_t fl = 0;
    float x[3];
    if (!mag)
        fl |= HUSP_FLAG_MAG_MISSING;
    else if (!vector_ok(mag, f->params.mag_range))
        fl |= HUSP_FLAG_MAG_REJECTED;
    if (!acc || !vector_ok(acc, f->params.acc_range) || !husp_tilt_x_from_acc(acc, x))
        return fl | HUSP_FLAG_ACC_REJECTED | HUSP_FLAG_NOT_STARTED;
    husp_tilt_reset(&f->tilt, x, f->params.init_tilt_var);
    start_heading(f, fl ? NULL : mag);
    f->started = 1;
    return fl | (f->gimbal ? HUSP_FLAG_GIMBAL : 0u) |
           (f->learn_remaining ? HUSP_FLAG_LEARNING_REF : 0u);
}

void husp_fusion_start_euler(HuspFusion *f, const float euler[3])
{
    if (!f || !euler || f->params_bad || !husp_all_finite(euler, 3))
        return;
    float x[3];
    husp_tilt_x_from_angles(euler[HUSP_ROLL], euler[HUSP_PITCH], x);
    husp_tilt_reset(&f->tilt, x, f->params.init_tilt_var);
    husp_heading_reset(&f->heading, euler[HUSP_YAW], f->params.init_bias,
                       f->params.init_yaw_var, f->params.init_bias_var);
    memcpy(f->ref_field, f->params.ref_field, sizeof f->ref_field);
    f->learn_remaining = 0;
    f->gimbal = in_gimbal_zone(f);
    f->yaw_reseed = 0;
    f->started = 1;
}

/* Tilt EKF step (eq. 9-13). Without a usable gyro the attitude is held and the process
 * noise is that of any rate within the gyro's range, so the accelerometer takes over. */
static uint32_t tilt_step(HuspFusion *f, const float gyr[3], bool gyro_ok, const float acc[3],
                          bool acc_ok, float dt)
{
    const HuspFusionParams *p = &f->params;
    if (gyro_ok) {
        husp_tilt_predict(&f->tilt, gyr, dt, p->gyro_var);
    } else {
        const float zero[3] = {0.0f, 0.0f, 0.0f};
        const float r2 = p->gyro_range * p->gyro_range;
        const float unknown[3] = {r2, r2, r2};
        husp_tilt_predict(&f->tilt, zero, dt, unknown);
    }
    if (acc_ok && !husp_tilt_correct(&f->tilt, acc, p->gravity, p->acc_var))
        return HUSP_FLAG_NUMERIC;
    return 0;
}

/* Heading EKF step (eq. 17-24). In the gimbal zone eq. 20 is singular and the yaw-rate
 * bias has no meaning: yaw is carried by the rotation itself
 * (husp_heading_propagate_rotation), the bias is frozen and decorrelated, and the
 * magnetometer correction goes on (R_xy(x) R_z(psi) is well defined at the pole). */
static uint32_t heading_step(HuspFusion *f, const float x_prev[3], const float gyr[3],
                             bool gyro_ok, const float mag[3], bool mag_ok, float dt)
{
    const HuspFusionParams *p = &f->params;
    HuspHeadingEkf *h = &f->heading;
    uint32_t fl = 0;
    f->gimbal = in_gimbal_zone(f);
    /* Without a usable gyro any rate within its range is possible. */
    const float r2 = p->gyro_range * p->gyro_range;
    const float unknown[3] = {r2, r2, r2};
    const float *var = gyro_ok ? p->gyro_var : unknown;
    const float zero[3] = {0.0f, 0.0f, 0.0f};

    if (f->yaw_reseed && mag_ok && f->learn_remaining == 0) {
        /* Yaw not known yet (start or reset without a field sample): take the compass. */
        husp_heading_reset(h, husp_heading_from_mag(f->tilt.x, mag, f->ref_field), h->bias,
                           fmaxf(h->P[0], p->init_yaw_var), h->P[3]);
        f->yaw_reseed = 0;
        f->yaw_rate = 0.0f;
        return HUSP_FLAG_YAW_REINIT | (f->gimbal ? HUSP_FLAG_GIMBAL : 0u);
    }
    if (f->gimbal) {
        const float psi = husp_heading_propagate_rotation(x_prev, h->psi, gyro_ok ? gyr : zero,
                                                          dt, f->tilt.x);
        f->yaw_rate = husp_wrap_pi(psi - h->psi) / dt;
        h->psi = psi;
        const float vmax = fmaxf(var[0], fmaxf(var[1], var[2]));
        h->P[0] += vmax * dt * dt;
        h->P[1] = h->P[2] = 0.0f; /* the bias is frozen: no update through correlation */
        fl |= HUSP_FLAG_GIMBAL;
    } else if (gyro_ok) {
        f->yaw_rate = husp_heading_rate(f->tilt.x, gyr); /* eq. 20 */
        husp_heading_predict(h, f->yaw_rate, husp_heading_rate_var(f->tilt.x, var), dt,
                             p->bias_var_rate);
    } else {
        f->yaw_rate = h->bias; /* hold yaw */
        husp_heading_predict(h, h->bias, husp_heading_rate_var(f->tilt.x, var), dt,
                             p->bias_var_rate);
    }
    if (mag_ok && f->learn_remaining == 0 &&
        !husp_heading_correct(h, f->tilt.x, mag, f->ref_field, p->mag_var))
        fl |= HUSP_FLAG_NUMERIC;
    return fl;
}

/* Reference-field learning at start (learn_ref_samples > 0): average the n-frame field,
 * then turn the frame so that H_E = 0 (magnetic north) and yaw with it. */
static uint32_t learn_step(HuspFusion *f, const float mag[3], bool mag_ok)
{
    if (f->learn_remaining == 0)
        return 0;
    if (mag_ok) {
        float m[3];
        field_in_n(f, mag, m);
        for (int i = 0; i < 3; i++)
            f->learn_sum[i] += m[i];
        f->learn_count++;
        f->learn_remaining--;
    }
    if (f->learn_remaining == 0 && f->learn_count > 0) {
        const float inv = 1.0f / (float)f->learn_count;
        const float hn = f->learn_sum[0] * inv, he = f->learn_sum[1] * inv;
        f->ref_field[0] = sqrtf(hn * hn + he * he);
        f->ref_field[1] = 0.0f;
        f->ref_field[2] = f->learn_sum[2] * inv;
        f->heading.psi = husp_wrap_pi(f->heading.psi - atan2f(he, hn));
    }
    return HUSP_FLAG_LEARNING_REF;
}

/* After a gap longer than dt_max the attitude is unknown by however far the probe turned:
 * widen both filters back to their start-up uncertainty so the accelerometer and compass
 * take over at once, instead of the gyro-trusting covariance of a long smooth run. */
static void inflate_after_gap(HuspFusion *f)
{
    const HuspFusionParams *p = &f->params;
    for (int i = 0; i < 3; i++)
        f->tilt.P[4 * i] += p->init_tilt_var;
    f->heading.P[0] += p->init_yaw_var;
}

static bool state_finite(const HuspFusion *f)
{
    if (!husp_all_finite(f->tilt.x, 3) || !husp_all_finite(f->tilt.P, 9) ||
        !husp_all_finite(f->heading.P, 4) || !isfinite(f->heading.psi) ||
        !isfinite(f->heading.bias) || !isfinite(f->yaw_rate))
        return false;
    /* A negative variance is as broken as a NaN. */
    return f->tilt.P[0] >= 0.0f && f->tilt.P[4] >= 0.0f && f->tilt.P[8] >= 0.0f &&
           f->heading.P[0] >= 0.0f && f->heading.P[3] >= 0.0f && husp_vec3_norm(f->tilt.x) > 0.5f;
}

/* Last line of defence: inputs are checked, so this should never run; if it does, start
 * again from this sample (or level, yaw 0) rather than emit NaN forever. */
static void reset_state(HuspFusion *f, const float acc[3], bool acc_ok, const float mag[3],
                        bool mag_ok)
{
    const HuspFusionParams *p = &f->params;
    float x[3] = {0.0f, 0.0f, 1.0f};
    if (acc_ok)
        husp_tilt_x_from_acc(acc, x);
    husp_tilt_reset(&f->tilt, x, p->init_tilt_var);
    f->yaw_rate = 0.0f;
    f->gimbal = in_gimbal_zone(f);
    const float psi = mag_ok ? husp_heading_from_mag(f->tilt.x, mag, f->ref_field)
                             : (isfinite(f->heading.psi) ? f->heading.psi : 0.0f);
    f->yaw_reseed = !mag_ok;
    husp_heading_reset(&f->heading, psi, p->init_bias, p->init_yaw_var, p->init_bias_var);
    if (!husp_all_finite(f->ref_field, 3))
        memcpy(f->ref_field, p->ref_field, sizeof f->ref_field);
    f->n_resets++;
}

uint32_t husp_fusion_update(HuspFusion *f, const float gyr[3], const float acc[3],
                            const float mag[3], float dt)
{
    if (!f)
        return HUSP_FLAG_BAD_ARG;
    if (!gyr || !acc || f->params_bad) {
        f->flags = HUSP_FLAG_BAD_ARG | (f->started ? 0u : HUSP_FLAG_NOT_STARTED);
        return f->flags;
    }
    const HuspFusionParams *p = &f->params;
    uint32_t fl = 0;
    f->n_updates++;

    /* Input checks: each sensor is judged on its own. */
    const bool gyro_ok = sample_ok(gyr, p->gyro_range);
    const bool acc_ok = vector_ok(acc, p->acc_range);
    const bool mag_ok = mag && vector_ok(mag, p->mag_range);
    if (!gyro_ok)
        fl |= HUSP_FLAG_GYRO_INVALID, f->n_gyro_invalid++;
    if (!acc_ok)
        fl |= HUSP_FLAG_ACC_REJECTED, f->n_acc_rejected++;
    if (!mag)
        fl |= HUSP_FLAG_MAG_MISSING, f->n_mag_missing++;
    else if (!mag_ok)
        fl |= HUSP_FLAG_MAG_REJECTED, f->n_mag_rejected++;

    if (!f->started) {
        if (acc_ok)
            fl |= husp_fusion_start(f, acc, mag_ok ? mag : NULL) &
                  (HUSP_FLAG_GIMBAL | HUSP_FLAG_LEARNING_REF);
        else
            fl |= HUSP_FLAG_NOT_STARTED;
        f->flags = fl;
        return fl;
    }
    if (!(dt > 0.0f) || !(dt <= p->dt_max)) { /* also catches NaN */
        f->n_dt_invalid++;
        if (dt > p->dt_max) /* a gap (also +Inf): the probe may have turned any amount */
            inflate_after_gap(f);
        f->flags = fl | HUSP_FLAG_DT_INVALID;
        return f->flags;
    }

    if (husp_improved_replaces_steps(f)) { /* husp_improved.c */
        fl |= husp_improved_step(f, gyr, gyro_ok, acc, acc_ok, mag, mag_ok, dt);
    } else {
        float gi[3], ai[3], mi[3];
        const float *g = gyr, *a = acc, *m = mag;
        if (p->variant == HUSP_VARIANT_IMPROVED) {
            fl |= husp_improved_inputs(f, gyr, gyro_ok, acc, acc_ok, mag, mag_ok, dt, gi, ai, mi);
            g = gi, a = ai, m = mag ? mi : NULL;
        }
        const float x_prev[3] = {f->tilt.x[0], f->tilt.x[1], f->tilt.x[2]};
        fl |= tilt_step(f, g, gyro_ok, a, acc_ok, dt);
        fl |= heading_step(f, x_prev, g, gyro_ok, m, mag_ok, dt);
    }
    fl |= learn_step(f, mag, mag_ok);
    if (fl & HUSP_FLAG_GIMBAL)
        f->n_gimbal++;
    if (!state_finite(f)) {
        reset_state(f, acc, acc_ok, mag, mag_ok);
        fl |= HUSP_FLAG_STATE_RESET;
    }
    f->flags = fl;
    return fl;
}

void husp_fusion_get_euler(const HuspFusion *f, float euler[3])
{
    if (!f || !euler)
        return;
    husp_tilt_angles(f->tilt.x, &euler[HUSP_ROLL], &euler[HUSP_PITCH]);
    euler[HUSP_YAW] = f->heading.psi;
}

void husp_fusion_get_quat(const HuspFusion *f, float q[4])
{
    float euler[3];
    if (!f || !q)
        return;
    husp_fusion_get_euler(f, euler);
    husp_euler_to_quat(euler, q);
}

void husp_fusion_get_state(const HuspFusion *f, HuspFusionState *s)
{
    if (!f || !s)
        return;
    memset(s, 0, sizeof *s);
    husp_fusion_get_euler(f, s->euler);
    husp_euler_to_quat(s->euler, s->quat);
    memcpy(s->tilt_x, f->tilt.x, sizeof s->tilt_x);
    memcpy(s->tilt_P, f->tilt.P, sizeof s->tilt_P);
    s->bias = f->heading.bias;
    memcpy(s->heading_P, f->heading.P, sizeof s->heading_P);
    memcpy(s->ref_field, f->ref_field, sizeof s->ref_field);
    s->yaw_rate = f->yaw_rate;
    s->flags = f->flags;
    s->started = f->started;
    s->gimbal = f->gimbal;
    s->learn_remaining = f->learn_remaining;
    s->n_updates = f->n_updates;
    s->n_gyro_invalid = f->n_gyro_invalid;
    s->n_acc_rejected = f->n_acc_rejected;
    s->n_mag_rejected = f->n_mag_rejected;
    s->n_mag_missing = f->n_mag_missing;
    s->n_gimbal = f->n_gimbal;
    s->n_resets = f->n_resets;
    s->n_dt_invalid = f->n_dt_invalid;
    s->variant = f->params.variant;
}

size_t husp_fusion_sizeof_params(void) { return sizeof(HuspFusionParams); }
size_t husp_fusion_sizeof_state(void) { return sizeof(HuspFusionState); }
size_t husp_fusion_sizeof_filter(void) { return sizeof(HuspFusion); }
