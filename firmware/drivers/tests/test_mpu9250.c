/* What is particular to the MPU-9250 / MPU-9255 and their AK8963, driver against the
 * emulator: WHO_AM_I identification (AUTO and a named part, a mismatch refused), the
 * ACCEL_CONFIG2 setting, the AK8963's 16-bit output (0.15 uT/LSB) and its 14-bit fallback
 * (ST2.BITM), the temperature scale, and the part table. The shared behaviour (every fault,
 * recovery, bounds) is test_driver.c, run on these parts too. */
#include <stdlib.h>
#include <string.h>

#include "drivers/husp_imu_part.h"
#include "drivers/husp_mpu9150.h"
#include "drivers/husp_mpu9150_emu.h"
#include "drivers/husp_mpu9150_regs.h"
#include "tests/husp_test.h"

static HuspMpuEmu emu;
static HuspI2cBus bus;
static HuspMpu9150 dev;
static HuspMpu9150Config cfg;

static HuspStatus setup(HuspImuPart emulated, HuspImuPart expected)
{
    HuspEmuConfig ecfg;
    husp_emu_default_config(&ecfg);
    ecfg.part = emulated;
    husp_emu_init(&emu, &ecfg);
    bus = husp_emu_bus(&emu);
    husp_mpu9150_default_config(&cfg);
    cfg.part = expected;
    cfg.sleep_us = husp_emu_sleep_us;
    cfg.sleep_ctx = &emu;
    cfg.stuck_limit = 0;
    return husp_mpu9150_init(&dev, &bus, &cfg);
}

static uint8_t rd(uint8_t addr, uint8_t reg)
{
    uint8_t v = 0xEE;
    HUSP_CHECK(husp_i2c_read_regs(&bus, addr, reg, &v, 1) == HUSP_I2C_OK);
    return v;
}

static void test_part_table(void)
{
    HUSP_CHECK(husp_imu_part_by_who_am_i(0x68)->part == HUSP_PART_MPU9150);
    HUSP_CHECK(husp_imu_part_by_who_am_i(0x71)->part == HUSP_PART_MPU9250);
    HUSP_CHECK(husp_imu_part_by_who_am_i(0x73)->part == HUSP_PART_MPU9255);
    HUSP_CHECK(husp_imu_part_by_who_am_i(0x70) == NULL); /* MPU-6500: no magnetometer */
    HUSP_CHECK(husp_imu_part_by_who_am_i(0x00) == NULL);
    HuspImuPart p = HUSP_PART_MPU9150;
    HUSP_CHECK(husp_imu_part_parse("auto", &p) && p == HUSP_PART_AUTO);
    HUSP_CHECK(husp_imu_part_parse("mpu9250", &p) && p == HUSP_PART_MPU9250);
    HUSP_CHECK(!husp_imu_part_parse("MPU-9250", &p) && !husp_imu_part_parse(NULL, &p));
    HUSP_CHECK(strcmp(husp_imu_part_name(HUSP_PART_MPU9255), "MPU-9255") == 0);
    HUSP_CHECK(strcmp(husp_imu_part_name((HuspImuPart)77), "unknown") == 0);
    /* Datasheet figures (docs/drivers.md): AK8963 16 bit 0.15 uT/LSB, +-32760. */
    const HuspImuPartInfo *i = husp_imu_part_info(HUSP_PART_MPU9250);
    HUSP_CHECK_NEAR(i->mag_ut_per_lsb, 0.15f, 1e-7f);
    HUSP_CHECK(i->mag_raw_max == 32760 && i->has_accel_config2 && i->mag_derr_mask == 0);
    HUSP_CHECK_NEAR(husp_imu_part_info(HUSP_PART_MPU9150)->mag_ut_per_lsb, 0.3f, 1e-7f);
}

static void test_emulator_identity(void)
{
    (void)setup(HUSP_PART_MPU9250, HUSP_PART_AUTO);
    husp_emu_power_cycle(&emu);
    HUSP_CHECK(rd(0x68, HUSP_MPU_WHO_AM_I) == 0x71);
    (void)setup(HUSP_PART_MPU9255, HUSP_PART_AUTO);
    husp_emu_power_cycle(&emu);
    HUSP_CHECK(rd(0x68, HUSP_MPU_WHO_AM_I) == 0x73);
    husp_emu_inject_fault(&emu, HUSP_EMU_FAULT_WRONG_ID);
    HUSP_CHECK(rd(0x68, HUSP_MPU_WHO_AM_I) == 0x70);
}

