/* The render-time image's bone echo on one column written out: the held attenuation, the
 * ring from its run's top, the surface above the next bone, a column starting in bone,
 * bad arguments. tests/test_scanner_bone_kernel.py compares whole images with the numpy
 * reference (husp.scanner.scatterers). */
#include "render/husp_bone.h"
#include "tests/husp_test.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>

#include "render/husp_synth.h"

static void test_one_column(void)
{
    enum { H = 12 };
    /* rows 4..9 bone, 10 not, 11 bone again */
    const uint8_t bone[H] = {0, 0, 0, 0, 1, 1, 1, 1, 1, 1, 0, 1};
    float att[H], spec[H], out[H];
    for (int r = 0; r < H; r++)
        att[r] = 1.0f / (float)(1 + r), spec[r] = 2.0f;
    uint8_t surface[H], ring[H];
    int32_t scratch[2];
    HUSP_CHECK(husp_bone_echo(bone, att, spec, 1, H, 2.5, 2, out, surface, ring, scratch) ==
               HUSP_BONE_OK);
    for (int r = 0; r < H; r++) {
        /* held at row 3 through the first run, at row 10 in the second */
        float held = r >= 4 && r <= 9 ? att[3] : (r == 11 ? att[10] : att[r]);
        HUSP_CHECK_NEAR(out[r], 2.0f * held, 0.0);
        /* ring: 3 or more rows under the run's top (rows 7..9) */
        HUSP_CHECK(ring[r] == (r >= 7 && r <= 9));
        /* surface: within 2 rows above the next bone (rows 2..6 and 9..11), not the ring */
        int near = r >= 2;
        HUSP_CHECK(surface[r] == (near && !(r >= 7 && r <= 9)));
    }
}

static void test_a_column_that_starts_in_bone_holds_row_0(void)
{
    const uint8_t bone[3] = {1, 1, 0};
    const float att[3] = {0.5f, 0.25f, 0.125f}, spec[3] = {1.0f, 1.0f, 1.0f};
    float out[3];
    uint8_t surface[3], ring[3];
    int32_t scratch[2];
    HUSP_CHECK(husp_bone_echo(bone, att, spec, 1, 3, 1.0, 0, out, surface, ring, scratch) == 0);
    HUSP_CHECK(out[0] == 0.5f && out[1] == 0.5f && out[2] == 0.125f);
    HUSP_CHECK(ring[0] == 0 && ring[1] == 1 && surface[0] == 1 && surface[2] == 0);
}

static void test_bands_of_columns_give_the_whole_images(void)
{
    /* 9 rows x 7 columns of mixed bone; columns [0, 3) and [3, 7) through
     * husp_bone_echo_columns (row stride 7) equal the one-call image exactly */
    enum { H = 9, W = 7 };
    uint8_t bone[H * W], s1[H * W], r1[H * W], s2[H * W], r2[H * W];
    float att[H * W], spec[H * W], o1[H * W], o2[H * W];
    for (int i = 0; i < H * W; i++) {
        bone[i] = (uint8_t)(((i * 7919) >> 3) % 3 == 0);
        att[i] = 1.0f / (float)(1 + i % 13);
        spec[i] = 0.5f + (float)(i % 5);
    }
    int32_t scratch[2 * W];
    HUSP_CHECK(husp_bone_echo(bone, att, spec, W, H, 1.5, 2, o1, s1, r1, scratch) == 0);
    HUSP_CHECK(husp_bone_echo_columns(bone, att, spec, W, 3, H, 1.5, 2, o2, s2, r2, scratch) ==
               0);
    HUSP_CHECK(husp_bone_echo_columns(bone + 3, att + 3, spec + 3, W, 4, H, 1.5, 2, o2 + 3,
                                      s2 + 3, r2 + 3, scratch) == 0);
    for (int i = 0; i < H * W; i++)
        HUSP_CHECK(o1[i] == o2[i] && s1[i] == s2[i] && r1[i] == r2[i]);
    /* a stride shorter than the band is refused */
    HUSP_CHECK(husp_bone_echo_columns(bone, att, spec, 2, 3, H, 1.5, 2, o2, s2, r2, scratch) ==
               HUSP_BONE_BAD_ARG);
}

static void test_bad_arguments_are_refused(void)
{
    uint8_t b[1] = {0}, s[1], g[1];
    float a[1] = {1.0f}, o[1];
    int32_t scratch[2];
    HUSP_CHECK(husp_bone_echo(NULL, a, a, 1, 1, 1.0, 1, o, s, g, scratch) == HUSP_BONE_BAD_ARG);
    HUSP_CHECK(husp_bone_echo(b, a, a, -1, 1, 1.0, 1, o, s, g, scratch) == HUSP_BONE_BAD_ARG);
    HUSP_CHECK(husp_bone_echo(b, a, a, 1, 1, 1.0, -1, o, s, g, scratch) == HUSP_BONE_BAD_ARG);
}

