/* The render-time scatterers: the hash's values (the numpy reference's, husp/scanner/speckle.py,
 * which tests/test_scanner_kernel.py compares on whole planes), the lattice points exact,
 * unit power, bands, bad arguments. */
#include "render/husp_synth.h"
#include "tests/husp_test.h"

#include <math.h>
#include <stdint.h>

static void test_hash_values_are_the_references(void)
{
    /* husp.scanner.speckle.hash3 on the same integers */
    HUSP_CHECK(husp_synth_hash3(1, 2, 3, 11) == 0x2d4bc3ecu);
    HUSP_CHECK(husp_synth_hash3(-5, 7, -1, 12345) == 0x7c35c51au);
    HUSP_CHECK(husp_synth_hash3(100000, -3, 8589934596LL, 7) == 0xc2df41cau);
}

static void test_a_pixel_on_a_lattice_point_is_that_points_value(void)
{
    /* a plane through lattice points: u steps along i, v along k, j = 4 */
    const double a[12] = {1.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 4.0, 0.0, 1.0, 0.0, -1.0};
    float out[3 * 2 * 2];
    HUSP_CHECK(husp_synth_speckle(a, 3, 0, 2, 11, out, NULL, 0) == HUSP_SYNTH_OK);
    /* pixel (1, 1) is lattice point (3, 4, 0), no interpolation; the noise kernel's pixel
     * (u, v) is lattice point (u, v, 0): its pixel (3, 4) is the same value */
    float one[4 * 2];
    HUSP_CHECK(husp_synth_noise(4, 4, 1, 11, one) == HUSP_SYNTH_OK);
    HUSP_CHECK_NEAR(out[(1 * 3 + 1) * 2], one[3 * 2], 1e-6);
    HUSP_CHECK_NEAR(out[(1 * 3 + 1) * 2 + 1], one[3 * 2 + 1], 1e-6);
}

static void test_the_field_has_unit_power_between_lattice_points(void)
{
    /* an oblique plane at fractional positions everywhere */
    const double a[12] = {0.31, 0.02, 0.0, 0.4, 0.01, 0.0, 0.0, 0.37, 0.0, 0.29, 0.0, 0.15};
    enum { W = 200, H = 150 };
    static float out[W * H * 2];
    HUSP_CHECK(husp_synth_speckle(a, W, 0, H, 3, out, NULL, 0) == HUSP_SYNTH_OK);
    double p = 0.0, m = 0.0;
    for (int i = 0; i < W * H; i++) {
        double re = (double)out[2 * i], im = (double)out[2 * i + 1];
        p += re * re + im * im;
        m += re;
    }
    HUSP_CHECK_NEAR(p / (W * H), 1.0, 0.1);
    HUSP_CHECK_NEAR(m / (W * H), 0.0, 0.05);
}

static void test_a_band_is_the_same_rows_of_the_whole(void)
{
    const double a[12] = {0.21, 0.05, 0, 0.3, 0.02, 0.19, 0, 0.1, 0, 0.03, 0.1, 0.2};
    float whole[12 * 20 * 2], band[12 * 7 * 2];
    HUSP_CHECK(husp_synth_speckle(a, 12, 0, 20, 5, whole, NULL, 0) == 0);
    HUSP_CHECK(husp_synth_speckle(a, 12, 9, 7, 5, band, NULL, 0) == 0);
    for (int i = 0; i < 12 * 7 * 2; i++)
        HUSP_CHECK(band[i] == whole[9 * 12 * 2 + i]);
}

static void test_mapped_points_are_the_planes_values_there(void)
{
    /* the identity map gives the plain plane; a map shifted by whole rows gives the plain
     * plane's rows further down (the scatterers belong to the tissue, not to the pixel) */
    const double a[12] = {0.21, 0.05, 0, 0.3, 0.02, 0.19, 0, 0.1, 0, 0.03, 0.1, 0.2};
    enum { W = 9, H = 12, SHIFT = 3 };
    float whole[W * (H + SHIFT) * 2], mapped[W * H * 2], mu[W * H], mv[W * H];
    HUSP_CHECK(husp_synth_speckle(a, W, 0, H + SHIFT, 5, whole, NULL, 0) == 0);
    for (int r = 0; r < H; r++)
        for (int u = 0; u < W; u++)
            mu[r * W + u] = (float)u, mv[r * W + u] = (float)r;
    HUSP_CHECK(husp_synth_speckle_at(a, mu, mv, W, H, 5, mapped, NULL, 0) == 0);
    for (int i = 0; i < W * H * 2; i++)
        HUSP_CHECK(mapped[i] == whole[i]);
    for (int i = 0; i < W * H; i++)
        mv[i] += (float)SHIFT;
    mv[0] = NAN;
    HUSP_CHECK(husp_synth_speckle_at(a, mu, mv, W, H, 5, mapped, NULL, 0) == 0);
    HUSP_CHECK(mapped[0] == 0.0f && mapped[1] == 0.0f);
    for (int i = 2; i < W * H * 2; i++)
        HUSP_CHECK_NEAR(mapped[i], whole[SHIFT * W * 2 + i], 1e-6);
}

