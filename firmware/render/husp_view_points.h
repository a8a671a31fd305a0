/* The pressed and pulsing tissue's sampling map carried onto a console view's pixels
 * (docs/image-engine.md §2d; husp.scanner.view.View.points_of, whose numpy code is the
 * reference, reproduced operation for operation in double: tests/test_scanner_view_points.py).
 * The map (map_u, map_v: h0 x w0 floats) says which base-image column and row each base
 * pixel shows; its displacement d = map - (the pixel's own column or row) is interpolated
 * bilinearly at each view pixel's base-image point (rows[i], cols[j]) (fractional base
 * pixels; clamped to the map, so its edge goes on beyond it), and the point moved by it is
 * written in the view's pixels: u = ((cols[j] + du) m0 - left) / s, v = ((rows[i] + dv) m0 -
 * top) / s (m0 the base image's mm a pixel, s the view's; left, top where the view starts,
 * mm). The grid is a product (one base row a view row, one base column a view column), so a
 * view row interpolates the map's two rows once across the columns it reaches, then along
 * them. out_u / out_v: n_rows x n_cols floats. scratch: 2 w0 + n_cols doubles; iscratch:
 * 2 n_cols int32. */
#ifndef HUSP_VIEW_POINTS_H
#define HUSP_VIEW_POINTS_H

#include <stdint.h>

enum {
    HUSP_VIEW_POINTS_OK = 0,
    HUSP_VIEW_POINTS_BAD_ARG = -1,
};

int husp_view_points(const float *map_u, const float *map_v, int32_t h0, int32_t w0,
                     const double *rows, int32_t n_rows, const double *cols, int32_t n_cols,
                     double m0, double s, double left, double top, float *out_u, float *out_v,
                     double *scratch, int32_t *iscratch);

#endif
