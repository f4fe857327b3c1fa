/* Uniaxial compression of a bonded cylinder (physics.md §7.2): specimen genesis in a mould,
 * bonding, relaxation, platen loading with a smooth speed ramp, stress–strain curve, UCS,
 * E50, inertial number, platen balance; CSV, plot and failure-pattern VTK writers. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "anchordem/calib.h"
#include "anchordem/record.h"
#include "calib/calib_internal.h"
#include "common/error.h"

#define UCS_PI 3.14159265358979323846

ad_material_def ad_calib_regolith(void)
{
    return (ad_material_def){.shear_modulus_Pa = 1e8, .poisson_ratio = 0.3, .density_kg_m3 = 2600};
}

ad_material_def ad_calib_steel(void)
{
    return (ad_material_def){.shear_modulus_Pa = 7.9e10, .poisson_ratio = 0.3, .density_kg_m3 = 7850};
}

ad_contact_def ad_calib_soil_contact(void)
{
    ad_contact_def c = ad_contact_def_default();
    c.restitution = 0.4;
    c.sliding_friction = 0.6;
    c.rolling_friction = 0.3;
    c.rolling_model = AD_ROLLING_C;
    return c;
}

ad_contact_def ad_calib_steel_contact(void)
{
    ad_contact_def c = ad_calib_soil_contact();
    c.sliding_friction = 0.5;
    c.rolling_friction = 0.05;
    return c;
}

ad_ucs_def ad_ucs_def_default(void)
{
    ad_ucs_def d;
    memset(&d, 0, sizeof d);
    d.diameter_m = 0.05;
    d.height_m = 0.10;
    d.radius = ad_radius_constant(0.002);
    d.solid_fraction = 0.58;
    d.seed = 1;
    ad_pack_def p = ad_pack_def_default();
    d.pack_growth_steps = p.growth_steps;
    d.pack_relax_steps = p.relax_steps;
    d.genesis_lid_speed_m_s = 0.02;
    d.genesis_rest_steps = 1000;
    /* virtual regolith and steel (domain.md §3.2) */
    d.particle = ad_calib_regolith();
    d.platen = ad_calib_steel();
    d.contact = ad_calib_soil_contact();
    d.platen_contact = ad_calib_steel_contact();
    /* ~100 kPa weak bonded soil seeds for 2 mm particles, λ = 1 (physics.md §8) */
    d.bond = ad_bond_model_def_default();
    d.bond.normal_stiffness_N_m3 = 5e9;
    d.bond.shear_stiffness_N_m3 = 2e9;
    d.bond.critical_normal_stress_Pa = 1e5;
    d.bond.critical_shear_stress_Pa = 1e5;
    d.bond.damping_ratio = 0.1;
    d.platen_speed_m_s = 0.01;
    d.ramp_strain = 5e-4;
    d.max_strain = 0.05;
    d.post_peak_fraction = 0.7;
    d.relax_max_time_s = 0.02;
    d.parallel_min_particles = ad_bed_def_default().parallel_min_particles;
    return d;
}

#define FINITE_POS(v) ((v) > 0 && isfinite(v))

static double radius_max(const ad_radius_dist *r)
{
    switch (r->type) {
    case AD_RADIUS_CONSTANT:
        return r->radius_m;
    case AD_RADIUS_DISCRETE: {
        double m = 0;
        for (int k = 0; k < r->n_discrete && k < AD_RADIUS_DISCRETE_MAX; k++)
            m = fmax(m, r->discrete_radius_m[k]);
        return m;
    }
    default:
        return r->max_m;
    }
}

static ad_status check_material(const char *name, const ad_material_def *m)
{
    if (!FINITE_POS(m->shear_modulus_Pa))
        return ad_fail(NULL, AD_ERR_INVALID, "ucs: %s.shear_modulus_Pa = %g Pa; must be > 0", name,
                       m->shear_modulus_Pa);
    if (!(m->poisson_ratio > -1 && m->poisson_ratio < 0.5))
        return ad_fail(NULL, AD_ERR_INVALID, "ucs: %s.poisson_ratio = %g; must be in (-1, 0.5)", name,
                       m->poisson_ratio);
    if (!FINITE_POS(m->density_kg_m3))
        return ad_fail(NULL, AD_ERR_INVALID, "ucs: %s.density_kg_m3 = %g kg/m^3; must be > 0", name,
                       m->density_kg_m3);
    return AD_OK;
}