static void test_identification(void)
{
    HUSP_CHECK(setup(HUSP_PART_MPU9250, HUSP_PART_AUTO) == HUSP_OK);
    HUSP_CHECK(dev.info && dev.info->part == HUSP_PART_MPU9250 && dev.who_am_i == 0x71);
    HUSP_CHECK(setup(HUSP_PART_MPU9255, HUSP_PART_AUTO) == HUSP_OK);
    HUSP_CHECK(dev.info->part == HUSP_PART_MPU9255);
    HUSP_CHECK(setup(HUSP_PART_MPU9150, HUSP_PART_AUTO) == HUSP_OK);
    HUSP_CHECK(dev.info->part == HUSP_PART_MPU9150);
    HUSP_CHECK(setup(HUSP_PART_MPU9250, HUSP_PART_MPU9250) == HUSP_OK);
    /* A named part that is not the one answering: refused before anything is written,
     * with what answered kept for the message. */
    HUSP_CHECK(setup(HUSP_PART_MPU9250, HUSP_PART_MPU9150) == HUSP_EWHOAMI);
    HUSP_CHECK(!dev.ready && dev.who_am_i == 0x71 && dev.info->part == HUSP_PART_MPU9250);
    HUSP_CHECK(emu.reg[HUSP_MPU_PWR_MGMT_1] == HUSP_MPU_BIT_SLEEP); /* untouched */
    HUSP_CHECK(setup(HUSP_PART_MPU9150, HUSP_PART_MPU9255) == HUSP_EWHOAMI);
    HUSP_CHECK(setup(HUSP_PART_MPU9250, (HuspImuPart)42) == HUSP_EINVAL);
    /* An unknown chip: not identified, and reconfigure does not touch it. */
    HuspEmuConfig ecfg;
    husp_emu_default_config(&ecfg);
    husp_emu_init(&emu, &ecfg);
    husp_emu_inject_fault(&emu, HUSP_EMU_FAULT_WRONG_ID);
    cfg.part = HUSP_PART_AUTO;
    HUSP_CHECK(husp_mpu9150_init(&dev, &bus, &cfg) == HUSP_EWHOAMI);
    HUSP_CHECK(dev.info == NULL && dev.who_am_i == 0x70);
    HUSP_CHECK(husp_mpu9150_reconfigure(&dev) == HUSP_ENOTREADY);
}

static void test_accel_config2(void)
{
    HUSP_CHECK(setup(HUSP_PART_MPU9250, HUSP_PART_AUTO) == HUSP_OK);
    /* Without it the accelerometer runs at 218 Hz bandwidth whatever CONFIG says. */
    HUSP_CHECK(emu.reg[HUSP_MPU_ACCEL_CONFIG2] == cfg.imu.dlpf_cfg);
    HUSP_CHECK(emu.reg[HUSP_MPU_CONFIG] == cfg.imu.dlpf_cfg);
    /* The MPU-9150 has no such register: the driver leaves 0x1D alone. */
    HUSP_CHECK(setup(HUSP_PART_MPU9150, HUSP_PART_AUTO) == HUSP_OK);
    HUSP_CHECK(emu.reg[HUSP_MPU_ACCEL_CONFIG2] == 0);
    /* A chip that loses the setting is caught by the read-back (then reapplied). */
    HUSP_CHECK(setup(HUSP_PART_MPU9250, HUSP_PART_AUTO) == HUSP_OK);
    HuspMpu9150Sample s;
    const uint8_t clobber[2] = {HUSP_MPU_ACCEL_CONFIG2, 0x00};
    HUSP_CHECK(bus.transfer(bus.ctx, 0x68, clobber, 2, NULL, 0) == HUSP_I2C_OK);
    dev.need_reconfigure = true;
    husp_emu_advance(&emu, 0.05);
    HUSP_CHECK(husp_mpu9150_read(&dev, &s) == HUSP_OK);
    HUSP_CHECK(emu.reg[HUSP_MPU_ACCEL_CONFIG2] == cfg.imu.dlpf_cfg);
}

static const float field[3] = {22.0f, -45.5f, 38.25f}; /* uT, probe frame */

static HuspStatus read_fresh_mag(HuspMpu9150Sample *s)
{
    HuspStatus st = HUSP_OK;
    for (int i = 0; i < 4; i++) {
        husp_emu_advance(&emu, 0.02);
        st = husp_mpu9150_read(&dev, s);
        if (s->mag_valid) break;
    }
    return st;
}

