/* The IMU parts the driver and the emulator know, and what differs between them.
 *
 * The MPU-9250 (and the MPU-9255, the same die with another WHO_AM_I) is the MPU-9150's
 * register map (accelerometer, temperature and gyro at 0x3B..0x48, the same full-scale
 * sensitivities, the I2C bypass to the magnetometer) plus ACCEL_CONFIG2 (0x1D: the
 * accelerometer's own low-pass filter; at its reset value 0 it runs at 218 Hz bandwidth,
 * whatever CONFIG says), another temperature scale, and an AK8963 magnetometer instead of
 * the AK8975 (same address, WIA, register addresses and ASA formula; 14- or 16-bit output
 * chosen by CNTL1 bit 4, 0.6 or 0.15 uT/LSB; no DERR bit). Everything the driver and the
 * emulator do differently per part comes from the HuspImuPartInfo below; the register
 * addresses are in husp_mpu9150_regs.h. Sources: docs/drivers.md. */
#ifndef HUSP_IMU_PART_H
#define HUSP_IMU_PART_H

#include <stdbool.h>
#include <stdint.h>

/* The numbers are also the part code in HELLO's capabilities (docs/wire-protocol.md):
 * keep them. */
typedef enum HuspImuPart {
    HUSP_PART_AUTO = 0, /* configuration: identify by WHO_AM_I; HELLO: not stated */
    HUSP_PART_MPU9150 = 1,
    HUSP_PART_MPU9250 = 2,
    HUSP_PART_MPU9255 = 3,
} HuspImuPart;

typedef enum HuspMagKind { HUSP_MAG_AK8975, HUSP_MAG_AK8963 } HuspMagKind;

typedef struct HuspImuPartInfo {
    HuspImuPart part;
    const char *name;     /* "MPU-9250" (logs, docs) */
    const char *option;   /* "mpu9250" (huspd --sensor) */
    uint8_t who_am_i;     /* WHO_AM_I (0x75) */
    bool has_accel_config2;   /* ACCEL_CONFIG2 (0x1D) A_DLPF_CFG must be set too */
    float temp_lsb_per_c;     /* T = (raw - 0) / temp_lsb_per_c + temp_offset_c */
    float temp_offset_c;
    HuspMagKind mag;
    const char *mag_name;     /* "AK8963" */
    uint8_t mag_cntl_bits;    /* OR-ed into every CNTL(1) measurement mode: AK8963 BIT (16-bit) */
    float mag_ut_per_lsb;     /* at the output width the driver selects */
    int16_t mag_raw_max;      /* |raw| limit at that width (beyond: HOFL) */
    uint8_t mag_derr_mask;    /* ST2 DERR bit, 0 if the part has none */
} HuspImuPartInfo;

/* The part's description; NULL for HUSP_PART_AUTO or an unknown value. */
const HuspImuPartInfo *husp_imu_part_info(HuspImuPart part);
/* The part that answers WHO_AM_I with who; NULL if none we know (e.g. 0x70, an MPU-6500,
 * which has no magnetometer). */
const HuspImuPartInfo *husp_imu_part_by_who_am_i(uint8_t who);
/* "auto", "mpu9150", "mpu9250", "mpu9255" -> *part; false for anything else. */
bool husp_imu_part_parse(const char *option, HuspImuPart *part);
/* "MPU-9250", or "auto" / "unknown". */
const char *husp_imu_part_name(HuspImuPart part);

#endif
