/* The echo volumes sampled at once (husp_echo_sample) against a trilinear sum in power in
 * double of each volume, coded back (the reference below): within one code (float weights)
 * and mostly equal, inside, on the far faces, outside and at NaN points; a one-voxel bright
 * sheet keeps its power between voxel centres (a sum of the codes kept a fifth); the plain
 * plane as the map of its own pixels; the inside mask. The Python test compares it with
 * the numpy reference on textured volumes and the bundled cases' echo models
 * (tests/test_scanner_echo_sample.py). */
#include "render/husp_echo_sample.h"
#include "tests/husp_test.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

enum { N0 = 7, N1 = 6, N2 = 5, NV = N0 * N1 * N2 };
static uint8_t vols[3][NV];
static const int64_t dims[3] = {N0, N1, N2};
static const int64_t strides[3] = {N1 * N2, N2, 1};

/* the codes' scale as husp.cases.format.echo makes it: 0.5 dB a code, code 0 at -90 dB and
 * taken as no echo; the thresholds at the codes' midpoints in dB */
enum { BIN_SHIFT = HUSP_ECHO_SAMPLE_BIN_SHIFT, MAX_BINS = 4096 };
static float power[256], amplitude[256], thresholds[255];
static uint8_t bins[MAX_BINS];
static husp_echo_codes codes;

static uint32_t bits_of(float x)
{
    uint32_t b;
    memcpy(&b, &x, sizeof b);
    return b;
}

static void make_codes(void)
{
    for (int c = 0; c < 256; c++)
        power[c] = c == 0 ? 0.0f : (float)pow(10.0, (-90.0 + 0.5 * c) / 10.0);
    for (int c = 0; c < 256; c++)
        amplitude[c] = c == 0 ? 0.0f : (float)pow(10.0, (-90.0 + 0.5 * c) / 20.0);
    for (int c = 0; c < 255; c++)
        thresholds[c] = (float)pow(10.0, (-90.0 + 0.5 * (c + 0.5)) / 10.0);
    const int32_t lo = (int32_t)(bits_of(thresholds[0] * 0.5f) >> BIN_SHIFT);
    const int32_t hi = (int32_t)(bits_of(thresholds[254] * 2.0f) >> BIN_SHIFT);
    HUSP_CHECK(hi - lo + 1 <= MAX_BINS);
    for (int32_t i = 0; i <= hi - lo; i++) {
        const uint32_t start = (uint32_t)(lo + i) << BIN_SHIFT;
        float f;
        memcpy(&f, &start, sizeof f);
        int n = 0;
        while (n < 255 && thresholds[n] <= f)
            n++;
        bins[i] = (uint8_t)n;
    }
    codes = (husp_echo_codes){power, amplitude, thresholds, bins, lo, hi - lo + 1};
}

/* the reference: the trilinear sum in power, in double; -1 off the grid (or at a point not
 * finite) */
static double reference_sum_of(const float *table, const uint8_t *vol, const double a[12],
                               double u, double v)
{
    const double x = a[3] + a[0] * u + a[1] * v;
    const double y = a[7] + a[4] * u + a[5] * v;
    const double z = a[11] + a[8] * u + a[9] * v;
    if (!(x >= 0 && x <= N0 - 1 && y >= 0 && y <= N1 - 1 && z >= 0 && z <= N2 - 1))
        return -1.0;
    const int i0 = (int)x, i1 = (int)y, i2 = (int)z;
    const double t[3] = {x - i0, y - i1, z - i2};
    double sum = 0.0;
    for (int corner = 0; corner < 8; corner++) {
        const int c0 = (corner >> 2) & 1, c1 = (corner >> 1) & 1, c2 = corner & 1;
        const int j0 = i0 + c0 < N0 ? i0 + c0 : i0, j1 = i1 + c1 < N1 ? i1 + c1 : i1,
                  j2 = i2 + c2 < N2 ? i2 + c2 : i2;
        const double w = (c0 ? t[0] : 1 - t[0]) * (c1 ? t[1] : 1 - t[1]) * (c2 ? t[2] : 1 - t[2]);
        sum += w * (double)table[vol[j0 * strides[0] + j1 * strides[1] + j2 * strides[2]]];
    }
    return sum;
}

static double reference_sum(const uint8_t *vol, const double a[12], double u, double v)
{
    return reference_sum_of(power, vol, a, u, v);
}

/* ... coded back by the thresholds; `fill` off the grid */
static uint8_t reference(const uint8_t *vol, const double a[12], double u, double v, uint8_t fill)
{
    const double sum = reference_sum(vol, a, u, v);
    if (sum < 0.0)
        return fill;
    int code = 0;
    while (code < 255 && sum >= (double)thresholds[code])
        code++;
    return (uint8_t)code;
}

