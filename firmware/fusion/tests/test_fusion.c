/* The dual filter: defaults, noise from rest, convergence, gyro-bias estimation, the
 * gimbal zone, bad samples and flags, the reset path, reference learning, batch = loop. */
#include <string.h>

#include "fusion/husp_euler.h"
#include "fusion/husp_fusion.h"
#include "fusion_truth.h"
#include "tests/husp_test.h"

#define DT (1.0f / 30.0f)

static void noisy_sensors(const double E[9], const double H[3], float acc[3], float mag[3])
{
    t_sensors(E, H, acc, mag);
    for (int i = 0; i < 3; i++) {
        acc[i] += (float)(0.022 * t_gauss());
        mag[i] += (float)(0.6 * t_gauss());
    }
}

static void noisy_gyro(const double w[3], float bias_z, float gyr[3])
{
    for (int i = 0; i < 3; i++)
        gyr[i] = (float)(w[i] + 0.028 * T_DEG * t_gauss());
    gyr[2] += bias_z;
}

static double attitude_error(const HuspFusion *f, const double E[9])
{
    float e[3];
    husp_fusion_get_euler(f, e);
    const double ed[3] = {e[0], e[1], e[2]};
    double Ee[9];
    t_euler_to_matrix(ed, Ee);
    return t_attitude_error(Ee, E);
}

static bool state_is_finite(const HuspFusion *f)
{
    HuspFusionState s;
    husp_fusion_get_state(f, &s);
    const float *v = (const float *)&s;
    for (size_t i = 0; i < offsetof(HuspFusionState, flags) / sizeof(float); i++)
        if (!isfinite(v[i]))
            return false;
    return true;
}

static void defaults_and_sizes(void)
{
    HuspFusionParams p;
    husp_fusion_default_params(&p);
    HUSP_CHECK(p.variant == HUSP_VARIANT_PAPER);
    HUSP_CHECK(p.gyro_var[0] > 0.0f && p.acc_var[1] > 0.0f && p.mag_var[2] > 0.0f);
    HUSP_CHECK_NEAR(p.gravity, 9.80665, 1e-6);
    HUSP_CHECK_NEAR(sqrt(p.ref_field[0] * p.ref_field[0] + p.ref_field[2] * p.ref_field[2]),
                    45.17, 0.05);
    HuspFusionParams q;
    husp_fusion_variant_params(&q, HUSP_VARIANT_IMPROVED);
    HUSP_CHECK(q.variant == HUSP_VARIANT_IMPROVED);
    husp_fusion_variant_params(&q, HUSP_VARIANT_PAPER);
    HUSP_CHECK(memcmp(&p, &q, sizeof p) == 0);
    HUSP_CHECK(husp_fusion_sizeof_params() == sizeof(HuspFusionParams));
    HUSP_CHECK(husp_fusion_sizeof_state() == sizeof(HuspFusionState));
    HUSP_CHECK(husp_fusion_sizeof_filter() == sizeof(HuspFusion));
    HuspFusion f;
    husp_fusion_init(&f, &p);
    HuspFusionState s;
    husp_fusion_get_state(&f, &s);
    HUSP_CHECK(!s.started && (s.flags & HUSP_FLAG_NOT_STARTED));
    /* flag names follow the enum */
    HUSP_CHECK(strcmp(husp_fusion_flag_name(0), "NOT_STARTED") == 0);
    HUSP_CHECK(1u << 5 == HUSP_FLAG_GIMBAL && strcmp(husp_fusion_flag_name(5), "GIMBAL") == 0);
    HUSP_CHECK(1u << 11 == HUSP_FLAG_NUMERIC && strcmp(husp_fusion_flag_name(11), "NUMERIC") == 0);
    HUSP_CHECK(husp_fusion_flag_name(12) == NULL && husp_fusion_flag_name(31) == NULL);
}

