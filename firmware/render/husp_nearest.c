#include "render/husp_nearest.h"

#include <math.h>

#define HUSP_DEG_PER_RAD 57.29577951308232

/* Search one cell: improve *best (squared distance) and *best_i. */
static void search_cell(const HuspFrameGrid *g, int64_t cell, const double q[3],
                        const double r[9], double *best, int64_t *best_i)
{
    const double w = g->deg_weight_mm;
    for (int64_t k = g->cell_start[cell]; k < g->cell_start[cell + 1]; k++) {
        const double *p = g->position + 3 * k;
        const double dx = p[0] - q[0], dy = p[1] - q[1], dz = p[2] - q[2];
        const double dp2 = dx * dx + dy * dy + dz * dz;
        if (dp2 >= *best)
            continue; /* farther by its position alone: no angle needed */
        const double *f = g->rotation + 9 * k;
        double tr = 0.0; /* trace(R_f^T R_q) = sum of the elementwise products */
        for (int m = 0; m < 9; m++)
            tr += f[m] * r[m];
        double c = (tr - 1.0) / 2.0;
        c = c < -1.0 ? -1.0 : c > 1.0 ? 1.0 : c;
        const double a = w * acos(c) * HUSP_DEG_PER_RAD;
        const double d2 = dp2 + a * a;
        if (d2 < *best) {
            *best = d2;
            *best_i = k;
        }
    }
}

int64_t husp_nearest_frame(const HuspFrameGrid *g, const double q[3], const double r[9],
                           double *dist)
{
    if (!g || !q || !r || !dist || !g->position || !g->rotation || !g->cell_start ||
        g->nx < 1 || g->ny < 1 || !(g->cell > 0.0) || !(g->deg_weight_mm >= 0.0))
        return -1;
    if (!isfinite(q[0]) || !isfinite(q[1]) || !isfinite(q[2]))
        return -1;
    const double fi = floor((q[0] - g->x0) / g->cell), fj = floor((q[1] - g->y0) / g->cell);
    /* the query's cell, clamped to one ring outside the grid (far queries search inwards) */
    const double lim_i = (double)g->nx, lim_j = (double)g->ny;
    const int64_t qi = (int64_t)(fi < -1.0 ? -1.0 : fi > lim_i ? lim_i : fi);
    const int64_t qj = (int64_t)(fj < -1.0 ? -1.0 : fj > lim_j ? lim_j : fj);
    /* a clamped query lies farther from every cell than its clamped cell says: the ring
     * bounds below stay lower bounds */
    int64_t reach = qi + 1;
    if (g->nx - qi > reach)
        reach = g->nx - qi;
    if (qj + 1 > reach)
        reach = qj + 1;
    if (g->ny - qj > reach)
        reach = g->ny - qj;
    double best = INFINITY;
    int64_t best_i = -1;
    for (int64_t ring = 0; ring <= reach; ring++) {
        if (ring >= 2) { /* a point in ring R is at least (R - 1) cells away in x or y */
            const double lb = (double)(ring - 1) * g->cell;
            if (lb * lb >= best)
                break;
        }
        for (int64_t i = qi - ring; i <= qi + ring; i++) {
            if (i < 0 || i >= g->nx)
                continue;
            const int edge = i == qi - ring || i == qi + ring;
            const int64_t step = edge ? 1 : 2 * ring; /* inside rows: the two ends only */
            for (int64_t j = qj - ring; j <= qj + ring; j += step > 0 ? step : 1) {
                if (j >= 0 && j < g->ny)
                    search_cell(g, i * g->ny + j, q, r, &best, &best_i);
            }
        }
    }
    if (best_i < 0)
        return -1;
    *dist = sqrt(best);
    return best_i;
}
