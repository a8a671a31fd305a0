/* The status flags of husp_fusion_update, both variants', with their names. */
#ifndef HUSP_FUSION_FLAGS_H
#define HUSP_FUSION_FLAGS_H

/* Status flags returned by husp_fusion_update (bitmask, for this update only; the counters
 * in HuspFusionState accumulate). Bits 16-31 are the variants' own
 * (below); every bit in use has a name (husp_fusion_flag_name, the Python binding's Flag). */
enum {
    HUSP_FLAG_NOT_STARTED = 1u << 0,  /* no valid acc sample yet: outputs not valid */
    HUSP_FLAG_GYRO_INVALID = 1u << 1, /* gyro NaN/Inf/saturated: attitude held, no prediction */
    HUSP_FLAG_ACC_REJECTED = 1u << 2, /* acc NaN/Inf/saturated/zero: no tilt correction */
    HUSP_FLAG_MAG_REJECTED = 1u << 3, /* mag NaN/Inf/saturated/zero: no heading correction */
    HUSP_FLAG_MAG_MISSING = 1u << 4,  /* no mag sample (NULL): no heading correction */
    HUSP_FLAG_GIMBAL = 1u << 5,       /* cos(pitch) < gimbal_cos: yaw carried by the rotation
                                         (not eq. 20), bias frozen; roll, yaw ill-conditioned */
    HUSP_FLAG_STATE_RESET = 1u << 6,  /* the state went non-finite and was re-initialised */
    HUSP_FLAG_DT_INVALID = 1u << 7,   /* dt NaN/Inf, <= 0 or > dt_max: update skipped (after
                                         a gap > dt_max the covariances are widened) */
    HUSP_FLAG_LEARNING_REF = 1u << 8, /* learning the reference field: no heading correction */
    HUSP_FLAG_BAD_ARG = 1u << 9,      /* NULL pointer or bad params: nothing done */
    HUSP_FLAG_YAW_REINIT = 1u << 10,  /* yaw taken from the compass (started/reset without
                                         a field sample, first one since) */
    HUSP_FLAG_NUMERIC = 1u << 11,     /* an innovation covariance was not invertible */
};

/* Flags of the improved variant (bits 16-31 are the variants'). */
enum {
    HUSP_FLAG_IMP_REST = 1u << 16,          /* at rest: gyro bias learnt this step */
    HUSP_FLAG_IMP_MAG_DISTURBED = 1u << 17, /* field norm/dip off: no heading correction */
};

/* Name of flag bit `bit` (0-31) without the HUSP_FLAG_ prefix, e.g. "GIMBAL"; NULL for an
 * unused bit. For logs, and for the binding to check its copy of the bits. */
const char *husp_fusion_flag_name(unsigned bit);

#endif
