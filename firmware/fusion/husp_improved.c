/* The IMPROVED variant's steps (see husp_improved.h for what each feature does and why).
 * Composed by husp_fusion_update in place of the paper's tilt and heading steps, over
 * explicit structs (husp_improved.h); reuses
 * the Tilt and Heading EKFs' own functions wherever the paper's step is kept. */
#include <math.h>
#include <string.h>

#include "fusion/husp_euler.h"
#include "fusion/husp_improved.h"
#include "fusion/husp_tilt_ekf.h"
#include "fusion/husp_mat.h"

#define DEG 0.0174532925199433f

void husp_improved_init(HuspImproved *s, const HuspImprovedParams *p)
{
    if (!s)
        return;
    memset(s, 0, sizeof *s);
    if (p)
        s->p = *p;
    else
        husp_improved_default_params(&s->p);
}

/* M = exp(-[w dt]x): how the probe-frame coordinates of a fixed n-frame vector change over
 * a step with constant body rate w (x' = x X w, integrated exactly; Rodrigues). */
static void step_rotation(const float w[3], float dt, float M[9])
{
    const float tx = w[0] * dt, ty = w[1] * dt, tz = w[2] * dt;
    const float a2 = tx * tx + ty * ty + tz * tz;
    float A, C; /* M = I - A K + C K^2, K = [t]x */
    if (a2 < 1e-6f) {
        A = 1.0f - a2 / 6.0f;
        C = 0.5f - a2 / 24.0f;
    } else {
        const float a = sqrtf(a2);
        A = sinf(a) / a;
        C = (1.0f - cosf(a)) / a2;
    }
    /* K^2 = t t^T - a2 I */
    M[0] = 1.0f + C * (tx * tx - a2);
    M[1] = A * tz + C * tx * ty;
    M[2] = -A * ty + C * tx * tz;
    M[3] = -A * tz + C * ty * tx;
    M[4] = 1.0f + C * (ty * ty - a2);
    M[5] = A * tx + C * ty * tz;
    M[6] = A * ty + C * tz * tx;
    M[7] = -A * tx + C * tz * ty;
    M[8] = 1.0f + C * (tz * tz - a2);
}

static float sq(float v) { return v * v; }

/* f / rate_ref: an averaged sample's variance grows with the rate (fewer raw readings in
 * it), so the per-sample variances meant for rate_ref are scaled by it at rate f = 1/dt. */
static float rate_scale(const HuspImprovedParams *p, float dt)
{
    return p->rate_ref > 0.0f ? 1.0f / (p->rate_ref * dt) : 1.0f;
}

/* Rest detection and, at rest, the gyro bias on all axes (BIAS3). */
static void rest_step(HuspImproved *s, const float gyr[3], bool gyro_ok, const float acc[3],
                      bool acc_ok, float dt, float *heading_bias)
{
    const HuspImprovedParams *p = &s->p;
    if (!gyro_ok || !acc_ok) {
        s->rest_timer = 0.0f;
        s->rest = 0;
        return;
    }
    if (!s->lp_started) {
        memcpy(s->w_lp, gyr, sizeof s->w_lp);
        memcpy(s->a_lp, acc, sizeof s->a_lp);
        s->lp_started = 1;
    }
    const float k = dt / (p->rest_tau + dt);
    float dw2 = 0.0f, da2 = 0.0f, w2 = 0.0f;
    for (int i = 0; i < 3; i++) {
        s->w_lp[i] += k * (gyr[i] - s->w_lp[i]);
        s->a_lp[i] += k * (acc[i] - s->a_lp[i]);
        dw2 += sq(gyr[i] - s->w_lp[i]);
        da2 += sq(acc[i] - s->a_lp[i]);
        w2 += sq(gyr[i]);
    }
    const float th2 = sq(p->rest_gyro_th);
    const bool steady = w2 < th2 && dw2 < th2 && da2 < sq(p->rest_acc_th);
    s->rest_timer = steady ? s->rest_timer + dt : 0.0f;
    s->rest = s->rest_timer >= p->rest_time;
    if (s->rest && (p->features & HUSP_IMP_BIAS3)) {
        const float kb = dt / (p->bias_tau + dt);
        for (int i = 0; i < 3; i++) {
            s->bias[i] += kb * (gyr[i] - s->bias[i]);
            s->bias[i] = fminf(fmaxf(s->bias[i], -p->bias_max), p->bias_max);
        }
        /* At rest the whole bias is measured here: the Heading EKF's yaw-rate bias b, which
         * may have absorbed part of it from the compass before, decays at the same pace, so
         * that the two do not count it twice. */
        *heading_bias *= 1.0f - kb;
    }
}

