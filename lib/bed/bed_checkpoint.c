/* The bed's part of a checkpoint (docs/checkpoints.md): settings and clock, materials and
 * contact parameters, walls and shapes with their motion state and meshes, every
 * per-particle array, and both levels of the neighbour list (the Verlet list of the skin and
 * the contact list filtered from it, with its contact history and the inner skin's state), so
 * that a bed read back continues bit-identically: the next refilter and rebuild happen at the
 * same steps and give the same pairs in the same order as without the checkpoint. The bonds
 * are the bond module's (lib/bond/bond_checkpoint.c).
 *
 * Each struct is described once (io_* functions) for both directions. Reading rebuilds
 * what has a public constructor through it (the def, materials, contacts, walls, shapes,
 * meshes: their validation comes free), then overwrites the evolving state; the arrays are
 * checked value by value, so a malformed file is AD_ERR_FORMAT, never an out-of-range
 * index later. Not saved: scratch (the neighbour grid, the packed arrays, wall-near flags,
 * the spare list) and the step hook (a function pointer: the caller re-installs it). */
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bed/bed_internal.h"
#include "bed/mesh.h"
#include "bond/bonds.h"
#include "common/quat.h"
#include "common/vec3.h"
#include "record/checkpoint_io.h"

/* Bytes one particle, one list pair and one wall take at least in their sections. */
#define PARTICLE_BYTES (23 * 8 + 4 + 4 + 8 + 1 + 3 * 8 + AD_WALL_SLOTS * 4 + AD_WALL_SLOTS * 6 * 8 + 3 * 8)
#define PAIR_BYTES (4 + 1 + 3 * 8 + 6 * 8)
#define CAND_PAIR_BYTES 4 /* a Verlet-list pair: its partner */
#define WALL_BYTES 200
/* Coordinates beyond this are refused (the neighbour grid refuses 1e12 m too). */
#define MAX_COORD 1e12

static int finite3(ad_vec3 v) { return isfinite(v.x) && isfinite(v.y) && isfinite(v.z); }

static int all_finite(const double *a, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (!isfinite(a[i]))
            return 0;
    return 1;
}

static int is_flag(int v) { return v == 0 || v == 1; }

/* ---- core: def, materials, contact parameters, clock and settings ---- */
static void io_def(ad_ck *c, ad_bed_def *d)
{
    ad_ck_vec3(c, &d->gravity_m_s2);
    ad_ck_f64(c, &d->time_step_s);
    ad_ck_f64(c, &d->auto_rayleigh_fraction);
    ad_ck_f64(c, &d->max_rayleigh_fraction);
    ad_ck_f64(c, &d->max_bond_step_fraction);
    ad_ck_int(c, &d->allow_unsafe_time_step);
    ad_ck_f64(c, &d->skin_m);
    ad_ck_int(c, &d->threads);
    ad_ck_long(c, &d->parallel_min_particles);
    ad_ck_int(c, &d->sort_every_rebuilds);
}

static void io_material(ad_ck *c, ad_material_def *m)
{
    ad_ck_f64(c, &m->shear_modulus_Pa);
    ad_ck_f64(c, &m->poisson_ratio);
    ad_ck_f64(c, &m->density_kg_m3);
}

static void io_contact(ad_ck *c, ad_contact_def *d)
{
    ad_ck_f64(c, &d->restitution);
    ad_ck_f64(c, &d->sliding_friction);
    ad_ck_f64(c, &d->rolling_friction);
    ad_ck_enum(c, d->rolling_model);
    ad_ck_f64(c, &d->rolling_damping_ratio);
    ad_ck_int(c, &d->clamp_attractive_normal);
}

