/* The render-time image's scatterers: husp_synth.h says what and why. */
#include "render/husp_synth.h"

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#define K0 0x9E3779B1u
#define K1 0x85EBCA77u
#define K2 0xC2B2AE3Du
#define K3 0x27D4EB2Fu

static uint32_t fmix32(uint32_t h)
{
    h ^= h >> 16;
    h *= 0x85EBCA6Bu;
    h ^= h >> 13;
    h *= 0xC2B2AE35u;
    h ^= h >> 16;
    return h;
}

uint32_t husp_synth_hash3(int64_t i, int64_t j, int64_t k, uint32_t seed)
{
    uint32_t h = (uint32_t)i * K0;
    h ^= fmix32((uint32_t)j * K1 + seed);
    h = fmix32(h);
    h ^= (uint32_t)k * K2;
    return fmix32(h);
}

static float byte_sum(uint32_t h)
{
    return (float)((h & 0xFFu) + ((h >> 8) & 0xFFu) + ((h >> 16) & 0xFFu) + (h >> 24));
}

static void gaussian(uint32_t h, float *re, float *im)
{
    /* sqrt(1/2) / SD of a sum of four uniform bytes (sqrt(4 (256^2 - 1) / 12)) */
    const float scale = (float)(0.70710678118654752 / 147.80054127099805);
    *re = (byte_sum(h) - 510.0f) * scale;
    *im = (byte_sum(fmix32(h ^ K3)) - 510.0f) * scale;
}

/* floor(x) as an integer, without libm's call (x well inside the int64 range: a plane's
 * index on the lattice) */
static int64_t floor_index(double x)
{
    int64_t i = (int64_t)x;
    return (double)i > x ? i - 1 : i;
}

/* The values of the lattice points met lately, by their indices (wrapped to 32 bits, as
 * the hash takes them): a voxel spans a few rows, so most of a row's corners were the last
 * rows' and are found here instead of hashed anew (a row of 604 pixels meets ~800 points).
 * Direct-mapped: a point's slot is a cheap mix of its indices; a newer point takes an
 * older one's slot. The values are the hash's, whichever way they come. */
#define POINT_SLOTS 4096u
/* The cells met lately likewise, with their eight corners' values: a cell spans a few
 * rows, so the next rows find a cell's corners whole instead of looking up four points. */
#define CELL_SLOTS 2048u
typedef struct {
    uint32_t i[POINT_SLOTS], j[POINT_SLOTS], k[POINT_SLOTS];
    uint8_t filled[POINT_SLOTS];
    float re[POINT_SLOTS], im[POINT_SLOTS];
    uint32_t ci[CELL_SLOTS], cj[CELL_SLOTS], ck[CELL_SLOTS];
    uint8_t cell_filled[CELL_SLOTS];
    float corners[CELL_SLOTS][16]; /* the eight re, then the eight im */
} PointCache;

static inline uint32_t slot_of(uint32_t i, uint32_t j, uint32_t k)
{
    return i * 73856093u ^ j * 19349663u ^ k * 83492791u;
}

static inline void point_value(PointCache *pc, int64_t i, int64_t j, int64_t k, uint32_t seed,
                               float *re, float *im)
{
    if (!pc) {
        gaussian(husp_synth_hash3(i, j, k, seed), re, im);
        return;
    }
    const uint32_t ui = (uint32_t)i, uj = (uint32_t)j, uk = (uint32_t)k;
    const uint32_t slot = slot_of(ui, uj, uk) & (POINT_SLOTS - 1u);
    if (!(pc->filled[slot] && pc->i[slot] == ui && pc->j[slot] == uj && pc->k[slot] == uk)) {
        gaussian(husp_synth_hash3(i, j, k, seed), &pc->re[slot], &pc->im[slot]);
        pc->i[slot] = ui, pc->j[slot] = uj, pc->k[slot] = uk, pc->filled[slot] = 1;
    }
    *re = pc->re[slot];
    *im = pc->im[slot];
}

size_t husp_synth_cache_bytes(void)
{
    return sizeof(PointCache);
}

/* The caller's scratch as an empty cache (NULL: too small, or none given: no cache) */
static PointCache *point_cache(void *scratch, size_t bytes)
{
    if (!scratch || bytes < sizeof(PointCache) || (uintptr_t)scratch % sizeof(uint32_t))
        return NULL;
    PointCache *pc = scratch;
    memset(pc->filled, 0, sizeof pc->filled);
    memset(pc->cell_filled, 0, sizeof pc->cell_filled);
    return pc;
}

/* One row of the scatterers: pixel u of it lies on the plane at (pu(u), pv), pu the
 * column itself or the map's; only where mask[u] is not 0 (mask NULL: everywhere).
 * Neighbouring pixels mostly share a cell (a voxel spans pixels): its eight corners'
 * values are kept until the cell changes. */
/* Pixels are interpolated in chunks of this many: each one's cell and fractions first
 * (scalar: the cell changes, the caches), its eight corners copied beside it, then the
 * weighting over the chunk in one loop the compiler vectorises. */
