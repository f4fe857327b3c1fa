/* Time step guard and the velocity-Verlet step loop (physics.md §4.1, §5.1). */
#include <math.h>
#include <stdlib.h>

#include "bed/bed_internal.h"
#include "bond/bonds.h"
#include "common/parallel.h"
#include "common/vec3.h"

double ad_bed_min_rayleigh(const ad_bed *b)
{
    double t = INFINITY;
    for (size_t i = 0; i < b->n; i++) {
        const ad_material_def *m = &b->mat_def[b->mat[i]];
        /* Rayleigh time step T_R = πR√(ρ/G)/(0.1631ν + 0.8766) (EDEM help) */
        double tr = AD_PI * b->r[i] * sqrt(m->density_kg_m3 / m->shear_modulus_Pa) /
                    (0.1631 * m->poisson_ratio + 0.8766);
        if (tr < t)
            t = tr;
    }
    return t;
}

static double rayleigh(ad_bed *b)
{
    if (b->tr_dirty) {
        b->t_rayleigh = ad_bed_min_rayleigh(b);
        b->tr_dirty = 0;
    }
    return b->t_rayleigh;
}

ad_status ad_bed_rayleigh_time_step(const ad_bed *b, double *t)
{
    if (!b || !t)
        return ad_fail(NULL, AD_ERR_NULL, "ad_bed_rayleigh_time_step: NULL argument");
    if (b->n == 0)
        return ad_fail((ad_errbuf *)&b->err, AD_ERR_STATE,
                       "bed: no particles, so no Rayleigh time step");
    *t = ad_bed_min_rayleigh(b);
    return AD_OK;
}

static ad_status guard(ad_bed *b, double dt)
{
    if (b->n == 0 || b->def.allow_unsafe_time_step)
        return AD_OK;
    if (b->bonds && b->bonds->n && dt > b->def.max_bond_step_fraction * b->bonds->critical_step)
        return ad_fail(&b->err, AD_ERR_TIMESTEP,
                       "bed: time step = %g s exceeds the bond guard %g x bond critical step %g s = %g s "
                       "(set allow_unsafe_time_step to override)",
                       dt, b->def.max_bond_step_fraction, b->bonds->critical_step,
                       b->def.max_bond_step_fraction * b->bonds->critical_step);
    double tr = rayleigh(b);
    double lim = b->def.max_rayleigh_fraction * tr;
    if (dt > lim)
        return ad_fail(&b->err, AD_ERR_TIMESTEP,
                       "bed: time step = %g s exceeds the guard %g x Rayleigh step %g s = %g s "
                       "(set allow_unsafe_time_step to override)",
                       dt, b->def.max_rayleigh_fraction, tr, lim);
    return AD_OK;
}

ad_status ad_bed_set_time_step(ad_bed *b, double dt)
{
    if (!b)
        return ad_fail(NULL, AD_ERR_NULL, "ad_bed_set_time_step: bed is NULL");
    if (!(dt > 0) || !isfinite(dt))
        return ad_fail(&b->err, AD_ERR_INVALID, "bed: time_step = %g s; must be > 0 and finite", dt);
    AD_TRY(guard(b, dt));
    b->dt = dt;
    b->dt_set = 1;
    b->forces_valid = 0;
    return AD_OK;
}

ad_status ad_bed_check_time_step(ad_bed *b)
{
    if (!b->dt_set) {
        if (b->n == 0)
            return ad_fail(&b->err, AD_ERR_STATE, "bed: no time step set and no particles to derive one");
        b->dt = b->def.auto_rayleigh_fraction * rayleigh(b);
        b->dt_set = 1;
    }
    return guard(b, b->dt);
}

double ad_bed_time_step(const ad_bed *b) { return b ? b->dt : 0.0; }
double ad_bed_time(const ad_bed *b) { return b ? b->time : 0.0; }

ad_status ad_bed_set_gravity(ad_bed *b, ad_vec3 g)
{
    if (!b)
        return ad_fail(NULL, AD_ERR_NULL, "ad_bed_set_gravity: bed is NULL");
    if (!v3_isfinite(g))
        return ad_fail(&b->err, AD_ERR_INVALID, "bed: gravity not finite");
    b->g = g;
    b->forces_valid = 0;
    return AD_OK;
}