static void noise_from_rest(void)
{
    t_seed(21);
    enum { N = 3000 };
    static float g[N * 3], a[N * 3];
    for (int k = 0; k < N; k++)
        for (int i = 0; i < 3; i++) {
            g[3 * k + i] = (float)(0.01 * (i + 1) * t_gauss() + 0.1);
            a[3 * k + i] = (float)(0.05 * t_gauss() - 9.8 * (i == 2));
        }
    HuspFusionParams p;
    husp_fusion_default_params(&p);
    const float mag_before = p.mag_var[0];
    HUSP_CHECK(husp_fusion_noise_from_rest(&p, N, g, a, NULL) == 0);
    for (int i = 0; i < 3; i++) {
        HUSP_CHECK_NEAR(p.gyro_var[i], 1e-4 * (i + 1) * (i + 1), 1e-4 * (i + 1) * (i + 1) * 0.08);
        HUSP_CHECK_NEAR(p.acc_var[i], 0.0025, 0.0025 * 0.08);
    }
    HUSP_CHECK(p.mag_var[0] == mag_before);
    HUSP_CHECK(husp_fusion_noise_from_rest(&p, 1, g, a, NULL) == -1);
    g[7] = NAN;
    HUSP_CHECK(husp_fusion_noise_from_rest(&p, N, g, NULL, NULL) == -1);
}

/* Static probe, noisy sensors: the start is from one sample, then the estimate settles
 * within a fraction of a degree and is far quieter than the raw sample. */
static void static_pose_converges(void)
{
    t_seed(22);
    const double e[3] = {20 * T_DEG, -35 * T_DEG, 120 * T_DEG};
    double E[9];
    t_euler_to_matrix(e, E);
    HuspFusionParams p;
    husp_fusion_default_params(&p);
    HuspFusion f;
    husp_fusion_init(&f, &p);
    const double w[3] = {0, 0, 0};
    for (int k = 0; k < 300; k++) {
        float gyr[3], acc[3], mag[3];
        noisy_gyro(w, 0.0f, gyr);
        noisy_sensors(E, T_FIELD, acc, mag);
        const uint32_t fl = husp_fusion_update(&f, gyr, acc, mag, DT);
        HUSP_CHECK(fl == 0);
    }
    float out[3];
    husp_fusion_get_euler(&f, out);
    for (int i = 0; i < 3; i++)
        HUSP_CHECK_NEAR(t_wrap(out[i] - e[i]), 0.0, 0.3 * T_DEG);
}

/* Started 25 deg off on every angle, the filter converges on a static probe. */
static void converges_from_wrong_start(void)
{
    t_seed(23);
    const double e[3] = {-10 * T_DEG, 15 * T_DEG, -60 * T_DEG};
    double E[9];
    t_euler_to_matrix(e, E);
    HuspFusionParams p;
    husp_fusion_default_params(&p);
    p.init_tilt_var = 0.25f;
    p.init_yaw_var = 1.0f;
    HuspFusion f;
    husp_fusion_init(&f, &p);
    const float wrong[3] = {(float)(e[0] + 25 * T_DEG), (float)(e[1] - 25 * T_DEG),
                            (float)(e[2] + 25 * T_DEG)};
    husp_fusion_start_euler(&f, wrong);
    const double w[3] = {0, 0, 0};
    for (int k = 0; k < 600; k++) {
        float gyr[3], acc[3], mag[3];
        noisy_gyro(w, 0.0f, gyr);
        noisy_sensors(E, T_FIELD, acc, mag);
        husp_fusion_update(&f, gyr, acc, mag, DT);
    }
    HUSP_CHECK(attitude_error(&f, E) < 0.5 * T_DEG);
}

/* Tumbling at up to 0.6 rad/s: the estimate follows within a degree. */
static void tracks_motion(void)
{
    t_seed(24);
    double E[9];
    const double e0[3] = {0.2, 0.1, -0.5};
    t_euler_to_matrix(e0, E);
    HuspFusion f;
    husp_fusion_init(&f, NULL);
    double worst = 0.0, max_pitch = 0.0;
    for (int k = 0; k < 900; k++) {
        const double t = k / 30.0;
        const double w[3] = {0.4 * cos(0.5 * t), 0.25 * cos(0.4 * t), 0.5 * cos(0.3 * t)};
        float gyr[3], acc[3], mag[3];
        if (k > 0)
            t_rotate(E, w, DT);
        noisy_gyro(w, 0.0f, gyr);
        noisy_sensors(E, T_FIELD, acc, mag);
        husp_fusion_update(&f, gyr, acc, mag, DT);
        worst = fmax(worst, attitude_error(&f, E));
        max_pitch = fmax(max_pitch, asin(fabs(E[2])));
    }
    HUSP_CHECK(max_pitch < 70 * T_DEG); /* the test's own premise: away from the gimbal */
    printf("motion worst %.3f deg\n", worst / T_DEG);
    HUSP_CHECK(worst < 1.0 * T_DEG);
}

