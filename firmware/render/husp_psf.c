/* The render-time image's point spread: husp_psf.h says what and why. */
#include "render/husp_psf.h"

#include <stddef.h>
#include <stdint.h>
#include <string.h>

/* Row i of an image of n rows, reflected about its edges with the edge repeated
 * (scipy.ndimage's "reflect"), for any i. */
static int32_t reflect_edge(int64_t i, int32_t n)
{
    int64_t p = 2 * (int64_t)n;
    int64_t m = i % p;
    if (m < 0)
        m += p;
    return (int32_t)(m >= n ? p - 1 - m : m);
}

/* Column i of a row of n, mirrored about its end samples (numpy.pad's "reflect"). */
static int32_t mirror(int64_t i, int32_t n)
{
    if (n < 2)
        return 0;
    int64_t p = 2 * ((int64_t)n - 1);
    int64_t m = i % p;
    if (m < 0)
        m += p;
    return (int32_t)(m >= n ? p - m : m);
}

/* Floats summed at a time: the chunk's sums stay in registers over all the taps, so a
 * tap costs two loads a float, not the sum's load and store as well. */
#define CHUNK 32
/* The axial pass's kernel radius up to which its rows' places are kept a row (on the stack) */
#define AXIAL_HOISTED 256

int husp_psf_axial(const float *in, int32_t width, int32_t height, const float *taps,
                   int32_t radius, int32_t row0, int32_t rows, float *out)
{
    if (!in || !taps || !out || width < 0 || height < 1 || radius < 0 || row0 < 0 || rows < 0 ||
        (int64_t)row0 + rows > height)
        return HUSP_PSF_BAD_ARG;
    const size_t n = 2 * (size_t)width; /* floats a row */
    /* the rows k above and below an output row, found once a row, not once a chunk (the
     * reflection's division, 2 radius a chunk, was a fifth of the pass) */
    const float *above[AXIAL_HOISTED + 1], *below[AXIAL_HOISTED + 1];
    const int hoisted = radius <= AXIAL_HOISTED;
    for (int32_t r = 0; r < rows; r++) {
        const int64_t y = (int64_t)row0 + r;
        float *o = out + (size_t)r * n;
        const float *c = in + (size_t)y * n;
        if (hoisted)
            for (int32_t k = 1; k <= radius; k++) {
                above[k] = in + (size_t)reflect_edge(y - k, height) * n;
                below[k] = in + (size_t)reflect_edge(y + k, height) * n;
            }
        for (size_t j0 = 0; j0 < n; j0 += CHUNK) {
            const size_t m = n - j0 < CHUNK ? n - j0 : CHUNK;
            float acc[CHUNK];
            for (size_t j = 0; j < m; j++)
                acc[j] = taps[0] * c[j0 + j];
            /* a symmetric kernel: the two rows k above and below share a tap */
            for (int32_t k = 1; k <= radius; k++) {
                const float *a =
                    (hoisted ? above[k] : in + (size_t)reflect_edge(y - k, height) * n) + j0;
                const float *b =
                    (hoisted ? below[k] : in + (size_t)reflect_edge(y + k, height) * n) + j0;
                const float t = taps[k];
                for (size_t j = 0; j < m; j++)
                    acc[j] += t * (a[j] + b[j]);
            }
            memcpy(o + j0, acc, m * sizeof(float));
        }
    }
    return HUSP_PSF_OK;
}

/* `row` (width pairs) as the reference pads it into one period of its FFT: mirrored by
 * `pad` pairs on the left and up to `period` on the right, then repeated; buf holds the
 * period's pairs from -radius to period + radius (period + 2 radius pairs). */
static void padded(const float *row, int32_t width, int32_t pad, int32_t period, int32_t radius,
                   float *buf)
{
    const int64_t len = (int64_t)period + 2 * (int64_t)radius;
    /* the place in the period followed along, and the mirror's common cases inline: no
     * division a sample (two of them were most of the padding's time) */
    int64_t p = (-(int64_t)radius) % period;
    if (p < 0)
        p += period;
    const int64_t last = (int64_t)width - 1;
    for (int64_t q = 0; q < len; q++, p = p + 1 == period ? 0 : p + 1) {
        const int64_t i = p - pad;
        const int32_t c = i >= 0 && i <= last     ? (int32_t)i
                          : i < 0 && -i <= last   ? (int32_t)-i
                          : i > last && i <= 2 * last ? (int32_t)(2 * last - i)
                                                      : mirror(i, width);
        buf[2 * q] = row[2 * c];
        buf[2 * q + 1] = row[2 * c + 1];
    }
}