static ad_status check_contact(const char *name, const ad_contact_def *c)
{
    if (!(c->restitution > 0 && c->restitution <= 1))
        return ad_fail(NULL, AD_ERR_INVALID, "ucs: %s.restitution = %g; must be in (0, 1]", name,
                       c->restitution);
    if (!(c->sliding_friction >= 0) || !isfinite(c->sliding_friction))
        return ad_fail(NULL, AD_ERR_INVALID, "ucs: %s.sliding_friction = %g; must be >= 0", name,
                       c->sliding_friction);
    if (!(c->rolling_friction >= 0) || !isfinite(c->rolling_friction))
        return ad_fail(NULL, AD_ERR_INVALID, "ucs: %s.rolling_friction = %g; must be >= 0", name,
                       c->rolling_friction);
    return AD_OK;
}

ad_status ad_ucs_check_def(const ad_ucs_def *d)
{
    if (!FINITE_POS(d->diameter_m))
        return ad_fail(NULL, AD_ERR_INVALID, "ucs: diameter_m = %g m; must be > 0", d->diameter_m);
    if (!FINITE_POS(d->height_m))
        return ad_fail(NULL, AD_ERR_INVALID, "ucs: height_m = %g m; must be > 0", d->height_m);
    const double rmax = radius_max(&d->radius);
    if (!FINITE_POS(rmax))
        return ad_fail(NULL, AD_ERR_INVALID, "ucs: radius: largest radius = %g m; must be > 0", rmax);
    if (d->diameter_m < 4 * rmax || d->height_m < 4 * rmax)
        return ad_fail(NULL, AD_ERR_INVALID,
                       "ucs: diameter_m = %g m, height_m = %g m; both must be >= 4 x the largest radius %g m",
                       d->diameter_m, d->height_m, rmax);
    if (!(d->solid_fraction > 0 && d->solid_fraction <= 0.62))
        return ad_fail(NULL, AD_ERR_INVALID, "ucs: solid_fraction = %g; must be in (0, 0.62]",
                       d->solid_fraction);
    if (d->pack_growth_steps <= 0)
        return ad_fail(NULL, AD_ERR_INVALID, "ucs: pack_growth_steps = %ld; must be > 0",
                       d->pack_growth_steps);
    if (d->pack_relax_steps < 0)
        return ad_fail(NULL, AD_ERR_INVALID, "ucs: pack_relax_steps = %ld; must be >= 0",
                       d->pack_relax_steps);
    if (!(d->genesis_pressure_Pa >= 0) || !isfinite(d->genesis_pressure_Pa))
        return ad_fail(NULL, AD_ERR_INVALID, "ucs: genesis_pressure_Pa = %g Pa; must be >= 0 (0 = auto)",
                       d->genesis_pressure_Pa);
    if (!FINITE_POS(d->genesis_lid_speed_m_s))
        return ad_fail(NULL, AD_ERR_INVALID, "ucs: genesis_lid_speed_m_s = %g m/s; must be > 0",
                       d->genesis_lid_speed_m_s);
    if (d->genesis_rest_steps < 0)
        return ad_fail(NULL, AD_ERR_INVALID, "ucs: genesis_rest_steps = %ld; must be >= 0",
                       d->genesis_rest_steps);
    AD_TRY(check_material("particle", &d->particle));
    AD_TRY(check_material("platen", &d->platen));
    AD_TRY(check_contact("contact", &d->contact));
    AD_TRY(check_contact("platen_contact", &d->platen_contact));
    if (d->frictionless_platens != 0 && d->frictionless_platens != 1)
        return ad_fail(NULL, AD_ERR_INVALID, "ucs: frictionless_platens = %d; must be 0 or 1",
                       d->frictionless_platens);
    if (!FINITE_POS(d->platen_speed_m_s))
        return ad_fail(NULL, AD_ERR_INVALID, "ucs: platen_speed_m_s = %g m/s; must be > 0",
                       d->platen_speed_m_s);
    if (!(d->ramp_strain >= 0 && d->ramp_strain <= 0.1))
        return ad_fail(NULL, AD_ERR_INVALID, "ucs: ramp_strain = %g; must be in [0, 0.1]", d->ramp_strain);
    if (!(d->max_strain > 0 && d->max_strain <= 0.5))
        return ad_fail(NULL, AD_ERR_INVALID, "ucs: max_strain = %g; must be in (0, 0.5]", d->max_strain);
    if (!(d->post_peak_fraction > 0 && d->post_peak_fraction < 1))
        return ad_fail(NULL, AD_ERR_INVALID, "ucs: post_peak_fraction = %g; must be in (0, 1)",
                       d->post_peak_fraction);
    if (!(d->unload_at_strain >= 0 && d->unload_at_strain < d->max_strain))
        return ad_fail(NULL, AD_ERR_INVALID,
                       "ucs: unload_at_strain = %g; must be 0 (off) or in (0, max_strain = %g)",
                       d->unload_at_strain, d->max_strain);
    if (!(d->gravity_m_s2 >= 0) || !isfinite(d->gravity_m_s2))
        return ad_fail(NULL, AD_ERR_INVALID, "ucs: gravity_m_s2 = %g m/s^2; must be >= 0", d->gravity_m_s2);
    if (!(d->sample_interval_s >= 0) || !isfinite(d->sample_interval_s))
        return ad_fail(NULL, AD_ERR_INVALID, "ucs: sample_interval_s = %g s; must be >= 0 (0 = auto)",
                       d->sample_interval_s);
    if (!(d->relax_max_time_s >= 0) || !isfinite(d->relax_max_time_s))
        return ad_fail(NULL, AD_ERR_INVALID, "ucs: relax_max_time_s = %g s; must be >= 0",
                       d->relax_max_time_s);
    if (!(d->time_step_s >= 0) || !isfinite(d->time_step_s))
        return ad_fail(NULL, AD_ERR_INVALID, "ucs: time_step_s = %g s; must be >= 0 (0 = auto)",
                       d->time_step_s);
    if (d->threads < 0)
        return ad_fail(NULL, AD_ERR_INVALID, "ucs: threads = %d; must be >= 0", d->threads);
    if (d->parallel_min_particles < 0)
        return ad_fail(NULL, AD_ERR_INVALID, "ucs: parallel_min_particles = %ld; must be >= 0",
                       d->parallel_min_particles);
    /* the bond model checks its own fields ("bond: …") */
    ad_bond_model *m = NULL;
    AD_TRY(ad_bond_model_create(&d->bond, &m));
    ad_bond_model_destroy(m);
    return AD_OK;
}

