/* The render-time image's bone echo (docs/image-engine.md §2d "what the render time keeps
 * of the build's tissue model"): a bone surface's echo is heard with the path to the
 * surface, and its pixels are split into the cortex's own echo and its ringing. Loaded by
 * husp/cases/kernel.py through ctypes; the numpy reference is husp.scanner.scatterers
 * (held_at_bone, bone_surface, bone_ring), which this reproduces exactly (tested:
 * tests/test_scanner_bone_kernel.py). Down each column of an image of `height` rows:
 *   - held: the attenuation `att` at each bone pixel replaced by its value at the last
 *     row above that is not bone (row 0's own where the column starts in bone); written as
 *     specular x held (the specular echo heard with the path to the surface);
 *   - ring: the bone pixels at least `ring_rows` rows (a fraction: the reference compares
 *     the row difference with BONE_DEPTH_SPREAD_MM / mm_per_px) below the top of their
 *     run of bone;
 *   - surface: the pixels at most `surface_rows` rows above the next bone pixel at or
 *     below them (the bone pixels themselves included), less the ring.
 * Images are row-major, `width` a row; the passes go across the rows (per-column state in
 * `scratch`, 2 width int32), so the memory is read in order. */
#ifndef HUSP_BONE_H
#define HUSP_BONE_H

#include <stddef.h>
#include <stdint.h>

enum {
    HUSP_BONE_OK = 0,
    HUSP_BONE_BAD_ARG = -1,
};

int husp_bone_echo(const uint8_t *bone, const float *att, const float *specular, int32_t width,
                   int32_t height, double ring_rows, int32_t surface_rows, float *spec_out,
                   uint8_t *surface, uint8_t *ring, int32_t *scratch);

/* husp_bone_echo on `width` columns of images whose rows are `stride` elements apart
 * (stride >= width): a band of the columns, each column's result its own (the passes keep
 * no state across columns), so bands of columns run on separate cores. */
int husp_bone_echo_columns(const uint8_t *bone, const float *att, const float *specular,
                           int32_t stride, int32_t width, int32_t height, double ring_rows,
                           int32_t surface_rows, float *spec_out, uint8_t *surface,
                           uint8_t *ring, int32_t *scratch);

/* The bone's echo added to the field with its phase (husp.scanner.synthesis.scatter's bone
 * echo; the numpy reference is husp.scanner.scatterers.add_bone_echo, reproduced within
 * float rounding, tests/test_scanner_bone_kernel.py): rows [0, rows) of the images, which
 * are rows [row0, row0 + rows) of the frame (row0: the plane's v of a pixel's own place).
 * At a pixel of `surface` (or `ring`, disjoint) the coarser lattice of index a_surface
 * (a_ring) and seed gives the phase p = s / |s| (husp_synth_speckle_masked, at the map's
 * point where map_u / map_v are given) and field += held facets[r] p; elsewhere field +=
 * held. field: complex (re, im) floats; facets: one a row; scratch: 2 width floats;
 * caches: 2 husp_synth_cache_bytes() bytes (4-byte aligned), the two lattices' caches of
 * points and cells across the rows (NULL or smaller: none; the same values either way). */
int husp_bone_phase(float *field, const float *held, const uint8_t *surface, const uint8_t *ring,
                    const float *facets, const double a_surface[12], uint32_t seed_surface,
                    const double a_ring[12], uint32_t seed_ring, const float *map_u,
                    const float *map_v, int32_t width, int32_t row0, int32_t rows,
                    float *scratch, void *caches, size_t cache_bytes);

#endif
