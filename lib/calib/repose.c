/* The fixed-funnel angle-of-repose test (physics.md §7.1; the paper's calibration of the
 * contact parameters): fill a conical funnel with its outlet closed, open it, let the heap
 * grow on a rough plate until it reaches the outlet, let it rest, measure it. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "anchordem/calib.h"
#include "calib/calib_internal.h"
#include "common/error.h"
#include "common/vec3.h"

ad_repose_def ad_repose_def_default(void)
{
    ad_repose_def d;
    memset(&d, 0, sizeof d);
    d.particle = ad_calib_regolith();
    d.wall = ad_calib_steel();
    d.contact = ad_calib_soil_contact();
    d.wall_contact = ad_calib_steel_contact();
    d.plate_contact = d.contact;
    d.plate_contact.sliding_friction = 1.5; /* rough: the toe must not slide (0.8/0.3 cost ~2°) */
    d.plate_contact.rolling_friction = 1.0;
    d.radius = ad_radius_uniform(0.0018, 0.0022);
    d.count = 3000;
    d.seed = 1;
    d.orifice_radius_m = 0.012;
    d.top_radius_m = 0.05;
    d.funnel_height_m = 0.05;
    d.orifice_height_m = 0.04;
    d.gravity_m_s2 = 9.81;
    d.fill_time_s = 0.15;
    d.max_flow_time_s = 1.5;
    d.min_flow_time_s = 0.3;
    d.rest_ke_ratio = 1e-6;
    d.rest_hold_s = 0.1;
    d.check_interval_s = 0.01;
    d.rayleigh_fraction = 0.2;
    d.parallel_min_particles = 4096;
    d.measure = ad_repose_measure_def_default();
    return d;
}

ad_status ad_repose_def_set_gravity(ad_repose_def *d, double g)
{
    if (!d)
        return ad_fail(NULL, AD_ERR_NULL, "ad_repose_def_set_gravity: def is NULL");
    if (!(g > 0) || !isfinite(g) || !(d->gravity_m_s2 > 0))
        return ad_fail(NULL, AD_ERR_INVALID, "repose: gravity %g m/s^2 (def has %g); both must be > 0", g,
                       d->gravity_m_s2);
    const double k = sqrt(d->gravity_m_s2 / g); /* free-fall time sqrt(d/g) */
    d->fill_time_s *= k;
    d->max_flow_time_s *= k;
    d->min_flow_time_s *= k;
    d->rest_hold_s *= k;
    d->check_interval_s *= k;
    d->gravity_m_s2 = g;
    return AD_OK;
}

void ad_repose_result_free(ad_repose_result *r)
{
    if (!r)
        return;
    ad_bed_destroy(r->heap);
    memset(r, 0, sizeof *r);
}

static ad_status check(const ad_repose_def *d)
{
    const double rmax = d->radius.type == AD_RADIUS_CONSTANT ? d->radius.radius_m : d->radius.max_m;
    if (d->count < 50 || d->count > 10000000)
        return ad_fail(NULL, AD_ERR_INVALID, "repose: count = %ld; must be in 50..1e7", d->count);
    if (!(rmax > 0))
        return ad_fail(NULL, AD_ERR_INVALID, "repose: particle radius %g m; must be > 0", rmax);
    if (!(d->orifice_radius_m > 2.5 * rmax))
        return ad_fail(NULL, AD_ERR_INVALID, "repose: orifice_radius_m = %g m; must exceed 2.5 x the largest radius (%g m)",
                       d->orifice_radius_m, 2.5 * rmax);
    if (!(d->top_radius_m > d->orifice_radius_m) || !(d->funnel_height_m > 0) || !(d->orifice_height_m > 4 * rmax))
        return ad_fail(NULL, AD_ERR_INVALID,
                       "repose: funnel (top_radius_m %g > orifice %g, funnel_height_m %g > 0, orifice_height_m %g > 4 radii) violated",
                       d->top_radius_m, d->orifice_radius_m, d->funnel_height_m, d->orifice_height_m);
    if (!(d->gravity_m_s2 > 0) || !(d->fill_time_s >= 0) || !(d->max_flow_time_s > 0))
        return ad_fail(NULL, AD_ERR_INVALID, "repose: gravity_m_s2 = %g (> 0), fill_time_s = %g (>= 0), max_flow_time_s = %g (> 0)",
                       d->gravity_m_s2, d->fill_time_s, d->max_flow_time_s);
    if (!(d->min_flow_time_s >= 0) || !(d->rest_ke_ratio > 0) || !(d->rest_hold_s >= 0) || !(d->check_interval_s > 0))
        return ad_fail(NULL, AD_ERR_INVALID,
                       "repose: min_flow_time_s = %g (>= 0), rest_ke_ratio = %g (> 0), rest_hold_s = %g (>= 0), "
                       "check_interval_s = %g (> 0)",
                       d->min_flow_time_s, d->rest_ke_ratio, d->rest_hold_s, d->check_interval_s);
    if (!(d->time_step_s >= 0) || (d->time_step_s == 0 && !(d->rayleigh_fraction > 0 && d->rayleigh_fraction <= 0.4)))
        return ad_fail(NULL, AD_ERR_INVALID, "repose: time_step_s = %g s (>= 0), rayleigh_fraction = %g; must be in (0, 0.4]",
                       d->time_step_s, d->rayleigh_fraction);
    if (d->threads < 0 || d->parallel_min_particles < 0)
        return ad_fail(NULL, AD_ERR_INVALID, "repose: threads = %d, parallel_min_particles = %ld; both must be >= 0",
                       d->threads, d->parallel_min_particles);
    return AD_OK;
}