ad_status ad_bed_set_threads(ad_bed *b, int threads)
{
    if (!b)
        return ad_fail(NULL, AD_ERR_NULL, "ad_bed_set_threads: bed is NULL");
    if (threads < 0 || threads > 1024)
        return ad_fail(&b->err, AD_ERR_INVALID, "bed: threads = %d; must be in 0..1024", threads);
    b->threads = threads;
    return AD_OK;
}

ad_status ad_bed_set_local_damping(ad_bed *b, double gamma)
{
    if (!b)
        return ad_fail(NULL, AD_ERR_NULL, "ad_bed_set_local_damping: bed is NULL");
    if (!(gamma >= 0 && gamma < 1))
        return ad_fail(&b->err, AD_ERR_INVALID, "bed: local damping = %g; must be in [0, 1)", gamma);
    b->local_damping = gamma;
    return AD_OK;
}

ad_status ad_bed_set_friction_scale(ad_bed *b, double f)
{
    if (!b)
        return ad_fail(NULL, AD_ERR_NULL, "ad_bed_set_friction_scale: bed is NULL");
    if (!(f >= 0) || !isfinite(f))
        return ad_fail(&b->err, AD_ERR_INVALID, "bed: friction scale = %g; must be >= 0", f);
    b->friction_scale = f;
    b->forces_valid = 0;
    return AD_OK;
}

static double min_radius(const ad_bed *b)
{
    double r = INFINITY;
    for (size_t i = 0; i < b->n; i++)
        r = fmin(r, b->r[i]);
    return r;
}

static ad_status bond_pairs(ad_bed *b);

static ad_status prepare(ad_bed *b)
{
    AD_TRY(ad_bed_check_time_step(b));
    if (b->skin == 0.0 || b->list_dirty)
        b->skin = b->def.skin_m > 0 ? b->def.skin_m : 0.5 * min_radius(b);
    size_t nblocks = (b->n + AD_BLOCK - 1) / AD_BLOCK;
    if (nblocks > b->wall_block_cap) {
        double *p = realloc(b->wall_block, nblocks * AD_MAX_WALLS * 6 * sizeof(double));
        if (!p)
            return ad_fail(&b->err, AD_ERR_NOMEM, "bed: no memory for wall loads");
        b->wall_block = p;
        b->wall_block_cap = nblocks;
    }
    if (b->n > b->wnear_cap) {
        uint8_t *p = realloc(b->wnear, b->n);
        if (!p)
            return ad_fail(&b->err, AD_ERR_NOMEM, "bed: no memory for wall flags");
        b->wnear = p;
        b->wnear_cap = b->n;
    }
    if (b->n > b->packed_cap) {
        /* 64-byte aligned, so each kin8 record is one cache line */
        size_t c = (b->n + 7) / 8 * 8;
        double *p4 = aligned_alloc(64, c * 4 * sizeof(double));
        double *k8 = aligned_alloc(64, c * 8 * sizeof(double));
        if (!p4 || !k8) {
            free(p4);
            free(k8);
            return ad_fail(&b->err, AD_ERR_NOMEM, "bed: no memory for packed particle data");
        }
        free(b->pos4);
        free(b->kin8);
        b->pos4 = p4;
        b->kin8 = k8;
        b->packed_cap = c;
    }
    if (!b->list_valid || b->list_dirty)
        AD_TRY(ad_bed_build_list(b, NULL));
    if (b->bonds && b->bonds->n_rows != b->n && ad_bonds_resize_rows(b->bonds, b->n))
        return ad_fail(&b->err, AD_ERR_NOMEM, "bed: no memory for the bond index");
    ad_bed_refresh_packed(b);
    ad_bed_refresh_wall_near(b);
    AD_TRY(bond_pairs(b));
    if (!b->forces_valid)
        ad_bed_compute_forces(b);
    return AD_OK;
}

/* The bonds' pair map for the current contact list (lib/bond/bonds.h), before a force
 * evaluation; a bond whose pair the list lacks (formed since the last filter) brings a
 * filter at the packed positions, which takes in every intact bonded pair. */
static ad_status bond_pairs(ad_bed *b)
{
    ad_bonds *bs = b->bonds;
    if (!bs || !bs->n || bs->map_gen == b->list_gen)
        return AD_OK;
    long orphans = ad_bonds_map(b);
    if (orphans > 0) {
        AD_TRY(ad_bed_filter_list(b));
        orphans = ad_bonds_map(b);
    }
    if (orphans < 0)
        return ad_fail(&b->err, AD_ERR_NOMEM, "bed: no memory for the bond pair map");
    if (orphans > 0)
        return ad_fail(&b->err, AD_ERR_STATE, "bed: %ld bonds have no pair in the contact list", orphans);
    return AD_OK;
}