enum { SPECKLE_CHUNK = 32 };

/* The corners of the cell at `base`, into cr/ci (the cell held there is `cell`). */
static void cell_corners(const int64_t base[3], int64_t cell[3], float cr[8], float ci[8],
                         uint32_t seed, PointCache *pc)
{
    const uint32_t bi = (uint32_t)base[0], bj = (uint32_t)base[1], bk = (uint32_t)base[2];
    const uint32_t cs = slot_of(bi, bj, bk) & (CELL_SLOTS - 1u);
    if (pc && pc->cell_filled[cs] && pc->ci[cs] == bi && pc->cj[cs] == bj && pc->ck[cs] == bk) {
        memcpy(cr, pc->corners[cs], 8 * sizeof(float));
        memcpy(ci, pc->corners[cs] + 8, 8 * sizeof(float));
        cell[0] = base[0], cell[1] = base[1], cell[2] = base[2];
        return;
    }
    /* a step of one cell along one axis (the common case along a row) keeps the four
     * corners on the face between the two cells: only the far four are hashed */
    int axis = -1, moved = 0;
    for (int d = 0; d < 3; d++)
        if (base[d] != cell[d]) {
            moved++;
            axis = d;
        }
    int64_t step = axis >= 0 ? base[axis] - cell[axis] : 0;
    int shared = moved == 1 && (step == 1 || step == -1);
    float nr[8], ni[8];
    for (int c = 0; c < 8; c++) {
        int bit = shared ? (c >> axis) & 1 : 0;
        if (shared && bit == (step == 1 ? 0 : 1)) {
            nr[c] = cr[c ^ (1 << axis)];
            ni[c] = ci[c ^ (1 << axis)];
        } else {
            point_value(pc, base[0] + (c & 1), base[1] + ((c >> 1) & 1), base[2] + ((c >> 2) & 1),
                        seed, &nr[c], &ni[c]);
        }
    }
    memcpy(cr, nr, sizeof nr);
    memcpy(ci, ni, sizeof ni);
    cell[0] = base[0], cell[1] = base[1], cell[2] = base[2];
    if (pc) {
        memcpy(pc->corners[cs], cr, 8 * sizeof(float));
        memcpy(pc->corners[cs] + 8, ci, 8 * sizeof(float));
        pc->ci[cs] = bi, pc->cj[cs] = bj, pc->ck[cs] = bk, pc->cell_filled[cs] = 1;
    }
}

/* One row of the scatterers: pixel u of it lies on the plane at (pu(u), pv), pu the
 * column itself or the map's; only where mask[u] is not 0 (mask NULL: everywhere).
 * Neighbouring pixels mostly share a cell (a voxel spans pixels): its eight corners'
 * values are kept until the cell changes. The trilinear weighting is seven lerps, axis 0
 * first (the corners' bit 0), then 1, then 2, divided by the root of the weights' squares'
 * sum, over a chunk at a time (sqrtf one instruction: the file is built without errno). */
static void speckle_row(const double a[12], int32_t width, const float *mu, const float *mv,
                        const uint8_t *mask, double v, uint32_t seed, PointCache *pc, float *o)
{
    int64_t cell[3] = {INT64_MIN, INT64_MIN, INT64_MIN};
    float cr[8] = {0}, ci[8] = {0};
    /* the plain plane: the row's term of each index once (the same sums, in the same
     * order, as at a mapped point: an identity map gives the plain plane exactly) */
    const double rv[3] = {a[1] * v, a[5] * v, a[9] * v};
    float f0[SPECKLE_CHUNK], f1[SPECKLE_CHUNK], f2[SPECKLE_CHUNK];
    float kr[8][SPECKLE_CHUNK], ki[8][SPECKLE_CHUNK], sr[SPECKLE_CHUNK], si[SPECKLE_CHUNK];
    int32_t at[SPECKLE_CHUNK];
    int32_t u = 0;
    while (u < width) {
        int32_t m = 0;
        for (; u < width && m < SPECKLE_CHUNK; u++) {
            if (mask && !mask[u])
                continue;
            int64_t base[3];
            float frac[3];
            if (mu) {
                const double pu = (double)mu[u], pv = (double)mv[u];
                if (!isfinite(pu) || !isfinite(pv)) {
                    o[2 * u] = o[2 * u + 1] = 0.0f; /* no point of the plane: no scatterer */
                    continue;
                }
                for (int d = 0; d < 3; d++) {
                    const double x = a[4 * d] * pu + a[4 * d + 1] * pv + a[4 * d + 3];
                    base[d] = floor_index(x);
                    frac[d] = (float)(x - (double)base[d]);
                }
            } else {
                for (int d = 0; d < 3; d++) {
                    const double x = a[4 * d] * (double)u + rv[d] + a[4 * d + 3];
                    base[d] = floor_index(x);
                    frac[d] = (float)(x - (double)base[d]);
                }
            }
            if (base[0] != cell[0] || base[1] != cell[1] || base[2] != cell[2])
                cell_corners(base, cell, cr, ci, seed, pc);
            f0[m] = frac[0], f1[m] = frac[1], f2[m] = frac[2];
            for (int c = 0; c < 8; c++)
                kr[c][m] = cr[c], ki[c][m] = ci[c];
            at[m++] = u;
        }
        for (int32_t j = 0; j < m; j++) {
            const float x0 = f0[j], x1 = f1[j], x2 = f2[j];
            const float var = (x0 * x0 + (1.0f - x0) * (1.0f - x0)) *
                              (x1 * x1 + (1.0f - x1) * (1.0f - x1)) *
                              (x2 * x2 + (1.0f - x2) * (1.0f - x2));
            const float r0 = kr[0][j] + (kr[1][j] - kr[0][j]) * x0;
            const float r1 = kr[2][j] + (kr[3][j] - kr[2][j]) * x0;
            const float r2 = kr[4][j] + (kr[5][j] - kr[4][j]) * x0;
            const float r3 = kr[6][j] + (kr[7][j] - kr[6][j]) * x0;
            const float i0 = ki[0][j] + (ki[1][j] - ki[0][j]) * x0;
            const float i1 = ki[2][j] + (ki[3][j] - ki[2][j]) * x0;
            const float i2 = ki[4][j] + (ki[5][j] - ki[4][j]) * x0;
            const float i3 = ki[6][j] + (ki[7][j] - ki[6][j]) * x0;
            const float r01 = r0 + (r1 - r0) * x1, r23 = r2 + (r3 - r2) * x1;
            const float i01 = i0 + (i1 - i0) * x1, i23 = i2 + (i3 - i2) * x1;
            const float norm = 1.0f / sqrtf(var);
            sr[j] = (r01 + (r23 - r01) * x2) * norm;
            si[j] = (i01 + (i23 - i01) * x2) * norm;
        }
        for (int32_t j = 0; j < m; j++) {
            o[2 * at[j]] = sr[j];
            o[2 * at[j] + 1] = si[j];
        }
    }
}