/* Issue 2's target: a yaw-axis gyro bias of 1 deg/s is estimated within 0.05 deg/s after
 * 60 s at rest, with yaw held within 1 deg. */
static void estimates_yaw_gyro_bias(void)
{
    t_seed(25);
    const double e[3] = {5 * T_DEG, -3 * T_DEG, 75 * T_DEG};
    double E[9];
    t_euler_to_matrix(e, E);
    HuspFusion f;
    husp_fusion_init(&f, NULL);
    const double w[3] = {0, 0, 0};
    double worst_yaw = 0.0, worst_late = 0.0;
    for (int k = 0; k < 60 * 30; k++) {
        float gyr[3], acc[3], mag[3];
        noisy_gyro(w, (float)(1.0 * T_DEG), gyr);
        noisy_sensors(E, T_FIELD, acc, mag);
        husp_fusion_update(&f, gyr, acc, mag, DT);
        float out[3];
        husp_fusion_get_euler(&f, out);
        const double err = fabs(t_wrap(out[2] - e[2]));
        worst_yaw = fmax(worst_yaw, err);
        if (k >= 2 * 30) /* after the start, which is one noisy field sample (~1.4 deg) */
            worst_late = fmax(worst_late, err);
    }
    HuspFusionState s;
    husp_fusion_get_state(&f, &s);
    HUSP_CHECK_NEAR(s.bias, 1.0 * T_DEG * cos(e[0]) / cos(e[1]), 0.05 * T_DEG);
    printf("bias %.4f deg/s; yaw error: worst %.2f deg, after 2 s %.2f deg\n", s.bias / T_DEG,
           worst_yaw / T_DEG, worst_late / T_DEG);
    HUSP_CHECK(worst_late < 1.0 * T_DEG);
    HUSP_CHECK(worst_yaw < 3.0 * T_DEG);
}

/* Pitch swept through +90 deg and -90 deg (a full turn about the probe's y axis), then an
 * off-axis turn, then a 10 s hold pointing straight up: never NaN/Inf, inclination always
 * tracked, GIMBAL flagged, and the whole attitude (not only the tilt) stays close to the
 * truth throughout, including in the zone where roll and yaw are ill-conditioned. */
