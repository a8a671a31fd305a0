/* The guided calibration procedure run by huspcal, independent of where the samples come
 * from (the real I2C bus, or the emulator driven by a motion stream):
 *   1. rest      -- probe still: gyro bias, noise variance of every input, temperature;
 *   2. poses     -- each of the six faces up in turn, held still: accelerometer offsets
 *                   and scales (poses are recognised, any order);
 *   3. rotation  -- slow rotation through all orientations: magnetometer hard and soft
 *                   iron by the ellipsoid fit, with coverage and residual; refused when
 *                   the coverage is too poor.
 * Every step is bounded in time (on the sample clock), so the procedure always ends. */
#ifndef HUSPCAL_PROCEDURE_H
#define HUSPCAL_PROCEDURE_H

#include <stdbool.h>
#include <stdio.h>

#include "calib/husp_calib.h"
#include "calib/husp_mag_fit.h"
#include "drivers/husp_mpu9150.h"

enum { HUSPCAL_STEP_REST = 1, HUSPCAL_STEP_POSES = 2, HUSPCAL_STEP_ROTATION = 4 };

/* Where samples come from. next() returns 1 with a sample (status in *st, time in *t_s,
 * seconds on the source's clock) or 0 when the input ended (stream end, interrupt). */
typedef struct HuspCalSource {
    int (*next)(void *ctx, HuspMpu9150Sample *s, HuspStatus *st, double *t_s);
    void *ctx;
} HuspCalSource;

typedef struct HuspCalProcedure {
    unsigned steps;         /* HUSPCAL_STEP_* bits */
    double settle_s;        /* ignored at the start of the rest step (default 2) */
    double rest_s;          /* rest step length (default 10) */
    double pose_s;          /* still time per pose (default 3) */
    double poses_timeout_s; /* bound for the six poses (default 180) */
    double rotate_min_s;    /* rotation at least this long (default 20) */
    double rotate_max_s;    /* and at most this long (default 120) */
    float target_coverage;  /* rotation ends early once reached (default 0.9) */
    float still_gyro_radps; /* |gyro - bias| below this counts as still (default 0.1) */
    HuspMagFitLimits mag_limits; /* refusal limits of the ellipsoid fit */
    /* Quantisation floor of the noise variances, LSB^2 / 12 of each sensor (huspcal sets
     * them from the driver's scales): a noise-free input still has quantisation noise,
     * and a zero variance would make the filter trust that input absolutely. */
    float var_floor_gyr, var_floor_acc, var_floor_mag;
    unsigned max_consecutive_errors; /* sensor faults in a row before giving up (50) */
    HuspImuSettings imu;    /* the chip settings the samples are taken at: recorded in the
                               calibration (huspcal sets them, husp_imu_settings_for_rate) */
    FILE *log;              /* guidance and progress (stdout); NULL = silent */
} HuspCalProcedure;

void huspcal_default_procedure(HuspCalProcedure *p);

/* Run the steps; on success fill *cal: it starts as a copy of *previous (or identity if
 * NULL) and gets the measured parts replaced, so re-running one step keeps the others.
 * Returns 0, or -1 with a message in err (nothing is to be written then). */
int huspcal_run(const HuspCalProcedure *p, HuspCalSource *src, const HuspCalibration *previous,
                HuspCalibration *cal, char *err, size_t nerr);

#endif