static ad_status rebuild(ad_bed *b)
{
    if (b->def.sort_every_rebuilds > 0 && ++b->rebuilds_since_sort >= b->def.sort_every_rebuilds) {
        b->rebuilds_since_sort = 0;
        return ad_bed_sort_spatial(b); /* re-sorts and rebuilds with history */
    }
    return ad_bed_build_list(b, NULL);
}

/* Runs the step hook, if any. A failing hook's status is returned; if the hook left no
 * message on the bed, one naming the hook and the time is written. */
static ad_status call_hook(ad_bed *b)
{
    if (!b->hook)
        return AD_OK;
    const char saved = b->err.msg[0];
    b->err.msg[0] = '\0';
    b->in_hook = 1;
    const ad_status st = b->hook(b, b->hook_user);
    b->in_hook = 0;
    if (st == AD_OK) {
        if (!b->err.msg[0])
            b->err.msg[0] = saved;
        return AD_OK;
    }
    if (!b->err.msg[0])
        return ad_fail(&b->err, st, "bed: the step hook returned %s at t = %g s (step %ld)",
                       ad_status_name(st), b->time, b->steps);
    return st;
}

/* The opening half kick and drift on the packed state: v^{n+½} = v^n + Δt/2 F/m,
 * x^{n+1} = x^n + Δt v^{n+½}. Runs for the first step of a call (prepare has just filled the
 * packed state from the arrays), and for every step when a step hook runs between the force
 * pass and the drift; later steps without a hook run it fused into the previous step's force
 * pass, with the same operations in the same order, so the trajectory is the same either
 * way. Writes the largest squared displacements since the grid search and since the
 * contact-list filter. */
static void kick_drift_packed(ad_bed *b, double dt, double h, int nth, double *maxd2_out,
                              double *maxd2_in_out)
{
    const size_t n = b->n;
    double *restrict P4 = b->pos4, *restrict K8 = b->kin8;
    const double *restrict FX = b->fx, *restrict FY = b->fy, *restrict FZ = b->fz;
    const double *restrict TX = b->tx, *restrict TY = b->ty, *restrict TZ = b->tz;
    const double *restrict IM = b->inv_m, *restrict II = b->inv_inertia;
    const double *restrict X0 = b->x0, *restrict Y0 = b->y0, *restrict Z0 = b->z0;
    const double *restrict X1 = b->x1, *restrict Y1 = b->y1, *restrict Z1 = b->z1;
    double maxd2 = 0.0, maxd2_in = 0.0;
#pragma omp parallel for schedule(static) num_threads(nth) reduction(max : maxd2, maxd2_in) if (n >= b->par_min)
    for (size_t i = 0; i < n; i++) {
        double *p4 = P4 + 4 * i, *k8 = K8 + 8 * i;
        const double im = IM[i], ii = II[i];
        k8[0] += h * FX[i] * im;
        k8[1] += h * FY[i] * im;
        k8[2] += h * FZ[i] * im;
        k8[4] += h * TX[i] * ii;
        k8[5] += h * TY[i] * ii;
        k8[6] += h * TZ[i] * ii;
        p4[0] += dt * k8[0];
        p4[1] += dt * k8[1];
        p4[2] += dt * k8[2];
        const double dx = p4[0] - X0[i], dy = p4[1] - Y0[i], dz = p4[2] - Z0[i];
        const double d2 = dx * dx + dy * dy + dz * dz;
        maxd2 = d2 > maxd2 ? d2 : maxd2;
        const double ex = p4[0] - X1[i], ey = p4[1] - Y1[i], ez = p4[2] - Z1[i];
        const double e2 = ex * ex + ey * ey + ez * ez;
        maxd2_in = e2 > maxd2_in ? e2 : maxd2_in;
    }
    *maxd2_out = maxd2;
    *maxd2_in_out = maxd2_in;
}