static void gimbal_sweep(void)
{
    t_seed(26);
    double E[9];
    const double e0[3] = {0.0, 0.0, 40 * T_DEG};
    t_euler_to_matrix(e0, E);
    HuspFusion f;
    husp_fusion_init(&f, NULL);
    int n_gimbal = 0, n_reinit = 0;
    double worst_incl = 0.0, worst_att = 0.0;
    const double turn = 2 * T_PI / 0.6, quarter = (T_PI / 2) / 0.6;
    const int n = 30 * 50;
    double t_worst = 0.0, c_worst = 0.0, worst_zone = 0.0;
    for (int k = 0; k < n; k++) {
        const double t = k / 30.0;
        double w[3] = {0, 0, 0};
        if (t > 2.0 && t <= 2.0 + turn)
            w[1] = 0.6; /* a full turn about y at 0.6 rad/s: through +90 and -90 */
        else if (t > 15.0 && t <= 15.0 + quarter)
            w[1] = 0.6; /* up to the pole, */
        else if (t > 19.0 && t <= 19.5)
            w[0] = 0.8; /* a twist about the probe's (now vertical) x axis, 10 s there, */
        else if (t > 30.0 && t <= 30.0 + quarter)
            w[1] = -0.6; /* back down, */
        else if (t > 36.0 && t <= 46.0)
            w[0] = 0.05, w[1] = -0.55, w[2] = 0.1; /* and an off-axis turn through the zone */
        float gyr[3], acc[3], mag[3];
        if (k > 0)
            t_rotate(E, w, DT);
        noisy_gyro(w, 0.0f, gyr);
        noisy_sensors(E, T_FIELD, acc, mag);
        const uint32_t fl = husp_fusion_update(&f, gyr, acc, mag, DT);
        HUSP_CHECK(state_is_finite(&f));
        HUSP_CHECK(!(fl & (HUSP_FLAG_STATE_RESET | HUSP_FLAG_NUMERIC)));
        n_gimbal += (fl & HUSP_FLAG_GIMBAL) != 0;
        n_reinit += (fl & HUSP_FLAG_YAW_REINIT) != 0;
        HuspFusionState s;
        husp_fusion_get_state(&f, &s);
        const double dot = s.tilt_x[0] * E[2] + s.tilt_x[1] * E[5] + s.tilt_x[2] * E[8];
        worst_incl = fmax(worst_incl, acos(fmin(1.0, dot)));
        const double att = attitude_error(&f, E);
        if (t > 1.0 && att > worst_att) /* after the start from one compass sample */
            worst_att = att, t_worst = t, c_worst = sqrt(E[5] * E[5] + E[8] * E[8]);
        if (t > 15.0 && t < 36.0) /* to the pole, twist, 10 s there, back */
            worst_zone = fmax(worst_zone, att);
        for (int i = 0; i < 3; i++)
            HUSP_CHECK(fabsf(s.euler[i]) <= 3.1416f);
    }
    printf("gimbal: %d samples; worst inclination %.2f deg; worst attitude at the pole %.2f deg, "
           "anywhere %.2f deg (t = %.1f s, cos(pitch) %.3f)\n", n_gimbal, worst_incl / T_DEG,
           worst_zone / T_DEG, worst_att / T_DEG, t_worst, c_worst);
    HUSP_CHECK(n_gimbal > 30 * 11 && n_gimbal < 30 * 15);
    HUSP_CHECK(n_reinit == 0);
    HUSP_CHECK(worst_incl < 1.0 * T_DEG);
    HUSP_CHECK(worst_zone < 2.0 * T_DEG);
    /* Just outside the zone eq. 20 turns the tilt's small error into a yaw-rate error
     * ~ |omega| delta / cos(pitch)^2: the off-axis pass costs most (see docs/fusion.md). */
    HUSP_CHECK(worst_att < 2.5 * T_DEG);
    HUSP_CHECK(attitude_error(&f, E) < 0.5 * T_DEG);
}

/* Exactly at 90 deg, from the start: finite, flagged, and fine once tilted back. */
static void starts_at_90_degrees(void)
{
    t_seed(27);
    double E[9];
    const double e0[3] = {0.0, T_PI / 2, 0.0};
    t_euler_to_matrix(e0, E);
    HuspFusion f;
    husp_fusion_init(&f, NULL);
    uint32_t fl = 0;
    for (int k = 0; k < 30 * 8; k++) {
        double w[3] = {0, k >= 30 && k < 30 + 78 ? -0.6 : 0.0, 0};
        float gyr[3], acc[3], mag[3];
        if (k > 0)
            t_rotate(E, w, DT);
        noisy_gyro(w, 0.0f, gyr);
        t_sensors(E, T_FIELD, acc, mag);
        fl = husp_fusion_update(&f, gyr, acc, mag, DT);
        if (k < 5)
            HUSP_CHECK(fl & HUSP_FLAG_GIMBAL);
        HUSP_CHECK(state_is_finite(&f));
    }
    HUSP_CHECK(!(fl & HUSP_FLAG_GIMBAL));
    HUSP_CHECK(attitude_error(&f, E) < 0.5 * T_DEG);
}

/* Ideal samples exactly at the pole, with signed zeros: the output attitude must match
 * the truth (roll 0 by convention there, not atan2f(0, -0) = pi). */
