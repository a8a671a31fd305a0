/* The sampling map on a view's pixels, on maps whose answer is known: the identity map
 * gives each view pixel its own place, a uniform shift moves every point by it, the edge
 * goes on beyond the map, a one-row map, bad arguments. tests/test_scanner_view_points.py
 * compares it with husp.scanner.view's numpy code on pressed maps. */
#include "render/husp_view_points.h"
#include "tests/husp_test.h"

#include <stdint.h>

enum { H0 = 6, W0 = 8 };

static void identity_map(float *mu, float *mv, float du, float dv)
{
    for (int r = 0; r < H0; r++)
        for (int c = 0; c < W0; c++)
            mu[r * W0 + c] = (float)c + du, mv[r * W0 + c] = (float)r + dv;
}

static void test_the_identity_map_gives_each_pixel_its_place(void)
{
    /* a zoom of 2 about the middle: view pixel (i, j) at base (1.5 + i / 2, 2 + j / 2) */
    float mu[H0 * W0], mv[H0 * W0], u[3 * 4], v[3 * 4];
    identity_map(mu, mv, 0.0f, 0.0f);
    const double rows[3] = {1.5, 2.0, 2.5}, cols[4] = {2.0, 2.5, 3.0, 3.5};
    double scratch[2 * W0 + 4];
    int32_t iscratch[2 * 4];
    /* m0 0.2 mm, s 0.1 mm, the view starting 0.4 mm right and 0.3 mm down */
    HUSP_CHECK(husp_view_points(mu, mv, H0, W0, rows, 3, cols, 4, 0.2, 0.1, 0.4, 0.3, u, v,
                                scratch, iscratch) == HUSP_VIEW_POINTS_OK);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 4; j++) {
            HUSP_CHECK_NEAR(u[i * 4 + j], (cols[j] * 0.2 - 0.4) / 0.1, 1e-5);
            HUSP_CHECK_NEAR(v[i * 4 + j], (rows[i] * 0.2 - 0.3) / 0.1, 1e-5);
        }
}

static void test_a_shift_moves_every_point_and_the_edge_goes_on(void)
{
    /* the map shows the tissue 1.5 columns right and 0.5 rows up; view rows below the map
     * (base row 9) and columns left of it take the edge's displacement, the same shift */
    float mu[H0 * W0], mv[H0 * W0], u[2 * 3], v[2 * 3];
    identity_map(mu, mv, 1.5f, -0.5f);
    const double rows[2] = {0.25, 9.0}, cols[3] = {-2.0, 3.75, 7.0};
    double scratch[2 * W0 + 3];
    int32_t iscratch[2 * 3];
    HUSP_CHECK(husp_view_points(mu, mv, H0, W0, rows, 2, cols, 3, 1.0, 1.0, 0.0, 0.0, u, v,
                                scratch, iscratch) == 0);
    for (int i = 0; i < 2; i++)
        for (int j = 0; j < 3; j++) {
            HUSP_CHECK_NEAR(u[i * 3 + j], cols[j] + 1.5, 1e-5);
            HUSP_CHECK_NEAR(v[i * 3 + j], rows[i] - 0.5, 1e-5);
        }
}

static void test_a_one_row_map_and_bad_arguments(void)
{
    const float mu[2] = {0.0f, 3.0f}, mv[2] = {0.25f, 0.25f};
    const double rows[1] = {4.0}, cols[1] = {0.5};
    float u[1], v[1];
    double scratch[2 * 2 + 1];
    int32_t iscratch[2];
    HUSP_CHECK(husp_view_points(mu, mv, 1, 2, rows, 1, cols, 1, 1.0, 1.0, 0.0, 0.0, u, v, scratch,
                                iscratch) == 0);
    /* du at column 0.5: (0 - 0) / 2 + (3 - 1) / 2 = 1; dv 0.25 */
    HUSP_CHECK_NEAR(u[0], 1.5, 1e-6);
    HUSP_CHECK_NEAR(v[0], 4.25, 1e-6);
    HUSP_CHECK(husp_view_points(NULL, mv, 1, 2, rows, 1, cols, 1, 1.0, 1.0, 0.0, 0.0, u, v,
                                scratch, iscratch) == HUSP_VIEW_POINTS_BAD_ARG);
    HUSP_CHECK(husp_view_points(mu, mv, 0, 2, rows, 1, cols, 1, 1.0, 1.0, 0.0, 0.0, u, v, scratch,
                                iscratch) == HUSP_VIEW_POINTS_BAD_ARG);
    HUSP_CHECK(husp_view_points(mu, mv, 1, 2, rows, 1, cols, 1, 1.0, 0.0, 0.0, 0.0, u, v, scratch,
                                iscratch) == HUSP_VIEW_POINTS_BAD_ARG);
}

int main(void)
{
    HUSP_RUN(test_the_identity_map_gives_each_pixel_its_place);
    HUSP_RUN(test_a_shift_moves_every_point_and_the_edge_goes_on);
    HUSP_RUN(test_a_one_row_map_and_bad_arguments);
    return husp_test_report();
}