/* The clock and settings that evolve (applied to a bed made from its def). */
static void io_clock(ad_ck *c, ad_bed *b)
{
    ad_ck_vec3(c, &b->g);
    ad_ck_f64(c, &b->dt);
    ad_ck_int(c, &b->dt_set);
    ad_ck_f64(c, &b->skin);
    ad_ck_f64(c, &b->time);
    ad_ck_long(c, &b->steps);
    ad_ck_int(c, &b->threads);
    ad_ck_size(c, &b->par_min);
    ad_ck_f64(c, &b->friction_scale);
    ad_ck_f64(c, &b->local_damping);
    ad_ck_int(c, &b->has_fext);
    ad_ck_i64(c, &b->next_id);
    ad_ck_f64(c, &b->t_rayleigh);
    ad_ck_int(c, &b->tr_dirty);
    ad_ck_int(c, &b->forces_valid);
    ad_ck_int(c, &b->list_valid);
    ad_ck_int(c, &b->list_dirty);
    ad_ck_f64(c, &b->growth_since_build);
    ad_ck_long(c, &b->rebuilds);
    ad_ck_int(c, &b->rebuilds_since_sort);
    ad_ck_f64(c, &b->wall_drift);
    /* the contact list's inner skin (neighbour.c): its fraction of the skin, and the growth
     * and step count at the last filter */
    ad_ck_f64(c, &b->inner_frac);
    ad_ck_f64(c, &b->growth_at_inner);
    ad_ck_long(c, &b->inner_step);
}

static void check_clock(ad_ck *c, const ad_bed *b)
{
    ad_ck_expect(c, finite3(b->g), "gravity not finite");
    ad_ck_expect(c, isfinite(b->dt) && b->dt >= 0 && is_flag(b->dt_set) && (!b->dt_set || b->dt > 0),
                 "time step %g s (set %d); must be > 0 once set", b->dt, b->dt_set);
    ad_ck_expect(c, isfinite(b->skin) && b->skin >= 0, "skin = %g m; must be >= 0", b->skin);
    ad_ck_expect(c, isfinite(b->time), "time not finite");
    ad_ck_expect(c, b->steps >= 0 && b->rebuilds >= 0 && b->rebuilds_since_sort >= 0,
                 "negative step or rebuild count");
    ad_ck_expect(c, b->threads >= 0 && b->threads <= 1024, "threads = %d; must be in 0..1024", b->threads);
    ad_ck_expect(c, b->par_min <= (size_t)LONG_MAX, "parallel_min_particles out of range");
    ad_ck_expect(c, isfinite(b->friction_scale) && b->friction_scale >= 0,
                 "friction scale = %g; must be >= 0", b->friction_scale);
    ad_ck_expect(c, b->local_damping >= 0 && b->local_damping < 1, "local damping = %g; must be in [0, 1)",
                 b->local_damping);
    ad_ck_expect(c, b->next_id >= 0, "next particle id = %lld; must be >= 0", (long long)b->next_id);
    ad_ck_expect(c, !isnan(b->t_rayleigh) && b->t_rayleigh >= 0, "Rayleigh step = %g s; must be >= 0",
                 b->t_rayleigh); /* 0 until first computed, +inf for a bed without particles */
    ad_ck_expect(c, is_flag(b->has_fext) && is_flag(b->tr_dirty) && is_flag(b->forces_valid) &&
                        is_flag(b->list_valid) && is_flag(b->list_dirty),
                 "a flag is neither 0 nor 1");
    ad_ck_expect(c, isfinite(b->growth_since_build) && b->growth_since_build >= 0 &&
                        isfinite(b->wall_drift) && b->wall_drift >= 0,
                 "growth or wall travel not finite and >= 0");
    ad_ck_expect(c, b->inner_frac >= 1.0 / 32.0 && b->inner_frac <= 1.0,
                 "inner skin fraction = %g; must be in [1/32, 1]", b->inner_frac);
    ad_ck_expect(c, b->growth_at_inner >= 0 && b->growth_at_inner <= b->growth_since_build && b->inner_step >= 0,
                 "growth at the last filter (%g m) not in [0, growth since the build] or negative filter step",
                 b->growth_at_inner);
}

static void write_core(ad_ck *c, ad_bed *b)
{
    ad_ck_begin(c, AD_CK_BED_CORE, AD_CK_REQUIRED, "bed core");
    io_def(c, &b->def);
    ad_ck_int(c, &b->n_mat);
    for (int k = 0; k < b->n_mat; k++)
        io_material(c, &b->mat_def[k]);
    for (int i = 0; i < b->n_mat; i++) /* symmetric: the upper triangle */
        for (int j = i; j < b->n_mat; j++)
            io_contact(c, &b->contact[i][j]);
    io_clock(c, b);
    ad_ck_end(c);
}