static void exact_pole_with_signed_zeros(void)
{
    const double H[3] = {20.0, 0.0, 40.0};
    for (int sign = -1; sign <= 1; sign += 2) {
        /* nose straight up (pitch +90) or down (-90), yaw 30 deg */
        const double e[3] = {0.0, sign * T_PI / 2, 30 * T_DEG};
        double E[9];
        t_euler_to_matrix(e, E);
        float acc[3], mag[3];
        t_sensors(E, H, acc, mag);
        acc[1] = -0.0f, acc[2] = -0.0f; /* x = [-+1, +0, +0] */
        HuspFusionParams p;
        husp_fusion_default_params(&p);
        for (int i = 0; i < 3; i++)
            p.ref_field[i] = (float)H[i];
        for (int variant = 0; variant < 2; variant++) {
            if (variant)
                acc[1] = 0.0f, acc[2] = 0.0f; /* x = [-+1, -0, -0] */
            HuspFusion f;
            husp_fusion_init(&f, &p);
            HUSP_CHECK(husp_fusion_start(&f, acc, mag) & HUSP_FLAG_GIMBAL);
            HUSP_CHECK(attitude_error(&f, E) < 1e-3);
            const float gyr[3] = {0, 0, 0};
            for (int k = 0; k < 30; k++)
                husp_fusion_update(&f, gyr, acc, mag, DT);
            HUSP_CHECK(attitude_error(&f, E) < 1e-3);
        }
    }
}

static void bad_samples_are_flagged(void)
{
    t_seed(28);
    double E[9];
    const double e0[3] = {0.1, -0.2, 0.3};
    t_euler_to_matrix(e0, E);
    HuspFusion f;
    husp_fusion_init(&f, NULL);
    float gyr[3] = {0, 0, 0}, acc[3], mag[3];
    t_sensors(E, T_FIELD, acc, mag);

    /* Not started: a NaN accelerometer cannot start it. */
    float bad[3] = {NAN, 0.0f, -9.8f};
    uint32_t fl = husp_fusion_update(&f, gyr, bad, mag, DT);
    HUSP_CHECK((fl & HUSP_FLAG_NOT_STARTED) && (fl & HUSP_FLAG_ACC_REJECTED));
    /* Without a field sample it starts with yaw 0, and re-seeds yaw from the next one. */
    fl = husp_fusion_update(&f, gyr, acc, NULL, DT);
    HUSP_CHECK(fl == HUSP_FLAG_MAG_MISSING);
    fl = husp_fusion_update(&f, gyr, acc, mag, DT);
    HUSP_CHECK(fl == HUSP_FLAG_YAW_REINIT);
    fl = husp_fusion_update(&f, gyr, acc, mag, DT);
    HUSP_CHECK(fl == 0);

    const float inf3[3] = {INFINITY, 0.0f, 0.0f};
    const float sat_gyr[3] = {0.0f, 4.4f, 0.0f};     /* 252 deg/s */
    const float sat_acc[3] = {0.0f, 0.0f, -19.6f};   /* 2 g */
    const float sat_mag[3] = {1300.0f, 0.0f, 0.0f};
    const float zero[3] = {0.0f, 0.0f, 0.0f};
    HUSP_CHECK(husp_fusion_update(&f, inf3, acc, mag, DT) == HUSP_FLAG_GYRO_INVALID);
    HUSP_CHECK(husp_fusion_update(&f, sat_gyr, acc, mag, DT) == HUSP_FLAG_GYRO_INVALID);
    HUSP_CHECK(husp_fusion_update(&f, gyr, inf3, mag, DT) == HUSP_FLAG_ACC_REJECTED);
    HUSP_CHECK(husp_fusion_update(&f, gyr, sat_acc, mag, DT) == HUSP_FLAG_ACC_REJECTED);
    HUSP_CHECK(husp_fusion_update(&f, gyr, zero, mag, DT) == HUSP_FLAG_ACC_REJECTED);
    HUSP_CHECK(husp_fusion_update(&f, gyr, acc, inf3, DT) == HUSP_FLAG_MAG_REJECTED);
    HUSP_CHECK(husp_fusion_update(&f, gyr, acc, sat_mag, DT) == HUSP_FLAG_MAG_REJECTED);
    HUSP_CHECK(husp_fusion_update(&f, gyr, acc, NULL, DT) == HUSP_FLAG_MAG_MISSING);
    HUSP_CHECK(husp_fusion_update(&f, gyr, acc, mag, NAN) == HUSP_FLAG_DT_INVALID);
    HUSP_CHECK(husp_fusion_update(&f, gyr, acc, mag, -0.1f) == HUSP_FLAG_DT_INVALID);
    HUSP_CHECK(husp_fusion_update(&f, gyr, acc, mag, 5.0f) == HUSP_FLAG_DT_INVALID);
    HUSP_CHECK(husp_fusion_update(&f, NULL, acc, mag, DT) & HUSP_FLAG_BAD_ARG);
    HUSP_CHECK(husp_fusion_update(NULL, gyr, acc, mag, DT) == HUSP_FLAG_BAD_ARG);
    HuspFusionState s;
    husp_fusion_get_state(&f, &s);
    HUSP_CHECK(s.n_gyro_invalid == 2 && s.n_acc_rejected == 4 && s.n_mag_rejected == 2);
    HUSP_CHECK(s.n_mag_missing == 2 && s.n_dt_invalid == 3);
    HUSP_CHECK(attitude_error(&f, E) < 0.2 * T_DEG);

    /* A missing magnetometer skips only the heading correction: the tilt still converges. */
    HuspFusion g;
    husp_fusion_init(&g, NULL);
    const float off[3] = {(float)e0[0] + 0.3f, (float)e0[1], (float)e0[2]};
    husp_fusion_start_euler(&g, off);
    float before[3], after[3];
    husp_fusion_get_euler(&g, before);
    for (int k = 0; k < 30; k++)
        husp_fusion_update(&g, gyr, acc, NULL, DT);
    husp_fusion_get_euler(&g, after);
    HUSP_CHECK_NEAR(after[0], e0[0], 0.5 * T_DEG);
    HUSP_CHECK_NEAR(after[2], before[2], 1e-6);

    /* A long stream of garbage mixed with good samples never breaks the state. */
    for (int k = 0; k < 3000; k++) {
        float gg[3], aa[3], mm[3];
        for (int i = 0; i < 3; i++) {
            const double u = t_uniform();
            gg[i] = u < 0.1 ? NAN : (float)(t_gauss() * (u < 0.3 ? 100.0 : 0.5));
            aa[i] = t_uniform() < 0.1 ? -INFINITY : (float)(acc[i] + 3.0 * t_gauss());
            mm[i] = t_uniform() < 0.1 ? 1e30f : (float)(mag[i] + 50.0 * t_gauss());
        }
        const float d = t_uniform() < 0.05 ? 0.0f : (float)(t_uniform() * 0.1);
        fl = husp_fusion_update(&f, gg, aa, t_uniform() < 0.2 ? NULL : mm, d);
        HUSP_CHECK(state_is_finite(&f));
    }
    husp_fusion_get_state(&f, &s);
    HUSP_CHECK(s.n_resets == 0);
}

