/* Inserting the probe into a regional bed: build and attach the probe and hold it; pack
 * (fine zone around each anchor, coarse elsewhere) and settle around its shapes; lower it
 * onto the settled surface; carve; bond (wished-in-place anchors, as the paper does); release
 * it to rest on the bonded bed (an unbonded bed at 1 g lets footpads plough in). A probe that
 * rests under its weight (rest_released) lands on its footpads first, with its anchors out of
 * the bed, and the anchors are then driven in where they were (docs/probe.md §11). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_sort.h>
#include <gsl/gsl_statistics_double.h>

#include "common/error.h"
#include "common/vec3.h"
#include "probe/couple.h"
#include "probe/probe_internal.h"

ad_anchor_bed_def ad_anchor_bed_def_default(void)
{
    ad_anchor_bed_def d;
    memset(&d, 0, sizeof d);
    d.half_width_m = 0.30;
    d.depth_m = 0.15;
    d.fine = ad_radius_constant(0.002);
    d.coarse = ad_radius_constant(0.010);
    d.solid_fraction = 0.58;
    d.seed = 1;
    d.damaged_strength_factor = 1.0;
    d.carve_tolerance = 0.01;
    d.prep_gravity_m_s2 = v3(0, 0, -9.81);
    d.settle_time_s = 0.3;
    return d;
}

static double dist_max(const ad_radius_dist *d)
{
    if (d->type == AD_RADIUS_CONSTANT)
        return d->radius_m;
    if (d->type == AD_RADIUS_DISCRETE) {
        double m = 0;
        for (int i = 0; i < d->n_discrete; i++)
            m = fmax(m, d->discrete_radius_m[i]);
        return m;
    }
    return d->max_m;
}

/* Surface height: the median over a grid of columns (cell = 2 coarse radii) of the highest
 * particle top, inside the central half of the bed. */
static ad_status surface_height(ad_bed *bed, double cx, double cy, double half, double cell,
                                double *zs)
{
    ad_particle_view v;
    AD_TRY(ad_bed_view(bed, &v));
    const int nc = (int)fmax(1.0, floor(half / cell));
    double *top = malloc((size_t)(2 * nc) * (size_t)(2 * nc) * sizeof *top);
    if (!top)
        return ad_fail(NULL, AD_ERR_NOMEM, "probe insert: no memory");
    for (int k = 0; k < 4 * nc * nc; k++)
        top[k] = -INFINITY;
    for (size_t i = 0; i < v.n; i++) {
        const int ix = (int)floor((v.x[i] - cx + nc * cell) / cell);
        const int iy = (int)floor((v.y[i] - cy + nc * cell) / cell);
        if (ix < 0 || iy < 0 || ix >= 2 * nc || iy >= 2 * nc)
            continue;
        double *t = &top[iy * 2 * nc + ix];
        *t = fmax(*t, v.z[i] + v.radius[i]);
    }
    size_t m = 0;
    for (int k = 0; k < 4 * nc * nc; k++)
        if (isfinite(top[k]))
            top[m++] = top[k];
    if (m == 0) {
        free(top);
        return ad_fail(NULL, AD_ERR_STATE, "probe insert: no particles under the probe");
    }
    gsl_sort(top, 1, m);
    *zs = gsl_stats_median_from_sorted_data(top, 1, m);
    free(top);
    return AD_OK;
}

