/* The emulator reproduces each register-level fact of the MPU-9150 / AK8975 it claims. */
#include <string.h>

#include "drivers/husp_mpu9150_emu.h"
#include "drivers/husp_mpu9150_regs.h"
#include "tests/husp_test.h"

static HuspMpuEmu emu;
static HuspI2cBus bus;

static uint8_t rd(uint8_t addr, uint8_t reg)
{
    uint8_t v = 0xEE;
    int r = husp_i2c_read_regs(&bus, addr, reg, &v, 1);
    HUSP_CHECK(r == HUSP_I2C_OK);
    return v;
}
static void wr(uint8_t addr, uint8_t reg, uint8_t v) { HUSP_CHECK(husp_i2c_write_reg(&bus, addr, reg, v) == 0); }
static int16_t rd_be16(uint8_t reg)
{
    uint8_t b[2];
    HUSP_CHECK(husp_i2c_read_regs(&bus, 0x68, reg, b, 2) == 0);
    return (int16_t)(uint16_t)((b[0] << 8) | b[1]);
}
static int16_t ak_rd_le16(uint8_t reg)
{
    uint8_t b[2];
    HUSP_CHECK(husp_i2c_read_regs(&bus, 0x0C, reg, b, 2) == 0);
    return (int16_t)(uint16_t)((b[1] << 8) | b[0]);
}

static void fresh(void)
{
    husp_emu_init(&emu, NULL);
    bus = husp_emu_bus(&emu);
}
static void wake(void)
{
    wr(0x68, HUSP_MPU_PWR_MGMT_1, 0x01);
    wr(0x68, HUSP_MPU_INT_ENABLE, 0x01);
}
static void bypass(void)
{
    wr(0x68, HUSP_MPU_USER_CTRL, 0x00);
    wr(0x68, HUSP_MPU_INT_PIN_CFG, HUSP_MPU_BIT_BYPASS_EN);
}

static void test_who_am_i_and_power_on(void)
{
    fresh();
    HUSP_CHECK(rd(0x68, 0x75) == 0x68);
    HUSP_CHECK(rd(0x68, HUSP_MPU_PWR_MGMT_1) == 0x40);
    uint8_t v;
    HUSP_CHECK(husp_i2c_read_regs(&bus, 0x69, 0x75, &v, 1) == HUSP_I2C_ENACK); /* AD0 low */
}

static void test_sleep_holds_data(void)
{
    fresh();
    const float acc[3] = {1.0f, 2.0f, -9.8f};
    husp_emu_set_input(&emu, NULL, acc, NULL);
    husp_emu_set_time(&emu, 1.0);
    for (uint8_t r = 0x3B; r <= 0x48; r++) HUSP_CHECK(rd(0x68, r) == 0);
    HUSP_CHECK(emu.samples_latched == 0);
    wake();
    husp_emu_advance(&emu, 0.05);
    HUSP_CHECK(rd_be16(0x3B) != 0);
    wr(0x68, HUSP_MPU_PWR_MGMT_1, 0x41); /* back to sleep: data hold */
    int16_t held = rd_be16(0x3B);
    const float acc2[3] = {-5.0f, 0.0f, 0.0f};
    husp_emu_set_input(&emu, NULL, acc2, NULL);
    husp_emu_advance(&emu, 0.5);
    HUSP_CHECK(rd_be16(0x3B) == held);
}