static void bad_params_refused(void)
{
    HuspFusionParams p;
    husp_fusion_default_params(&p);
    HUSP_CHECK(husp_fusion_params_check(&p) == NULL);
    HUSP_CHECK(husp_fusion_params_check(NULL) != NULL);
    for (int i = 0; i < 8; i++) {
        HuspFusionParams q = p;
        const char *want = "";
        switch (i) {
        case 0: q.acc_var[1] = 0.0f, want = "acc_var"; break;
        case 1: q.mag_var[0] = NAN, want = "mag_var"; break;
        case 2: q.gyro_var[2] = -1.0f, want = "gyro_var"; break;
        case 3: q.gravity = 0.0f, want = "gravity"; break;
        case 4: q.gimbal_cos = 1.0f, want = "gimbal_cos"; break;
        case 5: q.dt_max = INFINITY, want = "dt_max"; break;
        case 6: q.ref_field[0] = q.ref_field[1] = 0.0f, want = "ref_field"; break;
        default: q.init_yaw_var = 0.0f, want = "init_yaw_var"; break;
        }
        const char *bad = husp_fusion_params_check(&q);
        HUSP_CHECK(bad && strcmp(bad, want) == 0);
        HuspFusion f;
        HUSP_CHECK(husp_fusion_init(&f, &q) == -1);
        const float gyr[3] = {0, 0, 0}, acc[3] = {0, 0, -9.8f}, mag[3] = {20, 0, 40};
        HUSP_CHECK(husp_fusion_update(&f, gyr, acc, mag, DT) ==
                   (HUSP_FLAG_BAD_ARG | HUSP_FLAG_NOT_STARTED));
        HUSP_CHECK(husp_fusion_start(&f, acc, mag) & HUSP_FLAG_BAD_ARG);
        float e[3] = {1, 1, 1};
        husp_fusion_get_euler(&f, e);
        HUSP_CHECK(e[0] == 0.0f && e[2] == 0.0f);
    }
    p.variant = 7;
    HUSP_CHECK(strcmp(husp_fusion_params_check(&p), "variant") == 0);
}