/* Reads the core section into a new bed (*out), materials and contacts set. */
static void read_core(ad_ck *c, ad_bed **out)
{
    if (!ad_ck_enter(c, AD_CK_BED_CORE, 1, "bed core"))
        return;
    ad_bed_def d = ad_bed_def_default();
    io_def(c, &d);
    if (!ad_ck_ok(c))
        return;
    ad_bed *b = NULL;
    if (ad_bed_create(&d, &b) != AD_OK) {
        ad_ck_expect(c, 0, "%s", ad_last_error());
        return;
    }
    *out = b;
    int n_mat = 0;
    ad_ck_int(c, &n_mat);
    if (!ad_ck_expect(c, n_mat >= 0 && n_mat <= AD_MAX_MATERIALS, "%d materials; must be in 0..%d", n_mat,
                      AD_MAX_MATERIALS))
        return;
    for (int k = 0; k < n_mat && ad_ck_ok(c); k++) {
        ad_material_def m = ad_material_def_default();
        io_material(c, &m);
        if (ad_ck_ok(c) && ad_bed_add_material(b, &m, NULL) != AD_OK)
            ad_ck_expect(c, 0, "material %d: %s", k, ad_bed_errmsg(b));
    }
    for (int i = 0; i < n_mat; i++)
        for (int j = i; j < n_mat && ad_ck_ok(c); j++) {
            ad_contact_def cd = ad_contact_def_default();
            io_contact(c, &cd);
            if (ad_ck_ok(c) && ad_bed_set_contact(b, i, j, &cd) != AD_OK)
                ad_ck_expect(c, 0, "contact (%d, %d): %s", i, j, ad_bed_errmsg(b));
        }
    io_clock(c, b);
    check_clock(c, b);
    ad_ck_expect(c, b->failed == 0, "the bed is marked failed");
    ad_ck_leave(c);
}

/* ---- walls and shapes ---- */
static void io_wall_def(ad_ck *c, ad_wall_def *d)
{
    ad_ck_enum(c, d->type);
    ad_ck_int(c, &d->material);
    ad_ck_vec3(c, &d->point_m);
    ad_ck_vec3(c, &d->normal);
    ad_ck_vec3(c, &d->lo_m);
    ad_ck_vec3(c, &d->hi_m);
    uint32_t mask = d->faces_mask;
    ad_ck_u32(c, &mask);
    d->faces_mask = mask;
    ad_ck_f64(c, &d->radius_m);
    ad_ck_f64(c, &d->radius2_m);
    ad_ck_f64(c, &d->height_m);
    ad_ck_vec3(c, &d->velocity_m_s);
    ad_ck_f64(c, &d->spin_rad_s);
}

static void io_wall_state(ad_ck *c, ad_wall *w)
{
    ad_ck_vec3(c, &w->point);
    ad_ck_vec3(c, &w->axis);
    ad_ck_vec3(c, &w->lo);
    ad_ck_vec3(c, &w->hi);
    ad_ck_int(c, &w->enabled);
    ad_ck_vec3(c, &w->force);
    ad_ck_vec3(c, &w->torque);
}

static void io_shape_pose(ad_ck *c, ad_shape *s)
{
    ad_ck_quat(c, &s->q);
    ad_ck_f64v(c, s->rot, 9);
    ad_ck_vec3(c, &s->velocity);
    ad_ck_vec3(c, &s->omega);
}

