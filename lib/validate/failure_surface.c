/* The failure surface of a test (the paper's Fig 8), from the broken-bond log: the damaged
 * area on the wall face and the damage depth. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_sort.h>
#include <gsl/gsl_statistics_double.h>

#include "anchordem/bond.h"
#include "anchordem/validate.h"
#include "common/error.h"

static int cmp_long(const void *a, const void *b)
{
    const long x = *(const long *)a, y = *(const long *)b;
    return (x > y) - (x < y);
}

ad_status ad_failure_surface_measure(const ad_bed *bed, double since_s, double surface_z,
                                     double rf, double cell, double layer, ad_failure_surface *out)
{
    if (!bed || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_failure_surface_measure: NULL argument");
    if (!isfinite(since_s) || !isfinite(surface_z))
        return ad_fail(NULL, AD_ERR_INVALID, "failure surface: since_s and surface_z_m must be finite");
    if (!(rf > 0) || !isfinite(rf))
        return ad_fail(NULL, AD_ERR_INVALID, "failure surface: fine_radius_m = %g; must be > 0", rf);
    if (!(cell >= 0) || !(layer >= 0) || !isfinite(cell) || !isfinite(layer))
        return ad_fail(NULL, AD_ERR_INVALID,
                       "failure surface: cell_m = %g, face_layer_m = %g; must be >= 0 (0: default)",
                       cell, layer);
    memset(out, 0, sizeof *out);
    out->cell_m = cell > 0 ? cell : 4 * rf;
    out->face_layer_m = layer > 0 ? layer : 4 * rf;
    const ad_broken_bond *log;
    size_t n;
    AD_TRY(ad_bed_broken_bonds(bed, &log, &n));
    double *depth = malloc((n ? n : 1) * sizeof *depth);
    long *cells = malloc((n ? n : 1) * sizeof *cells);
    if (!depth || !cells) {
        free(depth);
        free(cells);
        return ad_fail(NULL, AD_ERR_NOMEM, "failure surface: no memory for %zu broken bonds", n);
    }
    size_t m = 0, nc = 0;
    for (size_t i = 0; i < n; i++) {
        if (!(log[i].time_s > since_s))
            continue;
        const double dz = fmax(0.0, surface_z - log[i].position_m.z);
        depth[m++] = dz;
        if (dz <= out->face_layer_m) {
            /* cell index on a grid of cell_m squares (2^20 cells a side is ample) */
            const long ix = (long)floor(log[i].position_m.x / out->cell_m) + (1L << 20);
            const long iy = (long)floor(log[i].position_m.y / out->cell_m) + (1L << 20);
            cells[nc++] = ix * (1L << 21) + iy;
        }
    }
    out->broken = m;
    if (nc) {
        qsort(cells, nc, sizeof *cells, cmp_long);
        size_t distinct = 1;
        for (size_t i = 1; i < nc; i++)
            distinct += cells[i] != cells[i - 1];
        out->face_area_m2 = (double)distinct * out->cell_m * out->cell_m;
    }
    if (m) {
        gsl_sort(depth, 1, m);
        out->depth_m = gsl_stats_quantile_from_sorted_data(depth, 1, m, 0.95);
        out->max_depth_m = depth[m - 1];
    }
    free(depth);
    free(cells);
    return AD_OK;
}