/* Translational kinetic energy over potential energy above the plate of the particles below
 * the outlet (rotation is left out: a grain spinning about the vertical on the plate meets no
 * rolling resistance and spins on without moving the heap). */
static double heap_ke_ratio(const ad_particle_view *v, double z_outlet, double g)
{
    double ke = 0, pe = 0;
    for (size_t i = 0; i < v->n; i++) {
        if (v->z[i] >= z_outlet - v->radius[i])
            continue;
        ke += 0.5 * v->mass[i] * (v->vx[i] * v->vx[i] + v->vy[i] * v->vy[i] + v->vz[i] * v->vz[i]);
        pe += v->mass[i] * g * v->z[i];
    }
    return pe > 0 ? ke / pe : INFINITY;
}

#define TRY_FAIL(call)           \
    do {                         \
        if ((st = (call)) != AD_OK) \
            goto fail;           \
    } while (0)

ad_status ad_repose_run(const ad_repose_def *d, ad_repose_result *out)
{
    if (!d || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_repose_run: NULL argument");
    memset(out, 0, sizeof *out);
    AD_TRY(check(d));
    ad_status st;
    ad_bed_def bd = ad_bed_def_default();
    bd.gravity_m_s2 = v3(0, 0, -d->gravity_m_s2);
    bd.time_step_s = d->time_step_s;
    bd.auto_rayleigh_fraction = d->rayleigh_fraction;
    if (d->rayleigh_fraction > bd.max_rayleigh_fraction)
        bd.max_rayleigh_fraction = d->rayleigh_fraction;
    bd.threads = d->threads;
    bd.parallel_min_particles = d->parallel_min_particles;
    ad_bed *b = NULL;
    AD_TRY(ad_bed_create(&bd, &b));
    int mp, mw, mplate;
    TRY_FAIL(ad_bed_add_material(b, &d->particle, &mp));
    TRY_FAIL(ad_bed_add_material(b, &d->wall, &mw));
    TRY_FAIL(ad_bed_add_material(b, &d->wall, &mplate)); /* the plate: steel, its own contact */
    TRY_FAIL(ad_bed_set_contact(b, mp, mp, &d->contact));
    TRY_FAIL(ad_bed_set_contact(b, mp, mw, &d->wall_contact));
    TRY_FAIL(ad_bed_set_contact(b, mp, mplate, &d->plate_contact));
    const double z0 = d->orifice_height_m, z1 = z0 + d->funnel_height_m;
    ad_wall_def w = ad_wall_def_default();
    w.type = AD_WALL_PLANE; /* the base plate at z = 0 */
    w.material = mplate;
    TRY_FAIL(ad_bed_add_wall(b, &w, NULL));
    w = ad_wall_def_default();
    w.type = AD_WALL_CONE;
    w.material = mw;
    w.point_m = v3(0, 0, z0);
    w.normal = v3(0, 0, 1);
    w.radius_m = d->orifice_radius_m;
    w.radius2_m = d->top_radius_m;
    w.height_m = d->funnel_height_m;
    TRY_FAIL(ad_bed_add_wall(b, &w, NULL));
    w.type = AD_WALL_DISK; /* the closed outlet */
    w.radius_m = d->orifice_radius_m;
    int lid;
    TRY_FAIL(ad_bed_add_wall(b, &w, &lid));
    /* fill: pack a column above the mouth, then let it pour into the closed funnel */
    const double rc = 0.85 * d->top_radius_m;
    double vp = 0;
    {
        const double rmean = d->radius.type == AD_RADIUS_CONSTANT ? d->radius.radius_m : 0.5 * (d->radius.min_m + d->radius.max_m);
        vp = (double)d->count * 4.0 / 3.0 * AD_PI * rmean * rmean * rmean;
    }
    ad_pack_def p = ad_pack_def_default();
    const double hc = vp / (0.5 * AD_PI * rc * rc);
    p.container = ad_region_cylinder(v3(0, 0, z1 + 0.002), v3(0, 0, 1), rc, hc);
    p.zones[0].radius = d->radius;
    p.zones[0].material = mp;
    p.count = d->count;
    p.seed = d->seed;
    p.growth_steps = 1000;
    p.relax_steps = 200;
    TRY_FAIL(ad_bed_pack(b, &p, NULL));
    const double dt = ad_bed_time_step(b);
    /* pour into the closed funnel */
    long fill_steps = (long)ceil((d->fill_time_s + sqrt(2 * (hc + 0.002) / d->gravity_m_s2)) / dt);
    TRY_FAIL(ad_bed_step(b, fill_steps));
    /* open the outlet; flow until the heap reaches it, then rest */
    TRY_FAIL(ad_bed_wall_set_enabled(b, lid, 0));
    {
        const long chunk = (long)fmax(1.0, ceil(d->check_interval_s / dt));
        double t = 0, rest_since = -1, ratio = INFINITY;
        while (t < d->max_flow_time_s) {
            TRY_FAIL(ad_bed_step(b, chunk));
            t += (double)chunk * dt;
            ad_particle_view v;
            ad_bed_view(b, &v);
            ratio = heap_ke_ratio(&v, z0, d->gravity_m_s2);
            if (t >= d->min_flow_time_s && ratio < d->rest_ke_ratio) {
                if (rest_since < 0)
                    rest_since = t;
                if (t - rest_since >= d->rest_hold_s) {
                    out->at_rest = 1;
                    break;
                }
            } else {
                rest_since = -1;
            }
        }
        out->ke_ratio = ratio;
    }
    /* what is still in the funnel (or on its way) is not part of the heap */
    {
        ad_particle_view v;
        ad_bed_view(b, &v);
        unsigned char *keep = malloc(v.n ? v.n : 1);
        if (!keep) {
            st = ad_fail(NULL, AD_ERR_NOMEM, "repose: no memory");
            goto fail;
        }
        size_t kept = 0;
        for (size_t i = 0; i < v.n; i++) {
            keep[i] = v.z[i] < z0 - v.radius[i];
            kept += keep[i];
        }
        st = ad_bed_remove_particles(b, keep);
        free(keep);
        if (st != AD_OK)
            goto fail;
        out->heap_particles = kept;
    }
    ad_particle_view v;
    ad_bed_view(b, &v);
    ad_repose_measure_def md = d->measure;
    md.floor_z_m = 0.0;
    st = ad_repose_measure_heap(&v, &md, &out->angle);
    if (st == AD_ERR_STATE && v.n >= 10) {
        /* a layer too thin for flanks (frictionless grains spread out): the cone estimate
         * tan θ = 2H/D_base (physics.md §7.1), no flank fits */
        double h = 0, cx = 0, cy = 0, rb = 0;
        for (size_t i = 0; i < v.n; i++)
            cx += v.x[i] / (double)v.n, cy += v.y[i] / (double)v.n;
        for (size_t i = 0; i < v.n; i++) {
            h = fmax(h, v.z[i] + v.radius[i]);
            rb = fmax(rb, hypot(v.x[i] - cx, v.y[i] - cy) + v.radius[i]);
        }
        memset(&out->angle, 0, sizeof out->angle);
        out->angle.angle_deg = out->angle.height_fit_angle_deg = atan(h / rb) * 180.0 / AD_PI;
        out->angle.heap_height_m = h;
        out->angle.axis_x_m = cx;
        out->angle.axis_y_m = cy;
        st = AD_OK;
    }
    if (st != AD_OK)
        goto fail;
    out->time_s = ad_bed_time(b);
    out->time_step_s = dt;
    {
        ad_bed_stats bs;
        if (ad_bed_stats_get(b, &bs) == AD_OK)
            out->steps = bs.steps;
    }
    out->def = *d;
    out->heap = b;
    return AD_OK;
fail:
    {
        char msg[AD_ERRMSG_LEN];
        snprintf(msg, sizeof msg, "%s", ad_last_error());
        ad_bed_destroy(b);
        memset(out, 0, sizeof *out);
        return ad_fail(NULL, st, "repose: %s", msg);
    }
}
