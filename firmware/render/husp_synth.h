/* The render-time image's scatterers (docs/image-engine.md §2d): seeded complex noise that
 * stays put. Loaded by husp/cases/kernel.py through ctypes; the numpy reference is
 * husp/scanner/speckle.py, which this reproduces within float rounding (tested:
 * tests/test_scanner_kernel.py):
 *   - a lattice point (i, j, k) (integers, wrapped to 32 bits) has the hash
 *       h = fmix32(fmix32(i K0 ^ fmix32(j K1 + seed)) ^ k K2)
 *     (fmix32 murmur3's finaliser) and the unit-power near-Gaussian complex value
 *       re = (B(h) - 510) s, im = (B(fmix32(h ^ K3)) - 510) s,
 *     B the sum of a word's four bytes, s = sqrt(1/2) / sqrt(4 (256^2 - 1) / 12);
 *   - pixel (u, v) of a plane lies at the fractional index A (u, v, 1) (A 3x4 row-major,
 *     column 2 unused) and takes the trilinear interpolation of its cell's eight corners,
 *     divided by the root of the sum of the weights squared (unit power everywhere).
 * Rows [row0, row0 + rows) are written to out as (re, im) float pairs, `width` a row. */
#ifndef HUSP_SYNTH_H
#define HUSP_SYNTH_H

#include <stddef.h>
#include <stdint.h>

enum {
    HUSP_SYNTH_OK = 0,
    HUSP_SYNTH_BAD_ARG = -1,
};

uint32_t husp_synth_hash3(int64_t i, int64_t j, int64_t k, uint32_t seed);

/* The tissue's scatterers on a plane (husp.scanner.speckle.tissue_speckle). `scratch`
 * (husp_synth_cache_bytes() bytes, 4-byte aligned; NULL or smaller: none) holds the values
 * of the lattice points met lately, so that a row's corners shared with the last rows' are
 * not hashed again, and the cells met lately with their eight corners, so that the next
 * rows through a cell take them whole (the same values either way; with both and the
 * weighting vectorised, 8.1 -> 5.7 ms a 604 x 477 plane on one core, issue 16). */
int husp_synth_speckle(const double a[12], int32_t width, int32_t row0, int32_t rows,
                       uint32_t seed, float *out, void *scratch, size_t scratch_bytes);

/* The bytes of the scratch husp_synth_speckle and husp_synth_speckle_at keep points in. */
size_t husp_synth_cache_bytes(void);

/* The same at mapped points: pixel (r, u) lies on the plane at (map_u, map_v)[r, u] (rows
 * of `width` floats, `rows` of them; the compressed and pulsing tissue's sampling map,
 * husp.tissue.deform), so the scatterers move with the tissue. A point that is not finite
 * gets 0 (husp.scanner.speckle.tissue_speckle with `at`). */
int husp_synth_speckle_at(const double a[12], const float *map_u, const float *map_v,
                          int32_t width, int32_t rows, uint32_t seed, float *out, void *scratch,
                          size_t scratch_bytes);

/* The same only at the pixels where mask (rows of `width` bytes) is not 0, the others of
 * `out` left as they are: a coarser lattice at a bone's pixels (husp_bone_phase). map_u and
 * map_v both NULL: pixel (r, u) lies at the plane's (u, row0 + r); else at the map's point
 * (its rows [0, rows), as husp_synth_speckle_at's). */
int husp_synth_speckle_masked(const double a[12], const float *map_u, const float *map_v,
                              const uint8_t *mask, int32_t width, int32_t row0, int32_t rows,
                              uint32_t seed, float *out);

/* A cache of lattice points and cells (as husp_synth_speckle's) in `scratch`
 * (husp_synth_cache_bytes() bytes, 4-byte aligned), empty: returned for
 * husp_synth_speckle_masked_cached, or NULL (no scratch, or too small: no cache). One
 * cache serves one lattice (one `a` and seed): it keys the values by the points alone. */
void *husp_synth_cache_start(void *scratch, size_t bytes);

/* husp_synth_speckle_masked through `cache` (husp_synth_cache_start's; NULL: none), which
 * keeps its points and cells across calls: a caller going a row at a time (husp_bone_phase)
 * finds the last rows' corners there instead of hashing them anew (the same values). */
int husp_synth_speckle_masked_cached(const double a[12], const float *map_u, const float *map_v,
                                     const uint8_t *mask, int32_t width, int32_t row0,
                                     int32_t rows, uint32_t seed, float *out, void *cache);

/* The receiver's noise fixed to the pixels: lattice point (u, v, 0), no interpolation
 * (husp.scanner.speckle.screen_noise). */
int husp_synth_noise(int32_t width, int32_t row0, int32_t rows, uint32_t seed, float *out);

#endif