static void test_bad_arguments_are_refused(void)
{
    const double a[12] = {0};
    float out[8];
    HUSP_CHECK(husp_synth_speckle(NULL, 2, 0, 2, 1, out, NULL, 0) == HUSP_SYNTH_BAD_ARG);
    HUSP_CHECK(husp_synth_speckle(a, -1, 0, 2, 1, out, NULL, 0) == HUSP_SYNTH_BAD_ARG);
    HUSP_CHECK(husp_synth_speckle(a, 2, 0, 2, 1, NULL, NULL, 0) == HUSP_SYNTH_BAD_ARG);
    HUSP_CHECK(husp_synth_noise(2, -1, 2, 1, out) == HUSP_SYNTH_BAD_ARG);
    float m[4] = {0};
    HUSP_CHECK(husp_synth_speckle_at(a, NULL, m, 2, 2, 1, out, NULL, 0) == HUSP_SYNTH_BAD_ARG);
    HUSP_CHECK(husp_synth_speckle_at(a, m, m, 2, -1, 1, out, NULL, 0) == HUSP_SYNTH_BAD_ARG);
}

/* the cache of lattice points changes no value: the same image with and without it, on an
 * oblique plane whose rows share most corners, plain and mapped, and a cache too small is
 * none */
static void test_the_point_cache_changes_no_value(void)
{
    enum { W = 97, H = 61 };
    static uint32_t cache[(1u << 18) / 4];
    static float plain[W * H * 2], kept[W * H * 2], mu[W * H], mv[W * H];
    HUSP_CHECK(husp_synth_cache_bytes() <= sizeof cache);
    const double a[12] = {0.31, 0.05, 0, 3.2, 0.02, 0.04, 0, -7.5, 0.07, 0.29, 0, 1.3};
    HUSP_CHECK(husp_synth_speckle(a, W, 0, H, 9, plain, NULL, 0) == 0);
    HUSP_CHECK(husp_synth_speckle(a, W, 0, H, 9, kept, cache, sizeof cache) == 0);
    int same = 1;
    for (int n = 0; n < W * H * 2; n++)
        same &= plain[n] == kept[n];
    HUSP_CHECK(same);
    for (int n = 0; n < W * H; n++)
        mu[n] = (float)(n % W) + 0.3f * (float)((n / W) % 3), mv[n] = (float)(n / W);
    HUSP_CHECK(husp_synth_speckle_at(a, mu, mv, W, H, 9, plain, NULL, 0) == 0);
    HUSP_CHECK(husp_synth_speckle_at(a, mu, mv, W, H, 9, kept, cache, sizeof cache) == 0);
    same = 1;
    for (int n = 0; n < W * H * 2; n++)
        same &= plain[n] == kept[n];
    HUSP_CHECK(same);
    HUSP_CHECK(husp_synth_speckle(a, W, 0, H, 9, kept, cache, 16) == 0); /* too small: none */
    /* the scratch after a call on seed 9 holds its points and cells: a call on another
     * seed, or another plane, starts it empty (its values are its own, not seed 9's) */
    HUSP_CHECK(husp_synth_speckle(a, W, 0, H, 9, kept, cache, sizeof cache) == 0);
    HUSP_CHECK(husp_synth_speckle(a, W, 0, H, 10, plain, NULL, 0) == 0);
    HUSP_CHECK(husp_synth_speckle(a, W, 0, H, 10, kept, cache, sizeof cache) == 0);
    same = 1;
    for (int n = 0; n < W * H * 2; n++)
        same &= plain[n] == kept[n];
    HUSP_CHECK(same);
    const double b[12] = {0.29, 0.06, 0, 4.2, 0.03, 0.02, 0, -6.5, 0.05, 0.31, 0, 0.3};
    HUSP_CHECK(husp_synth_speckle(b, W, 0, H, 10, plain, NULL, 0) == 0);
    HUSP_CHECK(husp_synth_speckle(b, W, 0, H, 10, kept, cache, sizeof cache) == 0);
    same = 1;
    for (int n = 0; n < W * H * 2; n++)
        same &= plain[n] == kept[n];
    HUSP_CHECK(same);
}

int main(void)
{
    HUSP_RUN(test_hash_values_are_the_references);
    HUSP_RUN(test_a_pixel_on_a_lattice_point_is_that_points_value);
    HUSP_RUN(test_the_field_has_unit_power_between_lattice_points);
    HUSP_RUN(test_a_band_is_the_same_rows_of_the_whole);
    HUSP_RUN(test_mapped_points_are_the_planes_values_there);
    HUSP_RUN(test_bad_arguments_are_refused);
    HUSP_RUN(test_the_point_cache_changes_no_value);
    return husp_test_report();
}
