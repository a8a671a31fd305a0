# The sensor's settings (husp_imu_settings.h): one description of the chip configuration
# shared by the driver, the filter's parameters, the calibration file and huspd.
add_library(husp_imu STATIC husp_imu_settings.c)
target_include_directories(husp_imu PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(husp_imu PUBLIC m)

add_executable(test_imu_settings tests/test_imu_settings.c)
target_link_libraries(test_imu_settings husp_imu)
add_test(NAME imu_test_imu_settings COMMAND test_imu_settings)