static void test_h_reset_restores_defaults(void)
{
    fresh();
    wake();
    wr(0x68, HUSP_MPU_SMPLRT_DIV, 9);
    wr(0x68, HUSP_MPU_CONFIG, 3);
    wr(0x68, HUSP_MPU_GYRO_CONFIG, 0x18);
    wr(0x68, HUSP_MPU_ACCEL_CONFIG, 0x08);
    bypass();
    const float acc[3] = {0, 0, -9.80665f};
    husp_emu_set_input(&emu, NULL, acc, NULL);
    husp_emu_advance(&emu, 0.1);
    HUSP_CHECK(rd_be16(0x3F) != 0);
    wr(0x68, HUSP_MPU_PWR_MGMT_1, 0x80);
    HUSP_CHECK(rd(0x68, HUSP_MPU_PWR_MGMT_1) == 0x40); /* SLEEP set, H_RESET self-cleared */
    wr(0x68, HUSP_MPU_SMPLRT_DIV, 7);                  /* too early: lost */
    HUSP_CHECK(rd(0x68, HUSP_MPU_SMPLRT_DIV) == 0);
    HUSP_CHECK(rd(0x68, HUSP_MPU_SMPLRT_DIV) == 0);
    HUSP_CHECK(rd(0x68, HUSP_MPU_CONFIG) == 0);
    HUSP_CHECK(rd(0x68, HUSP_MPU_GYRO_CONFIG) == 0);
    HUSP_CHECK(rd(0x68, HUSP_MPU_ACCEL_CONFIG) == 0);
    HUSP_CHECK(rd(0x68, HUSP_MPU_INT_PIN_CFG) == 0);
    HUSP_CHECK(rd(0x68, 0x75) == 0x68);
    HUSP_CHECK(rd_be16(0x3F) == 0);
    husp_emu_advance(&emu, 0.1);
    HUSP_CHECK(rd_be16(0x3F) == 0); /* asleep: no update */
    uint8_t v;
    HUSP_CHECK(husp_i2c_read_regs(&bus, 0x0C, 0x00, &v, 1) == HUSP_I2C_ENACK); /* bypass gone */
    wr(0x68, HUSP_MPU_SMPLRT_DIV, 7); /* 0.1 s later the reset is over */
    HUSP_CHECK(rd(0x68, HUSP_MPU_SMPLRT_DIV) == 7);
}

static void test_sample_rate(void)
{
    fresh();
    wake();
    wr(0x68, HUSP_MPU_CONFIG, 3);     /* DLPF on: 1 kHz base */
    wr(0x68, HUSP_MPU_SMPLRT_DIV, 9); /* 100 Hz */
    uint32_t n0 = emu.samples_latched;
    for (int i = 1; i <= 1000; i++) husp_emu_set_time(&emu, emu.now_s + 0.001);
    HUSP_CHECK(emu.samples_latched - n0 == 100);
    HUSP_CHECK_NEAR(husp_emu_sample_rate_hz(&emu), 100.0, 1e-9);
    wr(0x68, HUSP_MPU_CONFIG, 0); /* DLPF off: 8 kHz base */
    wr(0x68, HUSP_MPU_SMPLRT_DIV, 79);
    n0 = emu.samples_latched;
    for (int i = 1; i <= 1000; i++) husp_emu_set_time(&emu, emu.now_s + 0.001);
    HUSP_CHECK(emu.samples_latched - n0 == 100);
    /* Data change only at ticks: 10 Hz, set a new input just after a tick. */
    wr(0x68, HUSP_MPU_CONFIG, 1);
    wr(0x68, HUSP_MPU_SMPLRT_DIV, 99);
    const float a1[3] = {0, 0, -9.80665f};
    husp_emu_set_input(&emu, NULL, a1, NULL);
    husp_emu_advance(&emu, 0.101);
    int16_t before = rd_be16(0x3F);
    const float a2[3] = {0, 0, -4.903325f};
    husp_emu_set_input(&emu, NULL, a2, NULL);
    husp_emu_advance(&emu, 0.09); /* t = 0.191 s after the rate change: no tick yet */
    HUSP_CHECK(rd_be16(0x3F) == before);
    husp_emu_advance(&emu, 0.01); /* 0.201 s: tick 2 */
    HUSP_CHECK(rd_be16(0x3F) == before / 2);
}