/* Tilt covariance over the step: P = M P M^T + Q (Q = dT^2 B Sigma B^T as eq. 11). */
static void tilt_cov_predict(HuspTiltEkf *t, const float M[9], const float w[3], float dt,
                             const float gyro_var[3])
{
    float F[9], B[9], tmp[9], MT[9];
    husp_tilt_jacobians(t->x, w, F, B);
    husp_mat3_mul(M, t->P, tmp);
    husp_mat3_transpose(M, MT);
    husp_mat3_mul(tmp, MT, t->P);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            t->P[3 * i + j] += dt * dt *
                               (B[3 * i] * gyro_var[0] * B[3 * j] +
                                B[3 * i + 1] * gyro_var[1] * B[3 * j + 1] +
                                B[3 * i + 2] * gyro_var[2] * B[3 * j + 2]);
    husp_mat3_symmetrize(t->P);
}

/* Re-orthonormalise E (rows) against float drift: Gram-Schmidt on rows 0 and 1, row 2 as
 * their cross product. */
static void orthonormalise(float E[9])
{
    float *r0 = &E[0], *r1 = &E[3], *r2 = &E[6];
    const float n0 = husp_vec3_norm(r0);
    for (int i = 0; i < 3; i++)
        r0[i] /= n0;
    const float d = husp_vec3_dot(r0, r1);
    for (int i = 0; i < 3; i++)
        r1[i] -= d * r0[i];
    const float n1 = husp_vec3_norm(r1);
    for (int i = 0; i < 3; i++)
        r1[i] /= n1;
    husp_vec3_cross(r0, r1, r2);
}

/* E <- R E with R the smallest rotation taking unit a to unit b (both in b coordinates):
 * R = I + [v]x + [v]x^2 / (1 + c), v = a x b, c = a . b (exact, no trigonometry). */
static void turn_onto(float E[9], const float a[3], const float b[3])
{
    float v[3];
    husp_vec3_cross(a, b, v);
    const float c = husp_vec3_dot(a, b);
    if (c <= -0.99f)
        return; /* a half-turn correction is never a Kalman step: ignore */
    const float k = 1.0f / (1.0f + c);
    const float R[9] = {
        1.0f - k * (v[1] * v[1] + v[2] * v[2]), -v[2] + k * v[0] * v[1], v[1] + k * v[0] * v[2],
        v[2] + k * v[0] * v[1], 1.0f - k * (v[0] * v[0] + v[2] * v[2]), -v[0] + k * v[1] * v[2],
        -v[1] + k * v[0] * v[2], v[0] + k * v[1] * v[2], 1.0f - k * (v[0] * v[0] + v[1] * v[1]),
    };
    float out[9];
    husp_mat3_mul(R, E, out);
    memcpy(E, out, sizeof out);
}

/* E <- E R_z(d): the attitude turned about the vertical, yaw + d (E = R_x R_y R_z). */
static void turn_yaw(float E[9], float d)
{
    /* the turns here are small (a bias step, a Kalman correction): a series saves the
     * soft-float sinf/cosf (error < 1e-9 for |d| < 0.05 rad) */
    const float d2 = d * d;
    const bool small = d2 < 0.0025f;
    const float c = small ? 1.0f - 0.5f * d2 + d2 * d2 / 24.0f : cosf(d);
    const float s = small ? d * (1.0f - d2 / 6.0f) : sinf(d);
    for (int r = 0; r < 3; r++) {
        const float e0 = E[3 * r], e1 = E[3 * r + 1];
        E[3 * r] = e0 * c - e1 * s;
        E[3 * r + 1] = e0 * s + e1 * c;
    }
}

/* Scalar heading correction with innovation nu and variance var (MAG_HEADING). Returns the
 * yaw change applied. */
static float heading_correct_scalar(HuspHeadingEkf *h, float nu, float var)
{
    const float S = h->P[0] + var;
    const float k0 = h->P[0] / S, k1 = h->P[2] / S;
    h->bias += k1 * nu;
    const float p00 = h->P[0], p01 = h->P[1], p11 = h->P[3];
    h->P[0] = p00 - k0 * p00;
    h->P[1] = h->P[2] = p01 - k0 * p01;
    h->P[3] = p11 - k1 * p01;
    return k0 * nu;
}