#define MOULD_WALL 0
#define BOTTOM_WALL 1
#define TOP_WALL 2

static ad_status add_disk(ad_bed *b, double z, double radius)
{
    ad_wall_def w = ad_wall_def_default();
    w.type = AD_WALL_DISK;
    w.material = 1;
    w.point_m = (ad_vec3){0, 0, z};
    w.normal = (ad_vec3){0, 0, 1};
    w.radius_m = radius;
    return ad_bed_add_wall(b, &w, NULL);
}

/* Top-platen pressure of the last step (compressive positive). */
static double lid_pressure(const ad_bed *b, double A0)
{
    ad_vec3 f, t;
    ad_bed_wall_load(b, TOP_WALL, &f, &t);
    return f.z / A0;
}

/* Specimen genesis after ad_bed_pack (physics.md §3.4, P&C 2004): the mould is put back
 * (side wall 0; bottom 1 and top 2, the later platens), then, frictionless, the lid moves
 * until the axial pressure reaches genesis_pressure_Pa — down onto a loose packing (the
 * packer leaves no overlaps, so a packed specimen starts below it), up off an over-full one —
 * so that the bonds lock in a small isotropic stress in a dense, frictionless-compacted
 * specimen; friction is then restored and the specimen rests in the mould. */
static ad_status genesis(ad_bed *b, const ad_ucs_def *d)
{
    const double A0 = 0.25 * UCS_PI * d->diameter_m * d->diameter_m;
    ad_wall_def w = ad_wall_def_default();
    w.type = AD_WALL_CYLINDER;
    w.material = 1;
    w.point_m = (ad_vec3){0, 0, 0};
    w.normal = (ad_vec3){0, 0, 1};
    w.radius_m = 0.5 * d->diameter_m;
    w.height_m = 2 * d->height_m; /* the lid moves inside it */
    AD_TRY(ad_bed_add_wall(b, &w, NULL));
    AD_TRY(add_disk(b, 0, d->diameter_m));
    AD_TRY(add_disk(b, d->height_m, d->diameter_m));
    AD_TRY(ad_bed_set_friction_scale(b, 0));
    const double p_target = d->genesis_pressure_Pa > 0
                                ? d->genesis_pressure_Pa
                                : 0.005 * fmin(d->bond.critical_normal_stress_Pa, d->bond.critical_shear_stress_Pa);
    const double dt = ad_bed_time_step(b);
    const long chunk = 10;
    AD_TRY(ad_bed_step(b, 1));
    /* over-full: rise until the pressure falls to the target */
    if (lid_pressure(b, A0) > p_target) {
        AD_TRY(ad_bed_wall_set_velocity(b, TOP_WALL, (ad_vec3){0, 0, d->genesis_lid_speed_m_s}));
        double lift = 0;
        while (lid_pressure(b, A0) > p_target && lift < 0.1 * d->height_m) {
            AD_TRY(ad_bed_step(b, chunk));
            lift += chunk * dt * d->genesis_lid_speed_m_s;
        }
    } else {
        /* loose: press down until the target holds for 20 chunks running (not a single
           grain's knock on the lid), at most a fifth of the height */
        AD_TRY(ad_bed_wall_set_velocity(b, TOP_WALL, (ad_vec3){0, 0, -d->genesis_lid_speed_m_s}));
        double drop = 0;
        int held = 0;
        while (held < 20 && drop < 0.2 * d->height_m) {
            AD_TRY(ad_bed_step(b, chunk));
            drop += chunk * dt * d->genesis_lid_speed_m_s;
            held = lid_pressure(b, A0) >= p_target ? held + 1 : 0;
        }
    }
    AD_TRY(ad_bed_wall_set_velocity(b, TOP_WALL, (ad_vec3){0, 0, 0}));
    AD_TRY(ad_bed_set_friction_scale(b, 1));
    AD_TRY(ad_bed_step(b, d->genesis_rest_steps));
    return AD_OK;
}