/* A 5 s gap (dt > dt_max) during which the probe turned 30 deg about two axes: the update
 * is skipped, the covariances widened, and the next samples pull the attitude back fast. */
static void recovers_after_gap(void)
{
    t_seed(31);
    double E[9];
    const double e0[3] = {0.1, -0.1, 1.0};
    t_euler_to_matrix(e0, E);
    HuspFusion f;
    husp_fusion_init(&f, NULL);
    const double w0[3] = {0, 0, 0};
    float gyr[3], acc[3], mag[3];
    for (int k = 0; k < 300; k++) {
        noisy_gyro(w0, 0.0f, gyr);
        noisy_sensors(E, T_FIELD, acc, mag);
        husp_fusion_update(&f, gyr, acc, mag, DT);
    }
    const double w[3] = {0.1047, 0.0, 0.1047}; /* 30 deg over the 5 s gap */
    t_rotate(E, w, 5.0);
    noisy_gyro(w0, 0.0f, gyr);
    noisy_sensors(E, T_FIELD, acc, mag);
    HUSP_CHECK(husp_fusion_update(&f, gyr, acc, mag, 5.0f) == HUSP_FLAG_DT_INVALID);
    for (int k = 0; k < 30; k++) {
        noisy_gyro(w0, 0.0f, gyr);
        noisy_sensors(E, T_FIELD, acc, mag);
        husp_fusion_update(&f, gyr, acc, mag, DT);
    }
    HUSP_CHECK(attitude_error(&f, E) < 1.0 * T_DEG); /* within 1 s */
}

/* The last line of defence: a corrupted state is reset and flagged. */
static void reset_path(void)
{
    double E[9];
    const double e0[3] = {0.1, 0.2, 0.3};
    t_euler_to_matrix(e0, E);
    HuspFusion f;
    husp_fusion_init(&f, NULL);
    float gyr[3] = {0, 0, 0}, acc[3], mag[3];
    t_sensors(E, T_FIELD, acc, mag);
    husp_fusion_update(&f, gyr, acc, mag, DT);
    f.core.tilt.P[4] = NAN;
    const uint32_t fl = husp_fusion_update(&f, gyr, acc, mag, DT);
    HUSP_CHECK(fl & HUSP_FLAG_STATE_RESET);
    HUSP_CHECK(state_is_finite(&f));
    HUSP_CHECK(attitude_error(&f, E) < 0.1 * T_DEG);
    HuspFusionState s;
    husp_fusion_get_state(&f, &s);
    HUSP_CHECK(s.n_resets == 1);
}

/* Reference learnt from a 1 s rest: H_E = 0 defines magnetic north, so with a 14 deg
 * declination the yaw comes out 14 deg less than against true north. */
