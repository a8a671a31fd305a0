#include "calib/huspcal_procedure.h"

#include <math.h>
#include <stdarg.h>
#include <string.h>

#include "calib/husp_acc_poses.h"
#include "calib/husp_rest_stats.h"
#include "drivers/husp_mpu9150_regs.h"

void huspcal_default_procedure(HuspCalProcedure *p)
{
    memset(p, 0, sizeof *p);
    p->steps = HUSPCAL_STEP_REST | HUSPCAL_STEP_POSES | HUSPCAL_STEP_ROTATION;
    husp_imu_settings_default(&p->imu);
    husp_imu_settings_for_rate(&p->imu, 30.0f); /* huspd's default rate */
    p->settle_s = 2.0;
    p->rest_s = 10.0;
    p->pose_s = 3.0;
    p->poses_timeout_s = 180.0;
    p->rotate_min_s = 20.0;
    p->rotate_max_s = 120.0;
    p->target_coverage = 0.9f;
    p->still_gyro_radps = 0.1f;
    husp_magfit_default_limits(&p->mag_limits);
    p->max_consecutive_errors = 50;
    p->log = stdout;
}

static void say(const HuspCalProcedure *p, const char *fmt, ...)
{
    if (!p->log) return;
    va_list ap;
    va_start(ap, fmt);
    vfprintf(p->log, fmt, ap);
    va_end(ap);
    fflush(p->log);
}

/* Pull the next usable sample; bounded by max_consecutive_errors. 1 ok, 0 end, -1 fault. */
static int next_sample(const HuspCalProcedure *p, HuspCalSource *src, HuspMpu9150Sample *s, double *t,
                       char *err, size_t nerr)
{
    HuspStatus st = HUSP_OK;
    for (unsigned bad = 0; bad <= p->max_consecutive_errors; bad++) {
        if (!src->next(src->ctx, s, &st, t)) {
            snprintf(err, nerr, "input ended before the step was complete");
            return 0;
        }
        if (s->imu_valid) return 1;
    }
    snprintf(err, nerr, "sensor fault: %s", husp_status_str(st));
    return -1;
}

