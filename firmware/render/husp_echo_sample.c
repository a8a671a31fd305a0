/* The echo volumes sampled at once, in power: husp_echo_sample.h says what and why. */
#include "render/husp_echo_sample.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

/* Pixels are sampled in chunks of this many: each one's index, test, offset and weights
 * first (in double, the weights then as float), then for each volume the 8 corners
 * gathered as powers and weighted over the chunk in one loop the compiler vectorises (4 samples at a
 * time with SSE2 or NEON): husp_reslice_u8's interior arithmetic. */
enum { ECHO_CHUNK = 64 };

int husp_echo_sample_rows_u8(const uint8_t *const *volumes, int32_t n_volumes,
                             const int64_t dims[3], const int64_t strides[3], const double a[12],
                             const float *map_u, const float *map_v, int32_t width, int32_t row0,
                             int32_t rows, const husp_echo_codes *codes, int32_t n_coded,
                             uint32_t in_amplitude, uint8_t fill, void *const *outs,
                             uint8_t *inside)
{
    if (!volumes || !dims || !strides || !a || !outs || (!map_u) != (!map_v) || width < 0 ||
        rows < 0 || row0 < 0 || n_volumes < 1 || n_volumes > HUSP_ECHO_SAMPLE_MAX ||
        n_coded < 0 || n_coded > n_volumes || !codes || !codes->power || !codes->amplitude ||
        (in_amplitude & ((1u << n_coded) - 1u)) != 0 || (in_amplitude >> n_volumes) != 0 ||
        !codes->thresholds || !codes->bins || codes->n_bins < 1 ||
        codes->first_bin < 0 || codes->bins[0] != 0)
        return HUSP_ECHO_SAMPLE_BAD_ARG;
    const float *power = codes->power, *amplitude = codes->amplitude, *thr = codes->thresholds;
    const uint8_t *bins = codes->bins;
    const int64_t first_bin = codes->first_bin, last = codes->n_bins - 1;
    if (!(power[0] >= 0.0f) || !(thr[0] > 0.0f) || codes->n_bins > HUSP_ECHO_SAMPLE_MAX_BINS)
        return HUSP_ECHO_SAMPLE_BAD_ARG;
    for (int c = 1; c < 256; c++)
        if (!(power[c] >= power[c - 1]) || !(amplitude[c] >= 0.0f) ||
            (c < 255 && !(thr[c] > thr[c - 1])))
            return HUSP_ECHO_SAMPLE_BAD_ARG; /* not ascending (or NaN) */
    /* each bin's one threshold (none: above every power), so that coding a sum back is a
     * compare and no loop: a bin that holds two is refused */
    float bin_thr[HUSP_ECHO_SAMPLE_MAX_BINS];
    for (int64_t i = 0; i <= last; i++) {
        if (i < last && bins[i + 1] > bins[i] + 1)
            return HUSP_ECHO_SAMPLE_BAD_ARG;
        bin_thr[i] = bins[i] < 255 ? thr[bins[i]] : INFINITY;
    }
    int64_t span = 0;
    for (int32_t k = 0; k < n_volumes; k++)
        if (!volumes[k] || !outs[k])
            return HUSP_ECHO_SAMPLE_BAD_ARG;
    if (!(amplitude[0] >= 0.0f))
        return HUSP_ECHO_SAMPLE_BAD_ARG;
    const float fill_amplitude = amplitude[fill];
    for (int k = 0; k < 3; k++) {
        if (dims[k] < 1 || strides[k] < 0)
            return HUSP_ECHO_SAMPLE_BAD_ARG;
        span += (dims[k] - 1) * strides[k];
    }
    if (span > INT32_MAX) /* the chunks address the volumes with 32-bit offsets */
        return HUSP_ECHO_SAMPLE_BAD_ARG;
    const double hi0 = (double)(dims[0] - 1), hi1 = (double)(dims[1] - 1),
                 hi2 = (double)(dims[2] - 1);
    const int32_t s0 = (int32_t)strides[0], s1 = (int32_t)strides[1], s2 = (int32_t)strides[2];
    const int32_t d0 = dims[0] > 1 ? s0 : 0, d1 = dims[1] > 1 ? s1 : 0, d2 = dims[2] > 1 ? s2 : 0;
    int32_t off[ECHO_CHUNK], e0[ECHO_CHUNK], e1[ECHO_CHUNK], e2[ECHO_CHUNK];
    float w0[ECHO_CHUNK], w1[ECHO_CHUNK], w2[ECHO_CHUNK], r[ECHO_CHUNK];
    uint8_t in[ECHO_CHUNK];
    float c[8][ECHO_CHUNK];
    const size_t total = (size_t)width * (size_t)rows;
    /* the plain plane's pixel (column, row) of pixel n, followed along (no division a
     * pixel: it was a fifth of the kernel's time) */
    int32_t col = 0, row = row0;
    for (size_t n0 = 0; n0 < total; n0 += ECHO_CHUNK) {
        const int32_t m = total - n0 < ECHO_CHUNK ? (int32_t)(total - n0) : ECHO_CHUNK;
        for (int32_t j = 0; j < m; j++) {
            const size_t n = n0 + (size_t)j;
            const double uu = map_u ? (double)map_u[n] : (double)col;
            const double vv = map_v ? (double)map_v[n] : (double)row;
            if (++col == width)
                col = 0, row++;
            /* husp_warp_u8's index sums and test, in its order */
            const double x = a[3] + a[0] * uu + a[1] * vv;
            const double y = a[7] + a[4] * uu + a[5] * vv;
            const double z = a[11] + a[8] * uu + a[9] * vv;
            /* a NaN in the map fails every comparison: fill, never a wild read */
            in[j] = x >= 0.0 && x <= hi0 && y >= 0.0 && y <= hi1 && z >= 0.0 && z <= hi2;
            if (!in[j]) {
                off[j] = e0[j] = e1[j] = e2[j] = 0;
                w0[j] = w1[j] = w2[j] = 0.0f;
                continue;
            }
            const int32_t i0 = (int32_t)x, i1 = (int32_t)y, i2 = (int32_t)z;
            off[j] = i0 * s0 + i1 * s1 + i2 * s2;
            /* an index of exactly n - 1 has weight 0 on the neighbour: it reads none */
            e0[j] = i0 < dims[0] - 1 ? d0 : 0;
            e1[j] = i1 < dims[1] - 1 ? d1 : 0;
            e2[j] = i2 < dims[2] - 1 ? d2 : 0;
            w0[j] = (float)(x - (double)i0);
            w1[j] = (float)(y - (double)i1);
            w2[j] = (float)(z - (double)i2);
        }
        if (inside)
            memcpy(inside + n0, in, (size_t)m);
        for (int32_t k = 0; k < n_volumes; k++) {
            const uint8_t *vol = volumes[k];
            const int linear = (int)((in_amplitude >> k) & 1u);
            const float *table = linear ? amplitude : power;
            /* each corner's power (or amplitude): the 8-bit code indexes the 1 kB table (in
             * the first level cache) as it is loaded */
            for (int32_t j = 0; j < m; j++) {
                const uint8_t *p = vol + off[j];
                const int32_t a0 = e0[j], a1 = e1[j], a2 = e2[j];
                c[0][j] = table[p[0]];
                c[1][j] = table[p[a2]];
                c[2][j] = table[p[a1]];
                c[3][j] = table[p[a1 + a2]];
                c[4][j] = table[p[a0]];
                c[5][j] = table[p[a0 + a2]];
                c[6][j] = table[p[a0 + a1]];
                c[7][j] = table[p[a0 + a1 + a2]];
            }
            for (int32_t j = 0; j < m; j++) {
                const float t0 = w0[j], t1 = w1[j], t2 = w2[j];
                const float c00 = c[0][j] + (c[1][j] - c[0][j]) * t2;
                const float c01 = c[2][j] + (c[3][j] - c[2][j]) * t2;
                const float c10 = c[4][j] + (c[5][j] - c[4][j]) * t2;
                const float c11 = c[6][j] + (c[7][j] - c[6][j]) * t2;
                const float c0 = c00 + (c01 - c00) * t1, c1 = c10 + (c11 - c10) * t1;
                r[j] = c0 + (c1 - c0) * t0;
            }
            if (linear) { /* summed in amplitude: that sum */
                float *o = (float *)outs[k] + n0;
                for (int32_t j = 0; j < m; j++)
                    o[j] = in[j] ? r[j] : fill_amplitude;
                continue;
            }
            if (k >= n_coded) { /* the amplitude: no code, no look-up after */
                float *o = (float *)outs[k] + n0;
                for (int32_t j = 0; j < m; j++)
                    o[j] = in[j] ? sqrtf(r[j]) : fill_amplitude;
                continue;
            }
            /* the sum coded back: its bin (a positive float's bits grow with it; a sum of
             * non-negative powers is >= 0), then the one threshold the bin may hold */
            uint8_t *o = (uint8_t *)outs[k] + n0;
            for (int32_t j = 0; j < m; j++) {
                uint32_t bits;
                memcpy(&bits, &r[j], sizeof bits);
                int64_t i = (int64_t)(bits >> HUSP_ECHO_SAMPLE_BIN_SHIFT) - first_bin;
                i = i < 0 ? 0 : (i > last ? last : i);
                const int32_t code = bins[i] + (r[j] >= bin_thr[i]);
                o[j] = in[j] ? (uint8_t)code : fill;
            }
        }
    }
    return HUSP_ECHO_SAMPLE_OK;
}