static void learns_reference_field(void)
{
    t_seed(29);
    const double H[3] = {20.0, 5.0, 40.0}; /* declination atan2(5, 20) = 14.04 deg */
    const double e[3] = {8 * T_DEG, -12 * T_DEG, 30 * T_DEG};
    double E[9];
    t_euler_to_matrix(e, E);
    HuspFusionParams p;
    husp_fusion_default_params(&p);
    p.learn_ref_samples = 30;
    HuspFusion f;
    husp_fusion_init(&f, &p);
    const double w[3] = {0, 0, 0};
    int n_learning = 0;
    for (int k = 0; k < 120; k++) {
        float gyr[3], acc[3], mag[3];
        noisy_gyro(w, 0.0f, gyr);
        noisy_sensors(E, H, acc, mag);
        n_learning += (husp_fusion_update(&f, gyr, acc, mag, DT) & HUSP_FLAG_LEARNING_REF) != 0;
    }
    HUSP_CHECK(n_learning == 31);
    HuspFusionState s;
    husp_fusion_get_state(&f, &s);
    HUSP_CHECK_NEAR(s.ref_field[0], sqrt(H[0] * H[0] + H[1] * H[1]), 0.2);
    HUSP_CHECK_NEAR(s.ref_field[1], 0.0, 1e-6);
    HUSP_CHECK_NEAR(s.ref_field[2], H[2], 0.2);
    HUSP_CHECK_NEAR(t_wrap(s.euler[2] - (e[2] - atan2(H[1], H[0]))), 0.0, 0.3 * T_DEG);
}

/* husp_fusion_run equals the per-sample loop bit for bit (scalar and per-sample dt). */
static void batch_equals_loop(void)
{
    t_seed(30);
    enum { N = 400 };
    static float gyr[N][3], acc[N][3], mag[N][3], dts[N];
    static uint8_t valid[N];
    double E[9];
    const double e0[3] = {0.3, 0.2, -1.0};
    t_euler_to_matrix(e0, E);
    for (int k = 0; k < N; k++) {
        const double w[3] = {0.3 * sin(k * 0.05), 0.2, -0.1};
        dts[k] = DT * (float)(1.0 + 0.1 * t_gauss());
        t_rotate(E, w, dts[k]);
        noisy_gyro(w, 0.0f, gyr[k]);
        noisy_sensors(E, T_FIELD, acc[k], mag[k]);
        valid[k] = (k % 3) != 0;
    }
    acc[50][1] = NAN;
    HuspFusionParams p;
    husp_fusion_default_params(&p);
    static float euler[N][3], quat[N][4], bias[N];
    static uint32_t flags[N];
    for (int mode = 0; mode < 2; mode++) {
        const size_t n_dt = mode ? N : 1;
        husp_fusion_run(&p, N, &gyr[0][0], &acc[0][0], &mag[0][0], valid, dts, n_dt, NULL,
                        &euler[0][0], &quat[0][0], bias, flags);
        HuspFusion f;
        husp_fusion_init(&f, &p);
        int same = 1;
        for (int k = 0; k < N; k++) {
            const uint32_t fl =
                husp_fusion_update(&f, gyr[k], acc[k], valid[k] ? mag[k] : NULL, dts[mode ? k : 0]);
            float e[3], q[4];
            husp_fusion_get_euler(&f, e);
            husp_fusion_get_quat(&f, q);
            same &= fl == flags[k] && memcmp(e, euler[k], sizeof e) == 0 &&
                    memcmp(q, quat[k], sizeof q) == 0 && f.core.heading.bias == bias[k];
        }
        HUSP_CHECK(same);
        HUSP_CHECK(flags[50] & HUSP_FLAG_ACC_REJECTED);
    }
    HUSP_CHECK(husp_fusion_run(&p, N, &gyr[0][0], &acc[0][0], NULL, NULL, dts, 7, NULL, NULL,
                               NULL, NULL, NULL) == HUSP_FLAG_BAD_ARG);
}

int main(void)
{
    HUSP_RUN(defaults_and_sizes);
    HUSP_RUN(noise_from_rest);
    HUSP_RUN(static_pose_converges);
    HUSP_RUN(converges_from_wrong_start);
    HUSP_RUN(tracks_motion);
    HUSP_RUN(estimates_yaw_gyro_bias);
    HUSP_RUN(gimbal_sweep);
    HUSP_RUN(starts_at_90_degrees);
    HUSP_RUN(exact_pole_with_signed_zeros);
    HUSP_RUN(bad_samples_are_flagged);
    HUSP_RUN(recovers_after_gap);
    HUSP_RUN(bad_params_refused);
    HUSP_RUN(reset_path);
    HUSP_RUN(learns_reference_field);
    HUSP_RUN(batch_equals_loop);
    return husp_test_report();
}
