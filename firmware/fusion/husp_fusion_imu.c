/* Filter parameters from the sensor's settings (husp_fusion_imu.h). */
#include "fusion/husp_fusion_imu.h"

#define DEG_TO_RAD 0.0174532925199433f
#define SATURATION_FRACTION 0.99f /* readings this close to full scale may be clipped */

void husp_fusion_params_for_imu(HuspFusionParams *p, const HuspImuSettings *s)
{
    if (!p || !s)
        return;
    p->gyro_range = SATURATION_FRACTION * husp_imu_gyro_range_dps(s) * DEG_TO_RAD;
    p->acc_range = SATURATION_FRACTION * husp_imu_accel_range_g(s) * p->gravity;
    const float gv = husp_imu_gyro_noise_var(s), av = husp_imu_accel_noise_var(s);
    for (int i = 0; i < 3; i++) {
        p->gyro_var[i] = gv;
        p->acc_var[i] = av;
    }
}
