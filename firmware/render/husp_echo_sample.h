/* The render-time image's echo volumes sampled in one pass, on the plain plane or through
 * the tissue's sampling map (docs/image-engine.md §2d stage 1).
 *
 * The echo model's diffuse, specular and haze volumes lie on one grid: a pixel's index
 * sums, inside test, corner offsets and weights are the same for all of them. This takes
 * them once a pixel and the trilinear sum of each volume from them. Every volume must have
 * the dims and strides given; a point outside the grid (or not finite) takes `fill` in
 * every image.
 *
 * The volumes hold dB codes (husp.cases.format.echo). The sum is taken in power (or, for a
 * coherent echo, in amplitude), not in codes: each corner's code is looked up as its linear
 * power, the eight weighted, and the sum coded back. A trilinear sum of the codes is the logarithmic mean of the powers: a
 * sheet thinner than a voxel (a septum, a sheath, a bone's cortex) kept a fraction of its
 * power between voxel centres (docs/image-engine.md §2d "the echo sampled in power"). */
#ifndef HUSP_ECHO_SAMPLE_H
#define HUSP_ECHO_SAMPLE_H

#include <stdint.h>

enum {
    HUSP_ECHO_SAMPLE_OK = 0,
    HUSP_ECHO_SAMPLE_BAD_ARG = -1,
};

/* The most volumes one call samples. */
#define HUSP_ECHO_SAMPLE_MAX 4

/* The codes' bins of power: a positive float's bits shifted right by this many (its
 * exponent and top 4 mantissa bits: bins 2^(1/16) wide, 0.19 dB, under the codes' step) */
#define HUSP_ECHO_SAMPLE_BIN_SHIFT 19
/* The most bins a scale may have (256 octaves at 16 a octave: every positive float) */
#define HUSP_ECHO_SAMPLE_MAX_BINS 4096

/* The codes' scale, made by the caller from the one description of it
 * (husp.cases.format.echo): `power[c]` the linear power of code c (c = 0..255, ascending,
 * power[0] may be 0); `thresholds[c]` (c = 0..254, ascending, positive) the power from which
 * a sum is coded c + 1 (code c's and c + 1's midpoint in dB: the build's rounding);
 * `bins[i]` (n_bins) the number of thresholds at or under the lowest power of bin
 * first_bin + i (HUSP_ECHO_SAMPLE_BIN_SHIFT), bins[0] = 0, at most
 * HUSP_ECHO_SAMPLE_MAX_BINS: a sum's code is its bin's count plus the threshold inside the
 * bin it reaches (one compare: the codes' 0.5 dB span more than a bin; a scale with two
 * thresholds in a bin is refused), with no logarithm a pixel. */
typedef struct {
    const float *power;
    const float *amplitude; /* amplitude[c]: code c's linear amplitude (power's root) */
    const float *thresholds;
    const uint8_t *bins;
    int32_t first_bin;
    int32_t n_bins;
} husp_echo_codes;

/* outs[k] = volumes[k] trilinear in power at a·(u, v, 0, 1) (a: 3x4 row-major, pixel ->
 * voxel index), k < n_volumes (1..HUSP_ECHO_SAMPLE_MAX): for k < n_coded coded back
 * (`codes`; outs[k] uint8), for the others its amplitude, the sum's square root (outs[k]
 * float: what the later stages read of a volume they do not change, without coding it and
 * looking it up again; `fill`'s amplitude off the grid). A volume k whose bit is set in
 * `in_amplitude` (k >= n_coded) is summed in amplitude instead (a coherent echo: its field
 * adds, not its power) and written as that sum. For rows
 * [0, rows) of `width` pixels, which are rows [row0, row0 + rows) of the frame: (u, v) the
 * pixel's own place (v = row0 + its row) where map_u and map_v are both NULL (the plain
 * plane), else the map's point (rows x width floats each; the compressed and pulsing
 * tissue's sampling map). The index sums and the inside test are husp_warp_u8's, in its
 * order; the weights are float, in chunks the compiler vectorises (the reslice's interior
 * arithmetic, husp_reslice.c): a sum lies within float rounding of the double one, so one
 * within that of a threshold may code the other way (one code, 0.5 dB). inside (NULL: not
 * written) = 1 where the point lies in the grid (the test that chooses between the sum and
 * `fill`), else 0: what lies beyond the data (the scanner extends the deepest tissue there,
 * husp.scanner.beyond) without a second pass. Volumes of more than 2^31 elements are
 * refused (32-bit offsets), and so is a scale that is not ascending. */
int husp_echo_sample_rows_u8(const uint8_t *const *volumes, int32_t n_volumes,
                             const int64_t dims[3], const int64_t strides[3], const double a[12],
                             const float *map_u, const float *map_v, int32_t width, int32_t row0,
                             int32_t rows, const husp_echo_codes *codes, int32_t n_coded,
                             uint32_t in_amplitude, uint8_t fill, void *const *outs,
                             uint8_t *inside);

#endif
