/* ad_bed: lifetime, materials, particles and their array table, walls' bookkeeping. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "bed/bed_internal.h"
#include "bed/mesh.h"
#include "bond/bonds.h"
#include "common/morton.h"
#include "common/vec3.h"

/* ---- defaults ---- */
ad_material_def ad_material_def_default(void)
{
    ad_material_def d;
    memset(&d, 0, sizeof d);
    return d;
}

ad_contact_def ad_contact_def_default(void)
{
    ad_contact_def c;
    memset(&c, 0, sizeof c);
    c.restitution = 0.5;
    c.sliding_friction = 0.5;
    c.rolling_friction = 0.0;
    c.rolling_model = AD_ROLLING_NONE;
    c.rolling_damping_ratio = 0.3;
    return c;
}

ad_bed_def ad_bed_def_default(void)
{
    ad_bed_def d;
    memset(&d, 0, sizeof d);
    d.gravity_m_s2 = v3(0, 0, -9.81);
    d.auto_rayleigh_fraction = 0.2;
    d.max_rayleigh_fraction = 0.4;
    d.max_bond_step_fraction = 0.25;
    d.sort_every_rebuilds = 50;
    d.parallel_min_particles = 4096;
    return d;
}

ad_particle_def ad_particle_def_default(void)
{
    ad_particle_def p;
    memset(&p, 0, sizeof p);
    return p;
}

ad_wall_def ad_wall_def_default(void)
{
    ad_wall_def w;
    memset(&w, 0, sizeof w);
    w.type = AD_WALL_PLANE;
    w.normal = v3(0, 0, 1);
    w.faces_mask = 0x3f;
    return w;
}

/* ---- per-particle array table ---- */
typedef struct field_desc {
    size_t offset; /* of the pointer member in struct ad_bed */
    size_t elem;   /* bytes per entry */
} field_desc;

#define FD(member, per) {offsetof(struct ad_bed, member), (per)}
static const field_desc fields[] = {
    FD(x, sizeof(double)),         FD(y, sizeof(double)),        FD(z, sizeof(double)),
    FD(vx, sizeof(double)),        FD(vy, sizeof(double)),       FD(vz, sizeof(double)),
    FD(wx, sizeof(double)),        FD(wy, sizeof(double)),       FD(wz, sizeof(double)),
    FD(fx, sizeof(double)),        FD(fy, sizeof(double)),       FD(fz, sizeof(double)),
    FD(tx, sizeof(double)),        FD(ty, sizeof(double)),       FD(tz, sizeof(double)),
    FD(r, sizeof(double)),         FD(m, sizeof(double)),        FD(inv_m, sizeof(double)),
    FD(inertia, sizeof(double)),   FD(inv_inertia, sizeof(double)),
    FD(x0, sizeof(double)),        FD(y0, sizeof(double)),       FD(z0, sizeof(double)),
    FD(x1, sizeof(double)),        FD(y1, sizeof(double)),       FD(z1, sizeof(double)),
    FD(mat, sizeof(int32_t)),      FD(zone, sizeof(int32_t)),    FD(id, sizeof(int64_t)),
    FD(fixed, sizeof(uint8_t)),    FD(fext, 3 * sizeof(double)),
    FD(wkey, AD_WALL_SLOTS * sizeof(int32_t)), FD(whist, AD_WALL_SLOTS * 6 * sizeof(double)),
};
#define N_FIELDS (sizeof fields / sizeof fields[0])

static void *field_get(const ad_bed *b, size_t k)
{
    void *p;
    memcpy(&p, (const char *)b + fields[k].offset, sizeof p);
    return p;
}

static void field_set(ad_bed *b, size_t k, void *p)
{
    memcpy((char *)b + fields[k].offset, &p, sizeof p);
}