static void test_full_scale_and_saturation(void)
{
    fresh();
    wake();
    const float dps = 0.017453292519943295f;
    /* Probe x = chip x (mounting 180 deg about x). */
    float g[3] = {100.0f * dps, 0, 0};
    float a[3] = {0, 0, -9.80665f};
    husp_emu_set_input(&emu, g, a, NULL);
    wr(0x68, HUSP_MPU_GYRO_CONFIG, 0x00); /* +-250 dps: 131 LSB/dps */
    wr(0x68, HUSP_MPU_ACCEL_CONFIG, 0x00); /* +-2 g: 16384 LSB/g */
    husp_emu_advance(&emu, 0.01);
    HUSP_CHECK(rd_be16(0x43) == 13100);
    HUSP_CHECK(rd_be16(0x3F) == 16384); /* chip z reads +g when the probe lies level */
    HUSP_CHECK(rd(0x68, 0x3F) == 0x40 && rd(0x68, 0x40) == 0x00); /* big-endian */
    wr(0x68, HUSP_MPU_GYRO_CONFIG, 0x18); /* +-2000: 16.4 LSB/dps */
    wr(0x68, HUSP_MPU_ACCEL_CONFIG, 0x18); /* +-16 g: 2048 */
    husp_emu_advance(&emu, 0.01);
    HUSP_CHECK(rd_be16(0x43) == 1640);
    HUSP_CHECK(rd_be16(0x3F) == 2048);
    g[0] = 300.0f * dps;
    a[2] = 3.0f * 9.80665f; /* probe z +3 g = chip z -3 g */
    husp_emu_set_input(&emu, g, a, NULL);
    wr(0x68, HUSP_MPU_GYRO_CONFIG, 0x00);
    wr(0x68, HUSP_MPU_ACCEL_CONFIG, 0x00);
    husp_emu_advance(&emu, 0.01);
    HUSP_CHECK(rd_be16(0x43) == 32767);  /* saturates */
    HUSP_CHECK(rd_be16(0x3F) == -32768); /* saturates */
    g[0] = -300.0f * dps;
    husp_emu_set_input(&emu, g, NULL, NULL);
    husp_emu_advance(&emu, 0.01);
    HUSP_CHECK(rd_be16(0x43) == -32768);
    wr(0x68, HUSP_MPU_GYRO_CONFIG, 0x08); /* +-500: 65.5 */
    wr(0x68, HUSP_MPU_ACCEL_CONFIG, 0x10); /* +-8 g: 4096 */
    husp_emu_advance(&emu, 0.01);
    HUSP_CHECK(rd_be16(0x43) == -19650);
    HUSP_CHECK(rd_be16(0x3F) == -12288);
}

static void test_mounting_and_temperature(void)
{
    fresh();
    wake();
    const float a[3] = {1.0f * 9.80665f, 0.5f * 9.80665f, 0.25f * 9.80665f};
    husp_emu_set_input(&emu, NULL, a, NULL);
    husp_emu_set_temperature(&emu, 36.53f + 10.0f);
    husp_emu_advance(&emu, 0.01);
    HUSP_CHECK(rd_be16(0x3B) == 16384);
    HUSP_CHECK(rd_be16(0x3D) == -8192);
    HUSP_CHECK(rd_be16(0x3F) == -4096);
    HUSP_CHECK(rd_be16(0x41) == 3400);
}

static void test_int_status_and_burst(void)
{
    fresh();
    wake();
    wr(0x68, HUSP_MPU_SMPLRT_DIV, 9);
    wr(0x68, HUSP_MPU_CONFIG, 3);
    (void)rd(0x68, HUSP_MPU_INT_STATUS);
    HUSP_CHECK(rd(0x68, HUSP_MPU_INT_STATUS) == 0);
    const float g[3] = {0.1f, -0.2f, 0.3f}, a[3] = {1, 2, 3};
    husp_emu_set_input(&emu, g, a, NULL);
    husp_emu_advance(&emu, 0.0105);
    HUSP_CHECK(rd(0x68, HUSP_MPU_INT_STATUS) == HUSP_MPU_BIT_DATA_RDY_INT);
    HUSP_CHECK(rd(0x68, HUSP_MPU_INT_STATUS) == 0); /* cleared by the read */
    uint8_t burst[14];
    HUSP_CHECK(husp_i2c_read_regs(&bus, 0x68, 0x3B, burst, 14) == 0);
    for (int i = 0; i < 14; i++) HUSP_CHECK(burst[i] == rd(0x68, (uint8_t)(0x3B + i)));
    /* Without DATA_RDY_EN the bit stays 0. */
    wr(0x68, HUSP_MPU_INT_ENABLE, 0);
    husp_emu_advance(&emu, 0.02);
    HUSP_CHECK(rd(0x68, HUSP_MPU_INT_STATUS) == 0);
    /* Multi-byte write auto-increments: SMPLRT_DIV, CONFIG, GYRO_CONFIG, ACCEL_CONFIG. */
    const uint8_t w[5] = {HUSP_MPU_SMPLRT_DIV, 4, 2, 0x10, 0x08};
    HUSP_CHECK(bus.transfer(bus.ctx, 0x68, w, 5, NULL, 0) == 0);
    HUSP_CHECK(rd(0x68, 0x19) == 4 && rd(0x68, 0x1A) == 2 && rd(0x68, 0x1B) == 0x10 &&
               rd(0x68, 0x1C) == 0x08);
    /* WHO_AM_I is read-only */
    wr(0x68, 0x75, 0x12);
    HUSP_CHECK(rd(0x68, 0x75) == 0x68);
}