/* Field norm and dip against the reference's (MAG_GATE); x is the down vector in b. */
static bool field_disturbed(const HuspImprovedParams *p, const float m[3], const float x[3],
                            const float ref[3])
{
    const float nm = husp_vec3_norm(m), nref = husp_vec3_norm(ref);
    if (!(nm > 0.0f) || !(nref > 0.0f))
        return true;
    if (fabsf(nm / nref - 1.0f) > p->mag_norm_th)
        return true;
    const float s = husp_vec3_dot(m, x) / (nm * husp_vec3_norm(x));
    const float dip = asinf(fminf(fmaxf(s, -1.0f), 1.0f));
    const float dip_ref = atan2f(ref[2], sqrtf(ref[0] * ref[0] + ref[1] * ref[1]));
    return fabsf(dip - dip_ref) > p->mag_dip_th;
}

/* Heading innovation of field m: the yaw error that turns the horizontal part of the field
 * seen in n (E^T m) onto the reference's; false when that part is too small to tell. */
static bool heading_innovation(const float E[9], const float m[3], const float ref[3],
                               float *nu, float *horiz2)
{
    float mn[3];
    husp_mat3_tmul_vec(E, m, mn);
    *horiz2 = mn[0] * mn[0] + mn[1] * mn[1];
    if (!(*horiz2 > 1e-6f * (ref[0] * ref[0] + ref[1] * ref[1] + ref[2] * ref[2])))
        return false;
    *nu = husp_wrap_pi(atan2f(ref[1], ref[0]) - atan2f(mn[1], mn[0]));
    return true;
}

/* E from the core's tilt and yaw when they were changed outside this step (start, reset,
 * the end of reference learning, a re-seed). */
static void sync_attitude(HuspImproved *s, const HuspDualState *c)
{
    if (s->e_valid && c->heading.psi == s->psi_sync && c->tilt.x[0] == s->x_sync[0] &&
        c->tilt.x[1] == s->x_sync[1] && c->tilt.x[2] == s->x_sync[2])
        return;
    float euler[3];
    husp_tilt_angles(c->tilt.x, &euler[HUSP_ROLL], &euler[HUSP_PITCH]);
    euler[HUSP_YAW] = c->heading.psi;
    husp_euler_to_matrix(euler, s->E);
    s->e_valid = 1;
}

/* Tilt and yaw written back from E for everything that reads the core's state. */
static void publish_attitude(HuspImproved *s, HuspDualState *c)
{
    const float x[3] = {s->E[2], s->E[5], s->E[8]};
    const float n = husp_vec3_norm(x);
    for (int i = 0; i < 3; i++)
        c->tilt.x[i] = x[i] / n;
    c->heading.psi = husp_wrap_pi(atan2f(s->E[1], s->E[0]));
    memcpy(s->x_sync, c->tilt.x, sizeof s->x_sync);
    s->psi_sync = c->heading.psi;
}

/* The accelerometer's variance for this sample (ACC_ADAPT, REST_ACC). */
static void acc_variance(const HuspImproved *s, const HuspFusionParams *p, const float a[3],
                         const float w[3], float var[3])
{
    for (int i = 0; i < 3; i++)
        var[i] = p->acc_var[i];
    if ((s->p.features & HUSP_IMP_ACC_ADAPT) && !((s->p.features & HUSP_IMP_REST_ACC) && s->rest)) {
        const float dn = husp_vec3_norm(a) - p->gravity;
        const float extra = sq(s->p.acc_sd_min) + sq(s->p.acc_k_norm * dn) +
                            sq(s->p.acc_k_gyro) * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
        for (int i = 0; i < 3; i++)
            var[i] += extra;
    }
}

/* ACC_LPF: the accelerometer low-passed in the gyro-only frame I and turned back into b.
 * G (I -> b) follows the gyro exactly (G' = M G) and is never corrected, so gravity is
 * nearly constant in I while a hand's back-and-forth accelerations average out. */
static void acc_lowpass(HuspImproved *s, const float M[9], const float a[3], float dt,
                        float out[3])
{
    if (!s->g_valid) {
        for (int i = 0; i < 9; i++)
            s->G[i] = (i % 4 == 0) ? 1.0f : 0.0f;
        memcpy(s->a_i, a, sizeof s->a_i);
        s->g_valid = 1;
    } else {
        float Gn[9];
        husp_mat3_mul(M, s->G, Gn);
        memcpy(s->G, Gn, sizeof Gn);
        orthonormalise(s->G);
    }
    float ai[3];
    husp_mat3_tmul_vec(s->G, a, ai);
    const float k = dt / (s->p.acc_lpf_tau + dt);
    for (int i = 0; i < 3; i++)
        s->a_i[i] += k * (ai[i] - s->a_i[i]);
    husp_mat3_mul_vec(s->G, s->a_i, out);
}