static void fill_volumes(void)
{
    uint32_t h = 12345u;
    for (int k = 0; k < 3; k++)
        for (int i = 0; i < NV; i++) {
            h = h * 1664525u + 1013904223u; /* any texture: each volume its own */
            vols[k][i] = (uint8_t)(h >> 24);
        }
}

static void test_each_image_is_the_sum_in_power_of_its_volume(void)
{
    const double a[12] = {0.31, 0.04, 0, -0.2, 0.03, 0.27, 0, -0.3, 0.01, 0.02, 0, 0.4};
    enum { N = 600 };
    float mu[N], mv[N];
    for (int n = 0; n < N; n++) {
        mu[n] = (float)(0.05 * (n % 30) * 7.0 - 1.0);
        mv[n] = (float)(0.9 * (n / 30) - 0.5);
    }
    mu[7] = NAN;
    mv[9] = NAN;
    mu[11] = (float)((N0 + 1) / 0.31); /* past the far face: the fill */
    for (int nv = 1; nv <= 3; nv++) {
        uint8_t got[3][N], want[N];
        const uint8_t *in[3] = {vols[0], vols[1], vols[2]};
        void *out[3] = {got[0], got[1], got[2]};
        uint8_t in_grid[N];
        /* as 20 rows of 30 */
        HUSP_CHECK(husp_echo_sample_rows_u8(in, nv, dims, strides, a, mu, mv, 30, 0, N / 30,
                                            &codes, nv, 0, 9, out, in_grid) == 0);
        int filled = 0, inside = 0, equal = 0;
        for (int k = 0; k < nv; k++) {
            for (int n = 0; n < N; n++)
                want[n] = reference(vols[k], a, (double)mu[n], (double)mv[n], 9);
            for (int n = 0; n < N; n++) {
                HUSP_CHECK(abs(got[k][n] - want[n]) <= 1);
                equal += got[k][n] == want[n];
                if (k == 0 && n > 11)
                    want[n] == 9 ? filled++ : inside++;
            }
        }
        HUSP_CHECK(equal >= nv * N - 2); /* a sum within float rounding of a threshold */
        HUSP_CHECK(got[0][7] == 9 && got[0][9] == 9 && got[0][11] == 9);
        /* the inside mask is the test: the points off the grid and only those */
        HUSP_CHECK(!in_grid[7] && !in_grid[9] && !in_grid[11]);
        int off_grid = 0;
        for (int n = 0; n < N; n++) {
            const double un = (double)mu[n], vn = (double)mv[n];
            const double x = a[3] + a[0] * un + a[1] * vn;
            const double y = a[7] + a[4] * un + a[5] * vn;
            const double z = a[11] + a[8] * un + a[9] * vn;
            const int want_in = x >= 0 && x <= N0 - 1 && y >= 0 && y <= N1 - 1 && z >= 0 &&
                                z <= N2 - 1;
            HUSP_CHECK(in_grid[n] == want_in);
            off_grid += !want_in;
        }
        HUSP_CHECK(off_grid > 10);
        HUSP_CHECK(inside > 100 && filled > 10); /* both kinds of point were tested */
    }
    /* the first volume coded, the others as amplitudes: the reference sum's square root to
     * float rounding, `fill`'s amplitude off the grid; the coded one as before */
    uint8_t coded[N], again[N];
    float amp[2][N];
    const uint8_t *in[3] = {vols[0], vols[1], vols[2]};
    void *out[3] = {coded, amp[0], amp[1]};
    HUSP_CHECK(husp_echo_sample_rows_u8(in, 3, dims, strides, a, mu, mv, 30, 0, N / 30, &codes, 1,
                                        0, 9, out, NULL) == 0);
    void *alone[1] = {again};
    HUSP_CHECK(husp_echo_sample_rows_u8(in, 1, dims, strides, a, mu, mv, 30, 0, N / 30, &codes, 1,
                                        0, 9, alone, NULL) == 0);
    int sampled = 0;
    for (int n = 0; n < N; n++) {
        HUSP_CHECK(coded[n] == again[n]);
        for (int k = 0; k < 2; k++) {
            const double sum = reference_sum(vols[k + 1], a, (double)mu[n], (double)mv[n]);
            const double want = sum < 0.0 ? sqrt((double)power[9]) : sqrt(sum);
            HUSP_CHECK(fabs((double)amp[k][n] - want) <= 1e-5 * want + 1e-30);
            sampled += sum > 0.0;
        }
    }
    HUSP_CHECK(sampled > 500);
    /* the last summed in amplitude (a coherent echo): the reference's sum of amplitudes */
    HUSP_CHECK(husp_echo_sample_rows_u8(in, 3, dims, strides, a, mu, mv, 30, 0, N / 30, &codes, 1,
                                        4u, 9, out, NULL) == 0);
    int in_amp = 0;
    for (int n = 0; n < N; n++) {
        const double sum = reference_sum_of(amplitude, vols[2], a, (double)mu[n], (double)mv[n]);
        const double want = sum < 0.0 ? (double)amplitude[9] : sum;
        HUSP_CHECK(fabs((double)amp[1][n] - want) <= 1e-5 * want + 1e-30);
        in_amp += sum > 0.0 && fabs(sqrt(reference_sum(vols[2], a, (double)mu[n], (double)mv[n])) -
                                    sum) > 1e-3 * sum; /* not the root of the power's sum */
    }
    HUSP_CHECK(in_amp > 300);
}