ad_status ad_ucs_pack(const ad_ucs_def *d, ad_bed **out, double *overlap)
{
    *out = NULL;
    ad_bed_def bd = ad_bed_def_default();
    bd.gravity_m_s2 = (ad_vec3){0, 0, -d->gravity_m_s2};
    bd.time_step_s = d->time_step_s;
    bd.threads = d->threads;
    bd.parallel_min_particles = d->parallel_min_particles;
    ad_bed *b = NULL;
    AD_TRY(ad_bed_create(&bd, &b));
    int soil = 0, steel = 0;
    ad_status st = ad_bed_add_material(b, &d->particle, &soil);
    if (st == AD_OK)
        st = ad_bed_add_material(b, &d->platen, &steel);
    if (st == AD_OK)
        st = ad_bed_set_contact(b, soil, soil, &d->contact);
    ad_contact_def pc = d->platen_contact;
    if (d->frictionless_platens)
        pc.sliding_friction = pc.rolling_friction = 0;
    if (st == AD_OK)
        st = ad_bed_set_contact(b, soil, steel, &pc);
    /* the mould: ad_bed_pack's temporary cylinder + two disks, removed when it returns */
    ad_pack_def p = ad_pack_def_default();
    p.container = ad_region_cylinder((ad_vec3){0, 0, 0}, (ad_vec3){0, 0, 1}, 0.5 * d->diameter_m, d->height_m);
    p.zones[0].region.type = AD_REGION_ALL;
    p.zones[0].radius = d->radius;
    p.zones[0].material = soil;
    p.solid_fraction = d->solid_fraction;
    p.seed = d->seed;
    p.growth_steps = d->pack_growth_steps;
    p.relax_steps = d->pack_relax_steps;
    ad_pack_report rep;
    if (st == AD_OK)
        st = ad_bed_pack(b, &p, &rep);
    if (overlap)
        *overlap = st == AD_OK ? rep.max_overlap_ratio : 0;
    if (st == AD_OK && ad_bed_count(b) == 0)
        st = ad_fail(NULL, AD_ERR_STATE, "ucs: packing placed no particle");
    if (st == AD_OK)
        st = genesis(b, d);
    if (st != AD_OK) {
        ad_bed_destroy(b);
        return st;
    }
    *out = b;
    return AD_OK;
}

