/* The sensor settings' physical meaning: ranges, bandwidths, rates, the noise figures the
 * filter's defaults rest on, and the rate rule huspd and huspcal share. */
#include <string.h>

#include "imu/husp_imu_settings.h"
#include "tests/husp_test.h"

#define DEG 0.017453292519943295

static void test_default_is_the_driver_configuration(void)
{
    HuspImuSettings s;
    husp_imu_settings_default(&s);
    HUSP_CHECK(husp_imu_settings_check(&s) == NULL);
    HUSP_CHECK_NEAR(husp_imu_gyro_range_dps(&s), 1000.0, 0.0);
    HUSP_CHECK_NEAR(husp_imu_accel_range_g(&s), 4.0, 0.0);
    HUSP_CHECK_NEAR(husp_imu_gyro_bandwidth_hz(&s), 42.0, 0.0);
    HUSP_CHECK_NEAR(husp_imu_rate_hz(&s), 100.0, 1e-4);
    HUSP_CHECK_NEAR(husp_imu_gyro_lsb_per_dps(&s), 32.8, 1e-5);
    HUSP_CHECK_NEAR(husp_imu_accel_lsb_per_g(&s), 8192.0, 0.0);
}

static void test_for_rate_keeps_ranges_and_does_not_alias(void)
{
    HuspImuSettings s;
    husp_imu_settings_default(&s);
    husp_imu_settings_for_rate(&s, 30.0f);
    HUSP_CHECK(s.gyro_fs == 2 && s.accel_fs == 1);
    HUSP_CHECK(s.dlpf_cfg == 5); /* 10 Hz <= 15 Hz */
    HUSP_CHECK(husp_imu_rate_hz(&s) >= 120.0f);
    husp_imu_settings_for_rate(&s, 100.0f);
    HUSP_CHECK(s.dlpf_cfg == 3 && husp_imu_rate_hz(&s) >= 400.0f);
    husp_imu_settings_for_rate(&s, 400.0f);
    HUSP_CHECK(s.dlpf_cfg == 1 && s.smplrt_div == 0);
    husp_imu_settings_for_rate(&s, 5.0f);
    HUSP_CHECK(s.dlpf_cfg == 6);
}

/* The paper's settings reproduce the noise figures the filter's defaults always had:
 * 0.028 deg/s and 0.022 m/s^2 per sample behind the 20 Hz DLPF. */
static void test_noise_of_the_paper_settings(void)
{
    HuspImuSettings s;
    husp_imu_settings_paper(&s);
    HUSP_CHECK_NEAR(sqrt(husp_imu_gyro_noise_var(&s)) / DEG, 0.028, 0.0005);
    /* The accelerometer's DLPF is 21 Hz wide at DLPF_CFG 4, the gyro's 20 Hz. */
    HUSP_CHECK_NEAR(sqrt(husp_imu_accel_noise_var(&s)), 0.0225, 0.0003);
    /* A narrower DLPF passes less noise: variance proportional to the bandwidth. */
    HuspImuSettings n = s;
    n.dlpf_cfg = 5;
    HUSP_CHECK_NEAR(husp_imu_gyro_noise_var(&n) / husp_imu_gyro_noise_var(&s), 0.5, 1e-5);
}

static void test_check_equal_describe(void)
{
    HuspImuSettings a, b;
    husp_imu_settings_default(&a);
    b = a;
    HUSP_CHECK(husp_imu_settings_equal(&a, &b));
    b.dlpf_cfg = 5;
    HUSP_CHECK(!husp_imu_settings_equal(&a, &b));
    b = a;
    b.gyro_fs = 4;
    HUSP_CHECK(husp_imu_settings_check(&b) && strcmp(husp_imu_settings_check(&b), "gyro_fs") == 0);
    b = a;
    b.dlpf_cfg = 0; /* 8 kHz base rate: not a setting HUSP uses */
    HUSP_CHECK(husp_imu_settings_check(&b) && strcmp(husp_imu_settings_check(&b), "dlpf_cfg") == 0);
    char buf[80];
    HUSP_CHECK(strcmp(husp_imu_settings_describe(&a, buf, sizeof buf),
                      "+-1000 deg/s, +-4 g, DLPF 42 Hz, 100 Hz") == 0);
}

int main(void)
{
    HUSP_RUN(test_default_is_the_driver_configuration);
    HUSP_RUN(test_for_rate_keeps_ranges_and_does_not_alias);
    HUSP_RUN(test_noise_of_the_paper_settings);
    HUSP_RUN(test_check_equal_describe);
    return husp_test_report();
}