static void write_walls(ad_ck *c, ad_bed *b)
{
    ad_ck_begin(c, AD_CK_BED_WALLS, AD_CK_REQUIRED, "bed walls");
    size_t n_wall = (size_t)b->n_wall;
    ad_ck_count(c, &n_wall, WALL_BYTES, AD_MAX_WALLS, "wall count");
    for (int k = 0; k < b->n_wall; k++) {
        ad_wall *w = &b->wall[k];
        io_wall_def(c, &w->def);
        io_wall_state(c, w);
        if (w->def.type != AD_WALL_SHAPE)
            continue;
        ad_ck_shape_def(c, &w->shape.def);
        io_shape_pose(c, &w->shape);
        if (w->shape.def.type == AD_SHAPE_MESH) {
            ad_mesh *m = w->shape.mesh;
            ad_ck_count(c, &m->n_vertices, 24, UINT32_MAX, "mesh vertex count");
            ad_ck_f64v(c, m->vertex, 3 * m->n_vertices);
            ad_ck_count(c, &m->n_triangles, 12, SIZE_MAX / 96, "mesh triangle count");
            ad_ck_u32v(c, m->tri, 3 * m->n_triangles);
        }
    }
    ad_ck_end(c);
}

/* A mesh from its section: vertex and triangle arrays, validated by ad_mesh_create. */
static ad_mesh *read_mesh(ad_ck *c, int wall)
{
    size_t nv = 0, nt = 0;
    ad_ck_count(c, &nv, 24, UINT32_MAX, "mesh vertex count");
    double *v = ad_ck_ok(c) ? malloc((nv ? nv : 1) * 3 * sizeof *v) : NULL;
    if (ad_ck_ok(c) && !v) {
        ad_ck_fail(c, AD_ERR_NOMEM, "no memory for a mesh of %zu vertices", nv);
        return NULL;
    }
    if (v)
        ad_ck_f64v(c, v, 3 * nv);
    ad_ck_count(c, &nt, 12, SIZE_MAX / 96, "mesh triangle count");
    uint32_t *t = ad_ck_ok(c) ? malloc((nt ? nt : 1) * 3 * sizeof *t) : NULL;
    if (ad_ck_ok(c) && !t)
        ad_ck_fail(c, AD_ERR_NOMEM, "no memory for a mesh of %zu triangles", nt);
    if (t)
        ad_ck_u32v(c, t, 3 * nt);
    ad_mesh *m = NULL;
    if (ad_ck_ok(c) && ad_mesh_create(v, nv, t, nt, &m) != AD_OK)
        ad_ck_expect(c, 0, "wall %d: %s", wall, ad_last_error());
    free(v);
    free(t);
    return m;
}

static void read_walls(ad_ck *c, ad_bed *b)
{
    if (!ad_ck_enter(c, AD_CK_BED_WALLS, 1, "bed walls"))
        return;
    size_t n_wall = 0;
    ad_ck_count(c, &n_wall, WALL_BYTES, AD_MAX_WALLS, "wall count");
    for (size_t k = 0; k < n_wall && ad_ck_ok(c); k++) {
        ad_wall w;
        memset(&w, 0, sizeof w);
        io_wall_def(c, &w.def);
        io_wall_state(c, &w);
        if (!ad_ck_ok(c))
            return;
        int id = -1;
        if (w.def.type != AD_WALL_SHAPE) {
            if (ad_bed_add_wall(b, &w.def, &id) != AD_OK) {
                ad_ck_expect(c, 0, "wall %zu: %s", k, ad_bed_errmsg(b));
                return;
            }
        } else {
            ad_shape_def sd = ad_shape_def_default();
            ad_ck_shape_def(c, &sd);
            io_shape_pose(c, &w.shape);
            ad_mesh *m = NULL;
            if (ad_ck_ok(c) && sd.type == AD_SHAPE_MESH)
                sd.mesh = m = read_mesh(c, (int)k);
            if (!ad_ck_ok(c))
                return;
            /* the saved pose passed the same quaternion check when it was set */
            const ad_status st = ad_bed_add_shape(b, &sd, w.point, w.shape.q, &id);
            ad_mesh_destroy(m); /* the bed keeps its own copy */
            if (st != AD_OK) {
                ad_ck_expect(c, 0, "wall %zu (shape): %s", k, ad_bed_errmsg(b));
                return;
            }
            ad_shape *s = &b->wall[id].shape;
            ad_ck_expect(c, all_finite(w.shape.rot, 9) && finite3(w.shape.velocity) && finite3(w.shape.omega),
                         "wall %zu: shape pose not finite", k);
            ad_ck_expect(c, w.def.material == sd.material, "wall %zu: shape material %d differs from the wall's %d",
                         k, sd.material, w.def.material);
            /* the pose exactly as saved (ad_bed_add_shape renormalises the quaternion) */
            s->q = w.shape.q;
            memcpy(s->rot, w.shape.rot, sizeof s->rot);
            s->velocity = w.shape.velocity;
            s->omega = w.shape.omega;
        }
        ad_wall *dst = &b->wall[id];
        ad_ck_expect(c, finite3(w.point) && finite3(w.axis) && finite3(w.lo) && finite3(w.hi) &&
                            finite3(w.force) && finite3(w.torque) && is_flag(w.enabled),
                     "wall %zu: position or load not finite", k);
        dst->def = w.def;
        dst->point = w.point;
        dst->axis = w.axis;
        dst->lo = w.lo;
        dst->hi = w.hi;
        dst->enabled = w.enabled;
        dst->force = w.force;
        dst->torque = w.torque;
    }
    ad_ck_leave(c);
}

