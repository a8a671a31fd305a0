/* Nearest tagged frame under the pose distance (docs/image-engine.md §1, §2b):
 *     d = sqrt(|p_q - p_f|^2 + (w * theta)^2),  theta = angle of R_q^T R_f in degrees,
 * exactly, over frames bucketed on a grid of square cells in the pad's (x, y). Rings of
 * cells are searched outwards from the query's cell until the ring's nearest possible point
 * is farther than the best frame found; within a cell a frame whose position alone is
 * farther is skipped before its angle is computed. The Python reference is
 * husp.cases.nearest's cKDTree search (FrameIndex(..., index="kdtree")). */
#ifndef HUSP_NEAREST_H
#define HUSP_NEAREST_H

#include <stdint.h>

typedef struct {
    const double *position;    /* (n, 3) contact points (mm), sorted by cell */
    const double *rotation;    /* (n, 9) R_P<-b row-major, the same order */
    const int64_t *cell_start; /* (nx * ny + 1): frames of cell (i, j) are
                                * [cell_start[i * ny + j], cell_start[i * ny + j + 1]) */
    int64_t nx, ny;
    double x0, y0; /* cell (i, j) covers x in [x0 + i*cell, x0 + (i+1)*cell), y likewise */
    double cell;   /* mm, > 0 */
    double deg_weight_mm;
} HuspFrameGrid;

/* The index (in the grid's sorted order) of the nearest frame and its distance in *dist,
 * or -1 for bad arguments or no frames. */
int64_t husp_nearest_frame(const HuspFrameGrid *grid, const double position[3],
                           const double rotation[9], double *dist);

#endif