/* The full-attitude propagation (EXACT). */
static uint32_t step_exact(HuspImproved *s, HuspDualState *c, const HuspFusionParams *p,
                           const float w[3], const float gvar[3], const float hvar[3],
                           const float a[3], bool acc_ok, const float m[3], bool mag_ok,
                           float dt)
{
    uint32_t fl = 0;
    sync_attitude(s, c);

    /* Prediction: E' = M E, exactly; the tilt covariance by M, the heading's by the rate
     * noise about the vertical (x . w: bounded at any attitude), the yaw-rate bias. */
    float M[9], En[9];
    step_rotation(w, dt, M);
    husp_mat3_mul(M, s->E, En);
    memcpy(s->E, En, sizeof En);
    tilt_cov_predict(&c->tilt, M, w, dt, gvar);
    turn_yaw(s->E, -c->heading.bias * dt);
    orthonormalise(s->E);
    const float *x = c->tilt.x;
    float rate_var = x[0] * x[0] * hvar[0] + x[1] * x[1] * hvar[1] + x[2] * x[2] * hvar[2];
    if (s->p.features & HUSP_IMP_MAG_HEADING)
        rate_var += sq(s->p.yaw_rate_sd);
    {
        const float p00 = c->heading.P[0], p01 = c->heading.P[1], p11 = c->heading.P[3];
        c->heading.P[0] = p00 - 2.0f * dt * p01 + dt * dt * p11 + rate_var * dt * dt;
        c->heading.P[1] = c->heading.P[2] = p01 - dt * p11;
        c->heading.P[3] = p11 + p->bias_var_rate * dt;
    }
    float xe[3] = {s->E[2], s->E[5], s->E[8]};
    memcpy(c->tilt.x, xe, sizeof xe);
    c->yaw_rate = husp_vec3_dot(xe, w);

    /* Tilt correction; E turned onto the corrected x. */
    if (acc_ok) {
        float var[3], af[3];
        acc_variance(s, p, a, w, var);
        const float r = rate_scale(&s->p, dt);
        var[0] *= r, var[1] *= r, var[2] *= r;
        if (s->p.features & HUSP_IMP_ACC_LPF)
            acc_lowpass(s, M, a, dt, af);
        else
            memcpy(af, a, sizeof af);
        if (husp_tilt_correct(&c->tilt, af, p->gravity, var))
            turn_onto(s->E, xe, c->tilt.x);
        else
            fl |= HUSP_FLAG_NUMERIC;
    }
    c->gimbal = sqrtf(s->E[5] * s->E[5] + s->E[8] * s->E[8]) < p->gimbal_cos;
    if (c->gimbal)
        fl |= HUSP_FLAG_GIMBAL; /* reported only: the heading stays defined here */

    /* Heading correction about the vertical. */
    if (mag_ok && c->learn_remaining == 0) {
        const float xd[3] = {s->E[2], s->E[5], s->E[8]};
        s->mag_disturbed = (s->p.features & HUSP_IMP_MAG_GATE) &&
                           field_disturbed(&s->p, m, xd, c->ref_field);
        if (s->mag_disturbed) {
            fl |= HUSP_FLAG_IMP_MAG_DISTURBED;
        } else if (s->p.features & HUSP_IMP_MAG_HEADING) {
            float nu, h2;
            if (heading_innovation(s->E, m, c->ref_field, &nu, &h2)) {
                const float var = ((p->mag_var[0] + p->mag_var[1]) * 0.5f / h2 +
                                   sq(s->p.heading_sd)) *
                                  rate_scale(&s->p, dt);
                turn_yaw(s->E, heading_correct_scalar(&c->heading, nu, var));
            }
        } else {
            /* the paper's 3-axis correction (eq. 21-22), applied as a turn about the vertical */
            const float psi0 = husp_wrap_pi(atan2f(s->E[1], s->E[0]));
            HuspHeadingEkf h = c->heading;
            h.psi = psi0;
            if (husp_heading_correct(&h, xd, m, c->ref_field, p->mag_var)) {
                turn_yaw(s->E, husp_wrap_pi(h.psi - psi0));
                h.psi = c->heading.psi;
                c->heading = h;
            } else {
                fl |= HUSP_FLAG_NUMERIC;
            }
        }
    }
    publish_attitude(s, c);
    return fl;
}

bool husp_improved_replaces_steps(const HuspImproved *s, int32_t variant)
{
    return variant == HUSP_VARIANT_IMPROVED && (s->p.features & HUSP_IMP_EXACT);
}