/* ---- the curve ---- */
typedef struct curve {
    size_t n, cap;
    double *col[6]; /* time, strain, stress, F_top, F_bottom, broken */
} curve;

static int curve_push(curve *c, const double row[6])
{
    if (c->n == c->cap) {
        size_t cap = c->cap ? 2 * c->cap : 512;
        for (int k = 0; k < 6; k++) {
            double *q = realloc(c->col[k], cap * sizeof *q);
            if (!q)
                return -1;
            c->col[k] = q;
        }
        c->cap = cap;
    }
    for (int k = 0; k < 6; k++)
        c->col[k][c->n] = row[k];
    c->n++;
    return 0;
}

static void curve_free(curve *c)
{
    for (int k = 0; k < 6; k++)
        free(c->col[k]);
    memset(c, 0, sizeof *c);
}

/* Bonded relaxation: until the kinetic energy is that of the whole specimen moving at 1e-3
 * of the platen speed, or relax_max_time_s (not converging is not an error). */
static ad_status relax(ad_bed *b, const ad_ucs_def *d, double mass)
{
    if (d->relax_max_time_s <= 0)
        return AD_OK;
    ad_settle_def s = ad_settle_def_default();
    s.max_time_s = d->relax_max_time_s;
    s.min_time_s = 0;
    s.ke_relative = 0;
    s.ke_absolute_J = 0.5 * mass * pow(1e-3 * d->platen_speed_m_s, 2);
    s.check_interval_s = fmin(d->relax_max_time_s, 50 * ad_bed_time_step(b));
    ad_status st = ad_bed_settle(b, &s, NULL);
    return st == AD_ERR_NOT_CONVERGED ? AD_OK : st;
}