static void test_ak8963_16bit(void)
{
    HUSP_CHECK(setup(HUSP_PART_MPU9250, HUSP_PART_AUTO) == HUSP_OK);
    HUSP_CHECK(dev.mag_present);
    const float acc[3] = {0, 0, -9.80665f}, gyr[3] = {0.1f, 0, 0};
    husp_emu_set_input(&emu, gyr, acc, field);
    husp_emu_set_temperature(&emu, 31.5f);
    HuspMpu9150Sample s;
    HUSP_CHECK(read_fresh_mag(&s) == HUSP_OK);
    HUSP_CHECK(s.mag_valid);
    HUSP_CHECK((emu.ak_reg[HUSP_AK_CNTL] & HUSP_AK8963_BIT_16) != 0); /* the driver asks 16 bit */
    HUSP_CHECK((emu.ak_reg[HUSP_AK_ST2] & HUSP_AK8963_BIT_BITM) != 0);
    /* Half an LSB of 0.15 uT x the ASA factor (<= 1.2): four times finer than the AK8975. */
    for (int i = 0; i < 3; i++) HUSP_CHECK_NEAR(s.mag[i], field[i], 0.5f * 0.15f * 1.2f + 1e-4f);
    /* The raw value is the 16-bit one: x_ak = y_c = -y_b (mount 180 deg about x). */
    HUSP_CHECK_NEAR(s.raw_mag[0], 45.5f / 0.15f / ((0xAC + 128) / 256.0f), 1.0f);
    /* MPU-9250 temperature: raw / 333.87 + 21 deg C. */
    HUSP_CHECK_NEAR(s.temp_c, 31.5f, 0.5f / 333.87f + 1e-4f);
    HUSP_CHECK_NEAR(s.raw_temp, (31.5f - 21.0f) * 333.87f, 0.51f);
}

static void test_ak8963_14bit_and_overflow(void)
{
    HUSP_CHECK(setup(HUSP_PART_MPU9250, HUSP_PART_AUTO) == HUSP_OK);
    husp_emu_set_input(&emu, NULL, NULL, field);
    HuspMpu9150Sample s;
    HUSP_CHECK(read_fresh_mag(&s) == HUSP_OK && s.mag_valid);
    /* A 14-bit measurement (as if the chip had lost CNTL1.BIT): ST2.BITM says so and the
     * driver scales by 0.6 uT/LSB instead of reporting a field 4 x too small. */
    const uint8_t single14[2] = {HUSP_AK_CNTL, HUSP_AK_MODE_SINGLE};
    HUSP_CHECK(bus.transfer(bus.ctx, HUSP_AK_ADDR, single14, 2, NULL, 0) == HUSP_I2C_OK);
    husp_emu_advance(&emu, 0.01);
    HUSP_CHECK(husp_mpu9150_read(&dev, &s) == HUSP_OK);
    HUSP_CHECK(s.mag_valid);
    for (int i = 0; i < 3; i++) HUSP_CHECK_NEAR(s.mag[i], field[i], 0.5f * 0.6f * 1.2f + 1e-4f);
    HUSP_CHECK(abs(s.raw_mag[0]) < 8190 / 4); /* coarse raw values */
    /* Beyond 4912 uT: HOFL, the sample dropped. */
    const float huge[3] = {0, 6000.0f, 0};
    husp_emu_set_input(&emu, NULL, NULL, huge);
    HuspStatus st = HUSP_OK;
    for (int i = 0; i < 4 && st == HUSP_OK; i++) {
        husp_emu_advance(&emu, 0.02);
        st = husp_mpu9150_read(&dev, &s);
    }
    HUSP_CHECK(st == HUSP_EMAG_OVERFLOW && !s.mag_valid);
}

static void test_ak8963_soft_reset(void)
{
    HUSP_CHECK(setup(HUSP_PART_MPU9250, HUSP_PART_AUTO) == HUSP_OK);
    const uint8_t srst[2] = {HUSP_AK8963_CNTL2, 0x01};
    const uint8_t single[2] = {HUSP_AK_CNTL, HUSP_AK_MODE_SINGLE | HUSP_AK8963_BIT_16};
    HUSP_CHECK(bus.transfer(bus.ctx, HUSP_AK_ADDR, single, 2, NULL, 0) == HUSP_I2C_OK);
    HUSP_CHECK(bus.transfer(bus.ctx, HUSP_AK_ADDR, srst, 2, NULL, 0) == HUSP_I2C_OK);
    HUSP_CHECK(rd(HUSP_AK_ADDR, HUSP_AK_CNTL) == 0 && rd(HUSP_AK_ADDR, HUSP_AK_WIA) == 0x48);
    HUSP_CHECK(!emu.ak_measuring);
}

int main(void)
{
    HUSP_RUN(test_part_table);
    HUSP_RUN(test_emulator_identity);
    HUSP_RUN(test_identification);
    HUSP_RUN(test_accel_config2);
    HUSP_RUN(test_ak8963_16bit);
    HUSP_RUN(test_ak8963_14bit_and_overflow);
    HUSP_RUN(test_ak8963_soft_reset);
    return husp_test_report();
}