/* o (width pairs) op= the padded row `buf` (pad pairs each side) through taps[0 .. radius];
 * `add`: added to what o holds. Complex times a real tap is two independent floats, so
 * the row is one run of 2 width floats and the loop vectorises. */
static void convolve_row(const float *buf, int32_t width, int32_t pad, const float *taps,
                         int32_t radius, int add, float *o)
{
    const size_t n = 2 * (size_t)width;
    const float *c = buf + 2 * (size_t)pad;
    for (size_t j0 = 0; j0 < n; j0 += CHUNK) {
        const size_t m = n - j0 < CHUNK ? n - j0 : CHUNK;
        float acc[CHUNK];
        for (size_t j = 0; j < m; j++)
            acc[j] = taps[0] * c[j0 + j];
        for (int32_t k = 1; k <= radius; k++) {
            const float *a = c + j0 - 2 * (size_t)k;
            const float *b = c + j0 + 2 * (size_t)k;
            const float t = taps[k];
            for (size_t j = 0; j < m; j++)
                acc[j] += t * (a[j] + b[j]);
        }
        if (add) {
            for (size_t j = 0; j < m; j++)
                o[j0 + j] += acc[j];
        } else {
            memcpy(o + j0, acc, m * sizeof(float));
        }
    }
}

int husp_psf_lateral(const float *echo, const float *noise, int32_t width, int32_t rows,
                     const float *taps, const int32_t *radius, int32_t stride,
                     const float *noise_taps, int32_t noise_radius, int32_t pad, int32_t period,
                     int32_t max_radius, float *scratch, float *out)
{
    if (!echo || !taps || !radius || !scratch || !out || width < 1 || rows < 0 || pad < 0 ||
        (int64_t)pad + width > period || max_radius < 0 || stride < 1)
        return HUSP_PSF_BAD_ARG;
    if (noise && (!noise_taps || noise_radius < 0 || noise_radius > max_radius))
        return HUSP_PSF_BAD_ARG;
    for (int32_t r = 0; r < rows; r++)
        if (radius[r] < 0 || radius[r] > max_radius || radius[r] >= stride)
            return HUSP_PSF_BAD_ARG;
    const size_t n = 2 * (size_t)width;
    float *buf = scratch;
    for (int32_t r = 0; r < rows; r++) {
        float *o = out + (size_t)r * n;
        const int32_t k = radius[r];
        padded(echo + (size_t)r * n, width, pad, period, k, buf);
        convolve_row(buf + 2 * (size_t)pad, width, k, taps + (size_t)r * (size_t)stride, k, 0, o);
        if (noise) {
            padded(noise + (size_t)r * n, width, pad, period, noise_radius, buf);
            convolve_row(buf + 2 * (size_t)pad, width, noise_radius, noise_taps, noise_radius, 1,
                         o);
        }
    }
    return HUSP_PSF_OK;
}

int husp_psf_rows(const float *in, int32_t width, int32_t rows, const float *taps,
                  int32_t radius, float *scratch, float *out)
{
    if (!in || !taps || !scratch || !out || width < 1 || rows < 0 || radius < 0)
        return HUSP_PSF_BAD_ARG;
    const size_t n = 2 * (size_t)width;
    for (int32_t r = 0; r < rows; r++) {
        const float *row = in + (size_t)r * n;
        for (int64_t q = 0; q < (int64_t)width + 2 * (int64_t)radius; q++) {
            const int32_t c = reflect_edge(q - radius, width);
            scratch[2 * q] = row[2 * c];
            scratch[2 * q + 1] = row[2 * c + 1];
        }
        convolve_row(scratch, width, radius, taps, radius, 0, out + (size_t)r * n);
    }
    return HUSP_PSF_OK;
}
