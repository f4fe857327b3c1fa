/* Single-anchor capacities by displacement-controlled DEM pulls, for the force-closure
 * analysis: the rod is a kinematic body (so heavy that the bed's reaction cannot change its
 * prescribed velocity by more than 1e-6 relative over the pull), and the peak reaction on its
 * shape is the capacity in that direction. */
#include <math.h>
#include <string.h>

#include "anchordem/study.h"
#include "common/error.h"
#include "common/vec3.h"
#include "probe/couple.h"
#include "probe/probe_internal.h"

#define KINEMATIC_MASS_KG 1e9

static ad_status pull(const ad_bed *bed0, const ad_probe *probe, int k, ad_vec3 dir, double speed,
                      double travel, double *peak, double *at)
{
    const ad_probe_couple *c = ad_probe_couple_peek(probe);
    const ad_probe_parts *pt = &c->parts;
    ad_bed *bed;
    AD_TRY(ad_bed_clone(bed0, &bed));
    ad_probe *rod = NULL;
    ad_status st = AD_OK;
    for (int s = 0; s < c->n_shape && st == AD_OK; s++)
        st = ad_bed_wall_set_enabled(bed, c->shape[s].wall, 0);
    if (st == AD_OK)
        st = ad_probe_create(&rod);
    const ad_probe_shape *sh = &c->shape[pt->anchor_shape[k]];
    ad_body_def bd = ad_body_def_default();
    if (st == AD_OK) {
        ad_body_state bs;
        ad_probe_body_state(probe, pt->anchor_body[k], &bs);
        bd.mass_kg = KINEMATIC_MASS_KG;
        memset(bd.inertia_kg_m2, 0, sizeof bd.inertia_kg_m2);
        bd.inertia_kg_m2[0] = bd.inertia_kg_m2[4] = bd.inertia_kg_m2[8] = KINEMATIC_MASS_KG;
        bd.position_m = bs.position_m;
        bd.orientation = bs.orientation;
        bd.velocity_m_s = v3_scale(dir, speed);
        int body;
        st = ad_probe_add_body(rod, &bd, &body);
        if (st == AD_OK)
            st = ad_probe_add_shape(rod, body, &sh->def, sh->offset, sh->orientation, NULL);
        if (st == AD_OK)
            st = ad_probe_set_gravity(rod, v3(0, 0, 0));
        if (st == AD_OK)
            st = ad_probe_attach(rod, bed);
    }
    *peak = 0.0;
    *at = 0.0;
    const double dt = ad_bed_time_step(bed);
    const long steps = (long)ceil(travel / speed / dt);
    const long chunk = 20;
    for (long s = 0; s < steps && st == AD_OK; s += chunk) {
        st = ad_bed_step(bed, chunk);
        ad_vec3 f;
        if (st == AD_OK)
            st = ad_probe_shape_load(rod, 0, &f, NULL);
        if (st == AD_OK) {
            /* the bed's reaction against the pull */
            const double fr = -v3_dot(f, dir);
            if (fr > *peak) {
                *peak = fr;
                *at = (double)(s + chunk) * dt * speed;
            }
        }
    }
    if (st != AD_OK)
        st = ad_fail(NULL, st, "anchor capacity: %s", ad_last_error());
    ad_probe_destroy(rod);
    ad_bed_destroy(bed);
    return st;
}

ad_status ad_anchor_capacity_measure(const ad_bed *bed, const ad_probe *probe, int k, double speed,
                                     double travel, ad_anchor_capacity *out)
{
    if (!bed || !probe || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_anchor_capacity_measure: NULL argument");
    ad_probe_parts pt;
    AD_TRY(ad_probe_parts_get(probe, &pt));
    if (k < 0 || k >= pt.legs)
        return ad_fail(NULL, AD_ERR_INVALID, "anchor capacity: anchor = %d; must be in 0..%d", k, pt.legs - 1);
    if (!(speed > 0) || !isfinite(speed))
        return ad_fail(NULL, AD_ERR_INVALID, "anchor capacity: speed_m_s = %g; must be > 0", speed);
    if (!(travel >= 0) || !isfinite(travel))
        return ad_fail(NULL, AD_ERR_INVALID, "anchor capacity: travel_m = %g; must be >= 0", travel);
    if (travel == 0)
        travel = 0.5 * pt.anchor_depth_m;
    if (ad_probe_bed(probe) != bed)
        return ad_fail(NULL, AD_ERR_STATE, "anchor capacity: the probe is not attached to this bed");
    const ad_vec3 a = pt.anchor_axis[k];
    /* sideways: normal to the axis in its vertical plane, upward */
    ad_vec3 lat = v3_sub(v3(0, 0, 1), v3_scale(a, a.z));
    lat = v3_norm(lat) > 1e-9 ? v3_unit(lat) : pt.leg_direction[k];
    memset(out, 0, sizeof *out);
    AD_TRY(pull(bed, probe, k, v3_scale(a, -1.0), speed, travel, &out->pullout_N,
                &out->pullout_travel_at_peak_m));
    AD_TRY(pull(bed, probe, k, lat, speed, travel, &out->lateral_N, &out->lateral_travel_at_peak_m));
    return AD_OK;
}
