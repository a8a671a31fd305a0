/* The IMU parts and their differences (husp_imu_part.h). Figures and sources in
 * docs/drivers.md ("Parts"). */
#include "drivers/husp_imu_part.h"

#include <stddef.h>
#include <string.h>

#include "drivers/husp_mpu9150_regs.h"

/* AK8963 in 16-bit mode: 4912 uT full scale over +-32760 LSB = 0.15 uT/LSB (AK8963 datasheet
 * 8.3.4; Linux ak8975.c uses the 14-bit mode, +-8190 and 0.6 uT/LSB). */
#define AK8963_16BIT_PARTS(who, part_id, part_name, opt)                                      \
    {part_id, part_name, opt, who, true, 333.87f, 21.0f, HUSP_MAG_AK8963, "AK8963",           \
     HUSP_AK8963_BIT_16, 0.15f, 32760, 0x00}

static const HuspImuPartInfo parts[] = {
    {HUSP_PART_MPU9150, "MPU-9150", "mpu9150", HUSP_MPU_WHO_AM_I_VALUE, false, HUSP_MPU_TEMP_LSB_PER_C,
     HUSP_MPU_TEMP_OFFSET_C, HUSP_MAG_AK8975, "AK8975", 0x00, HUSP_AK_UT_PER_LSB, HUSP_AK_RAW_MAX,
     HUSP_AK_BIT_DERR},
    AK8963_16BIT_PARTS(0x71, HUSP_PART_MPU9250, "MPU-9250", "mpu9250"),
    AK8963_16BIT_PARTS(0x73, HUSP_PART_MPU9255, "MPU-9255", "mpu9255"),
};

const HuspImuPartInfo *husp_imu_part_info(HuspImuPart part)
{
    for (size_t i = 0; i < sizeof parts / sizeof parts[0]; i++)
        if (parts[i].part == part) return &parts[i];
    return NULL;
}

const HuspImuPartInfo *husp_imu_part_by_who_am_i(uint8_t who)
{
    for (size_t i = 0; i < sizeof parts / sizeof parts[0]; i++)
        if (parts[i].who_am_i == who) return &parts[i];
    return NULL;
}

bool husp_imu_part_parse(const char *option, HuspImuPart *part)
{
    if (!option) return false;
    if (strcmp(option, "auto") == 0) {
        *part = HUSP_PART_AUTO;
        return true;
    }
    for (size_t i = 0; i < sizeof parts / sizeof parts[0]; i++)
        if (strcmp(parts[i].option, option) == 0) {
            *part = parts[i].part;
            return true;
        }
    return false;
}

const char *husp_imu_part_name(HuspImuPart part)
{
    if (part == HUSP_PART_AUTO) return "auto";
    const HuspImuPartInfo *p = husp_imu_part_info(part);
    return p ? p->name : "unknown";
}