ad_status ad_bed_reserve(ad_bed *b, size_t cap)
{
    if (cap <= b->cap)
        return AD_OK;
    size_t c = b->cap ? b->cap : 64;
    while (c < cap)
        c *= 2;
    for (size_t k = 0; k < N_FIELDS; k++) {
        void *p = realloc(field_get(b, k), c * fields[k].elem);
        if (!p)
            return ad_fail(&b->err, AD_ERR_NOMEM, "bed: cannot grow to %zu particles", c);
        field_set(b, k, p);
    }
    b->cap = c;
    return AD_OK;
}

ad_status ad_bed_permute(ad_bed *b, const size_t *old_of_new, size_t n_new)
{
    size_t maxe = 0;
    for (size_t k = 0; k < N_FIELDS; k++)
        if (fields[k].elem > maxe)
            maxe = fields[k].elem;
    char *tmp = malloc((n_new ? n_new : 1) * maxe);
    if (!tmp)
        return ad_fail(&b->err, AD_ERR_NOMEM, "bed: no memory to reorder particles");
    for (size_t k = 0; k < N_FIELDS; k++) {
        char *a = field_get(b, k);
        size_t e = fields[k].elem;
        for (size_t i = 0; i < n_new; i++)
            memcpy(tmp + i * e, a + old_of_new[i] * e, e);
        memcpy(a, tmp, n_new * e);
    }
    free(tmp);
    const size_t n_old = b->n;
    b->n = n_new;
    if (b->bonds && ad_bonds_remap(b->bonds, old_of_new, n_new, n_old))
        return ad_fail(&b->err, AD_ERR_NOMEM, "bed: no memory to reorder the bonds");
    return AD_OK;
}

void ad_bed_update_mass(ad_bed *b, size_t i)
{
    double rho = b->mat_def[b->mat[i]].density_kg_m3;
    double r = b->r[i];
    b->m[i] = rho * (4.0 / 3.0) * AD_PI * r * r * r;
    b->inertia[i] = 0.4 * b->m[i] * r * r; /* solid sphere, I = 2/5 m R² */
    /* a fixed particle has infinite mass for the integrator (contacts keep its real mass) */
    b->inv_m[i] = b->fixed[i] ? 0.0 : 1.0 / b->m[i];
    b->inv_inertia[i] = b->fixed[i] ? 0.0 : 1.0 / b->inertia[i];
}

void ad_bed_update_props(ad_bed *b)
{
    b->uses_type_c = 0;
    for (int i = 0; i < b->n_mat; i++)
        for (int j = 0; j < b->n_mat; j++) {
            ad_pair_props_make(&b->mat_def[i], &b->mat_def[j], &b->contact[i][j], &b->props[i][j]);
            if (b->contact[i][j].rolling_model == AD_ROLLING_C)
                b->uses_type_c = 1;
        }
}

/* ---- lifetime ---- */
static ad_status check_def(const ad_bed_def *d)
{
    if (!v3_isfinite(d->gravity_m_s2))
        return ad_fail(NULL, AD_ERR_INVALID, "bed: gravity_m_s2 is not finite");
    if (!(d->time_step_s >= 0) || !isfinite(d->time_step_s))
        return ad_fail(NULL, AD_ERR_INVALID, "bed: time_step_s = %g s; must be ≥ 0 (0 = auto)",
                       d->time_step_s);
    if (!(d->auto_rayleigh_fraction > 0 && d->auto_rayleigh_fraction <= 1))
        return ad_fail(NULL, AD_ERR_INVALID, "bed: auto_rayleigh_fraction = %g; must be in (0, 1]",
                       d->auto_rayleigh_fraction);
    if (!(d->max_rayleigh_fraction > 0 && d->max_rayleigh_fraction <= 10))
        return ad_fail(NULL, AD_ERR_INVALID, "bed: max_rayleigh_fraction = %g; must be in (0, 10]",
                       d->max_rayleigh_fraction);
    if (!(d->max_bond_step_fraction > 0 && d->max_bond_step_fraction <= 10))
        return ad_fail(NULL, AD_ERR_INVALID, "bed: max_bond_step_fraction = %g; must be in (0, 10]",
                       d->max_bond_step_fraction);
    if (!(d->skin_m >= 0) || !isfinite(d->skin_m))
        return ad_fail(NULL, AD_ERR_INVALID, "bed: skin_m = %g m; must be ≥ 0 (0 = auto)",
                       d->skin_m);
    if (d->threads < 0 || d->threads > 1024)
        return ad_fail(NULL, AD_ERR_INVALID, "bed: threads = %d; must be in 0..1024", d->threads);
    if (d->parallel_min_particles < 0)
        return ad_fail(NULL, AD_ERR_INVALID, "bed: parallel_min_particles = %ld; must be >= 0",
                       d->parallel_min_particles);
    if (d->sort_every_rebuilds < 0)
        return ad_fail(NULL, AD_ERR_INVALID, "bed: sort_every_rebuilds = %d; must be ≥ 0",
                       d->sort_every_rebuilds);
    return AD_OK;
}