ad_status ad_ucs_load(ad_bed *b, const ad_ucs_def *d, ad_ucs_result *out)
{
    memset(out, 0, sizeof *out);
    curve cv;
    memset(&cv, 0, sizeof cv);
    ad_bond_model *model = NULL;
    ad_status st = ad_bond_model_create(&d->bond, &model);
    ad_bond_report brep;
    memset(&brep, 0, sizeof brep);
    if (st == AD_OK)
        st = ad_bed_form_bonds(b, model, &brep);
    ad_bond_model_destroy(model);
    /* auto time step: stiff bonds (gypsum) limit it more than the Rayleigh step does */
    if (st == AD_OK && d->time_step_s == 0) {
        const double lim = 0.8 * ad_bed_def_default().max_bond_step_fraction * brep.critical_step_s;
        if (ad_bed_time_step(b) > lim)
            st = ad_bed_set_time_step(b, lim);
    }
    if (st != AD_OK)
        goto fail;

    ad_particle_view v;
    ad_bed_view(b, &v);
    double mass = 0, rsum = 0;
    for (size_t i = 0; i < v.n; i++) {
        mass += v.mass[i];
        rsum += v.radius[i];
    }
    const size_t n_part = v.n;
    const double r_mean = rsum / (double)n_part;
    /* bonded in the mould; then the side wall goes and the specimen relaxes between the
     * platens (the mould's bottom and lid) */
    if ((st = ad_bed_wall_set_enabled(b, MOULD_WALL, 0)) != AD_OK || (st = relax(b, d, mass)) != AD_OK)
        goto fail;
    const int bottom = BOTTOM_WALL, top = TOP_WALL;
    ad_vec3 pb, pt0;
    ad_bed_wall_position(b, bottom, &pb);
    ad_bed_wall_position(b, top, &pt0);
    const double z_bottom = pb.z, z_top0 = pt0.z;
    const double H0 = z_top0 - z_bottom;
    const double A0 = 0.25 * UCS_PI * d->diameter_m * d->diameter_m;
    const double vp = d->platen_speed_m_s;
    const double dt = ad_bed_time_step(b);
    /* half-cosine ramp: the platen travels ramp_strain·H0 while the speed rises to v_p */
    const double t_ramp = 2.0 * d->ramp_strain * H0 / vp;
    const double t_sample = d->sample_interval_s > 0 ? d->sample_interval_s : 5e-5 * H0 / vp;
    long sample_steps = (long)llround(t_sample / dt);
    if (sample_steps < 1)
        sample_steps = 1;
    /* a generous bound on the loading time (the strain is prescribed) */
    const double t_limit = 2.0 * (d->max_strain * H0 / vp + 2 * t_ramp) + 10 * dt * (double)sample_steps;

    double t = 0, t_rev = -1, ftop_sum = 0, fbot_sum = 0, peak = -INFINITY, strain = 0;
    double speed_set = NAN;
    size_t i_peak = 0;
    long steps = 0, in_sample = 0;
    ad_ucs_stop stop = AD_UCS_STOP_MAX_STRAIN;
    for (;;) {
        /* downward platen speed at this step */
        double s;
        if (t_rev >= 0) {
            double x = t_ramp > 0 ? (t - t_rev) / t_ramp : 1.0;
            s = x < 1 ? vp * cos(UCS_PI * x) : -vp;
        } else {
            s = t < t_ramp ? vp * 0.5 * (1 - cos(UCS_PI * t / t_ramp)) : vp;
        }
        if (s != speed_set) {
            if ((st = ad_bed_wall_set_velocity(b, top, (ad_vec3){0, 0, -s})) != AD_OK)
                goto fail;
            speed_set = s;
        }
        if ((st = ad_bed_step(b, 1)) != AD_OK)
            goto fail;
        steps++;
        t += dt;
        ad_vec3 ft, fb, tq;
        ad_bed_wall_load(b, top, &ft, &tq);
        ad_bed_wall_load(b, bottom, &fb, &tq);
        ftop_sum += ft.z;  /* the specimen pushes the top platen up … */
        fbot_sum -= fb.z;  /* … and the bottom one down */
        if (++in_sample < sample_steps)
            continue;
        ad_vec3 pt;
        ad_bed_wall_position(b, top, &pt);
        strain = (z_top0 - pt.z) / H0;
        const double F_top = ftop_sum / (double)in_sample, F_bot = fbot_sum / (double)in_sample;
        const double sigma = (F_top + F_bot) / (2.0 * A0);
        ad_bond_counts bc;
        ad_bed_bond_counts(b, &bc);
        const double row[6] = {t, strain, sigma, F_top, F_bot, (double)(bc.broken_tension + bc.broken_shear)};
        if (curve_push(&cv, row)) {
            st = ad_fail(NULL, AD_ERR_NOMEM, "ucs: no memory for the curve");
            goto fail;
        }
        in_sample = 0;
        ftop_sum = fbot_sum = 0;
        if (sigma > peak) {
            peak = sigma;
            i_peak = cv.n - 1;
        }
        if (d->progress && d->progress(fmin(1.0, strain / d->max_strain), "ucs", d->user)) {
            st = ad_fail(NULL, AD_ERR_CANCELLED, "ucs: cancelled at strain %g", strain);
            goto fail;
        }
        if (d->unload_at_strain > 0) {
            if (t_rev < 0 && strain >= d->unload_at_strain)
                t_rev = t;
            if (t_rev >= 0 && strain <= 0) {
                stop = AD_UCS_STOP_UNLOADED;
                break;
            }
        } else if (cv.n - 1 > i_peak && peak > 0 && sigma < d->post_peak_fraction * peak &&
                   row[5] > 0 && strain > d->ramp_strain) {
            /* a drop counts as failure only with bonds broken and past the ramp (a relaxation
             * transient at the start is not a peak) */
            stop = AD_UCS_STOP_POST_PEAK;
            break;
        }
        if (strain >= d->max_strain || t > t_limit) {
            stop = AD_UCS_STOP_MAX_STRAIN;
            break;
        }
    }

    out->ucs_Pa = peak;
    out->strain_at_peak = cv.col[1][i_peak];
    /* E50: secant from the origin to the first point of the rising branch at 0.5 UCS */
    out->e50_Pa = NAN;
    {
        const double half = 0.5 * peak;
        double e0 = 0, s0 = 0;
        for (size_t k = 0; k <= i_peak; k++) {
            const double e1 = cv.col[1][k], s1 = cv.col[2][k];
            if (s1 >= half) {
                const double e50 = s1 > s0 ? e0 + (half - s0) * (e1 - e0) / (s1 - s0) : e1;
                if (e50 > 0)
                    out->e50_Pa = half / e50;
                break;
            }
            e0 = e1;
            s0 = s1;
        }
    }
    out->strain_rate_per_s = vp / H0;
    /* inertial number (GDR MiDi 2004): I = ε̇ d √(ρ_p/σ) at σ = UCS */
    out->inertial_number = peak > 0 ? out->strain_rate_per_s * 2 * r_mean * sqrt(d->particle.density_kg_m3 / peak) : NAN;
    {
        const double a = cv.col[3][i_peak], c = cv.col[4][i_peak];
        out->platen_imbalance = (a + c) > 0 ? fabs(a - c) / (0.5 * (a + c)) : NAN;
    }
    out->initial_height_m = H0;
    out->area_m2 = A0;
    out->mean_radius_m = r_mean;
    out->bulk_density_kg_m3 = mass / (A0 * H0);
    out->final_stress_Pa = cv.col[2][cv.n - 1];
    out->time_step_s = dt;
    out->steps = steps;
    out->particles = n_part;
    ad_bond_counts bc;
    ad_bed_bond_counts(b, &bc);
    out->bonds_formed = bc.formed;
    out->broken_tension = bc.broken_tension;
    out->broken_shear = bc.broken_shear;
    out->stop = stop;
    out->n = cv.n;
    out->time_s = cv.col[0];
    out->strain = cv.col[1];
    out->stress_Pa = cv.col[2];
    out->force_top_N = cv.col[3];
    out->force_bottom_N = cv.col[4];
    out->broken_bonds = cv.col[5];
    out->specimen = b;
    out->def = *d;
    return AD_OK;
fail:
    curve_free(&cv);
    ad_bed_destroy(b);
    memset(out, 0, sizeof *out);
    return st;
}

