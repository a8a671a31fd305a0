#include "render/husp_reslice.h"

#include <stddef.h>

/* One kernel body for both sample types (T = uint8_t or uint16_t). */
#define HUSP_RESLICE_BODY(T)                                                                  \
    if (!volume || !dims || !strides || !a || !out || width < 0 || rows < 0 || row0 < 0 ||    \
        (order != 0 && order != 1))                                                           \
        return HUSP_RESLICE_BAD_ARG;                                                          \
    for (int k = 0; k < 3; k++)                                                               \
        if (dims[k] < 1 || strides[k] < 0)                                                    \
            return HUSP_RESLICE_BAD_ARG;                                                      \
    const double hi0 = (double)(dims[0] - 1), hi1 = (double)(dims[1] - 1),                    \
                 hi2 = (double)(dims[2] - 1);                                                 \
    const int64_t s0 = strides[0], s1 = strides[1], s2 = strides[2];                          \
    /* the far corner's neighbour along an axis of one voxel is itself (weight 0 there) */    \
    const int64_t d0 = dims[0] > 1 ? s0 : 0, d1 = dims[1] > 1 ? s1 : 0,                       \
                  d2 = dims[2] > 1 ? s2 : 0;                                                  \
    const int32_t n_outer = inner_v ? width : rows, n_inner = inner_v ? rows : width;         \
    for (int32_t o = 0; o < n_outer; o++) {                                                   \
        for (int32_t i = 0; i < n_inner; i++) {                                               \
            const int32_t u = inner_v ? o : i, r = inner_v ? i : o;                           \
            const double uu = (double)u, vv = (double)(row0 + r);                             \
            /* the same sum, in the same order, as ndimage's matrix product */                \
            const double x = a[3] + a[0] * uu + a[1] * vv;                                    \
            const double y = a[7] + a[4] * uu + a[5] * vv;                                    \
            const double z = a[11] + a[8] * uu + a[9] * vv;                                   \
            T *dst = out + (ptrdiff_t)r * width + u;                                          \
            if (!(x >= 0.0 && x <= hi0 && y >= 0.0 && y <= hi1 && z >= 0.0 && z <= hi2)) {    \
                *dst = fill;                                                                  \
                continue;                                                                     \
            }                                                                                 \
            /* inside, so x, y, z >= 0: truncation is floor (and no libm call) */             \
            if (order == 0) {                                                                 \
                const int64_t i0 = (int64_t)(x + 0.5), i1 = (int64_t)(y + 0.5),               \
                              i2 = (int64_t)(z + 0.5);                                        \
                *dst = volume[i0 * s0 + i1 * s1 + i2 * s2];                                   \
                continue;                                                                     \
            }                                                                                 \
            const int64_t i0 = (int64_t)x, i1 = (int64_t)y, i2 = (int64_t)z;                  \
            const double t0 = x - (double)i0, t1 = y - (double)i1, t2 = z - (double)i2;       \
            const int64_t e0 = i0 < dims[0] - 1 ? d0 : 0, e1 = i1 < dims[1] - 1 ? d1 : 0,     \
                          e2 = i2 < dims[2] - 1 ? d2 : 0;                                     \
            const T *p = volume + i0 * s0 + i1 * s1 + i2 * s2;                                \
            const double c00 = p[0] * (1.0 - t2) + p[e2] * t2;                                \
            const double c01 = p[e1] * (1.0 - t2) + p[e1 + e2] * t2;                          \
            const double c10 = p[e0] * (1.0 - t2) + p[e0 + e2] * t2;                          \
            const double c11 = p[e0 + e1] * (1.0 - t2) + p[e0 + e1 + e2] * t2;                \
            const double c0 = c00 * (1.0 - t1) + c01 * t1;                                    \
            const double c1 = c10 * (1.0 - t1) + c11 * t1;                                    \
            const double value = c0 * (1.0 - t0) + c1 * t0;                                   \
            *dst = (T)(value + 0.5); /* in range: a mean of in-range samples */               \
        }                                                                                     \
    }                                                                                         \
    return HUSP_RESLICE_OK;

int husp_reslice_u8(const uint8_t *volume, const int64_t dims[3], const int64_t strides[3],
                    const double a[12], int32_t width, int32_t row0, int32_t rows, int32_t order,
                    uint8_t fill, int32_t inner_v, uint8_t *out)
{
    HUSP_RESLICE_BODY(uint8_t)
}

int husp_reslice_u16(const uint16_t *volume, const int64_t dims[3], const int64_t strides[3],
                     const double a[12], int32_t width, int32_t row0, int32_t rows, int32_t order,
                     uint16_t fill, int32_t inner_v, uint16_t *out)
{
    HUSP_RESLICE_BODY(uint16_t)
}