int husp_synth_speckle(const double a[12], int32_t width, int32_t row0, int32_t rows,
                       uint32_t seed, float *out, void *scratch, size_t scratch_bytes)
{
    if (!a || !out || width < 0 || rows < 0 || row0 < 0)
        return HUSP_SYNTH_BAD_ARG;
    PointCache *pc = point_cache(scratch, scratch_bytes);
    for (int32_t r = 0; r < rows; r++)
        speckle_row(a, width, NULL, NULL, NULL, (double)(row0 + r), seed, pc,
                    out + (size_t)r * (size_t)width * 2);
    return HUSP_SYNTH_OK;
}

int husp_synth_speckle_at(const double a[12], const float *map_u, const float *map_v,
                          int32_t width, int32_t rows, uint32_t seed, float *out, void *scratch,
                          size_t scratch_bytes)
{
    if (!a || !map_u || !map_v || !out || width < 0 || rows < 0)
        return HUSP_SYNTH_BAD_ARG;
    PointCache *pc = point_cache(scratch, scratch_bytes);
    for (int32_t r = 0; r < rows; r++) {
        size_t off = (size_t)r * (size_t)width;
        speckle_row(a, width, map_u + off, map_v + off, NULL, 0.0, seed, pc, out + off * 2);
    }
    return HUSP_SYNTH_OK;
}

int husp_synth_speckle_masked(const double a[12], const float *map_u, const float *map_v,
                              const uint8_t *mask, int32_t width, int32_t row0, int32_t rows,
                              uint32_t seed, float *out)
{
    return husp_synth_speckle_masked_cached(a, map_u, map_v, mask, width, row0, rows, seed, out,
                                            NULL);
}

void *husp_synth_cache_start(void *scratch, size_t bytes)
{
    return point_cache(scratch, bytes);
}

int husp_synth_speckle_masked_cached(const double a[12], const float *map_u, const float *map_v,
                                     const uint8_t *mask, int32_t width, int32_t row0,
                                     int32_t rows, uint32_t seed, float *out, void *cache)
{
    if (!a || !mask || !out || width < 0 || rows < 0 || row0 < 0 || (!map_u) != (!map_v))
        return HUSP_SYNTH_BAD_ARG;
    for (int32_t r = 0; r < rows; r++) {
        size_t off = (size_t)r * (size_t)width;
        speckle_row(a, width, map_u ? map_u + off : NULL, map_v ? map_v + off : NULL,
                    mask + off, (double)(row0 + r), seed, (PointCache *)cache, out + off * 2);
    }
    return HUSP_SYNTH_OK;
}

int husp_synth_noise(int32_t width, int32_t row0, int32_t rows, uint32_t seed, float *out)
{
    if (!out || width < 0 || rows < 0 || row0 < 0)
        return HUSP_SYNTH_BAD_ARG;
    for (int32_t r = 0; r < rows; r++) {
        float *o = out + (size_t)r * (size_t)width * 2;
        for (int32_t u = 0; u < width; u++)
            gaussian(husp_synth_hash3(u, row0 + r, 0, seed), &o[2 * u], &o[2 * u + 1]);
    }
    return HUSP_SYNTH_OK;
}