static ad_status check(const ad_anchor_bed_def *b, const ad_probe_def *p)
{
    if (!(b->half_width_m > 0) || !(b->depth_m > 0) || !isfinite(b->half_width_m + b->depth_m))
        return ad_fail(NULL, AD_ERR_INVALID, "anchor bed: half_width_m = %g, depth_m = %g; both must be > 0",
                       b->half_width_m, b->depth_m);
    const double rc = dist_max(&b->coarse), rf = dist_max(&b->fine);
    if (!(rf > 0) || !(rc > 0))
        return ad_fail(NULL, AD_ERR_INVALID, "anchor bed: fine and coarse radii must be > 0");
    const double reach = p->anchor_depth_m * sin(p->anchor_inclination_deg * AD_PI / 180.0);
    if (reach > b->depth_m - 2 * rc)
        return ad_fail(NULL, AD_ERR_INVALID,
                       "anchor bed: the anchor tip reaches %g m below the surface; the bed "
                       "depth_m = %g m must exceed it by 2 coarse radii (%g m)",
                       reach, b->depth_m, 2 * rc);
    const double out = p->footprint_radius_m + p->footpad_radius_m;
    if (out > b->half_width_m - 2 * rc)
        return ad_fail(NULL, AD_ERR_INVALID,
                       "anchor bed: the footpads reach %g m from the centre; half_width_m = %g m "
                       "must exceed it by 2 coarse radii", out, b->half_width_m);
    if (!(b->carve_tolerance >= 0 && b->carve_tolerance <= 1))
        return ad_fail(NULL, AD_ERR_INVALID, "anchor bed: carve_tolerance = %g; must be in [0, 1]",
                       b->carve_tolerance);
    if (!(b->clearance_m >= 0) || !(b->damaged_annulus_m >= 0))
        return ad_fail(NULL, AD_ERR_INVALID, "anchor bed: clearance_m and damaged_annulus_m must be >= 0");
    if (!(b->damaged_strength_factor > 0 && b->damaged_strength_factor <= 1))
        return ad_fail(NULL, AD_ERR_INVALID, "anchor bed: damaged_strength_factor = %g; must be in (0, 1]",
                       b->damaged_strength_factor);
    for (int k = 0; k < AD_MAX_LEGS; k++)
        if (!(b->site_strength_factor[k] >= 0 && b->site_strength_factor[k] <= 10))
            return ad_fail(NULL, AD_ERR_INVALID, "anchor bed: site_strength_factor[%d] = %g; must be in "
                           "[0, 10] (0: none)", k, b->site_strength_factor[k]);
    if (!(b->site_radius_m >= 0) || !isfinite(b->site_radius_m))
        return ad_fail(NULL, AD_ERR_INVALID, "anchor bed: site_radius_m = %g; must be >= 0 (0: the fine "
                       "zone radius)", b->site_radius_m);
    if (!(b->anchor_prestrain >= 0 && b->anchor_prestrain <= 0.5))
        return ad_fail(NULL, AD_ERR_INVALID, "anchor bed: anchor_prestrain = %g; must be in [0, 0.5]",
                       b->anchor_prestrain);
    if (!(b->settle_time_s > 0))
        return ad_fail(NULL, AD_ERR_INVALID, "anchor bed: settle_time_s = %g; must be > 0", b->settle_time_s);
    return AD_OK;
}

static ad_status fail_bed(ad_bed *bed, ad_status st, const char *what)
{
    return ad_fail(NULL, st, "probe insert: %s: %s", what, ad_bed_errmsg(bed));
}

static ad_status step_time(ad_bed *bed, double t)
{
    return ad_bed_step(bed, (long)ceil(t / ad_bed_time_step(bed)));
}

static size_t bonds_broken(const ad_bed *bed)
{
    ad_bond_counts bc;
    return ad_bed_bond_counts(bed, &bc) == AD_OK ? bc.broken_tension + bc.broken_shear : 0;
}

/* Radial pre-stress: each anchor rod grows from r to r (1 + strain) in AD_PRESTRAIN_INCREMENTS
 * equal steps, each a new shape wall in the rod's pose (the former one disabled; a shape's
 * geometry is fixed once added), each followed by a rest of rest_s, the probe held. The
 * bonded grains around the rod are pushed outward and press back on it: a cylindrical cavity
 * expansion (docs/probe.md §10). */
