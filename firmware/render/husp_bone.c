/* The render-time image's bone echo: husp_bone.h says what and why. */
#include "render/husp_bone.h"

#include <math.h>
#include <stddef.h>
#include <stdint.h>

#include "render/husp_synth.h"

int husp_bone_echo(const uint8_t *bone, const float *att, const float *specular, int32_t width,
                   int32_t height, double ring_rows, int32_t surface_rows, float *spec_out,
                   uint8_t *surface, uint8_t *ring, int32_t *scratch)
{
    return husp_bone_echo_columns(bone, att, specular, width, width, height, ring_rows,
                                  surface_rows, spec_out, surface, ring, scratch);
}

int husp_bone_echo_columns(const uint8_t *bone, const float *att, const float *specular,
                           int32_t stride, int32_t width, int32_t height, double ring_rows,
                           int32_t surface_rows, float *spec_out, uint8_t *surface,
                           uint8_t *ring, int32_t *scratch)
{
    if (!bone || !att || !specular || !spec_out || !surface || !ring || !scratch || width < 0 ||
        stride < width || height < 0 || surface_rows < 0 || !(ring_rows == ring_rows))
        return HUSP_BONE_BAD_ARG;
    const size_t w = (size_t)width, s = (size_t)stride;
    int32_t *last = scratch;      /* a column's last row that is not bone (0: none yet) */
    int32_t *top = scratch + w;   /* the first row of its current run of bone */
    for (size_t u = 0; u < w; u++)
        last[u] = 0, top[u] = 0;
    /* down: the held attenuation and the ring */
    for (int32_t r = 0; r < height; r++) {
        const size_t row = (size_t)r * s;
        for (size_t u = 0; u < w; u++) {
            const size_t i = row + u;
            if (!bone[i]) {
                last[u] = r;
                spec_out[i] = specular[i] * att[i];
                ring[i] = 0;
                continue;
            }
            if (r == 0 || !bone[i - s])
                top[u] = r;
            spec_out[i] = specular[i] * att[(size_t)last[u] * s + u];
            ring[i] = (double)(r - top[u]) >= ring_rows;
        }
    }
    /* up: the surface, from the next bone row at or below (none: height) */
    int32_t *below = scratch;
    for (size_t u = 0; u < w; u++)
        below[u] = height;
    for (int32_t r = height - 1; r >= 0; r--) {
        const size_t row = (size_t)r * s;
        for (size_t u = 0; u < w; u++) {
            const size_t i = row + u;
            if (bone[i])
                below[u] = r;
            surface[i] = (int64_t)below[u] - r <= surface_rows && !ring[i];
        }
    }
    return HUSP_BONE_OK;
}

int husp_bone_phase(float *field, const float *held, const uint8_t *surface, const uint8_t *ring,
                    const float *facets, const double a_surface[12], uint32_t seed_surface,
                    const double a_ring[12], uint32_t seed_ring, const float *map_u,
                    const float *map_v, int32_t width, int32_t row0, int32_t rows,
                    float *scratch, void *caches, size_t cache_bytes)
{
    if (!field || !held || !surface || !ring || !facets || !a_surface || !a_ring || !scratch ||
        width < 0 || rows < 0 || row0 < 0 || (!map_u) != (!map_v))
        return HUSP_BONE_BAD_ARG;
    const size_t w = (size_t)width;
    /* one cache a lattice (their values are keyed by the points alone) */
    const size_t one = husp_synth_cache_bytes();
    void *cache_surface = NULL, *cache_ring = NULL;
    if (caches && cache_bytes >= 2 * one) {
        cache_surface = husp_synth_cache_start(caches, one);
        cache_ring = husp_synth_cache_start((uint8_t *)caches + one, one);
    }
    for (int32_t r = 0; r < rows; r++) {
        const size_t row = (size_t)r * w;
        const float *mu = map_u ? map_u + row : NULL, *mv = map_v ? map_v + row : NULL;
        int any_surface = 0, any_ring = 0;
        for (size_t u = 0; u < w; u++) {
            any_surface |= surface[row + u];
            any_ring |= ring[row + u];
        }
        /* the two masks are disjoint: both lattices' values go into one row */
        if (any_surface)
            husp_synth_speckle_masked_cached(a_surface, mu, mv, surface + row, width, row0 + r,
                                             1, seed_surface, scratch, cache_surface);
        if (any_ring)
            husp_synth_speckle_masked_cached(a_ring, mu, mv, ring + row, width, row0 + r, 1,
                                             seed_ring, scratch, cache_ring);
        const float kept = facets[r];
        float *f = field + 2 * row;
        for (size_t u = 0; u < w; u++) {
            const float h = held[row + u];
            if (!surface[row + u] && !ring[row + u]) {
                f[2 * u] += h; /* a coherent echo elsewhere: its phase is the field's own */
                continue;
            }
            /* the lattice's phase alone (its unit power and the stage's norm cancel in it);
             * no point of the plane (0): no echo, as the reference's 0 / 1e-12 */
            const float re = scratch[2 * u], im = scratch[2 * u + 1];
            const float m = sqrtf(re * re + im * im);
            const float k = h * kept / (m > 1e-12f ? m : 1e-12f);
            f[2 * u] += re * k;
            f[2 * u + 1] += im * k;
        }
    }
    return HUSP_BONE_OK;
}