/* ---- particles ---- */
static void io_particles(ad_ck *c, ad_bed *b)
{
    const size_t n = b->n;
    double *const dbl[] = {b->x,  b->y,  b->z,  b->vx, b->vy, b->vz, b->wx,      b->wy,
                           b->wz, b->fx, b->fy, b->fz, b->tx, b->ty, b->tz,      b->r,
                           b->m,  b->inv_m, b->inertia, b->inv_inertia, b->x0, b->y0, b->z0};
    for (size_t k = 0; k < sizeof dbl / sizeof dbl[0]; k++)
        ad_ck_f64v(c, dbl[k], n);
    ad_ck_i32v(c, b->mat, n);
    ad_ck_i32v(c, b->zone, n);
    ad_ck_i64v(c, b->id, n);
    ad_ck_u8v(c, b->fixed, n);
    ad_ck_f64v(c, b->fext, 3 * n);
    ad_ck_i32v(c, b->wkey, AD_WALL_SLOTS * n);
    ad_ck_f64v(c, b->whist, AD_WALL_SLOTS * 6 * n);
    double *const at_filter[] = {b->x1, b->y1, b->z1}; /* positions at the last contact-list filter */
    for (size_t k = 0; k < 3; k++)
        ad_ck_f64v(c, at_filter[k], n);
}

static void write_particles(ad_ck *c, ad_bed *b)
{
    ad_ck_begin(c, AD_CK_BED_PARTICLES, AD_CK_REQUIRED, "bed particles");
    ad_ck_count(c, &b->n, PARTICLE_BYTES, INT32_MAX - 1, "particle count");
    io_particles(c, b);
    ad_ck_end(c);
}