/* the far corner: an index of exactly n - 1 on every axis reads no voxel beyond the grid */
static void test_the_far_corner_is_the_last_voxel(void)
{
    const double a[12] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, N2 - 1};
    float mu[1] = {(float)(N0 - 1)}, mv[1] = {(float)(N1 - 1)};
    uint8_t o0[1], o1[1];
    const uint8_t *in[2] = {vols[1], vols[2]};
    void *out[2] = {o0, o1};
    HUSP_CHECK(husp_echo_sample_rows_u8(in, 2, dims, strides, a, mu, mv, 1, 0, 1, &codes, 2, 0, 0,
                                        out, NULL) == 0);
    HUSP_CHECK(o0[0] == vols[1][NV - 1] && o1[0] == vols[2][NV - 1]);
}

/* a sheet one voxel thick, 20 dB over its neighbours, sampled half a voxel off its centre:
 * the sum in power keeps the mean of the two powers, (100 + 1) / 2 of the neighbours', to
 * the codes' rounding (0.25 dB); the codes' own mean (code 120: 10 dB over) kept a fifth */
static void test_a_thin_bright_sheet_keeps_its_power_between_voxel_centres(void)
{
    static uint8_t sheet[NV];
    for (int i = 0; i < NV; i++)
        sheet[i] = (i % N2) == 2 ? 140 : 100; /* the plane z = 2 */
    const double a[12] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 2.5}; /* z = 2.5 everywhere */
    enum { W = N0, R = N1 };
    uint8_t got[W * R];
    const uint8_t *in[1] = {sheet};
    void *out[1] = {got};
    HUSP_CHECK(husp_echo_sample_rows_u8(in, 1, dims, strides, a, NULL, NULL, W, 0, R, &codes, 1,
                                        0, 0, out, NULL) == 0);
    const double want = 0.5 * ((double)power[100] + (double)power[140]);
    for (int n = 0; n < W * R; n++) {
        const double kept = (double)power[got[n]] / want;
        HUSP_CHECK(kept > 0.94 && kept < 1.06); /* +-0.25 dB */
    }
    HUSP_CHECK((double)power[120] / want < 0.25); /* what the codes' mean would keep */
}

/* every code of the scale is coded back to itself from its own power, and the thresholds
 * code the powers just under and at them apart (the bins' one compare) */
static void test_each_codes_power_is_coded_back_to_it(void)
{
    static uint8_t flat[256][NV];
    const double a[12] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 1};
    for (int c = 0; c < 256; c++) {
        memset(flat[c], c, NV);
        uint8_t got[1];
        const uint8_t *in[1] = {flat[c]};
        void *out[1] = {got};
        float mu[1] = {1.5f}, mv[1] = {2.25f};
        HUSP_CHECK(husp_echo_sample_rows_u8(in, 1, dims, strides, a, mu, mv, 1, 0, 1, &codes,
                                            1, 0, 0, out, NULL) == 0);
        HUSP_CHECK(got[0] == c);
    }
}

/* the plain plane: pixel (u, v) of rows [row0, row0 + rows) at its own place, as the map of
 * those places gives it, off the grid included */
static void test_the_plain_plane_is_the_map_of_its_own_pixels(void)
{
    const double a[12] = {0.29, 0.05, 0, -0.4, 0.02, 0.31, 0, -0.2, 0.03, 0.04, 0, 0.6};
    enum { W = 25, R = 16, ROW0 = 3 };
    float mu[W * R], mv[W * R];
    for (int n = 0; n < W * R; n++)
        mu[n] = (float)(n % W), mv[n] = (float)(ROW0 + n / W);
    const uint8_t *in[2] = {vols[0], vols[2]};
    uint8_t p0[W * R], p1[W * R], m0[W * R], m1[W * R], pin[W * R], min_[W * R];
    void *plain[2] = {p0, p1}, *mapped[2] = {m0, m1};
    HUSP_CHECK(husp_echo_sample_rows_u8(in, 2, dims, strides, a, NULL, NULL, W, ROW0, R, &codes,
                                        2, 0, 7, plain, pin) == 0);
    HUSP_CHECK(husp_echo_sample_rows_u8(in, 2, dims, strides, a, mu, mv, W, ROW0, R, &codes, 2,
                                        0, 7, mapped, min_) == 0);
    int outside = 0;
    for (int n = 0; n < W * R; n++) {
        HUSP_CHECK(p0[n] == m0[n] && p1[n] == m1[n] && pin[n] == min_[n]);
        outside += !pin[n];
        HUSP_CHECK(pin[n] || (p0[n] == 7 && p1[n] == 7));
    }
    HUSP_CHECK(outside > 10 && outside < W * R - 10);
}

