/* Carving: removing the particles a wall or shape overlaps (wished-in-place anchors, drilled
 * holes with a clearance). */
#include <math.h>
#include <stdlib.h>

#include "bed/bed_internal.h"
#include "common/vec3.h"

ad_status ad_bed_remove_touching(ad_bed *b, int wall, double clearance_m, size_t *removed)
{
    if (!b)
        return ad_fail(NULL, AD_ERR_NULL, "ad_bed_remove_touching: bed is NULL");
    if (wall < 0 || wall >= b->n_wall)
        return ad_fail(&b->err, AD_ERR_INVALID, "wall = %d; must be in 0..%d", wall, b->n_wall - 1);
    if (!(clearance_m >= 0) || !isfinite(clearance_m))
        return ad_fail(&b->err, AD_ERR_INVALID, "clearance_m = %g m; must be >= 0 and finite",
                       clearance_m);
    unsigned char *keep = malloc(b->n ? b->n : 1);
    if (!keep)
        return ad_fail(&b->err, AD_ERR_NOMEM, "bed: no memory to carve");
    size_t gone = 0;
    for (size_t i = 0; i < b->n; i++) {
        ad_wall_hit hits[6];
        const int nh = ad_wall_contacts(&b->wall[wall], v3(b->x[i], b->y[i], b->z[i]),
                                        b->r[i] + clearance_m, hits);
        keep[i] = nh == 0;
        gone += nh != 0;
    }
    ad_status st = gone ? ad_bed_remove_particles(b, keep) : AD_OK;
    free(keep);
    if (removed)
        *removed = st == AD_OK ? gone : 0;
    return st;
}

ad_status ad_bed_remove_overlapping(ad_bed *b, int wall, double max_overlap_m, size_t *removed)
{
    if (!b)
        return ad_fail(NULL, AD_ERR_NULL, "ad_bed_remove_overlapping: bed is NULL");
    if (wall < 0 || wall >= b->n_wall)
        return ad_fail(&b->err, AD_ERR_INVALID, "wall = %d; must be in 0..%d", wall, b->n_wall - 1);
    if (!(max_overlap_m >= 0) || !isfinite(max_overlap_m))
        return ad_fail(&b->err, AD_ERR_INVALID, "max_overlap_m = %g m; must be >= 0 and finite",
                       max_overlap_m);
    unsigned char *keep = malloc(b->n ? b->n : 1);
    if (!keep)
        return ad_fail(&b->err, AD_ERR_NOMEM, "bed: no memory to carve");
    size_t gone = 0;
    for (size_t i = 0; i < b->n; i++) {
        ad_wall_hit hits[6];
        const int nh = ad_wall_contacts(&b->wall[wall], v3(b->x[i], b->y[i], b->z[i]), b->r[i], hits);
        int deep = 0;
        for (int h = 0; h < nh; h++)
            deep |= hits[h].overlap > max_overlap_m;
        keep[i] = !deep;
        gone += deep;
    }
    ad_status st = gone ? ad_bed_remove_particles(b, keep) : AD_OK;
    free(keep);
    if (removed)
        *removed = st == AD_OK ? gone : 0;
    return st;
}