static void check_particles(ad_ck *c, const ad_bed *b)
{
    for (size_t i = 0; i < b->n && ad_ck_ok(c); i++) {
        const double p[9] = {b->x[i],  b->y[i],  b->z[i],  b->x0[i], b->y0[i],
                             b->z0[i], b->x1[i], b->y1[i], b->z1[i]};
        int pos_ok = 1;
        for (int k = 0; k < 9; k++)
            pos_ok = pos_ok && fabs(p[k]) < MAX_COORD;
        ad_ck_expect(c, pos_ok, "particle %zu: position (%g, %g, %g) not finite or beyond %g m", i, b->x[i],
                     b->y[i], b->z[i], MAX_COORD);
        const double v[12] = {b->vx[i], b->vy[i], b->vz[i], b->wx[i], b->wy[i], b->wz[i],
                              b->fx[i], b->fy[i], b->fz[i], b->tx[i], b->ty[i], b->tz[i]};
        ad_ck_expect(c, all_finite(v, 12) && all_finite(b->fext + 3 * i, 3) &&
                            all_finite(b->whist + AD_WALL_SLOTS * 6 * i, AD_WALL_SLOTS * 6),
                     "particle %zu: velocity, force or contact history not finite", i);
        ad_ck_expect(c, b->r[i] > 0 && isfinite(b->r[i]), "particle %zu: radius = %g m; must be > 0", i,
                     b->r[i]);
        ad_ck_expect(c, b->mat[i] >= 0 && b->mat[i] < b->n_mat, "particle %zu: material = %d; must be in 0..%d",
                     i, (int)b->mat[i], b->n_mat - 1);
        ad_ck_expect(c, b->zone[i] >= 0, "particle %zu: zone = %d; must be >= 0", i, (int)b->zone[i]);
        ad_ck_expect(c, b->fixed[i] <= 1, "particle %zu: fixed flag = %u", i, (unsigned)b->fixed[i]);
        ad_ck_expect(c, b->m[i] > 0 && isfinite(b->m[i]) && b->inertia[i] > 0 && isfinite(b->inertia[i]),
                     "particle %zu: mass or inertia not > 0", i);
        ad_ck_expect(c, b->fixed[i] ? b->inv_m[i] == 0 && b->inv_inertia[i] == 0
                                    : b->inv_m[i] > 0 && isfinite(b->inv_m[i]) && b->inv_inertia[i] > 0 &&
                                          isfinite(b->inv_inertia[i]),
                     "particle %zu: inverse mass or inertia inconsistent", i);
        for (int s = 0; s < AD_WALL_SLOTS; s++)
            ad_ck_expect(c, b->wkey[AD_WALL_SLOTS * i + (size_t)s] >= -1, "particle %zu: wall key %d", i,
                         (int)b->wkey[AD_WALL_SLOTS * i + (size_t)s]);
    }
}

static void read_particles(ad_ck *c, ad_bed *b)
{
    if (!ad_ck_enter(c, AD_CK_BED_PARTICLES, 1, "bed particles"))
        return;
    size_t n = 0;
    ad_ck_count(c, &n, PARTICLE_BYTES, INT32_MAX - 1, "particle count");
    if (!ad_ck_ok(c))
        return;
    if (ad_bed_reserve(b, n) != AD_OK) {
        ad_ck_fail(c, AD_ERR_NOMEM, "no memory for %zu particles", n);
        return;
    }
    b->n = n;
    io_particles(c, b);
    check_particles(c, b);
    ad_ck_leave(c);
}

/* ---- the neighbour list: the contact list, then the Verlet list it is filtered from ---- */
static void write_list(ad_ck *c, ad_bed *b)
{
    if (!b->list_valid)
        return; /* rebuilt from positions at the next step */
    ad_nlist *l = &b->list;
    ad_ck_begin(c, AD_CK_BED_LIST, AD_CK_REQUIRED, "bed neighbour list");
    ad_ck_size(c, &l->n_rows);
    ad_ck_count(c, &l->n_pairs, PAIR_BYTES, UINT32_MAX - 1, "neighbour pair count");
    int has_mr = l->mr != NULL;
    ad_ck_int(c, &has_mr);
    ad_ck_u32v(c, l->row_start, l->n_rows + 1);
    ad_ck_u32v(c, l->partner, l->n_pairs);
    ad_ck_u8v(c, l->touch, l->n_pairs);
    ad_ck_f64v(c, l->xi, 3 * l->n_pairs);
    if (has_mr)
        ad_ck_f64v(c, l->mr, 3 * l->n_pairs);
    ad_ck_f64v(c, l->jload, 6 * l->n_pairs);
    ad_cand *cd = &b->cand; /* built with every contact list (ad_bed_build_list) */
    ad_ck_size(c, &cd->n_rows);
    ad_ck_count(c, &cd->n_pairs, CAND_PAIR_BYTES, UINT32_MAX - 1, "Verlet pair count");
    ad_ck_u32v(c, cd->row_start, cd->n_rows + 1);
    ad_ck_u32v(c, cd->partner, cd->n_pairs);
    ad_ck_end(c);
}

/* 1 if the CSR row starts of rows rows run ascending from 0 to np. */
static int rows_ascending(const uint32_t *row_start, size_t rows, size_t np)
{
    int ok = row_start[0] == 0 && row_start[rows] == np;
    for (size_t i = 0; i < rows && ok; i++)
        ok = row_start[i] <= row_start[i + 1];
    return ok;
}

