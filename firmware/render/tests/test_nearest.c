/* The nearest-frame grid search on frames whose answer is known (the Python tests compare it
 * with brute force and the cKDTree: tests/test_case_nearest_grid.py). */
#include "render/husp_nearest.h"
#include "tests/husp_test.h"

#include <math.h>

/* four frames on a 2 x 2 grid of 10 mm cells; frame 3 is turned 90 deg about z */
static const double pos[4 * 3] = {1, 1, 0, 2, 12, 0, 13, 3, 0, 14, 14, 0};
static const double rot[4 * 9] = {
    1, 0, 0, 0, 1, 0, 0, 0, 1, 1, 0, 0, 0, 1, 0, 0, 0, 1,
    1, 0, 0, 0, 1, 0, 0, 0, 1, 0, -1, 0, 1, 0, 0, 0, 0, 1,
};
static const int64_t start[5] = {0, 1, 2, 3, 4};
static const double eye[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};

static HuspFrameGrid grid(void)
{
    HuspFrameGrid g = {pos, rot, start, 2, 2, 0.0, 0.0, 10.0, 0.5};
    return g;
}

static void test_nearest_by_position_and_by_angle(void)
{
    HuspFrameGrid g = grid();
    double d = -1.0;
    const double q0[3] = {2, 2, 0};
    HUSP_CHECK(husp_nearest_frame(&g, q0, eye, &d) == 0);
    HUSP_CHECK_NEAR(d, sqrt(2.0), 1e-12);
    /* at frame 3's position but not turned: 90 deg * 0.5 mm = 45 mm-equivalent away, so a
     * frame 11 mm away wins */
    const double q3[3] = {14, 14, 0};
    HUSP_CHECK(husp_nearest_frame(&g, q3, eye, &d) == 2);
    HUSP_CHECK_NEAR(d, sqrt(1.0 + 121.0), 1e-9);
    HUSP_CHECK(husp_nearest_frame(&g, q3, rot + 27, &d) == 3);
    HUSP_CHECK_NEAR(d, 0.0, 1e-6);
}

static void test_far_queries_search_inwards(void)
{
    HuspFrameGrid g = grid();
    double d = -1.0;
    const double far[3] = {-500, 300, 0};
    HUSP_CHECK(husp_nearest_frame(&g, far, eye, &d) == 1);
    HUSP_CHECK_NEAR(d, hypot(502.0, 288.0), 1e-9);
}

static void test_bad_arguments_are_refused(void)
{
    HuspFrameGrid g = grid();
    double d = 0.0;
    const double nan_q[3] = {NAN, 0, 0}, q[3] = {0, 0, 0};
    HUSP_CHECK(husp_nearest_frame(&g, nan_q, eye, &d) == -1);
    HUSP_CHECK(husp_nearest_frame(NULL, q, eye, &d) == -1);
    g.cell = 0.0;
    HUSP_CHECK(husp_nearest_frame(&g, q, eye, &d) == -1);
}

int main(void)
{
    HUSP_RUN(test_nearest_by_position_and_by_angle);
    HUSP_RUN(test_far_queries_search_inwards);
    HUSP_RUN(test_bad_arguments_are_refused);
    return husp_test_report();
}