static void test_ak_reachable_only_through_bypass(void)
{
    fresh();
    uint8_t v;
    HUSP_CHECK(husp_i2c_read_regs(&bus, 0x0C, 0x00, &v, 1) == HUSP_I2C_ENACK);
    bypass();
    HUSP_CHECK(rd(0x0C, HUSP_AK_WIA) == 0x48);
    wr(0x68, HUSP_MPU_USER_CTRL, HUSP_MPU_BIT_I2C_MST_EN); /* master on: bypass ineffective */
    HUSP_CHECK(husp_i2c_read_regs(&bus, 0x0C, 0x00, &v, 1) == HUSP_I2C_ENACK);
    wr(0x68, HUSP_MPU_USER_CTRL, 0);
    wr(0x68, HUSP_MPU_INT_PIN_CFG, 0);
    HUSP_CHECK(husp_i2c_read_regs(&bus, 0x0C, 0x00, &v, 1) == HUSP_I2C_ENACK);
}

static int16_t expected_raw(float h, uint8_t asa)
{
    return (int16_t)roundf(h / 0.3f / ((asa + 128.0f) / 256.0f));
}

static void test_ak_single_measurement(void)
{
    fresh();
    bypass(); /* the MPU may sleep: the bypass mux still works */
    const float m[3] = {10.0f, 20.0f, 30.0f};
    husp_emu_set_input(&emu, NULL, NULL, m);
    HUSP_CHECK(rd(0x0C, HUSP_AK_ST1) == 0);
    wr(0x0C, HUSP_AK_CNTL, 0x01);
    HUSP_CHECK(rd(0x0C, HUSP_AK_CNTL) == 0x01);
    husp_emu_advance(&emu, 0.007); /* < 7.3 ms */
    HUSP_CHECK((rd(0x0C, HUSP_AK_ST1) & 1) == 0);
    husp_emu_advance(&emu, 0.0005);
    HUSP_CHECK((rd(0x0C, HUSP_AK_ST1) & 1) == 1);
    HUSP_CHECK(rd(0x0C, HUSP_AK_CNTL) == 0x00); /* back to power-down */
    /* probe [10,20,30] -> chip (10,-20,-30) -> AK (y_c, x_c, -z_c) = (-20, 10, 30) */
    HUSP_CHECK(ak_rd_le16(0x03) == expected_raw(-20.0f, 0xAC));
    HUSP_CHECK(ak_rd_le16(0x05) == expected_raw(10.0f, 0xB2));
    HUSP_CHECK(ak_rd_le16(0x07) == expected_raw(30.0f, 0xA0));
    HUSP_CHECK((rd(0x0C, HUSP_AK_ST1) & 1) == 0); /* data read cleared DRDY */
    HUSP_CHECK(rd(0x0C, HUSP_AK_ST2) == 0);
    /* Adjusted value recovers the input within half an LSB. */
    float hadj = (float)ak_rd_le16(0x07) * (0xA0 + 128) / 256.0f * 0.3f;
    HUSP_CHECK_NEAR(hadj, 30.0f, 0.3f * 0.5f * (0xA0 + 128) / 256.0f + 1e-4f);
    /* Reading ST2 clears DRDY too. */
    wr(0x0C, HUSP_AK_CNTL, 0x01);
    husp_emu_advance(&emu, 0.009);
    HUSP_CHECK((rd(0x0C, HUSP_AK_ST1) & 1) == 1);
    (void)rd(0x0C, HUSP_AK_ST2);
    HUSP_CHECK((rd(0x0C, HUSP_AK_ST1) & 1) == 0);
}

static void test_ak_derr_and_hofl(void)
{
    fresh();
    bypass();
    wr(0x0C, HUSP_AK_CNTL, 0x01);
    uint8_t d[6];
    HUSP_CHECK(husp_i2c_read_regs(&bus, 0x0C, 0x03, d, 6) == 0); /* during conversion */
    HUSP_CHECK(rd(0x0C, HUSP_AK_ST2) & HUSP_AK_BIT_DERR);
    HUSP_CHECK((rd(0x0C, HUSP_AK_ST2) & HUSP_AK_BIT_DERR) == 0); /* ST2 read cleared it */
    const float big[3] = {0, 0, 1500.0f}; /* beyond 4095 LSB * 0.3 uT */
    husp_emu_set_input(&emu, NULL, NULL, big);
    husp_emu_advance(&emu, 0.01);
    wr(0x0C, HUSP_AK_CNTL, 0x01);
    husp_emu_advance(&emu, 0.01);
    HUSP_CHECK(ak_rd_le16(0x07) == 4095); /* AK z = -chip z = probe z: saturated */
    HUSP_CHECK(rd(0x0C, HUSP_AK_ST2) & HUSP_AK_BIT_HOFL);
    const float ok[3] = {0, 0, 40.0f};
    husp_emu_set_input(&emu, NULL, NULL, ok);
    wr(0x0C, HUSP_AK_CNTL, 0x01); /* HOFL cleared at the next start */
    HUSP_CHECK((rd(0x0C, HUSP_AK_ST2) & HUSP_AK_BIT_HOFL) == 0);
}