/* The Verlet list (after the contact list): rows as the contact list's, each row's partners
 * strictly ascending (as the grid search sorts them), other particles of those rows. */
static void read_cand(ad_ck *c, ad_bed *b, size_t n_rows)
{
    ad_cand *cd = &b->cand;
    size_t rows = 0, np = 0;
    ad_ck_size(c, &rows);
    ad_ck_count(c, &np, CAND_PAIR_BYTES, UINT32_MAX - 1, "Verlet pair count");
    if (!ad_ck_expect(c, rows == n_rows, "a Verlet list of %zu rows for a contact list of %zu", rows, n_rows))
        return;
    if (ad_cand_reserve(cd, rows, np)) {
        ad_ck_fail(c, AD_ERR_NOMEM, "no memory for %zu Verlet pairs", np);
        return;
    }
    cd->n_pairs = np;
    ad_ck_u32v(c, cd->row_start, rows + 1);
    ad_ck_u32v(c, cd->partner, np);
    if (!ad_ck_ok(c))
        return;
    if (!ad_ck_expect(c, rows_ascending(cd->row_start, rows, np),
                      "Verlet row starts not ascending from 0 to the %zu pairs", np))
        return;
    for (size_t i = 0; i < rows && ad_ck_ok(c); i++)
        for (uint32_t p = cd->row_start[i]; p < cd->row_start[i + 1] && ad_ck_ok(c); p++) {
            const uint32_t j = cd->partner[p];
            ad_ck_expect(c, j < rows && j != i && (p == cd->row_start[i] || cd->partner[p - 1] < j),
                         "Verlet pair %u: partner %u of particle %zu (%zu rows) out of range or order",
                         (unsigned)p, (unsigned)j, i, rows);
        }
}

static void read_list(ad_ck *c, ad_bed *b)
{
    if (!ad_ck_enter(c, AD_CK_BED_LIST, b->list_valid, "bed neighbour list"))
        return;
    ad_ck_expect(c, b->list_valid, "a neighbour list for a bed whose list is not valid");
    ad_nlist *l = &b->list;
    size_t n_rows = 0, np = 0;
    int has_mr = 0;
    ad_ck_size(c, &n_rows);
    ad_ck_count(c, &np, PAIR_BYTES, UINT32_MAX - 1, "neighbour pair count");
    ad_ck_int(c, &has_mr);
    /* a list older than particles added since (list_dirty) has fewer rows than the bed */
    if (!ad_ck_expect(c, n_rows <= b->n && (b->list_dirty || n_rows == b->n) && is_flag(has_mr),
                      "%zu rows for %zu particles (rebuild pending: %d)", n_rows, b->n, b->list_dirty))
        return;
    const size_t ng = (n_rows + AD_BLOCK - 1) / AD_BLOCK + 1, cap = np ? np : 1;
    l->n_rows = n_rows;
    l->n_pairs = np;
    l->cap = cap;
    l->n_gblocks = ng - 1;
    l->rows_cap = n_rows;
    l->row_start = malloc((n_rows + 1) * sizeof(uint32_t));
    l->rev_start = malloc((n_rows + 1) * sizeof(uint32_t));
    l->glo = malloc(ng * sizeof(uint32_t));
    l->ghi = malloc(ng * sizeof(uint32_t));
    l->gdone = calloc(ng, 1);
    l->partner = malloc(cap * sizeof(uint32_t));
    l->touch = malloc(cap);
    l->xi = malloc(cap * 3 * sizeof(double));
    l->jload = malloc(cap * 6 * sizeof(double));
    l->jslot = malloc(cap * sizeof(uint32_t));
    l->mr = has_mr ? malloc(cap * 3 * sizeof(double)) : NULL;
    if (!l->row_start || !l->rev_start || !l->glo || !l->ghi || !l->gdone || !l->partner || !l->touch ||
        !l->xi || !l->jload || !l->jslot || (has_mr && !l->mr)) {
        ad_ck_fail(c, AD_ERR_NOMEM, "no memory for %zu neighbour pairs", np);
        return;
    }
    ad_ck_u32v(c, l->row_start, n_rows + 1);
    ad_ck_u32v(c, l->partner, np);
    ad_ck_u8v(c, l->touch, np);
    ad_ck_f64v(c, l->xi, 3 * np);
    if (has_mr)
        ad_ck_f64v(c, l->mr, 3 * np);
    ad_ck_f64v(c, l->jload, 6 * np);
    if (!ad_ck_ok(c))
        return;
    if (!ad_ck_expect(c, rows_ascending(l->row_start, n_rows, np), "row starts not ascending from 0 to the %zu pairs",
                      np))
        return;
    for (size_t p = 0; p < np && ad_ck_ok(c); p++)
        ad_ck_expect(c, l->partner[p] < n_rows && l->touch[p] <= 1, "pair %zu: partner %u of %zu rows, touch %u",
                     p, (unsigned)l->partner[p], n_rows, (unsigned)l->touch[p]);
    ad_ck_expect(c, all_finite(l->xi, 3 * np) && all_finite(l->jload, 6 * np) && (!has_mr || all_finite(l->mr, 3 * np)),
                 "contact history not finite");
    read_cand(c, b, n_rows);
    if (ad_ck_ok(c)) { /* the reverse index and gather spans, as the list build derives them */
        uint32_t *cursor = malloc((n_rows + 1) * sizeof *cursor);
        if (cursor)
            ad_nlist_derive_index(l, cursor);
        else
            ad_ck_fail(c, AD_ERR_NOMEM, "no memory for the reverse index");
        free(cursor);
        b->list_gen++; /* a new list: the bonds' pair map is rebuilt before the next step */
    }
    ad_ck_leave(c);
}

