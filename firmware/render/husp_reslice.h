/* Reslice a voxel volume on an image plane: the per-frame kernel of the image engine
 * (docs/image-engine.md §2b). Loaded by husp/cases/kernel.py through ctypes; the Python
 * reference is scipy.ndimage.affine_transform (husp/cases/reslice.py), which this
 * reproduces sample for sample:
 *   - output pixel (u, v) samples the volume at index A·(u, v, 0, 1), A 3x4 row-major;
 *   - a sample is inside when 0 <= index <= n-1 on every axis, else it is `fill`;
 *   - order 1: trilinear, rounded half up; order 0: the voxel floor(index + 0.5).
 * Rows [row0, row0 + rows) of the image are written to out (row-major, `width` a row),
 * so callers may split one image over threads. */
#ifndef HUSP_RESLICE_H
#define HUSP_RESLICE_H

#include <stdint.h>

enum {
    HUSP_RESLICE_OK = 0,
    HUSP_RESLICE_BAD_ARG = -1,
};

/* volume: dims (n0, n1, n2) voxels, strides in elements (any order, non-negative).
 * inner_v: walk each column down (v fastest) instead of each row across: the caller picks
 * whichever steps through the volume's memory in the smaller strides. */
int husp_reslice_u8(const uint8_t *volume, const int64_t dims[3], const int64_t strides[3],
                    const double a[12], int32_t width, int32_t row0, int32_t rows, int32_t order,
                    uint8_t fill, int32_t inner_v, uint8_t *out);

/* The same for 16-bit label volumes (order 0 only is meaningful, order 1 is allowed). */
int husp_reslice_u16(const uint16_t *volume, const int64_t dims[3], const int64_t strides[3],
                     const double a[12], int32_t width, int32_t row0, int32_t rows, int32_t order,
                     uint16_t fill, int32_t inner_v, uint16_t *out);

#endif