static ad_status grow_anchors(ad_bed *bed, ad_probe *p, double strain, double rest_s, int similar_tip)
{
    ad_probe_couple *c = ad_probe_couple_get(p);
    if (!c)
        return ad_fail(NULL, AD_ERR_NOMEM, "probe insert: no memory");
    const ad_probe_parts *pt = &c->parts;
    double r0[AD_MAX_LEGS], tl0[AD_MAX_LEGS];
    for (int k = 0; k < pt->legs; k++) {
        r0[k] = c->shape[pt->anchor_shape[k]].def.radius_m;
        tl0[k] = c->shape[pt->anchor_shape[k]].def.tip_length_m;
    }
    for (int i = 1; i <= AD_PRESTRAIN_INCREMENTS; i++) {
        const double scale = 1.0 + strain * i / AD_PRESTRAIN_INCREMENTS;
        for (int k = 0; k < pt->legs; k++) {
            ad_probe_shape *sh = &c->shape[pt->anchor_shape[k]];
            ad_shape_def d = sh->def;
            d.radius_m = r0[k] * scale;
            /* similar_tip: the cone grows with the radius (same apex, same angle), so its
               surface stays where it was and only the shaft presses outward; otherwise the
               cone keeps its length, turns blunter and presses on the grains ahead of it
               (docs/probe.md §10) */
            if (similar_tip && d.tip == AD_TIP_CONE)
                d.tip_length_m = fmin(tl0[k] * scale, d.length_m);
            ad_vec3 pos;
            ad_quat q;
            int wall;
            AD_TRY(ad_bed_shape_pose(bed, sh->wall, &pos, &q));
            AD_TRY(ad_bed_add_shape(bed, &d, pos, q, &wall));
            AD_TRY(ad_bed_wall_set_enabled(bed, sh->wall, 0));
            sh->wall = wall;
            sh->def = d;
        }
        AD_TRY(step_time(bed, rest_s));
    }
    return AD_OK;
}

/* The landing of a probe that will rest under its weight (rest_released; docs/probe.md §11),
 * on the bonded bed, the probe held: the anchor walls are disabled, and the probe, released,
 * comes to rest on its footpads under gravity g for land_s in quenched dynamics (its velocities
 * are zeroed whenever its kinetic energy passes a maximum, so that it creeps onto the footpads
 * instead of dropping and bouncing on them). Held again, the anchors are put back where they
 * were, in their holes, fixed to the landed legs there (their joints rebased), and their walls
 * enabled; grains that moved into a hole meanwhile (overlap > carve_tolerance) are carved. */
static ad_status land_on_footpads(ad_bed *bed, const ad_anchor_bed_def *bd, ad_probe *p, ad_vec3 g,
                                  double land_s, double rf, ad_insert_report *r)
{
    const ad_probe_couple *cp = ad_probe_couple_peek(p);
    const ad_probe_parts *pt = &cp->parts;
    ad_status st = ad_probe_set_gravity(p, g);
    if (st != AD_OK)
        return ad_fail(NULL, st, "probe insert: landing: %s", ad_probe_errmsg(p));
    double mass;
    ad_vec3 com0, com1, xa[AD_MAX_LEGS];
    ad_quat qa[AD_MAX_LEGS];
    AD_TRY(ad_probe_mass_centre(p, &mass, &com0));
    for (int k = 0; k < pt->legs; k++) {
        ad_probe_body_pose(p, pt->anchor_body[k], &xa[k], &qa[k]);
        AD_TRY(ad_bed_wall_set_enabled(bed, cp->shape[pt->anchor_shape[k]].wall, 0));
    }
    AD_TRY(ad_probe_set_held(p, 0));
    const long n = (long)ceil(land_s / ad_bed_time_step(bed));
    double ke_prev = 0.0;
    for (long i = 0; i < n; i++) {
        if ((st = ad_bed_step(bed, 1)) != AD_OK)
            return fail_bed(bed, st, "landing on the footpads");
        const double ke = ad_probe_kinetic_energy(p);
        if (ke < ke_prev) {
            AD_TRY(ad_probe_set_held(p, 1)); /* zeroes the velocities */
            AD_TRY(ad_probe_set_held(p, 0));
            ke_prev = 0.0;
        } else
            ke_prev = ke;
    }
    AD_TRY(ad_probe_set_held(p, 1));
    AD_TRY(ad_probe_mass_centre(p, &mass, &com1));
    r->landed_m = com0.z - com1.z;
    for (int k = 0; k < pt->legs; k++) {
        ad_vec3 x;
        ad_probe_body_pose(p, pt->anchor_body[k], &x, NULL);
        r->anchor_shift_m = fmax(r->anchor_shift_m, v3_norm(v3_sub(x, xa[k])));
        ad_probe_body_set_pose(p, pt->anchor_body[k], xa[k], qa[k]);
        ad_probe_joint_rebase(p, pt->anchor_joint[k]);
    }
    AD_TRY(ad_probe_set_held(p, 1)); /* the shapes to the bodies' poses */
    for (int k = 0; k < pt->legs; k++) {
        const int w = cp->shape[pt->anchor_shape[k]].wall;
        size_t gone = 0;
        AD_TRY(ad_bed_wall_set_enabled(bed, w, 1));
        if ((st = ad_bed_remove_overlapping(bed, w, bd->carve_tolerance * rf, &gone)) != AD_OK)
            return fail_bed(bed, st, "carving after landing");
        r->removed_landing += gone;
    }
    return AD_OK;
}

