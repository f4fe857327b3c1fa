/* Carving: removing the particles a wall or shape overlaps (wished-in-place anchors, drilled
 * holes with a clearance). */
#include <math.h>
#include <stdlib.h>

#include "bed/bed_internal.h"
#include "common/vec3.h"

/* Removes every particle that, grown by reach, overlaps the wall by more than min_overlap. */
static ad_status carve(ad_bed *b, int wall, double reach, double min_overlap, size_t *removed)
{
    unsigned char *keep = malloc(b->n ? b->n : 1);
    if (!keep)
        return ad_fail(&b->err, AD_ERR_NOMEM, "bed: no memory to carve");
    size_t gone = 0;
    for (size_t i = 0; i < b->n; i++) {
        ad_wall_hit hits[6];
        const int nh = ad_wall_contacts(&b->wall[wall], v3(b->x[i], b->y[i], b->z[i]), b->r[i] + reach, hits);
        int cut = 0;
        for (int h = 0; h < nh; h++)
            cut |= hits[h].overlap > min_overlap;
        keep[i] = !cut;
        gone += cut;
    }
    ad_status st = gone ? ad_bed_remove_particles(b, keep) : AD_OK;
    free(keep);
    if (removed)
        *removed = st == AD_OK ? gone : 0;
    return st;
}

static ad_status check(ad_bed *b, const char *fn, int wall, const char *name, double value)
{
    if (!b)
        return ad_fail(NULL, AD_ERR_NULL, "%s: bed is NULL", fn);
    if (wall < 0 || wall >= b->n_wall)
        return ad_fail(&b->err, AD_ERR_INVALID, "wall = %d; must be in 0..%d", wall, b->n_wall - 1);
    if (!(value >= 0) || !isfinite(value))
        return ad_fail(&b->err, AD_ERR_INVALID, "%s = %g m; must be >= 0 and finite", name, value);
    return AD_OK;
}

ad_status ad_bed_remove_touching(ad_bed *b, int wall, double clearance_m, size_t *removed)
{
    AD_TRY(check(b, "ad_bed_remove_touching", wall, "clearance_m", clearance_m));
    return carve(b, wall, clearance_m, 0.0, removed);
}

ad_status ad_bed_remove_overlapping(ad_bed *b, int wall, double max_overlap_m, size_t *removed)
{
    AD_TRY(check(b, "ad_bed_remove_overlapping", wall, "max_overlap_m", max_overlap_m));
    return carve(b, wall, 0.0, max_overlap_m, removed);
}

ad_status ad_bed_remove_within(ad_bed *b, int wall, double clearance_m, double max_overlap_m, size_t *removed)
{
    AD_TRY(check(b, "ad_bed_remove_within", wall, "clearance_m", clearance_m));
    AD_TRY(check(b, "ad_bed_remove_within", wall, "max_overlap_m", max_overlap_m));
    return carve(b, wall, clearance_m, max_overlap_m, removed);
}