static void test_bad_arguments_are_refused(void)
{
    const double a[12] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0};
    float mu[1] = {0}, mv[1] = {0};
    uint8_t o[1];
    const uint8_t *in[5] = {vols[0], vols[1], vols[2], vols[0], vols[1]};
    void *out[5] = {o, o, o, o, o};
    const uint8_t *none[1] = {NULL};
    const int64_t bad_dims[3] = {N0, 0, N2};
    float descending[256];
    memcpy(descending, power, sizeof descending);
    descending[40] = descending[39] * 0.5f;
    const husp_echo_codes bad_scale = {descending, amplitude, thresholds, bins, codes.first_bin,
                                       codes.n_bins};
    const husp_echo_codes no_bins = {power, amplitude, thresholds, NULL, codes.first_bin,
                                     codes.n_bins};
    static uint8_t jump[MAX_BINS];
    memcpy(jump, bins, sizeof jump);
    int step = codes.n_bins / 2;
    while (bins[step] == bins[step - 1]) /* a bin with a threshold in it */
        step++;
    for (int i = step; i < codes.n_bins; i++) /* ... given two */
        jump[i] = bins[i] < 255 ? (uint8_t)(bins[i] + 1) : bins[i];
    const husp_echo_codes two_in_a_bin = {power, amplitude, thresholds, jump, codes.first_bin,
                                          codes.n_bins};
#define SAMPLE(vs, n, d, m_u, m_v, rows) \
    husp_echo_sample_rows_u8(vs, n, d, strides, a, m_u, m_v, 1, 0, rows, &codes, 1, 0, 0, out, NULL)
    HUSP_CHECK(SAMPLE(in, 0, dims, mu, mv, 1) < 0);
    HUSP_CHECK(SAMPLE(in, 5, dims, mu, mv, 1) < 0);
    HUSP_CHECK(SAMPLE(none, 1, dims, mu, mv, 1) < 0);
    HUSP_CHECK(SAMPLE(in, 1, bad_dims, mu, mv, 1) < 0);
    HUSP_CHECK(SAMPLE(in, 1, dims, mu, mv, -1) < 0);
    HUSP_CHECK(SAMPLE(in, 1, dims, mu, NULL, 1) < 0); /* one map alone */
#define WITH(scale, n_coded, bits) \
    husp_echo_sample_rows_u8(in, 1, dims, strides, a, mu, mv, 1, 0, 1, scale, n_coded, bits, 0, out, NULL)
    HUSP_CHECK(husp_echo_sample_rows_u8(in, 1, dims, strides, NULL, mu, mv, 1, 0, 1, &codes, 1, 0, 0,
                                        out, NULL) < 0);
    HUSP_CHECK(WITH(NULL, 1, 0) < 0);
    HUSP_CHECK(WITH(&bad_scale, 1, 0) < 0);
    HUSP_CHECK(WITH(&no_bins, 1, 0) < 0);
    HUSP_CHECK(WITH(&two_in_a_bin, 1, 0) < 0);
    HUSP_CHECK(WITH(&codes, 2, 0) < 0); /* more coded than volumes */
    HUSP_CHECK(WITH(&codes, -1, 0) < 0);
    HUSP_CHECK(WITH(&codes, 0, 0) == 0);
    HUSP_CHECK(WITH(&codes, 1, 1u) < 0); /* a coded volume summed in amplitude */
    HUSP_CHECK(WITH(&codes, 0, 2u) < 0); /* a volume beyond the last */
    HUSP_CHECK(WITH(&codes, 0, 1u) == 0);
#undef WITH
    HUSP_CHECK(SAMPLE(in, 1, dims, mu, mv, 0) == 0);
#undef SAMPLE
}

int main(void)
{
    fill_volumes();
    make_codes();
    HUSP_RUN(test_each_image_is_the_sum_in_power_of_its_volume);
    HUSP_RUN(test_the_far_corner_is_the_last_voxel);
    HUSP_RUN(test_a_thin_bright_sheet_keeps_its_power_between_voxel_centres);
    HUSP_RUN(test_each_codes_power_is_coded_back_to_it);
    HUSP_RUN(test_the_plain_plane_is_the_map_of_its_own_pixels);
    HUSP_RUN(test_bad_arguments_are_refused);
    return husp_test_report();
}