ad_status ad_bed_create(const ad_bed_def *def, ad_bed **out)
{
    if (!out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_bed_create: out is NULL");
    *out = NULL;
    if (!def)
        return ad_fail(NULL, AD_ERR_NULL, "ad_bed_create: def is NULL");
    AD_TRY(check_def(def));
    ad_bed *b = calloc(1, sizeof *b);
    if (!b)
        return ad_fail(NULL, AD_ERR_NOMEM, "ad_bed_create: out of memory");
    b->def = *def;
    b->g = def->gravity_m_s2;
    b->dt = def->time_step_s;
    b->dt_set = def->time_step_s > 0;
    b->threads = def->threads;
    b->par_min = (size_t)def->parallel_min_particles;
    b->friction_scale = 1.0;
    b->inner_frac = 0.125;
    if (ad_bed_reserve(b, 64) != AD_OK) {
        ad_bed_destroy(b);
        return ad_fail(NULL, AD_ERR_NOMEM, "ad_bed_create: out of memory");
    }
    *out = b;
    return AD_OK;
}

void ad_bed_destroy(ad_bed *b)
{
    if (!b)
        return;
    for (size_t k = 0; k < N_FIELDS; k++)
        free(field_get(b, k));
    ad_cand_free(&b->cand);
    ad_nlist_free(&b->list);
    ad_nlist_free(&b->spare);
    ad_bonds_free(b->bonds);
    ad_hgrid_free(&b->grid);
    free(b->cursor);
    free(b->wall_block);
    free(b->wnear);
    free(b->pos4);
    free(b->kin8);
    for (int k = 0; k < b->n_wall; k++)
        ad_mesh_destroy(b->wall[k].shape.mesh);
    free(b);
}

ad_status ad_bed_clone(const ad_bed *src, ad_bed **out)
{
    if (!out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_bed_clone: out is NULL");
    *out = NULL;
    if (!src)
        return ad_fail(NULL, AD_ERR_NULL, "ad_bed_clone: bed is NULL");
    ad_bed *b = malloc(sizeof *b);
    if (!b)
        return ad_fail(NULL, AD_ERR_NOMEM, "ad_bed_clone: out of memory");
    *b = *src;
    for (size_t k = 0; k < N_FIELDS; k++)
        field_set(b, k, NULL);
    memset(&b->cand, 0, sizeof b->cand);
    memset(&b->list, 0, sizeof b->list);
    memset(&b->spare, 0, sizeof b->spare);
    b->wall_block = NULL;
    b->wall_block_cap = 0;
    b->wnear = NULL;
    b->wnear_cap = 0;
    b->pos4 = b->kin8 = NULL;
    b->packed_cap = 0;
    b->cap = 0;
    b->bonds = NULL;
    memset(&b->grid, 0, sizeof b->grid);
    b->cursor = NULL;
    b->cursor_cap = 0;
    b->hook = NULL; /* the hook is not cloned */
    b->hook_user = NULL;
    b->in_hook = 0;
    int shapes_ok = 1;
    for (int k = 0; k < b->n_wall; k++) { /* deep copy of the shapes' meshes */
        ad_shape *s = &b->wall[k].shape;
        if (s->mesh) {
            s->mesh = ad_mesh_copy(src->wall[k].shape.mesh);
            shapes_ok = shapes_ok && s->mesh;
        }
        s->def.mesh = s->mesh;
    }
    if (!shapes_ok || ad_bed_reserve(b, src->cap) != AD_OK || ad_nlist_copy(&b->list, &src->list) != AD_OK ||
        ad_cand_copy(&b->cand, &src->cand) != AD_OK ||
        (src->bonds && !(b->bonds = ad_bonds_clone(src->bonds)))) {
        ad_bed_destroy(b);
        return ad_fail(NULL, AD_ERR_NOMEM, "ad_bed_clone: out of memory");
    }
    for (size_t k = 0; k < N_FIELDS; k++)
        memcpy(field_get(b, k), field_get(src, k), src->n * fields[k].elem);
    *out = b;
    return AD_OK;
}

const char *ad_bed_errmsg(const ad_bed *b) { return b ? b->err.msg : "bed is NULL"; }

/* ---- materials ---- */
ad_status ad_material_check(ad_errbuf *e, const ad_material_def *d)
{
    if (!(d->shear_modulus_Pa > 0) || !isfinite(d->shear_modulus_Pa))
        return ad_fail(e, AD_ERR_INVALID, "material: shear_modulus_Pa = %g Pa; must be > 0",
                       d->shear_modulus_Pa);
    if (!(d->poisson_ratio > -1.0 && d->poisson_ratio < 0.5))
        return ad_fail(e, AD_ERR_INVALID, "material: poisson_ratio = %g; must be in (-1, 0.5)",
                       d->poisson_ratio);
    if (!(d->density_kg_m3 > 0) || !isfinite(d->density_kg_m3))
        return ad_fail(e, AD_ERR_INVALID, "material: density_kg_m3 = %g kg/m^3; must be > 0",
                       d->density_kg_m3);
    return AD_OK;
}

ad_status ad_bed_add_material(ad_bed *b, const ad_material_def *d, int *id)
{
    if (!b)
        return ad_fail(NULL, AD_ERR_NULL, "ad_bed_add_material: bed is NULL");
    if (!d)
        return ad_fail(&b->err, AD_ERR_NULL, "ad_bed_add_material: def is NULL");
    AD_TRY(ad_material_check(&b->err, d));
    if (b->n_mat >= AD_MAX_MATERIALS)
        return ad_fail(&b->err, AD_ERR_CAPACITY, "bed: %d materials already; at most %d",
                       b->n_mat, AD_MAX_MATERIALS);
    int k = b->n_mat++;
    b->mat_def[k] = *d;
    for (int j = 0; j < b->n_mat; j++)
        b->contact[k][j] = b->contact[j][k] = ad_contact_def_default();
    ad_bed_update_props(b);
    b->forces_valid = 0;
    b->tr_dirty = 1;
    if (id)
        *id = k;
    return AD_OK;
}

ad_status ad_contact_check(ad_errbuf *e, const ad_contact_def *c)
{
    if (!(c->restitution > 0.0 && c->restitution <= 1.0))
        return ad_fail(e, AD_ERR_INVALID, "contact: restitution = %g; must be in (0, 1]",
                       c->restitution);
    if (!(c->sliding_friction >= 0) || !isfinite(c->sliding_friction))
        return ad_fail(e, AD_ERR_INVALID, "contact: sliding_friction = %g; must be >= 0",
                       c->sliding_friction);
    if (!(c->rolling_friction >= 0) || !isfinite(c->rolling_friction))
        return ad_fail(e, AD_ERR_INVALID, "contact: rolling_friction = %g; must be >= 0",
                       c->rolling_friction);
    if (c->rolling_model != AD_ROLLING_NONE && c->rolling_model != AD_ROLLING_A &&
        c->rolling_model != AD_ROLLING_C)
        return ad_fail(e, AD_ERR_INVALID, "contact: rolling_model = %d; must be 0 (none), 1 (A) or 2 (C)",
                       (int)c->rolling_model);
    if (!(c->rolling_damping_ratio >= 0) || !isfinite(c->rolling_damping_ratio))
        return ad_fail(e, AD_ERR_INVALID, "contact: rolling_damping_ratio = %g; must be >= 0",
                       c->rolling_damping_ratio);
    return AD_OK;
}

ad_status ad_bed_set_contact(ad_bed *b, int ma, int mb, const ad_contact_def *c)
{
    if (!b)
        return ad_fail(NULL, AD_ERR_NULL, "ad_bed_set_contact: bed is NULL");
    if (!c)
        return ad_fail(&b->err, AD_ERR_NULL, "ad_bed_set_contact: def is NULL");
    if (ma < 0 || ma >= b->n_mat || mb < 0 || mb >= b->n_mat)
        return ad_fail(&b->err, AD_ERR_INVALID, "contact: materials (%d, %d); must be in 0..%d",
                       ma, mb, b->n_mat - 1);
    AD_TRY(ad_contact_check(&b->err, c));
    b->contact[ma][mb] = b->contact[mb][ma] = *c;
    ad_bed_update_props(b);
    return AD_OK;
}

ad_status ad_bed_get_contact(const ad_bed *b, int ma, int mb, ad_contact_def *out)
{
    if (!b || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_bed_get_contact: NULL argument");
    if (ma < 0 || ma >= b->n_mat || mb < 0 || mb >= b->n_mat)
        return ad_fail(NULL, AD_ERR_INVALID, "contact: materials (%d, %d); must be in 0..%d",
                       ma, mb, b->n_mat - 1);
    *out = b->contact[ma][mb];
    return AD_OK;
}

/* ---- particles ---- */
ad_status ad_bed_add_particle(ad_bed *b, const ad_particle_def *p, size_t *index)
{
    if (!b)
        return ad_fail(NULL, AD_ERR_NULL, "ad_bed_add_particle: bed is NULL");
    if (!p)
        return ad_fail(&b->err, AD_ERR_NULL, "ad_bed_add_particle: def is NULL");
    if (!(p->radius_m > 0) || !isfinite(p->radius_m))
        return ad_fail(&b->err, AD_ERR_INVALID, "particle: radius_m = %g m; must be > 0",
                       p->radius_m);
    if (p->material < 0 || p->material >= b->n_mat)
        return ad_fail(&b->err, AD_ERR_INVALID, "particle: material = %d; must be in 0..%d",
                       p->material, b->n_mat - 1);
    if (p->zone < 0)
        return ad_fail(&b->err, AD_ERR_INVALID, "particle: zone = %d; must be >= 0", p->zone);
    if (!v3_isfinite(p->position_m) || !v3_isfinite(p->velocity_m_s) ||
        !v3_isfinite(p->angular_velocity_rad_s))
        return ad_fail(&b->err, AD_ERR_INVALID, "particle: position or velocity not finite");
    if (b->n >= INT32_MAX - 1)
        return ad_fail(&b->err, AD_ERR_CAPACITY, "bed: particle count limit %d reached", INT32_MAX - 1);
    AD_TRY(ad_bed_reserve(b, b->n + 1));
    size_t i = b->n++;
    b->x[i] = p->position_m.x;
    b->y[i] = p->position_m.y;
    b->z[i] = p->position_m.z;
    b->vx[i] = p->velocity_m_s.x;
    b->vy[i] = p->velocity_m_s.y;
    b->vz[i] = p->velocity_m_s.z;
    b->wx[i] = p->angular_velocity_rad_s.x;
    b->wy[i] = p->angular_velocity_rad_s.y;
    b->wz[i] = p->angular_velocity_rad_s.z;
    b->fx[i] = b->fy[i] = b->fz[i] = b->tx[i] = b->ty[i] = b->tz[i] = 0.0;
    b->x0[i] = b->x1[i] = b->x[i];
    b->y0[i] = b->y1[i] = b->y[i];
    b->z0[i] = b->z1[i] = b->z[i];
    b->r[i] = p->radius_m;
    b->mat[i] = p->material;
    b->zone[i] = p->zone;
    b->id[i] = b->next_id++;
    b->fixed[i] = 0;
    b->fext[3 * i] = b->fext[3 * i + 1] = b->fext[3 * i + 2] = 0.0;
    for (int s = 0; s < AD_WALL_SLOTS; s++)
        b->wkey[i * AD_WALL_SLOTS + s] = -1;
    memset(&b->whist[i * AD_WALL_SLOTS * 6], 0, AD_WALL_SLOTS * 6 * sizeof(double));
    ad_bed_update_mass(b, i);
    b->list_dirty = 1;
    b->tr_dirty = 1;
    b->forces_valid = 0;
    if (index)
        *index = i;
    return AD_OK;
}

size_t ad_bed_count(const ad_bed *b) { return b ? b->n : 0; }

ad_status ad_bed_view(const ad_bed *b, ad_particle_view *v)
{
    if (!b || !v)
        return ad_fail(NULL, AD_ERR_NULL, "ad_bed_view: NULL argument");
    v->n = b->n;
    v->x = b->x;
    v->y = b->y;
    v->z = b->z;
    v->vx = b->vx;
    v->vy = b->vy;
    v->vz = b->vz;
    v->wx = b->wx;
    v->wy = b->wy;
    v->wz = b->wz;
    v->fx = b->fx;
    v->fy = b->fy;
    v->fz = b->fz;
    v->radius = b->r;
    v->mass = b->m;
    v->material = b->mat;
    v->zone = b->zone;
    v->id = b->id;
    v->time_s = b->time;
    return AD_OK;
}

ad_status ad_bed_remove_particles(ad_bed *b, const unsigned char *keep)
{
    if (!b)
        return ad_fail(NULL, AD_ERR_NULL, "ad_bed_remove_particles: bed is NULL");
    if (!keep)
        return ad_fail(&b->err, AD_ERR_NULL, "ad_bed_remove_particles: keep is NULL");
    size_t *old_of_new = malloc((b->n ? b->n : 1) * sizeof *old_of_new);
    if (!old_of_new)
        return ad_fail(&b->err, AD_ERR_NOMEM, "bed: no memory to remove particles");
    size_t m = 0;
    for (size_t i = 0; i < b->n; i++)
        if (keep[i])
            old_of_new[m++] = i;
    ad_status st = ad_bed_permute(b, old_of_new, m);
    if (st == AD_OK && b->list_valid)
        st = ad_bed_build_list(b, old_of_new);
    free(old_of_new);
    b->forces_valid = 0;
    b->tr_dirty = 1;
    return st;
}

ad_status ad_bed_set_particle_velocity(ad_bed *b, size_t i, ad_vec3 v, ad_vec3 w)
{
    if (!b)
        return ad_fail(NULL, AD_ERR_NULL, "ad_bed_set_particle_velocity: bed is NULL");
    if (i >= b->n)
        return ad_fail(&b->err, AD_ERR_INVALID, "particle index = %zu; must be < %zu", i, b->n);
    if (!v3_isfinite(v) || !v3_isfinite(w))
        return ad_fail(&b->err, AD_ERR_INVALID, "particle %zu: velocity not finite", i);
    b->vx[i] = v.x;
    b->vy[i] = v.y;
    b->vz[i] = v.z;
    b->wx[i] = w.x;
    b->wy[i] = w.y;
    b->wz[i] = w.z;
    return AD_OK;
}

ad_status ad_bed_set_particle_fixed(ad_bed *b, size_t i, int fixed)
{
    if (!b)
        return ad_fail(NULL, AD_ERR_NULL, "ad_bed_set_particle_fixed: bed is NULL");
    if (i >= b->n)
        return ad_fail(&b->err, AD_ERR_INVALID, "particle index = %zu; must be < %zu", i, b->n);
    b->fixed[i] = fixed != 0;
    if (b->fixed[i])
        b->vx[i] = b->vy[i] = b->vz[i] = b->wx[i] = b->wy[i] = b->wz[i] = 0.0;
    ad_bed_update_mass(b, i);
    return AD_OK;
}

ad_status ad_bed_set_particle_force(ad_bed *b, size_t i, ad_vec3 f)
{
    if (!b)
        return ad_fail(NULL, AD_ERR_NULL, "ad_bed_set_particle_force: bed is NULL");
    if (i >= b->n)
        return ad_fail(&b->err, AD_ERR_INVALID, "particle index = %zu; must be < %zu", i, b->n);
    if (!v3_isfinite(f))
        return ad_fail(&b->err, AD_ERR_INVALID, "particle %zu: external force not finite", i);
    b->fext[3 * i] = f.x;
    b->fext[3 * i + 1] = f.y;
    b->fext[3 * i + 2] = f.z;
    if (f.x != 0 || f.y != 0 || f.z != 0)
        b->has_fext = 1;
    b->forces_valid = 0;
    return AD_OK;
}

void ad_bed_zero_velocities(ad_bed *b)
{
    if (!b)
        return;
    for (size_t i = 0; i < b->n; i++)
        b->vx[i] = b->vy[i] = b->vz[i] = b->wx[i] = b->wy[i] = b->wz[i] = 0.0;
}

/* ---- Morton sort ---- */
typedef struct sort_key {
    uint64_t code;
    size_t index;
} sort_key;

static int cmp_key(const void *a, const void *b)
{
    const sort_key *p = a, *q = b;
    if (p->code != q->code)
        return p->code < q->code ? -1 : 1;
    return (p->index > q->index) - (p->index < q->index);
}

ad_status ad_bed_sort_spatial(ad_bed *b)
{
    if (b->n < 2)
        return AD_OK;
    double lo[3] = {INFINITY, INFINITY, INFINITY}, rmin = INFINITY;
    for (size_t i = 0; i < b->n; i++) {
        lo[0] = fmin(lo[0], b->x[i]);
        lo[1] = fmin(lo[1], b->y[i]);
        lo[2] = fmin(lo[2], b->z[i]);
        rmin = fmin(rmin, b->r[i]);
    }
    sort_key *k = malloc(b->n * sizeof *k);
    size_t *perm = malloc(b->n * sizeof *perm);
    if (!k || !perm) {
        free(k);
        free(perm);
        return ad_fail(&b->err, AD_ERR_NOMEM, "bed: no memory to sort particles");
    }
    /* cells of one smallest diameter, clamped to the 21 bits a Morton code holds per axis
       (beyond 2^21 cells the far particles share the last cell: the order only serves the
       cache, and the conversion stays defined for any finite extent) */
    const double inv = 1.0 / (2.0 * rmin), top = 2097151.0;
    for (size_t i = 0; i < b->n; i++) {
        uint64_t cx = (uint64_t)fmin((b->x[i] - lo[0]) * inv, top);
        uint64_t cy = (uint64_t)fmin((b->y[i] - lo[1]) * inv, top);
        uint64_t cz = (uint64_t)fmin((b->z[i] - lo[2]) * inv, top);
        k[i].code = ad_morton_spread3(cx) | ad_morton_spread3(cy) << 1 | ad_morton_spread3(cz) << 2;
        k[i].index = i;
    }
    qsort(k, b->n, sizeof *k, cmp_key);
    for (size_t i = 0; i < b->n; i++)
        perm[i] = k[i].index;
    free(k);
    ad_status st = ad_bed_permute(b, perm, b->n);
    if (st == AD_OK && b->list_valid)
        st = ad_bed_build_list(b, perm);
    free(perm);
    return st;
}