static float norm3(const float v[3]) { return sqrtf(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

static int step_rest(const HuspCalProcedure *p, HuspCalSource *src, HuspCalibration *cal, char *err,
                     size_t nerr)
{
    say(p, "\nStep: rest. Lay the probe flat on the table and do not touch it for %.0f s.\n",
        p->settle_s + p->rest_s);
    HuspRestStats r;
    husp_rest_init(&r);
    HuspMpu9150Sample s;
    double t, t0 = -1.0, next_report = 2.0;
    for (;;) {
        if (next_sample(p, src, &s, &t, err, nerr) != 1) return -1;
        if (t0 < 0) t0 = t;
        double el = t - t0;
        if (el < p->settle_s) continue;
        husp_rest_add(&r, s.gyr, s.acc, s.mag_valid ? s.mag : NULL, s.temp_c);
        if (el - p->settle_s >= next_report) {
            say(p, "  rest %3.0f %%\n", 100.0 * (el - p->settle_s) / p->rest_s);
            next_report += 2.0;
        }
        if (el >= p->settle_s + p->rest_s) break;
    }
    float gvar[3], avar[3], mvar[3], mean_t[3];
    husp_stat_var(&r.gyr, gvar);
    husp_stat_var(&r.acc, avar);
    husp_stat_var(&r.mag, mvar);
    husp_stat_mean(&r.temp, mean_t);
    /* Movement shows as a variance far above sensor noise (MPU-9150 gyro noise is about
     * 0.005 deg/s/sqrt(Hz): ~1e-6 (rad/s)^2 at these bandwidths). */
    for (int i = 0; i < 3; i++)
        if (sqrtf(gvar[i]) > 0.02f || sqrtf(avar[i]) > 0.3f) {
            snprintf(err, nerr, "the probe moved during the rest step (gyro std %.4f rad/s, accel "
                                "std %.3f m/s^2 on axis %c): repeat it without touching the probe",
                     (double)sqrtf(gvar[i]), (double)sqrtf(avar[i]), "xyz"[i]);
            return -1;
        }
    if (r.gyr.n < 20) {
        snprintf(err, nerr, "only %u samples at rest", (unsigned)r.gyr.n);
        return -1;
    }
    husp_stat_mean(&r.gyr, cal->gyro_bias);
    for (int i = 0; i < 3; i++) {
        cal->gyro_var[i] = fmaxf(gvar[i], p->var_floor_gyr);
        cal->acc_var[i] = fmaxf(avar[i], p->var_floor_acc);
        if (r.mag.n > 1) cal->mag_var[i] = fmaxf(mvar[i], p->var_floor_mag);
    }
    cal->temp_c = mean_t[0];
    cal->parts |= HUSP_CAL_GYRO;
    say(p, "  gyro bias (%.5f, %.5f, %.5f) rad/s; noise std gyro %.5f rad/s, accel %.4f m/s^2, "
           "mag %.3f uT; %.1f C; %u samples\n",
        (double)cal->gyro_bias[0], (double)cal->gyro_bias[1], (double)cal->gyro_bias[2],
        (double)sqrtf(gvar[0]), (double)sqrtf(avar[0]), (double)sqrtf(mvar[0]), (double)cal->temp_c,
        (unsigned)r.gyr.n);
    return 0;
}

static int step_poses(const HuspCalProcedure *p, HuspCalSource *src, const float bias[3],
                      HuspCalibration *cal, char *err, size_t nerr)
{
    say(p, "\nStep: six poses. Put the probe on each of its six faces in turn (any order) and "
           "hold it still %.0f s on each:\n", p->pose_s);
    for (int k = 0; k < HUSP_POSE_COUNT; k++) say(p, "  - %s\n", husp_acc_pose_name(k));
    HuspAccPoses poses;
    husp_acc_poses_init(&poses);
    HuspRunningStat run;
    memset(&run, 0, sizeof run);
    int run_pose = -1, captured = 0;
    bool have[HUSP_POSE_COUNT] = {false};
    double run_t0 = 0.0, t, t_start = -1.0;
    const double settle = 0.5; /* let the hand leave the probe */
    HuspMpu9150Sample s;
    while (captured < HUSP_POSE_COUNT) {
        if (next_sample(p, src, &s, &t, err, nerr) != 1) return -1;
        if (t_start < 0) t_start = t;
        if (t - t_start > p->poses_timeout_s) {
            int n = snprintf(err, nerr, "poses not all held still within %.0f s; missing:",
                             p->poses_timeout_s);
            for (int k = 0; k < HUSP_POSE_COUNT && n > 0 && (size_t)n < nerr; k++)
                if (!have[k]) n += snprintf(err + n, nerr - (size_t)n, " [%s]", husp_acc_pose_name(k));
            return -1;
        }
        float w[3] = {s.gyr[0] - bias[0], s.gyr[1] - bias[1], s.gyr[2] - bias[2]};
        int pose = husp_acc_pose_classify(s.acc);
        bool still = norm3(w) < p->still_gyro_radps;
        if (pose < 0 || !still || pose != run_pose) {
            run_pose = still ? pose : -1;
            run_t0 = t;
            memset(&run, 0, sizeof run);
            continue;
        }
        if (have[pose] || t - run_t0 < settle) continue;
        husp_stat_add(&run, s.acc);
        if (t - run_t0 >= settle + p->pose_s) {
            poses.pose[pose] = run;
            have[pose] = true;
            captured++;
            say(p, "  captured %s (%d of 6)%s\n", husp_acc_pose_name(pose), captured,
                captured < HUSP_POSE_COUNT ? ": turn to the next face" : "");
        }
    }
    float off[3], sc[3];
    if (husp_acc_poses_solve(&poses, 10, off, sc, err, nerr)) return -1;
    memcpy(cal->acc_offset, off, sizeof off);
    memcpy(cal->acc_scale, sc, sizeof sc);
    cal->parts |= HUSP_CAL_ACC;
    say(p, "  accel offset (%.4f, %.4f, %.4f) m/s^2, scale (%.5f, %.5f, %.5f)\n", (double)off[0],
        (double)off[1], (double)off[2], (double)sc[0], (double)sc[1], (double)sc[2]);
    return 0;
}

static HuspMagFit fit; /* 12 KB: static rather than on a small embedded stack */

static int step_rotation(const HuspCalProcedure *p, HuspCalSource *src, HuspCalibration *cal,
                         char *err, size_t nerr)
{
    say(p, "\nStep: rotation. Away from metal and magnets, turn the probe slowly through every "
           "orientation: nose up, down, to every side, and roll it about its axis, for %.0f to "
           "%.0f s.\n", p->rotate_min_s, p->rotate_max_s);
    husp_magfit_init(&fit);
    HuspMagFitLimits progress_lim = p->mag_limits;
    progress_lim.min_coverage = 0.0f;
    progress_lim.max_residual = 1e9f;
    progress_lim.min_field_ut = 0.0f;
    progress_lim.max_field_ut = 1e9f;
    HuspMagFitResult res;
    HuspMpu9150Sample s;
    double t, t0 = -1.0, next_report = 2.0;
    unsigned mag_faults = 0;
    double el = 0.0;
    for (;;) {
        int got = next_sample(p, src, &s, &t, err, nerr);
        if (got < 0) return -1;
        if (got == 0) {
            if (el >= p->rotate_min_s) break; /* the session ended: fit what we have */
            return -1;
        }
        if (t0 < 0) t0 = t;
        if (s.mag_valid) {
            husp_magfit_add(&fit, s.mag);
            mag_faults = 0;
        } else if (s.mag_status != HUSP_OK && ++mag_faults > p->max_consecutive_errors) {
            snprintf(err, nerr, "magnetometer fault: %s", husp_status_str(s.mag_status));
            return -1;
        }
        el = t - t0;
        if (el >= next_report || el >= p->rotate_max_s) {
            next_report += 2.0;
            char why[200];
            float cov = 0.0f;
            if (husp_magfit_solve(&fit, &progress_lim, &res, why, sizeof why) == 0) cov = res.coverage;
            say(p, "  %3.0f s: %u samples, coverage %3.0f %%\n", el, (unsigned)fit.n,
                (double)(100.0f * cov));
            if ((el >= p->rotate_min_s && cov >= p->target_coverage) || el >= p->rotate_max_s) break;
        }
    }
    char why[200];
    if (husp_magfit_solve(&fit, &p->mag_limits, &res, why, sizeof why)) {
        snprintf(err, nerr, "magnetometer calibration refused: %s", why);
        return -1;
    }
    memcpy(cal->mag_hard_iron, res.hard_iron, sizeof res.hard_iron);
    memcpy(cal->mag_soft_iron, res.soft_iron, sizeof res.soft_iron);
    cal->mag_field_ut = res.field_ut;
    cal->mag_residual = res.residual;
    cal->mag_coverage = res.coverage;
    cal->parts |= HUSP_CAL_MAG;
    say(p, "  hard iron (%.2f, %.2f, %.2f) uT, field %.2f uT, residual %.2f %% of the field, "
           "coverage %.0f %%\n", (double)res.hard_iron[0], (double)res.hard_iron[1],
        (double)res.hard_iron[2], (double)res.field_ut, (double)(100.0f * res.residual),
        (double)(100.0f * res.coverage));
    return 0;
}

int huspcal_run(const HuspCalProcedure *p, HuspCalSource *src, const HuspCalibration *previous,
                HuspCalibration *cal, char *err, size_t nerr)
{
    HuspCalibration out;
    if (previous)
        out = *previous;
    else
        husp_calib_identity(&out);
    float bias[3] = {0, 0, 0};
    if (out.parts & HUSP_CAL_GYRO) memcpy(bias, out.gyro_bias, sizeof bias);
    char why[400];
    const char *failed = NULL;
    /* Noise variances kept from a calibration made at other chip settings would describe
     * another sensor: the rest step must measure them again. */
    if ((out.parts & HUSP_CAL_GYRO) && !(p->steps & HUSPCAL_STEP_REST) &&
        (!out.imu_known || !husp_imu_settings_equal(&out.imu, &p->imu))) {
        char made[80], now[80];
        snprintf(err, nerr,
                 "the previous calibration's rest step was made with the chip at %s, this run "
                 "uses %s: include the rest step (--steps rest,...)",
                 out.imu_known ? husp_imu_settings_describe(&out.imu, made, sizeof made)
                               : "unrecorded settings",
                 husp_imu_settings_describe(&p->imu, now, sizeof now));
        return -1;
    }
    if (!failed && (p->steps & HUSPCAL_STEP_REST) && step_rest(p, src, &out, why, sizeof why))
        failed = "rest";
    if (out.parts & HUSP_CAL_GYRO) memcpy(bias, out.gyro_bias, sizeof bias);
    if (!failed && (p->steps & HUSPCAL_STEP_POSES) && step_poses(p, src, bias, &out, why, sizeof why))
        failed = "poses";
    if (!failed && (p->steps & HUSPCAL_STEP_ROTATION) && step_rotation(p, src, &out, why, sizeof why))
        failed = "rotation";
    if (failed) {
        snprintf(err, nerr, "step %s: %s", failed, why);
        return -1;
    }
    out.format_version = HUSP_CALIB_FORMAT_VERSION;
    out.imu = p->imu;
    out.imu_known = 1;
    *cal = out;
    return 0;
}