ad_status ad_bed_step(ad_bed *b, long n_steps)
{
    if (!b)
        return ad_fail(NULL, AD_ERR_NULL, "ad_bed_step: bed is NULL");
    if (n_steps < 0)
        return ad_fail(&b->err, AD_ERR_INVALID, "bed: n_steps = %ld; must be >= 0", n_steps);
    if (b->failed)
        return ad_fail(&b->err, AD_ERR_DIVERGED, "bed: an earlier step diverged; the bed is unusable");
    if (b->in_hook)
        return ad_fail(&b->err, AD_ERR_STATE, "ad_bed_step: called from inside the step hook");
    if (b->n == 0) {
        for (long s = 0; s < n_steps; s++) {
            AD_TRY(call_hook(b));
            b->time += b->dt;
        }
        return AD_OK;
    }
    AD_TRY(prepare(b));
    const double dt = b->dt, h = 0.5 * dt;
    const double half_skin = 0.5 * b->skin;
    const int nth = ad_threads(b->threads);
    const int hooked = b->hook != NULL;
    double maxd2 = 0.0, maxd2_in = 0.0;
    for (long s = 0; s < n_steps; s++) {
        if (hooked) {
            /* the state is (x^n, v^n) at t_n (in the packed arrays after the first step);
             * the wall loads are those of the last force evaluation, at t_n */
            const ad_status hs = call_hook(b);
            if (hs != AD_OK) {
                if (s > 0)
                    ad_bed_sync_from_packed(b);
                return hs;
            }
        }
        if (s == 0 || hooked)
            kick_drift_packed(b, dt, h, nth, &maxd2, &maxd2_in);
        double wall_step = 0.0;
        for (int k = 0; k < b->n_wall; k++) {
            ad_wall *w = &b->wall[k];
            if (w->def.type == AD_WALL_SHAPE)
                continue; /* shapes move only through ad_bed_shape_set_pose */
            ad_vec3 dv = v3_scale(w->def.velocity_m_s, dt);
            w->point = v3_add(w->point, dv);
            w->lo = v3_add(w->lo, dv);
            w->hi = v3_add(w->hi, dv);
            wall_step = fmax(wall_step, v3_norm(dv));
        }
        b->wall_drift += wall_step;
        b->time += dt;
        b->steps++;
        /* NaN compares false: a non-finite displacement forces a rebuild, caught below */
        const double reach = half_skin - b->growth_since_build;
        if (!(maxd2 <= reach * reach) || reach <= 0.0) {
            ad_bed_sync_from_packed(b);
            ad_status st = rebuild(b);
            if (st != AD_OK)
                return st;
            ad_bed_refresh_packed(b); /* a rebuild may re-sort */
            ad_bed_refresh_wall_near(b);
        } else {
            /* the contact list: refiltered from the Verlet list when a particle has moved
             * half the inner skin since the last filter */
            const double reach_in =
                0.5 * ad_bed_inner_skin(b) - (b->growth_since_build - b->growth_at_inner);
            if (!(maxd2_in <= reach_in * reach_in) || reach_in <= 0.0) {
                ad_status st = ad_bed_refilter_list(b);
                if (st != AD_OK) {
                    ad_bed_sync_from_packed(b);
                    return st;
                }
            }
            if (b->wall_drift + b->growth_since_build >= half_skin)
                ad_bed_refresh_wall_near(b);
        }
        {
            const ad_status st = bond_pairs(b);
            if (st != AD_OK) {
                ad_bed_sync_from_packed(b);
                return st;
            }
        }
        /* forces at x^{n+1}, fused with the second half kick v^{n+1} = v^{n+½} + Δt/2 F^{n+1}/m
         * and, unless this is the last step, the next step's half kick and drift */
        const int bad = ad_bed_forces_kick(b, h, s + 1 < n_steps && !hooked ? &maxd2 : NULL, &maxd2_in);
        if (bad) {
            ad_bed_sync_from_packed(b);
            b->failed = 1;
            size_t first = 0;
            for (size_t i = 0; i < b->n; i++)
                if (!isfinite(b->x[i] + b->y[i] + b->z[i] + b->vx[i] + b->vy[i] + b->vz[i] +
                              b->wx[i] + b->wy[i] + b->wz[i])) {
                    first = i;
                    break;
                }
            return ad_fail(&b->err, AD_ERR_DIVERGED,
                           "bed: particle id %lld became non-finite at t = %g s (step %ld); "
                           "time step %g s may be too large for the loads",
                           (long long)b->id[first], b->time, b->steps, dt);
        }
    }
    ad_bed_sync_from_packed(b);
    return AD_OK;
}
