/* Six-pose accelerometer calibration, rest statistics, and applying a calibration. */
#include <string.h>

#include "calib/husp_acc_poses.h"
#include "calib/husp_calib.h"
#include "calib/husp_rest_stats.h"
#include "fusion/husp_fusion.h"
#include "calib_synth.h"
#include "tests/husp_test.h"

static const float G = 9.80665f;

static void test_six_poses(void)
{
    const float off[3] = {0.21f, -0.35f, 0.12f}, sc[3] = {1.02f, 0.97f, 1.005f};
    HuspAccPoses p;
    husp_acc_poses_init(&p);
    synth_seed(11);
    int order[6] = {5, 0, 3, 1, 4, 2}; /* any order: poses are recognised */
    for (int k = 0; k < 6; k++) {
        int pose = order[k];
        float truth[3] = {0, 0, 0};
        truth[pose / 2] = (pose % 2) ? -G : G;
        truth[(pose / 2 + 1) % 3] = 0.3f; /* 1.7 deg off the face: still this pose */
        for (int n = 0; n < 300; n++) {
            float raw[3];
            for (int i = 0; i < 3; i++) raw[i] = truth[i] / sc[i] + off[i] + 0.02f * synth_gauss();
            int c = husp_acc_pose_classify(raw);
            HUSP_CHECK(c == pose);
            husp_acc_poses_add(&p, c, raw);
        }
    }
    float o[3], s[3];
    char err[160];
    HUSP_CHECK(husp_acc_poses_solve(&p, 100, o, s, err, sizeof err) == 0);
    for (int i = 0; i < 3; i++) {
        HUSP_CHECK_NEAR(o[i], off[i], 0.01f);
        HUSP_CHECK_NEAR(s[i], sc[i], 0.002f);
    }
    /* A missing pose is named. */
    husp_acc_poses_init(&p);
    const float up[3] = {0, 0, G};
    husp_acc_poses_add(&p, 4, up);
    HUSP_CHECK(husp_acc_poses_solve(&p, 1, o, s, err, sizeof err) == -1);
    HUSP_CHECK(strstr(err, "+X up") != NULL);
    /* Between faces or moving: no pose. */
    const float tilted[3] = {6.9f, 0.0f, 6.9f}, shaken[3] = {0, 0, 15.0f};
    HUSP_CHECK(husp_acc_pose_classify(tilted) == -1);
    HUSP_CHECK(husp_acc_pose_classify(shaken) == -1);
}

static void test_rest_stats(void)
{
    HuspRestStats r;
    husp_rest_init(&r);
    synth_seed(5);
    const float bias[3] = {0.01f, -0.02f, 0.005f}, sg = 0.003f, sa = 0.04f, sm = 0.5f;
    for (int n = 0; n < 4000; n++) {
        float g[3], a[3], m[3];
        for (int i = 0; i < 3; i++) {
            g[i] = bias[i] + sg * synth_gauss();
            a[i] = (i == 2 ? -G : 0.0f) + sa * synth_gauss();
            m[i] = 20.0f + sm * synth_gauss();
        }
        husp_rest_add(&r, g, a, n % 3 == 0 ? m : NULL, 30.0f);
    }
    float mean[3], var[3];
    husp_stat_mean(&r.gyr, mean);
    husp_stat_var(&r.gyr, var);
    for (int i = 0; i < 3; i++) {
        HUSP_CHECK_NEAR(mean[i], bias[i], 3.0f * sg / sqrtf(4000.0f));
        HUSP_CHECK_NEAR(var[i], sg * sg, 0.1f * sg * sg);
    }
    husp_stat_var(&r.acc, var);
    for (int i = 0; i < 3; i++) HUSP_CHECK_NEAR(var[i], sa * sa, 0.1f * sa * sa);
    HUSP_CHECK(r.mag.n == 1334);
    husp_stat_var(&r.mag, var);
    for (int i = 0; i < 3; i++) HUSP_CHECK_NEAR(var[i], sm * sm, 0.15f * sm * sm);
}

/* One rest-variance implementation: the calibration's rest statistics and the filter's
 * husp_fusion_noise_from_rest give the same floats for the same samples. */
static void test_rest_variance_shared_with_the_filter(void)
{
    enum { N = 900 };
    static float g[N][3], a[N][3];
    synth_seed(8);
    HuspRestStats r;
    husp_rest_init(&r);
    for (int n = 0; n < N; n++) {
        for (int i = 0; i < 3; i++) {
            g[n][i] = 0.01f + 0.002f * synth_gauss();
            a[n][i] = (i == 2 ? -G : 0.0f) + 0.01f * synth_gauss();
        }
        husp_rest_add(&r, g[n], a[n], NULL, 30.0f);
    }
    float gv[3], av[3];
    husp_stat_var(&r.gyr, gv);
    husp_stat_var(&r.acc, av);
    HuspFusionParams p;
    husp_fusion_default_params(&p);
    HUSP_CHECK(husp_fusion_noise_from_rest(&p, N, &g[0][0], &a[0][0], NULL) == 0);
    HUSP_CHECK(memcmp(p.gyro_var, gv, sizeof gv) == 0);
    HUSP_CHECK(memcmp(p.acc_var, av, sizeof av) == 0);
}

static void test_apply(void)
{
    HuspCalibration c;
    husp_calib_identity(&c);
    HuspMpu9150Sample s;
    memset(&s, 0, sizeof s);
    s.imu_valid = s.mag_valid = true;
    const float g[3] = {0.1f, 0.2f, 0.3f}, a[3] = {1, 2, 3}, m[3] = {10, 20, 30};
    memcpy(s.gyr, g, sizeof g);
    memcpy(s.acc, a, sizeof a);
    memcpy(s.mag, m, sizeof m);
    husp_calib_apply(&c, &s); /* no parts: nothing changes */
    HUSP_CHECK(memcmp(s.gyr, g, sizeof g) == 0 && memcmp(s.mag, m, sizeof m) == 0);
    c.parts = HUSP_CAL_GYRO | HUSP_CAL_ACC | HUSP_CAL_MAG;
    c.gyro_bias[1] = 0.05f;
    c.acc_offset[0] = 0.5f;
    c.acc_scale[0] = 2.0f;
    c.mag_hard_iron[2] = 10.0f;
    c.mag_soft_iron[0] = 0.0f; /* swap x and y through the matrix */
    c.mag_soft_iron[1] = 1.0f;
    c.mag_soft_iron[3] = 1.0f;
    c.mag_soft_iron[4] = 0.0f;
    husp_calib_apply(&c, &s);
    HUSP_CHECK_NEAR(s.gyr[1], 0.15f, 1e-6f);
    HUSP_CHECK_NEAR(s.acc[0], 1.0f, 1e-6f);
    HUSP_CHECK_NEAR(s.mag[0], 20.0f, 1e-6f);
    HUSP_CHECK_NEAR(s.mag[1], 10.0f, 1e-6f);
    HUSP_CHECK_NEAR(s.mag[2], 20.0f, 1e-6f);
    s.mag_valid = false; /* an invalid magnetometer reading is left alone */
    s.mag[2] = 99.0f;
    husp_calib_apply(&c, &s);
    HUSP_CHECK_NEAR(s.mag[2], 99.0f, 0.0f);
}

int main(void)
{
    HUSP_RUN(test_six_poses);
    HUSP_RUN(test_rest_stats);
    HUSP_RUN(test_rest_variance_shared_with_the_filter);
    HUSP_RUN(test_apply);
    return husp_test_report();
}