/* ---- entry points (bed_internal.h) ---- */
ad_status ad_bed_ck_write(ad_ck *c, const ad_bed *bed)
{
    ad_bed *b = (ad_bed *)bed; /* the writer only reads through the field pointers */
    if (b->in_hook)
        return ad_ck_fail(c, AD_ERR_STATE,
                          "bed: a checkpoint cannot be written from inside the step hook (the particle "
                          "arrays are current only once ad_bed_step returns)");
    if (b->failed)
        return ad_ck_fail(c, AD_ERR_DIVERGED, "bed: an earlier step diverged; the state is not written out");
    for (size_t i = 0; i < b->n; i++)
        if (!isfinite(b->x[i] + b->y[i] + b->z[i] + b->vx[i] + b->vy[i] + b->vz[i] + b->wx[i] + b->wy[i] +
                      b->wz[i]))
            return ad_ck_fail(c, AD_ERR_DIVERGED, "bed: particle id %lld has a non-finite state",
                              (long long)b->id[i]);
    write_core(c, b);
    write_walls(c, b);
    write_particles(c, b);
    write_list(c, b);
    if (b->bonds)
        ad_bonds_ck_write(c, b->bonds);
    return c->status;
}

ad_status ad_bed_ck_read(ad_ck *c, ad_bed **out)
{
    *out = NULL;
    ad_bed *b = NULL;
    read_core(c, &b);
    if (b) {
        const int forces_valid = b->forces_valid; /* adding walls clears it */
        read_walls(c, b);
        read_particles(c, b);
        read_list(c, b);
        if (ad_ck_ok(c) && ad_ck_has(c, AD_CK_BONDS))
            (void)ad_bonds_ck_read(c, b->n, &b->bonds);
        b->forces_valid = forces_valid;
    }
    if (!ad_ck_ok(c)) {
        ad_bed_destroy(b);
        return c->status;
    }
    *out = b;
    return AD_OK;
}

const ad_mesh *ad_bed_wall_mesh(const ad_bed *b, int wall)
{
    if (!b || wall < 0 || wall >= b->n_wall || b->wall[wall].def.type != AD_WALL_SHAPE)
        return NULL;
    return b->wall[wall].shape.mesh;
}

void ad_bed_set_errmsg(const ad_bed *b, const char *msg)
{
    if (b)
        snprintf(((ad_bed *)b)->err.msg, sizeof b->err.msg, "%s", msg);
}
