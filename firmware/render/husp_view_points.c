/* The sampling map on a view's pixels: husp_view_points.h says what and why. */
#include "render/husp_view_points.h"

#include <math.h>
#include <stddef.h>

/* numpy's _lerp_indices: x clamped to [0, n - 1], its lower neighbour (at most n - 2), the
 * upper (at most n - 1) and the upper's weight */
static void lerp_index(double x, int32_t n, int32_t *i0, int32_t *i1, double *t)
{
    const double hi = (double)n - 1.0;
    x = x < 0.0 ? 0.0 : (x > hi ? hi : x);
    int32_t lo = (int32_t)floor(x);
    const int32_t top = n - 2 > 0 ? n - 2 : 0;
    if (lo > top)
        lo = top;
    *i0 = lo;
    *i1 = lo + 1 < n - 1 ? lo + 1 : n - 1;
    *t = x - (double)lo;
}

int husp_view_points(const float *map_u, const float *map_v, int32_t h0, int32_t w0,
                     const double *rows, int32_t n_rows, const double *cols, int32_t n_cols,
                     double m0, double s, double left, double top, float *out_u, float *out_v,
                     double *scratch, int32_t *iscratch)
{
    if (!map_u || !map_v || !rows || !cols || !out_u || !out_v || !scratch || !iscratch ||
        h0 < 1 || w0 < 1 || n_rows < 0 || n_cols < 0 || !(s != 0.0))
        return HUSP_VIEW_POINTS_BAD_ARG;
    double *across_u = scratch, *across_v = scratch + w0, *tc = scratch + 2 * (size_t)w0;
    int32_t *c0 = iscratch, *c1 = iscratch + n_cols;
    int32_t k_lo = w0, k_hi = -1; /* the map's columns the view reaches */
    for (int32_t j = 0; j < n_cols; j++) {
        lerp_index(cols[j], w0, &c0[j], &c1[j], &tc[j]);
        if (c0[j] < k_lo)
            k_lo = c0[j];
        if (c1[j] > k_hi)
            k_hi = c1[j];
    }
    for (int32_t i = 0; i < n_rows; i++) {
        int32_t r0, r1;
        double tr;
        lerp_index(rows[i], h0, &r0, &r1, &tr);
        const float *u0 = map_u + (size_t)r0 * (size_t)w0, *u1 = map_u + (size_t)r1 * (size_t)w0;
        const float *v0 = map_v + (size_t)r0 * (size_t)w0, *v1 = map_v + (size_t)r1 * (size_t)w0;
        /* the displacement (map - own column, map - own row) across the two rows, as the
         * reference's image[r0] (1 - tr) + image[r1] tr */
        for (int32_t k = k_lo; k <= k_hi; k++) {
            const double col = (double)k;
            across_u[k] = ((double)u0[k] - col) * (1.0 - tr) + ((double)u1[k] - col) * tr;
            across_v[k] = ((double)v0[k] - (double)r0) * (1.0 - tr) +
                          ((double)v1[k] - (double)r1) * tr;
        }
        float *ou = out_u + (size_t)i * (size_t)n_cols, *ov = out_v + (size_t)i * (size_t)n_cols;
        for (int32_t j = 0; j < n_cols; j++) {
            const double t = tc[j];
            const double du = across_u[c0[j]] * (1.0 - t) + across_u[c1[j]] * t;
            const double dv = across_v[c0[j]] * (1.0 - t) + across_v[c1[j]] * t;
            ou[j] = (float)(((cols[j] + du) * m0 - left) / s);
            ov[j] = (float)(((rows[i] + dv) * m0 - top) / s);
        }
    }
    return HUSP_VIEW_POINTS_OK;
}
