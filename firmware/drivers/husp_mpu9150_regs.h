/* MPU-9150 and AK8975 register map (the subset the driver and the emulator use), and the
 * few registers and bits the MPU-9250's and AK8963's maps add (husp_imu_part.h).
 * Sources: InvenSense MPU-9150 Register Map rev 4.2 / MPU-6000 register map; AKM AK8975
 * datasheet; cross-checked against Linux drivers/iio/imu/inv_mpu6050/inv_mpu_iio.h and
 * drivers/iio/magnetometer/ak8975.c. */
#ifndef HUSP_MPU9150_REGS_H
#define HUSP_MPU9150_REGS_H

#define HUSP_MPU_ADDR 0x68     /* AD0 low; 0x69 with AD0 high */
#define HUSP_MPU_WHO_AM_I_VALUE 0x68

#define HUSP_MPU_SMPLRT_DIV 0x19
#define HUSP_MPU_CONFIG 0x1A       /* DLPF_CFG bits 2:0 */
#define HUSP_MPU_GYRO_CONFIG 0x1B  /* FS_SEL bits 4:3 */
#define HUSP_MPU_ACCEL_CONFIG 0x1C /* AFS_SEL bits 4:3 */
#define HUSP_MPU_ACCEL_CONFIG2 0x1D /* MPU-9250 only: A_DLPF_CFG bits 2:0, ACCEL_FCHOICE_B bit 3 */
#define HUSP_MPU_FIFO_EN 0x23
#define HUSP_MPU_INT_PIN_CFG 0x37
#define HUSP_MPU_BIT_BYPASS_EN 0x02
#define HUSP_MPU_INT_ENABLE 0x38
#define HUSP_MPU_BIT_DATA_RDY_EN 0x01
#define HUSP_MPU_INT_STATUS 0x3A
#define HUSP_MPU_BIT_DATA_RDY_INT 0x01
#define HUSP_MPU_BIT_FIFO_OFLOW_INT 0x10
#define HUSP_MPU_ACCEL_XOUT_H 0x3B /* 0x3B..0x40 accel, 0x41..0x42 temp, 0x43..0x48 gyro */
#define HUSP_MPU_TEMP_OUT_H 0x41
#define HUSP_MPU_GYRO_XOUT_H 0x43
#define HUSP_MPU_USER_CTRL 0x6A
#define HUSP_MPU_BIT_I2C_MST_EN 0x20
#define HUSP_MPU_BIT_FIFO_RESET 0x04
#define HUSP_MPU_PWR_MGMT_1 0x6B
#define HUSP_MPU_BIT_H_RESET 0x80
#define HUSP_MPU_BIT_SLEEP 0x40
#define HUSP_MPU_CLKSEL_PLL_GYROX 0x01
#define HUSP_MPU_PWR_MGMT_2 0x6C
#define HUSP_MPU_FIFO_COUNTH 0x72
#define HUSP_MPU_FIFO_R_W 0x74
#define HUSP_MPU_WHO_AM_I 0x75

#define HUSP_AK_ADDR 0x0C
#define HUSP_AK_WIA 0x00
#define HUSP_AK_WIA_VALUE 0x48
#define HUSP_AK_INFO 0x01
#define HUSP_AK_ST1 0x02
#define HUSP_AK_BIT_DRDY 0x01
#define HUSP_AK_HXL 0x03 /* 0x03..0x08: X, Y, Z little-endian int16 */
#define HUSP_AK_ST2 0x09
#define HUSP_AK_BIT_DERR 0x04
#define HUSP_AK_BIT_HOFL 0x08
#define HUSP_AK_CNTL 0x0A
#define HUSP_AK_MODE_POWER_DOWN 0x00
#define HUSP_AK_MODE_SINGLE 0x01
#define HUSP_AK_MODE_SELF_TEST 0x08
#define HUSP_AK_MODE_FUSE_ROM 0x0F
#define HUSP_AK8963_BIT_16 0x10  /* AK8963 CNTL1 BIT: 16-bit output (0: 14-bit) */
#define HUSP_AK8963_BIT_BITM 0x10 /* AK8963 ST2 BITM: mirrors the output width of this sample */
#define HUSP_AK8963_CNTL2 0x0B    /* SRST bit 0 */
#define HUSP_AK_ASTC 0x0C
#define HUSP_AK_ASAX 0x10 /* 0x10..0x12 sensitivity adjustment, fuse-ROM mode only */

/* Scales. */
#define HUSP_AK_UT_PER_LSB 0.3f
#define HUSP_AK_RAW_MAX 4095
#define HUSP_AK_RAW_MIN (-4096)
#define HUSP_STANDARD_GRAVITY 9.80665f
#define HUSP_MPU_TEMP_LSB_PER_C 340.0f
#define HUSP_MPU_TEMP_OFFSET_C 36.53f /* T = raw/340 + 36.53 (MPU-6050/9150 register map) */

#endif