/* The rate the filters see (bias-corrected) and the gyro variances for the tilt (gvar, with
 * GYRO_ERR's floor) and the heading (hvar). */
static void body_rate(const HuspImproved *s, const HuspFusionParams *p, const float gyr[3],
                      bool gyro_ok, float dt, float w[3], float gvar[3], float hvar[3])
{
    if (!gyro_ok) {
        const float r2 = p->gyro_range * p->gyro_range;
        for (int i = 0; i < 3; i++)
            w[i] = 0.0f, gvar[i] = hvar[i] = r2;
        return;
    }
    for (int i = 0; i < 3; i++) {
        w[i] = (s->p.features & HUSP_IMP_BIAS3) ? gyr[i] - s->bias[i] : gyr[i];
        gvar[i] = hvar[i] = p->gyro_var[i];
    }
    if (s->p.features & HUSP_IMP_GYRO_ERR) {
        const float extra = sq(s->p.gyro_sd_min) +
                            sq(s->p.gyro_k_rate) * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
        for (int i = 0; i < 3; i++)
            gvar[i] += extra;
    }
    const float r = rate_scale(&s->p, dt);
    for (int i = 0; i < 3; i++)
        gvar[i] *= r, hvar[i] *= r;
}

/* MIDSTAMP: v turned by the second half of the step's rotation (or copied). */
static void to_interval_end(const HuspImproved *s, const float w[3], float dt, const float v[3],
                            bool ok, float out[3])
{
    if (!ok || !(s->p.features & HUSP_IMP_MIDSTAMP)) {
        for (int i = 0; i < 3; i++)
            out[i] = ok ? v[i] : 0.0f;
        return;
    }
    float Mh[9];
    step_rotation(w, 0.5f * dt, Mh);
    husp_mat3_mul_vec(Mh, v, out);
}

uint32_t husp_improved_inputs(HuspImproved *s, HuspDualState *c, const HuspFusionParams *p,
                              const float gyr[3], bool gyro_ok, const float acc[3], bool acc_ok,
                              const float mag[3], bool mag_ok, float dt, float gyr_out[3],
                              float acc_out[3], float mag_out[3])
{
    rest_step(s, gyr, gyro_ok, acc, acc_ok, dt, &c->heading.bias);
    float w[3], gvar[3], hvar[3];
    body_rate(s, p, gyr, gyro_ok, dt, w, gvar, hvar); /* w = 0 without a usable gyro */
    for (int i = 0; i < 3; i++)
        gyr_out[i] = gyro_ok ? w[i] : gyr[i]; /* a bad sample: the paper's step judges it */
    to_interval_end(s, w, dt, acc, acc_ok, acc_out);
    to_interval_end(s, w, dt, mag, mag_ok, mag_out);
    if (s->rest)
        s->n_rest++;
    return s->rest ? HUSP_FLAG_IMP_REST : 0u;
}

uint32_t husp_improved_step(HuspImproved *s, HuspDualState *c, const HuspFusionParams *p,
                            const float gyr[3], bool gyro_ok, const float acc[3], bool acc_ok,
                            const float mag[3], bool mag_ok, float dt)
{
    uint32_t fl = 0;
    rest_step(s, gyr, gyro_ok, acc, acc_ok, dt, &c->heading.bias);
    if (s->rest)
        fl |= HUSP_FLAG_IMP_REST, s->n_rest++;
    float w[3], gvar[3], hvar[3], a[3], m[3];
    body_rate(s, p, gyr, gyro_ok, dt, w, gvar, hvar);
    to_interval_end(s, w, dt, acc, acc_ok, a);
    to_interval_end(s, w, dt, mag, mag_ok, m);
    fl |= step_exact(s, c, p, w, gvar, hvar, a, acc_ok, m, mag_ok, dt);
    if (fl & HUSP_FLAG_IMP_MAG_DISTURBED)
        s->n_mag_disturbed++;
    return fl;
}

void husp_improved_gyro_bias(const HuspImproved *s, const HuspDualState *c, float bias[3])
{
    const bool bias3 = (s->p.features & HUSP_IMP_BIAS3) != 0;
    for (int i = 0; i < 3; i++)
        bias[i] = (bias3 ? s->bias[i] : 0.0f) + c->tilt.x[i] * c->heading.bias;
}

float husp_improved_yaw_bias(const HuspImproved *s, const HuspDualState *c)
{
    const float *b = s->bias, *x = c->tilt.x;
    const float b3 = (s->p.features & HUSP_IMP_BIAS3) ? x[0] * b[0] + x[1] * b[1] + x[2] * b[2] : 0.0f;
    return b3 + c->heading.bias;
}