static void test_ak_asa_fuse_rom_only(void)
{
    fresh();
    bypass();
    uint8_t asa[3];
    HUSP_CHECK(husp_i2c_read_regs(&bus, 0x0C, 0x10, asa, 3) == 0);
    HUSP_CHECK(asa[0] == 0 && asa[1] == 0 && asa[2] == 0);
    wr(0x0C, HUSP_AK_CNTL, 0x0F);
    HUSP_CHECK(husp_i2c_read_regs(&bus, 0x0C, 0x10, asa, 3) == 0);
    HUSP_CHECK(asa[0] == 0xAC && asa[1] == 0xB2 && asa[2] == 0xA0);
    wr(0x0C, HUSP_AK_CNTL, 0x00);
    HUSP_CHECK(rd(0x0C, 0x10) == 0);
}

static void test_faults(void)
{
    fresh();
    wake();
    bypass();
    uint8_t v[4];
    husp_emu_inject_fault(&emu, HUSP_EMU_FAULT_NACK);
    HUSP_CHECK(husp_i2c_read_regs(&bus, 0x68, 0x75, v, 1) == HUSP_I2C_ENACK);
    HUSP_CHECK(husp_i2c_read_regs(&bus, 0x0C, 0x00, v, 1) == HUSP_I2C_ENACK);
    husp_emu_clear_fault(&emu, HUSP_EMU_FAULT_NACK);
    HUSP_CHECK(rd(0x68, 0x75) == 0x68);

    husp_emu_inject_fault(&emu, HUSP_EMU_FAULT_AK_NACK);
    HUSP_CHECK(husp_i2c_read_regs(&bus, 0x0C, 0x00, v, 1) == HUSP_I2C_ENACK);
    HUSP_CHECK(rd(0x68, 0x75) == 0x68);
    husp_emu_clear_fault(&emu, HUSP_EMU_FAULT_AK_NACK);
    HUSP_CHECK(rd(0x0C, 0x00) == 0x48);

    husp_emu_inject_fault(&emu, HUSP_EMU_FAULT_MISSING);
    HUSP_CHECK(husp_i2c_read_regs(&bus, 0x68, 0x75, v, 1) == HUSP_I2C_ENACK);
    HUSP_CHECK(husp_i2c_read_regs(&bus, 0x0C, 0x00, v, 1) == HUSP_I2C_ENACK);
    husp_emu_clear_fault(&emu, HUSP_EMU_FAULT_MISSING);

    husp_emu_inject_fault(&emu, HUSP_EMU_FAULT_SHORT_READ);
    HUSP_CHECK(husp_i2c_read_regs(&bus, 0x68, 0x3B, v, 4) == HUSP_I2C_ESHORT);
    husp_emu_clear_fault(&emu, HUSP_EMU_FAULT_SHORT_READ);
    HUSP_CHECK(husp_i2c_read_regs(&bus, 0x68, 0x3B, v, 4) == 0);

    husp_emu_inject_fault(&emu, HUSP_EMU_FAULT_WRONG_ID);
    HUSP_CHECK(rd(0x68, 0x75) == 0x70); /* an MPU-6500: no part the driver takes */
    husp_emu_clear_fault(&emu, HUSP_EMU_FAULT_WRONG_ID);

    husp_emu_inject_fault(&emu, HUSP_EMU_FAULT_OVERFLOW);
    husp_emu_advance(&emu, 0.01);
    HUSP_CHECK(rd(0x68, HUSP_MPU_INT_STATUS) & HUSP_MPU_BIT_FIFO_OFLOW_INT);
    wr(0x0C, HUSP_AK_CNTL, 0x01);
    husp_emu_advance(&emu, 0.01);
    HUSP_CHECK(rd(0x0C, HUSP_AK_ST2) & HUSP_AK_BIT_HOFL);
    husp_emu_clear_fault(&emu, HUSP_EMU_FAULT_OVERFLOW);
    husp_emu_advance(&emu, 0.01);
    (void)rd(0x68, HUSP_MPU_INT_STATUS);
    husp_emu_advance(&emu, 0.01);
    HUSP_CHECK((rd(0x68, HUSP_MPU_INT_STATUS) & HUSP_MPU_BIT_FIFO_OFLOW_INT) == 0);

    husp_emu_inject_fault(&emu, HUSP_EMU_FAULT_DERR);
    wr(0x0C, HUSP_AK_CNTL, 0x01);
    husp_emu_advance(&emu, 0.01);
    HUSP_CHECK(rd(0x0C, HUSP_AK_ST2) & HUSP_AK_BIT_DERR);
    husp_emu_clear_fault(&emu, HUSP_EMU_FAULT_DERR);

    husp_emu_inject_fault(&emu, HUSP_EMU_FAULT_AK_NO_DRDY);
    wr(0x0C, HUSP_AK_CNTL, 0x01);
    husp_emu_advance(&emu, 1.0);
    HUSP_CHECK((rd(0x0C, HUSP_AK_ST1) & 1) == 0);
    husp_emu_clear_fault(&emu, HUSP_EMU_FAULT_AK_NO_DRDY);
    husp_emu_advance(&emu, 0.001);
    HUSP_CHECK((rd(0x0C, HUSP_AK_ST1) & 1) == 1);

    const float a1[3] = {0, 0, -9.80665f}, a2[3] = {5, 0, 0};
    husp_emu_set_input(&emu, NULL, a1, NULL);
    husp_emu_advance(&emu, 0.01);
    int16_t z = rd_be16(0x3F);
    husp_emu_inject_fault(&emu, HUSP_EMU_FAULT_STUCK);
    husp_emu_set_input(&emu, NULL, a2, NULL);
    husp_emu_advance(&emu, 0.1);
    HUSP_CHECK(rd_be16(0x3F) == z);
    husp_emu_clear_fault(&emu, HUSP_EMU_FAULT_STUCK);
    husp_emu_advance(&emu, 0.1);
    HUSP_CHECK(rd_be16(0x3F) == 0);
}