ad_status ad_ucs_run(const ad_ucs_def *def, ad_ucs_result *out)
{
    if (!out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_ucs_run: out is NULL");
    memset(out, 0, sizeof *out);
    if (!def)
        return ad_fail(NULL, AD_ERR_NULL, "ad_ucs_run: def is NULL");
    AD_TRY(ad_ucs_check_def(def));
    ad_bed *b = NULL;
    double overlap = 0;
    AD_TRY(ad_ucs_pack(def, &b, &overlap));
    AD_TRY(ad_ucs_load(b, def, out));
    out->pack_max_overlap_ratio = overlap;
    return AD_OK;
}

void ad_ucs_result_free(ad_ucs_result *r)
{
    if (!r)
        return;
    free(r->time_s);
    free(r->strain);
    free(r->stress_Pa);
    free(r->force_top_N);
    free(r->force_bottom_N);
    free(r->broken_bonds);
    ad_bed_destroy(r->specimen);
    memset(r, 0, sizeof *r);
}

/* ---- output ---- */
static const char *stop_name(ad_ucs_stop s)
{
    switch (s) {
    case AD_UCS_STOP_POST_PEAK:
        return "post_peak";
    case AD_UCS_STOP_MAX_STRAIN:
        return "max_strain";
    case AD_UCS_STOP_UNLOADED:
        return "unloaded";
    }
    return "unknown";
}

ad_status ad_ucs_write_csv(const ad_ucs_result *r, const char *path)
{
    if (!r || !path)
        return ad_fail(NULL, AD_ERR_NULL, "ad_ucs_write_csv: %s is NULL", r ? "path" : "result");
    if (r->n == 0 || !r->strain)
        return ad_fail(NULL, AD_ERR_STATE, "ad_ucs_write_csv: the result has no curve");
    static const char *const cols[] = {"time_s", "strain", "stress_Pa", "force_top_N", "force_bottom_N",
                                       "broken_bonds"};
    ad_csv *c = NULL;
    AD_TRY(ad_csv_create(path, cols, 6, &c));
    const ad_ucs_def *d = &r->def;
    char buf[96];
    ad_status st = AD_OK;
#define META(key, ...)                                     \
    do {                                                   \
        snprintf(buf, sizeof buf, __VA_ARGS__);            \
        if (st == AD_OK)                                   \
            st = ad_csv_meta(c, (key), buf);               \
    } while (0)
    META("source", "libanchordem ad_ucs_run (uniaxial compression, physics.md 7.2)");
    META("diameter_m", "%.6g", d->diameter_m);
    META("height_m", "%.6g", d->height_m);
    META("initial_height_m", "%.6g", r->initial_height_m);
    META("particles", "%zu", r->particles);
    META("mean_radius_m", "%.6g", r->mean_radius_m);
    META("max_radius_m", "%.6g", radius_max(&d->radius));
    META("bulk_density_kg_m3", "%.6g", r->bulk_density_kg_m3);
    META("seed", "%lu", d->seed);
    META("bond_seed", "%lu", d->bond.seed);
    META("platen_speed_m_s", "%.6g", d->platen_speed_m_s);
    META("strain_rate_per_s", "%.6g", r->strain_rate_per_s);
    META("ramp_strain", "%.6g", d->ramp_strain);
    META("platens", "%s", d->frictionless_platens ? "frictionless" : "steel with friction");
    META("gravity_m_s2", "%.6g", d->gravity_m_s2);
    META("bond_normal_stiffness_N_m3", "%.6g", d->bond.normal_stiffness_N_m3);
    META("bond_shear_stiffness_N_m3", "%.6g", d->bond.shear_stiffness_N_m3);
    META("bond_critical_normal_stress_Pa", "%.6g", d->bond.critical_normal_stress_Pa);
    META("bond_critical_shear_stress_Pa", "%.6g", d->bond.critical_shear_stress_Pa);
    META("time_step_s", "%.6g", r->time_step_s);
    META("ucs_Pa", "%.6g", r->ucs_Pa);
    META("e50_secant_Pa", "%.6g", r->e50_Pa);
    META("strain_at_peak", "%.6g", r->strain_at_peak);
    META("inertial_number", "%.3g", r->inertial_number);
    META("platen_imbalance_at_peak", "%.3g", r->platen_imbalance);
    META("bonds_formed", "%zu", r->bonds_formed);
    META("bonds_broken_tension", "%zu", r->broken_tension);
    META("bonds_broken_shear", "%zu", r->broken_shear);
    META("stop", "%s", stop_name(r->stop));
#undef META
    for (size_t k = 0; k < r->n && st == AD_OK; k++) {
        const double row[6] = {r->time_s[k], r->strain[k], r->stress_Pa[k], r->force_top_N[k],
                               r->force_bottom_N[k], r->broken_bonds[k]};
        st = ad_csv_row(c, row);
    }
    ad_status st2 = ad_csv_close(c);
    return st != AD_OK ? st : st2;
}

ad_status ad_ucs_plot(const char *csv_path, const char *png_path, int *rendered)
{
    const int ys[] = {2};
    return ad_plot_csv(csv_path, png_path, "Uniaxial compression: stress vs strain", 1, ys, 1, rendered);
}

ad_status ad_ucs_write_vtk(const ad_ucs_result *r, const char *dir, const char *basename)
{
    if (!r || !dir || !basename)
        return ad_fail(NULL, AD_ERR_NULL, "ad_ucs_write_vtk: an argument is NULL");
    if (!r->specimen)
        return ad_fail(NULL, AD_ERR_STATE, "ad_ucs_write_vtk: the result has no specimen");
    const size_t n = ad_bed_count(r->specimen);
    double *stressed = malloc((n ? n : 1) * sizeof *stressed);
    double *broken = malloc((n ? n : 1) * sizeof *broken);
    ad_vtk_series *s = NULL;
    ad_status st = (stressed && broken) ? AD_OK : ad_fail(NULL, AD_ERR_NOMEM, "ad_ucs_write_vtk: out of memory");
    if (st == AD_OK)
        st = ad_bed_bond_flags(r->specimen, stressed, broken, n);
    if (st == AD_OK)
        st = ad_vtk_series_create(dir, basename, &s);
    if (st == AD_OK)
        st = ad_vtk_series_add_scalar(s, "stressed", stressed, n);
    if (st == AD_OK)
        st = ad_vtk_series_add_scalar(s, "broken", broken, n);
    ad_particle_view v;
    if (st == AD_OK)
        st = ad_bed_view(r->specimen, &v);
    if (st == AD_OK)
        st = ad_vtk_series_write(s, &v);
    ad_vtk_series_destroy(s);
    free(stressed);
    free(broken);
    return st;
}