ad_status ad_probe_insert(ad_bed *bed, const ad_anchor_bed_def *bd, const ad_probe_def *pdef,
                          ad_probe **out, ad_insert_report *rep)
{
    if (!bed || !bd || !pdef || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_probe_insert: NULL argument");
    *out = NULL;
    AD_TRY(check(bd, pdef));
    ad_insert_report r;
    memset(&r, 0, sizeof r);
    const ad_vec3 c0 = pdef->centre_m;
    const double rf = dist_max(&bd->fine), rc = dist_max(&bd->coarse);
    const double zone_r = bd->fine_zone_radius_m > 0 ? bd->fine_zone_radius_m
                                                     : 2 * pdef->anchor_diameter_m + 6 * rf;
    const double beyond = bd->fine_zone_beyond_tip_m > 0 ? bd->fine_zone_beyond_tip_m : 4 * rf;
    const double top = c0.z; /* nominal surface: the fill height */
    const ad_vec3 lo = v3(c0.x - bd->half_width_m, c0.y - bd->half_width_m, top - bd->depth_m);
    const ad_vec3 hi = v3(c0.x + bd->half_width_m, c0.y + bd->half_width_m, top);

    /* container: base and four sides, open top */
    ad_wall_def w = ad_wall_def_default();
    w.type = AD_WALL_BOX;
    w.material = bd->wall_material;
    w.lo_m = lo;
    w.hi_m = v3(hi.x, hi.y, hi.z + 4 * bd->depth_m);
    w.faces_mask = 0x1f;
    ad_status st = ad_bed_add_wall(bed, &w, NULL);
    if (st != AD_OK)
        return fail_bed(bed, st, "container");
    AD_TRY(ad_bed_set_gravity(bed, bd->prep_gravity_m_s2));

    /* the probe first, held in place: the particles are packed and settle around its shapes
     * (the anchors are wished in place, and the grains lie against them) */
    ad_probe *p;
    AD_TRY(ad_probe_build(pdef, &p));
    if ((st = ad_probe_set_gravity(p, bd->prep_gravity_m_s2)) != AD_OK ||
        (st = ad_probe_attach(p, bed)) != AD_OK || (st = ad_probe_set_held(p, 1)) != AD_OK) {
        st = ad_fail(NULL, st, "probe insert: %s", ad_probe_errmsg(p));
        goto fail;
    }
    const ad_probe_couple *cp = ad_probe_couple_peek(p);
    const ad_probe_parts *pt = &cp->parts;

    ad_pack_def pk = ad_pack_def_default();
    pk.container = ad_region_box(lo, hi);
    pk.solid_fraction = bd->solid_fraction;
    pk.seed = bd->seed;
    pk.n_zones = pdef->legs + 1;
    for (int k = 0; k < pdef->legs; k++) {
        const ad_vec3 e = pt->anchor_entry_m[k], a = pt->anchor_axis[k];
        /* from 2 coarse radii above the surface to beyond the tip */
        const double up = 2 * rc / fmax(1e-9, -a.z);
        ad_zone_def *z = &pk.zones[k];
        z->region = ad_region_cylinder(v3_sub(e, v3_scale(a, up)), a, zone_r,
                                       up + pdef->anchor_depth_m + beyond);
        z->radius = bd->fine;
        z->material = bd->material;
    }
    pk.zones[pdef->legs].region.type = AD_REGION_ALL;
    pk.zones[pdef->legs].radius = bd->coarse;
    pk.zones[pdef->legs].material = bd->material;
    ad_pack_report prep;
    if ((st = ad_bed_pack(bed, &pk, &prep)) != AD_OK) {
        st = fail_bed(bed, st, "packing");
        goto fail;
    }
    for (int k = 0; k < pdef->legs; k++)
        r.fine_particles += (size_t)prep.inserted[k];
    r.coarse_particles = (size_t)prep.inserted[pdef->legs];
    if (bd->progress && bd->progress(0.3, "bed packed", bd->user)) {
        st = ad_fail(NULL, AD_ERR_CANCELLED, "probe insert: cancelled");
        goto fail;
    }
    ad_settle_def sd = ad_settle_def_default();
    sd.max_time_s = bd->settle_time_s;
    st = ad_bed_settle(bed, &sd, NULL);
    if (st != AD_OK && st != AD_ERR_NOT_CONVERGED) {
        st = fail_bed(bed, st, "settling the bed");
        goto fail;
    }
    if (bd->progress && bd->progress(0.6, "bed settled", bd->user)) {
        st = ad_fail(NULL, AD_ERR_CANCELLED, "probe insert: cancelled");
        goto fail;
    }
    if ((st = surface_height(bed, c0.x, c0.y, bd->half_width_m - 2 * rc, 2 * rc, &r.surface_z_m)) != AD_OK)
        goto fail;

    /* lower the probe onto the settled surface, gradually (a fiftieth of a fine radius per
     * 20 steps, so that the grains make room instead of being carved away), until a footpad
     * touches (a pressed probe would spring back once released) */
    {
        const double share = 1e-9;
        const double dz = 0.02 * rf, max_travel = 4 * rc;
        double moved = 0.0;
        for (;;) {
            double fmax_z = 0.0;
            for (int k = 0; k < pt->legs; k++) {
                ad_vec3 f;
                ad_probe_shape_load(p, pt->footpad_shape[k], &f, NULL);
                fmax_z = fmax(fmax_z, f.z);
            }
            if (fmax_z >= share || moved >= max_travel)
                break;
            if ((st = ad_probe_move(p, v3(0, 0, -dz))) != AD_OK || (st = ad_bed_step(bed, 20)) != AD_OK) {
                st = ad_fail(NULL, st, "probe insert: lowering the probe: %s", ad_last_error());
                goto fail;
            }
            moved += dz;
        }
        /* a step of dz into stiff grains (gypsum) presses them hard (Hertz: tens of N at
         * 40 µm), and the bonds would lock that preload in: bisect the height between the
         * last free position and the first touching one down to dz/128, ending at the
         * lowest height whose footpad force stays below a thousandth of the probe's weight
         * at prep gravity (at least 1e-6 N) */
        if (moved > 0) {
            double mass;
            ad_vec3 com;
            if ((st = ad_probe_mass_centre(p, &mass, &com)) != AD_OK)
                goto fail;
            const double cap = fmax(1e-6, 1e-3 * mass * v3_norm(bd->prep_gravity_m_s2));
            double step = 0.5 * dz, up_total = 0.0;
            for (int it = 0; it < 7; it++, step *= 0.5) {
                double fz = 0.0;
                for (int k = 0; k < pt->legs; k++) {
                    ad_vec3 f;
                    ad_probe_shape_load(p, pt->footpad_shape[k], &f, NULL);
                    fz = fmax(fz, f.z);
                }
                const double sgn = fz > cap ? 1.0 : -1.0; /* pressed: up; free: down */
                if ((st = ad_probe_move(p, v3(0, 0, sgn * step))) != AD_OK ||
                    (st = ad_bed_step(bed, 20)) != AD_OK) {
                    st = ad_fail(NULL, st, "probe insert: placing the probe: %s", ad_last_error());
                    goto fail;
                }
                up_total += sgn * step;
            }
            moved -= up_total;
        }
        r.lowered_m = moved;
    }
    for (int s = 0; s < cp->n_shape; s++) {
        int is_anchor = 0;
        for (int k = 0; k < pt->legs; k++)
            is_anchor |= s == pt->anchor_shape[k];
        size_t gone = 0;
        /* only grains pushed into a shape are removed, and those that settled against it keep
         * their contacts (removing every touching grain would leave each anchor in a tunnel
         * with no grain against it: no bearing until the probe has moved); a drilled hole of
         * clearance c removes the grains pushed into the anchor grown by c, so that the hole
         * widens continuously from the wished-in-place anchor at c = 0 */
        if (is_anchor)
            st = ad_bed_remove_within(bed, cp->shape[s].wall, bd->clearance_m, bd->carve_tolerance * rf, &gone);
        else
            st = ad_bed_remove_overlapping(bed, cp->shape[s].wall, bd->carve_tolerance * rf, &gone);
        if (st != AD_OK) {
            st = fail_bed(bed, st, "carving");
            goto fail;
        }
        r.removed += gone;
    }
    /* a short rest after the move, then the bonds */
    if ((st = step_time(bed, 0.25 * bd->settle_time_s)) != AD_OK) {
        st = fail_bed(bed, st, "settling after carving");
        goto fail;
    }
    if (bd->bond) {
        ad_bond_model_def bm = *bd->bond;
        if (bd->damaged_annulus_m > 0 && bd->damaged_strength_factor < 1) {
            for (int k = 0; k < pt->legs; k++) {
                if (bm.n_regions >= AD_MAX_BOND_REGIONS) {
                    st = ad_fail(NULL, AD_ERR_CAPACITY, "probe insert: no bond region left for the "
                                 "damaged annulus of anchor %d (at most %d)", k, AD_MAX_BOND_REGIONS);
                    goto fail;
                }
                ad_bond_region *g = &bm.regions[bm.n_regions++];
                const ad_vec3 a = pt->anchor_axis[k];
                const double up = 2 * rc;
                g->region = ad_region_cylinder(v3_sub(pt->anchor_entry_m[k], v3_scale(a, up)), a,
                                               0.5 * pdef->anchor_diameter_m + bd->clearance_m +
                                                   bd->damaged_annulus_m,
                                               up + pdef->anchor_depth_m + rf);
                g->strength_factor = bd->damaged_strength_factor;
                g->stiffness_factor = 1.0;
            }
        }
        for (int k = 0; k < pt->legs; k++) {
            const double f = bd->site_strength_factor[k];
            if (f == 0 || f == 1)
                continue;
            if (bm.n_regions >= AD_MAX_BOND_REGIONS) {
                st = ad_fail(NULL, AD_ERR_CAPACITY, "probe insert: no bond region left for the site "
                             "strength of anchor %d (at most %d)", k, AD_MAX_BOND_REGIONS);
                goto fail;
            }
            ad_bond_region *g = &bm.regions[bm.n_regions++];
            const ad_vec3 a = pt->anchor_axis[k];
            const double up = 4 * rc, radius = bd->site_radius_m > 0 ? bd->site_radius_m : zone_r;
            g->region = ad_region_cylinder(v3_sub(pt->anchor_entry_m[k], v3_scale(a, up)), a, radius,
                                           up + pdef->anchor_depth_m + radius);
            g->strength_factor = f;
            g->stiffness_factor = 1.0;
        }
        ad_bond_model *model;
        if ((st = ad_bond_model_create(&bm, &model)) != AD_OK)
            goto fail;
        ad_bond_report br;
        st = ad_bed_form_bonds(bed, model, &br);
        ad_bond_model_destroy(model);
        if (st != AD_OK) {
            st = fail_bed(bed, st, "bonding");
            goto fail;
        }
        r.bonds = br.bonds;
        /* the bonds' critical step may be below the step the loose bed ran at */
        const double dt_bond = 0.2 * br.critical_step_s;
        if (br.bonds && ad_bed_time_step(bed) > dt_bond && (st = ad_bed_set_time_step(bed, dt_bond)) != AD_OK) {
            st = fail_bed(bed, st, "time step for the bonded bed");
            goto fail;
        }
    }
    if (bd->progress && bd->progress(0.8, "bed bonded", bd->user)) {
        st = ad_fail(NULL, AD_ERR_CANCELLED, "probe insert: cancelled");
        goto fail;
    }
    /* rest at rest gravity for settle_time_s: held (the default: the bonded bed comes to rest
     * around the fixed probe, which a trial then releases at rest), or released
     * (rest_released: a probe under a real weight settles onto its footpads) */
    {
        const double t0 = ad_bed_time(bed);
        const ad_vec3 g = v3_norm(bd->rest_gravity_m_s2) > 0 ? bd->rest_gravity_m_s2 : bd->prep_gravity_m_s2;
        st = ad_bed_set_gravity(bed, g);
        if (st == AD_OK)
            st = ad_probe_set_gravity(p, g);
        /* rest_released: the first half of the rest is the landing on the footpads, the
           anchors out of the bed; they are then driven in, unloaded, where they were */
        const double rest_s = bd->rest_released ? 0.5 * bd->settle_time_s : bd->settle_time_s;
        if (st == AD_OK && bd->rest_released &&
            (st = land_on_footpads(bed, bd, p, g, 0.5 * bd->settle_time_s, rf, &r)) != AD_OK)
            goto fail;
        /* the anchors grow at rest gravity, held, so that no later change of gravity or of
           the probe's support undoes the grip */
        if (st == AD_OK && bd->anchor_prestrain > 0) {
            const size_t b0 = bonds_broken(bed);
            st = grow_anchors(bed, p, bd->anchor_prestrain, 0.05 * bd->settle_time_s, bd->rest_released);
            r.prestrain_bonds_broken = bonds_broken(bed) - b0;
            if (st != AD_OK) {
                st = fail_bed(bed, st, "anchor pre-strain");
                goto fail;
            }
        }
        if (st == AD_OK && bd->anchor_prestrain > 0) {
            /* the pressure on the anchors' tips pushes them out of their holes (docs/probe.md
               §10): released for half the rest, the probe finds its equilibrium against the
               anchors' grip, so that a trial does not start with it; then held again (unless
               rest_released) while the bed comes to rest around it */
            st = ad_probe_set_held(p, 0);
            if (st == AD_OK)
                st = step_time(bed, 0.5 * rest_s);
            if (st == AD_OK && !bd->rest_released)
                st = ad_probe_set_held(p, 1);
            if (st == AD_OK)
                st = step_time(bed, 0.5 * rest_s);
        } else {
            if (st == AD_OK && bd->rest_released)
                st = ad_probe_set_held(p, 0);
            if (st == AD_OK)
                st = step_time(bed, rest_s);
        }
        if (st != AD_OK) {
            st = fail_bed(bed, st, "settling bed and probe");
            goto fail;
        }
        r.settle_time_s = ad_bed_time(bed) - t0;
    }
    r.particles = ad_bed_count(bed);
    for (int k = 0; k < pt->legs; k++) {
        ad_vec3 f;
        ad_probe_shape_load(p, pt->footpad_shape[k], &f, NULL);
        r.footpad_force_N = v3_add(r.footpad_force_N, f);
        ad_probe_shape_load(p, pt->anchor_shape[k], &f, NULL);
        r.anchor_force_N = v3_add(r.anchor_force_N, f);
    }
    ad_probe_shape_load(p, pt->body_shape, &r.body_force_N, NULL);
    if (rep)
        *rep = r;
    *out = p;
    return AD_OK;
fail:
    ad_bed_set_step_hook(bed, NULL, NULL);
    ad_probe_destroy(p);
    return st;
}