static void test_the_phase_keeps_the_echos_magnitude(void)
{
    /* one row of four: surface at 1, ring at 2; the field gains held x facet at unit
     * phase there, held (real) elsewhere */
    const uint8_t surface[4] = {0, 1, 0, 0}, ring[4] = {0, 0, 1, 0};
    const float held[4] = {1.0f, 2.0f, 3.0f, 4.0f}, facets[1] = {0.5f};
    float field[8] = {0};
    float scratch[8];
    const double a[12] = {0.3, 0.1, 0, 5.2, 0.2, 0, 0, 7.7, 0, 0.4, 0, 1.1};
    HUSP_CHECK(husp_bone_phase(field, held, surface, ring, facets, a, 1u, a, 2u, NULL, NULL, 4,
                               3, 1, scratch, NULL, 0) == HUSP_BONE_OK);
    HUSP_CHECK(field[0] == 1.0f && field[1] == 0.0f && field[6] == 4.0f && field[7] == 0.0f);
    HUSP_CHECK_NEAR(hypot(field[2], field[3]), 1.0, 1e-6); /* 2 x 0.5 */
    HUSP_CHECK_NEAR(hypot(field[4], field[5]), 1.5, 1e-6);
    HUSP_CHECK(field[3] != 0.0f && field[5] != 0.0f); /* a phase, not the magnitude alone */
    /* the ring's own draw: the same point on the surface's seed has another phase */
    float other[8] = {0};
    const uint8_t both[4] = {0, 0, 1, 0}, none[4] = {0};
    husp_bone_phase(other, held, both, none, facets, a, 2u, a, 1u, NULL, NULL, 4, 3, 1,
                    scratch, NULL, 0);
    HUSP_CHECK(other[4] == field[4] && other[5] == field[5]);
    husp_bone_phase(other, held, both, none, facets, a, 1u, a, 2u, NULL, NULL, 4, 3, 1,
                    scratch, NULL, 0);
    HUSP_CHECK(other[4] != 2.0f * field[4]);
    HUSP_CHECK(husp_bone_phase(NULL, held, surface, ring, facets, a, 1u, a, 2u, NULL, NULL, 4, 0,
                               1, scratch, NULL, 0) == HUSP_BONE_BAD_ARG);
    HUSP_CHECK(husp_bone_phase(field, held, surface, ring, facets, a, 1u, a, 2u, field, NULL, 4,
                               0, 1, scratch, NULL, 0) == HUSP_BONE_BAD_ARG); /* one map alone */
}

static void test_the_phase_is_the_same_through_the_caches(void)
{
    /* 40 rows of 50: the surface and ring masks in runs, the two lattices oblique; row by
     * row through the points' and cells' caches, or without: the same field, exactly */
    enum { H = 40, W = 50 };
    static uint8_t surface[H * W], ring[H * W];
    static float held[H * W], a_field[2 * H * W], b_field[2 * H * W], facets[H];
    for (int r = 0; r < H; r++) {
        facets[r] = 0.5f + 0.01f * (float)r;
        for (int u = 0; u < W; u++) {
            const int i = r * W + u;
            surface[i] = (uint8_t)((u + r) % 7 < 3);
            ring[i] = (uint8_t)(!surface[i] && (u * 3 + r) % 5 == 0);
            held[i] = 1.0f + (float)(i % 11);
        }
    }
    const double as[12] = {0.11, 0.03, 0, 2.2, 0.02, 0.01, 0, 5.5, 0.04, 0.12, 0, 1.1};
    const double ar[12] = {0.07, 0.05, 0, 9.2, 0.01, 0.02, 0, 3.5, 0.06, 0.08, 0, 4.1};
    float scratch[2 * W];
    const size_t bytes = 2 * husp_synth_cache_bytes();
    void *caches = malloc(bytes);
    HUSP_CHECK(caches != NULL);
    HUSP_CHECK(husp_bone_phase(a_field, held, surface, ring, facets, as, 3u, ar, 4u, NULL, NULL,
                               W, 2, H, scratch, NULL, 0) == HUSP_BONE_OK);
    HUSP_CHECK(husp_bone_phase(b_field, held, surface, ring, facets, as, 3u, ar, 4u, NULL, NULL,
                               W, 2, H, scratch, caches, bytes) == HUSP_BONE_OK);
    for (int i = 0; i < 2 * H * W; i++)
        HUSP_CHECK(a_field[i] == b_field[i]);
    free(caches);
}

int main(void)
{
    HUSP_RUN(test_one_column);
    HUSP_RUN(test_a_column_that_starts_in_bone_holds_row_0);
    HUSP_RUN(test_bands_of_columns_give_the_whole_images);
    HUSP_RUN(test_bad_arguments_are_refused);
    HUSP_RUN(test_the_phase_keeps_the_echos_magnitude);
    HUSP_RUN(test_the_phase_is_the_same_through_the_caches);
    return husp_test_report();
}