static void test_power_cycle(void)
{
    fresh();
    wake();
    bypass();
    husp_emu_power_cycle(&emu);
    HUSP_CHECK(rd(0x68, HUSP_MPU_PWR_MGMT_1) == 0x40);
    uint8_t v;
    HUSP_CHECK(husp_i2c_read_regs(&bus, 0x0C, 0x00, &v, 1) == HUSP_I2C_ENACK);
}

static void test_follow_monotonic(void)
{
    fresh();
    husp_emu_set_time(&emu, 5.0);
    husp_emu_follow_monotonic(&emu, true); /* continues from 5 s, never backwards */
    (void)rd(0x68, 0x75);
    double t1 = emu.now_s;
    husp_emu_sleep_us(&emu, 2000); /* really sleeps now */
    (void)rd(0x68, 0x75);
    HUSP_CHECK(t1 >= 5.0);
    HUSP_CHECK(emu.now_s >= t1 + 0.002);
    husp_emu_follow_monotonic(&emu, false);
    double t2 = emu.now_s;
    husp_emu_sleep_us(&emu, 1000000); /* back to simulated time: instant */
    HUSP_CHECK_NEAR(emu.now_s, t2 + 1.0, 1e-9);
}

int main(void)
{
    HUSP_RUN(test_follow_monotonic);
    HUSP_RUN(test_who_am_i_and_power_on);
    HUSP_RUN(test_sleep_holds_data);
    HUSP_RUN(test_h_reset_restores_defaults);
    HUSP_RUN(test_sample_rate);
    HUSP_RUN(test_full_scale_and_saturation);
    HUSP_RUN(test_mounting_and_temperature);
    HUSP_RUN(test_int_status_and_burst);
    HUSP_RUN(test_ak_reachable_only_through_bypass);
    HUSP_RUN(test_ak_single_measurement);
    HUSP_RUN(test_ak_derr_and_hofl);
    HUSP_RUN(test_ak_asa_fuse_rom_only);
    HUSP_RUN(test_faults);
    HUSP_RUN(test_power_cycle);
    return husp_test_report();
}
