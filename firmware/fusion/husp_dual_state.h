/* What the dual EKF's steps share: the Tilt EKF, the Heading EKF, the reference field in
 * use and the per-step outputs both variants write. An explicit struct, so the paper's
 * steps (husp_fusion.c) and the improved variant's (husp_improved.c) work on the same
 * state without knowing each other's files. */
#ifndef HUSP_DUAL_STATE_H
#define HUSP_DUAL_STATE_H

#include <stdint.h>

#include "fusion/husp_heading_ekf.h"
#include "fusion/husp_tilt_ekf.h"

typedef struct HuspDualState {
    HuspTiltEkf tilt;
    HuspHeadingEkf heading;
    float ref_field[3];       /* H_n in use (uT, NED) */
    float yaw_rate;           /* last psi' (rad/s), before bias removal */
    uint32_t gimbal;          /* 1 while in the gimbal zone */
    uint32_t learn_remaining; /* samples still to learn the reference field from: no
                                 heading correction while > 0 */
} HuspDualState;

#endif
