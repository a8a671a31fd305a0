/* HUSP dual EKF: the Tilt EKF (roll, pitch) followed by the Heading EKF (yaw, yaw-rate
 * bias) at each gyro/accelerometer/magnetometer sample. float32, no heap, libm only.
 *
 * Usage:
 *     HuspFusionParams p;  husp_fusion_default_params(&p);  (adjust p)
 *     HuspFusion f;        husp_fusion_init(&f, &p);
 *     husp_fusion_start(&f, acc, mag);          (optional: update() starts by itself)
 *     each sample: flags = husp_fusion_update(&f, gyr, acc, mag_or_NULL, dt);
 *                  husp_fusion_get_euler(&f, euler);  husp_fusion_get_state(&f, &s);
 * Units: gyro rad/s, accelerometer m/s^2, magnetometer uT, dt s, angles rad, all in the
 * probe frame b (x forward, y right, z down); earth frame n = NED. See docs/fusion.md. */
#ifndef HUSP_FUSION_H
#define HUSP_FUSION_H

#include <stddef.h>
#include <stdint.h>

#include "fusion/husp_dual_state.h"
#include "fusion/husp_fusion_flags.h"
#include "fusion/husp_fusion_params.h"
#include "fusion/husp_improved.h"

/* What the filter exposes. Fill with husp_fusion_get_state. */
typedef struct {
    float euler[3];      /* roll, pitch, yaw (rad); yaw in [-pi, pi) */
    float quat[4];       /* q(b->n) = (w, x, y, z), w >= 0: rotates probe vectors into NED */
    float tilt_x[3];     /* Tilt EKF state (eq. 7) */
    float tilt_P[9];     /* its covariance, row-major */
    float bias;          /* Heading EKF yaw-rate bias (rad/s) */
    float heading_P[4];  /* covariance of [yaw, bias], row-major */
    float ref_field[3];  /* reference field in use (uT, NED) */
    float yaw_rate;      /* last psi' (eq. 20), rad/s, before bias removal */
    uint32_t flags;      /* flags of the last update */
    uint32_t started;    /* 1 once started */
    uint32_t gimbal;     /* 1 while in the gimbal zone */
    uint32_t learn_remaining; /* samples still to learn the reference field from */
    uint32_t n_updates;  /* husp_fusion_update calls since init */
    uint32_t n_gyro_invalid, n_acc_rejected, n_mag_rejected, n_mag_missing;
    uint32_t n_gimbal, n_resets, n_dt_invalid;
    int32_t variant;
    /* Gyro bias in the probe frame, rad/s: the all-axis bias learnt at rest (IMPROVED with
     * BIAS3) plus the yaw-rate bias along the vertical (bias x); tilt_x . gyro_bias is the
     * bias of the rate about the vertical. PAPER: bias x. huspd sends it in ATTITUDE. */
    float gyro_bias[3];
    uint32_t rest;            /* 1 while the improved variant detects rest */
    uint32_t n_rest, n_mag_disturbed; /* improved variant: updates at rest / disturbed field */
} HuspFusionState;

/* The filter. Treat as opaque; read it through husp_fusion_get_state. */
typedef struct {
    HuspFusionParams params;
    HuspDualState core; /* the two EKFs and what their steps share */
    float learn_sum[3]; /* sum of n-frame field estimates while learning */
    uint32_t learn_count;
    uint32_t started, flags;
    uint32_t yaw_reseed; /* yaw to be taken from the compass (no field at start/reset) */
    uint32_t params_bad; /* init got params failing husp_fusion_params_check */
    uint32_t n_updates, n_gyro_invalid, n_acc_rejected, n_mag_rejected, n_mag_missing;
    uint32_t n_gimbal, n_resets, n_dt_invalid;
    HuspImproved imp; /* the IMPROVED variant's own state (husp_improved.h) */
} HuspFusion;

/* Copies the params (NULL: defaults); the filter is NOT_STARTED until start() or the first
 * good update. Returns 0, or -1 when the params fail husp_fusion_params_check: the filter
 * then refuses to start (every update returns BAD_ARG | NOT_STARTED). */
int husp_fusion_init(HuspFusion *f, const HuspFusionParams *p);
/* Initial attitude from one accelerometer + magnetometer sample (tilt from acc, yaw from
 * the tilt-compensated field); with learn_ref_samples > 0 also the reference field.
 * Needs a valid acc (else NOT_STARTED | ACC_REJECTED). mag may be NULL or rejected
 * (flagged): yaw then starts at 0 and is re-seeded from the first good field sample.
 * Returns the flags (0: started from both). */
uint32_t husp_fusion_start(HuspFusion *f, const float acc[3], const float mag[3]);
/* Start from a known attitude (rad) instead; uses the configured ref_field. */
void husp_fusion_start_euler(HuspFusion *f, const float euler[3]);
/* One step: Tilt EKF then Heading EKF. mag may be NULL (no sample this step). Starts the
 * filter from this sample when not yet started. Returns HUSP_FLAG_* bits. */
uint32_t husp_fusion_update(HuspFusion *f, const float gyr[3], const float acc[3],
                            const float mag[3], float dt);

void husp_fusion_get_euler(const HuspFusion *f, float euler[3]);
void husp_fusion_get_quat(const HuspFusion *f, float q[4]);
void husp_fusion_get_state(const HuspFusion *f, HuspFusionState *s);

/* Whole recording (husp_fusion_batch.c): n samples, arrays n x 3 row-major. dt has n_dt
 * entries: 1 (constant step) or n (dt[k] is the step ending at sample k). mag_valid
 * (n, nonzero = present) and init_euler (3, rad) may be NULL. Outputs (any may be NULL):
 * euler n x 3, quat n x 4, bias n (the bias of the rate about the vertical:
 * the Heading EKF's b, plus x . bias3 in the improved variant), flags n. Sample k is an update; when init_euler is
 * NULL the first sample starts the filter (its dt unused). Returns the OR of all flags
 * (BAD_ARG alone, nothing written, for bad arguments or params). */
uint32_t husp_fusion_run(const HuspFusionParams *p, size_t n, const float *gyr,
                         const float *acc, const float *mag, const uint8_t *mag_valid,
                         const float *dt, size_t n_dt, const float *init_euler,
                         float *euler_out, float *quat_out, float *bias_out,
                         uint32_t *flags_out);

/* Sizes, so a binding can check that its mirror of the structs matches this build. */
size_t husp_fusion_sizeof_params(void);
size_t husp_fusion_sizeof_state(void);
size_t husp_fusion_sizeof_filter(void);

#endif
