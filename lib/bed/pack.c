/* Packing: random sequential insertion at a reduced radius, radius growth inside temporary
 * confining walls (no gravity, friction scaled down), relaxation. Zones give the regional
 * model (fine particles near the anchors, coarse elsewhere). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>

#include "bed/bed_internal.h"
#include "bed/hgrid.h"
#include "bed/pack_internal.h"
#include "common/region.h"
#include "common/vec3.h"

ad_pack_def ad_pack_def_default(void)
{
    ad_pack_def d;
    memset(&d, 0, sizeof d);
    d.container.type = AD_REGION_BOX;
    d.n_zones = 1;
    d.zones[0].region.type = AD_REGION_ALL;
    d.solid_fraction = 0.58;
    d.seed = 1;
    d.growth_steps = 4000;
    d.growth_friction_scale = 0.0;
    d.relax_steps = 2000;
    d.max_growth_per_step = 1e-4;
    d.damping = 0.7;
    d.max_overlap_ratio = 0.001;
    d.relax_max_steps = 50000;
    return d;
}

static int zone_of(const ad_pack_def *d, ad_vec3 p)
{
    for (int z = 0; z < d->n_zones; z++)
        if (ad_region_contains(&d->zones[z].region, p))
            return z;
    return -1;
}

/* Inside the container with clearance c from its boundary. */
static int inside_inset(const ad_region *r, ad_vec3 p, double c)
{
    if (r->type == AD_REGION_BOX)
        return p.x >= r->lo.x + c && p.x <= r->hi.x - c && p.y >= r->lo.y + c &&
               p.y <= r->hi.y - c && p.z >= r->lo.z + c && p.z <= r->hi.z - c;
    ad_vec3 u = v3_unit(r->axis), d = v3_sub(p, r->base);
    double h = v3_dot(d, u);
    if (h < c || h > r->height_m - c)
        return 0;
    double rr = r->radius_m - c;
    return rr > 0 && v3_norm2(v3_sub(d, v3_scale(u, h))) <= rr * rr;
}

static ad_status check_pack(ad_bed *b, const ad_pack_def *d)
{
    const ad_region *c = &d->container;
    if (c->type == AD_REGION_BOX) {
        if (!(c->hi.x > c->lo.x && c->hi.y > c->lo.y && c->hi.z > c->lo.z))
            return ad_fail(&b->err, AD_ERR_INVALID, "pack: container box hi must exceed lo on every axis");
    } else if (c->type == AD_REGION_CYLINDER) {
        if (!(c->radius_m > 0) || !(c->height_m > 0) || v3_norm(c->axis) < 1e-12)
            return ad_fail(&b->err, AD_ERR_INVALID,
                           "pack: container cylinder radius_m = %g, height_m = %g; both must be > 0 and axis non-zero",
                           c->radius_m, c->height_m);
    } else {
        return ad_fail(&b->err, AD_ERR_INVALID, "pack: container type %d; must be a box or a cylinder",
                       (int)c->type);
    }
    if (d->n_zones < 1 || d->n_zones > AD_MAX_ZONES)
        return ad_fail(&b->err, AD_ERR_INVALID, "pack: n_zones = %d; must be in 1..%d", d->n_zones,
                       AD_MAX_ZONES);
    for (int z = 0; z < d->n_zones; z++) {
        AD_TRY(ad_radius_dist_check(&b->err, &d->zones[z].radius, z));
        if (d->zones[z].material < 0 || d->zones[z].material >= b->n_mat)
            return ad_fail(&b->err, AD_ERR_INVALID, "pack: zone %d material = %d; must be in 0..%d", z,
                           d->zones[z].material, b->n_mat - 1);
    }
    if (!(d->solid_fraction > 0 && d->solid_fraction <= 0.62))
        return ad_fail(&b->err, AD_ERR_INVALID, "pack: solid_fraction = %g; must be in (0, 0.62]",
                       d->solid_fraction);
    if (d->count < 0 || (d->count > 0 && d->n_zones != 1))
        return ad_fail(&b->err, AD_ERR_INVALID,
                       "pack: count = %ld; must be >= 0, and > 0 only with a single zone", d->count);
    if (d->growth_steps < 1 || d->relax_steps < 0)
        return ad_fail(&b->err, AD_ERR_INVALID, "pack: growth_steps = %ld (must be >= 1), relax_steps = %ld (>= 0)",
                       d->growth_steps, d->relax_steps);
    if (!(d->max_growth_per_step > 0 && d->max_growth_per_step <= 0.01))
        return ad_fail(&b->err, AD_ERR_INVALID, "pack: max_growth_per_step = %g; must be in (0, 0.01]",
                       d->max_growth_per_step);
    if (!(d->damping >= 0 && d->damping < 1))
        return ad_fail(&b->err, AD_ERR_INVALID, "pack: damping = %g; must be in [0, 1)", d->damping);
    if (!(d->max_overlap_ratio > 0 && d->max_overlap_ratio < 0.5))
        return ad_fail(&b->err, AD_ERR_INVALID, "pack: max_overlap_ratio = %g; must be in (0, 0.5)",
                       d->max_overlap_ratio);
    if (d->relax_max_steps < d->relax_steps)
        return ad_fail(&b->err, AD_ERR_INVALID, "pack: relax_max_steps = %ld; must be >= relax_steps = %ld",
                       d->relax_max_steps, d->relax_steps);
    if (!(d->growth_friction_scale >= 0))
        return ad_fail(&b->err, AD_ERR_INVALID, "pack: growth_friction_scale = %g; must be >= 0",
                       d->growth_friction_scale);
    if (b->n != 0)
        return ad_fail(&b->err, AD_ERR_STATE, "pack: the bed already holds %zu particles; pack an empty bed",
                       b->n);
    return AD_OK;
}

typedef struct draw {
    double r;    /* full radius */
    int zone;
    size_t seq;  /* draw order (tie-break) */
} draw;

static int cmp_draw(const void *a, const void *b)
{
    const draw *p = a, *q = b;
    if (p->r != q->r)
        return p->r > q->r ? -1 : 1;
    return (p->seq > q->seq) - (p->seq < q->seq);
}

/* Distance from p to a box or cylinder region (0 inside; AD_REGION_ALL: 0). */
static double region_distance(const ad_region *r, ad_vec3 p)
{
    if (r->type == AD_REGION_BOX) {
        double dx = fmax(fmax(r->lo.x - p.x, 0), p.x - r->hi.x);
        double dy = fmax(fmax(r->lo.y - p.y, 0), p.y - r->hi.y);
        double dz = fmax(fmax(r->lo.z - p.z, 0), p.z - r->hi.z);
        return sqrt(dx * dx + dy * dy + dz * dz);
    }
    if (r->type == AD_REGION_CYLINDER) {
        ad_vec3 u = v3_unit(r->axis), d = v3_sub(p, r->base);
        double h = v3_dot(d, u), rho = v3_norm(v3_sub(d, v3_scale(u, h)));
        double dh = fmax(fmax(-h, 0), h - r->height_m), dr = fmax(rho - r->radius_m, 0);
        return sqrt(dh * dh + dr * dr);
    }
    return 0.0;
}

/* Thickness of the container's boundary layer left out of a zone's hosting volume, in units
 * of the zone's largest radius. The wall effect of random packings: the mean void fraction
 * of a bed of spheres of diameter d in a tube of diameter D rises as ≈ 0.34 d/D (Dixon
 * 1988), i.e. a deficit of 0.085 d of solid-free thickness at φ ≈ 0.64 per unit wall area,
 * about 0.27 R at the φ of the bed. 0.25 R: a 2 mm / 8 mm bed 3 coarse diameters deep then
 * relaxes below 0.1 % overlap in ≈ 3000 steps, while 0 jams at 7 % (docs/model.md §11). */
#define AD_PACK_WALL_LAYER 0.25

/* 1 if a sphere (p, r) touches one of the bed's enabled walls or shapes. */
static int touches_bed_wall(const ad_bed *b, ad_vec3 p, double r)
{
    ad_wall_hit hits[6];
    for (int w = 0; w < b->n_wall; w++)
        if (b->wall[w].enabled && ad_wall_contacts(&b->wall[w], p, r, hits) > 0)
            return 1;
    return 0;
}

/* The packing state shared by the zone passes. */
typedef struct packer {
    const ad_pack_def *d;
    double s;                   /* insertion radius scale */
    int done[AD_MAX_ZONES];     /* zones already inserted */
    double margin;              /* largest radius inserted so far */
    draw *list;                 /* all particles, in insertion order */
    double *px, *py, *pz;
    size_t n, cap;
    ad_hgrid grid[AD_MAX_ZONES];/* per zone, at the insertion scale */
    int grid_ok[AD_MAX_ZONES];
} packer;

/* Where zone z's centres may go: its own points, plus — next to a zone of larger particles
 * inserted before it — a margin of one large radius into that zone, so that the small
 * particles fill the pockets the large ones leave along the boundary (no voids there).
 * r: the sphere's full radius (large spheres keep out of zones of smaller ones). */
static int may_host(const packer *k, int z, ad_vec3 p, double r)
{
    const ad_pack_def *d = k->d;
    if (!ad_region_contains(&d->container, p))
        return 0;
    int zp = zone_of(d, p);
    if (zp == z) {
        /* a sphere of radius r must not intrude into a zone of smaller particles that is
         * still to come: that zone is theirs alone */
        for (int y = 0; y < d->n_zones; y++)
            if (y != z && !k->done[y] && d->zones[y].region.type != AD_REGION_ALL &&
                region_distance(&d->zones[y].region, p) < r)
                return 0;
        return 1;
    }
    if (zp < 0 || !k->done[zp] || d->zones[z].region.type == AD_REGION_ALL || k->margin == 0.0)
        return 0;
    return region_distance(&d->zones[z].region, p) < k->margin;
}

static int grow_lists(packer *k, size_t need)
{
    if (need <= k->cap)
        return 0;
    size_t c = k->cap ? k->cap : 1024;
    while (c < need)
        c *= 2;
    draw *l = realloc(k->list, c * sizeof *l);
    if (!l)
        return -1;
    k->list = l;
    double *a[3] = {k->px, k->py, k->pz};
    for (int q = 0; q < 3; q++) {
        double *t = realloc(a[q], c * sizeof(double));
        if (!t)
            return -1;
        a[q] = t;
    }
    k->px = a[0];
    k->py = a[1];
    k->pz = a[2];
    k->cap = c;
    return 0;
}

/* Volume zone z may fill and the solid already in it, by a 96³ lattice over the container.
 * The container's boundary layer AD_PACK_WALL_LAYER × R thick (R: the zone's largest radius)
 * is left out of the hosting volume: spheres pack looser against a wall, and a bed filled to
 * φ right up to its walls is over-full, so it jams before the radii reach full size. */
static ad_status zone_budget(ad_bed *b, packer *k, int z, double *target)
{
    const ad_pack_def *d = k->d;
    ad_vec3 lo, hi;
    ad_region_bounds(&d->container, &lo, &hi);
    double *rf = malloc((k->n ? k->n : 1) * sizeof *rf);
    if (!rf)
        return ad_fail(&b->err, AD_ERR_NOMEM, "pack: no memory");
    for (size_t q = 0; q < k->n; q++)
        rf[q] = k->list[q].r;
    ad_hgrid g;
    if (ad_hgrid_init(&g, rf, k->n, 0.0, k->n)) {
        free(rf);
        return ad_fail(&b->err, AD_ERR_NOMEM, "pack: no memory");
    }
    for (size_t q = 0; q < k->n; q++)
        ad_hgrid_insert(&g, (int32_t)q, rf[q], k->px[q], k->py[q], k->pz[q]);
    const int m = 96;
    const double rz = ad_radius_dist_max(&d->zones[z].radius);
    const double cell = (hi.x - lo.x) * (hi.y - lo.y) * (hi.z - lo.z) / ((double)m * m * m);
    double host = 0, solid = 0;
    int32_t heads[64];
    for (int a = 0; a < m; a++)
        for (int c = 0; c < m; c++)
            for (int e = 0; e < m; e++) {
                ad_vec3 p = v3(lo.x + (hi.x - lo.x) * (a + 0.5) / m, lo.y + (hi.y - lo.y) * (c + 0.5) / m,
                               lo.z + (hi.z - lo.z) * (e + 0.5) / m);
                if (!may_host(k, z, p, rz) || !inside_inset(&d->container, p, AD_PACK_WALL_LAYER * rz))
                    continue;
                host += cell;
                int hit = 0;
                for (int l = 0; l < g.n_levels && !hit; l++) {
                    int nb = ad_hgrid_buckets(&g, l, p.x, p.y, p.z, g.r_max[l], heads, 64);
                    for (int q = 0; q < nb && q < 64 && !hit; q++)
                        for (int32_t j = heads[q]; j >= 0 && !hit; j = g.next[j]) {
                            double dx = p.x - k->px[j], dy = p.y - k->py[j], dz = p.z - k->pz[j];
                            hit = dx * dx + dy * dy + dz * dz < rf[j] * rf[j];
                        }
                }
                solid += hit ? cell : 0.0;
            }
    ad_hgrid_free(&g);
    free(rf);
    *target = d->solid_fraction * host - solid;
    return AD_OK;
}

/* Draws zone z's radii up to its budget (or the count) and inserts them, largest first, at
 * the insertion scale without overlap (random sequential insertion, seeded GSL draws). */
static ad_status pack_zone(ad_bed *b, packer *k, int z, gsl_rng *rng)
{
    const ad_pack_def *d = k->d;
    double target = 0;
    if (d->count <= 0)
        AD_TRY(zone_budget(b, k, z, &target));
    const ad_radius_dist *rd = &d->zones[z].radius;
    gsl_ran_discrete_t *table = NULL;
    if (rd->type == AD_RADIUS_DISCRETE &&
        !(table = gsl_ran_discrete_preproc((size_t)rd->n_discrete, rd->discrete_fraction)))
        return ad_fail(&b->err, AD_ERR_NUMERIC, "pack: zone %d: GSL discrete table failed", z);
    const size_t first = k->n;
    double vol = 0;
    for (long c = 0; d->count > 0 ? c < d->count : vol < target; c++) {
        if (k->n >= (size_t)INT32_MAX / 2) {
            gsl_ran_discrete_free(table);
            return ad_fail(&b->err, AD_ERR_CAPACITY, "pack: more than %d particles requested", INT32_MAX / 2);
        }
        if (grow_lists(k, k->n + 1)) {
            gsl_ran_discrete_free(table);
            return ad_fail(&b->err, AD_ERR_NOMEM, "pack: no memory for %zu particles", k->n + 1);
        }
        double r = ad_radius_dist_draw(rd, rng, table);
        k->list[k->n] = (draw){r, z, k->n};
        k->n++;
        vol += (4.0 / 3.0) * AD_PI * r * r * r;
    }
    if (table)
        gsl_ran_discrete_free(table);
    const size_t cnt = k->n - first;
    draw *zl = k->list + first;
    qsort(zl, cnt, sizeof *zl, cmp_draw);
    /* this zone's grid at the insertion scale */
    double *rs = malloc((cnt ? cnt : 1) * sizeof *rs);
    if (!rs)
        return ad_fail(&b->err, AD_ERR_NOMEM, "pack: no memory");
    for (size_t q = 0; q < cnt; q++)
        rs[q] = k->s * zl[q].r;
    int gi = ad_hgrid_init(&k->grid[z], rs, cnt, 0.0, k->n);
    free(rs);
    if (gi)
        return ad_fail(&b->err, AD_ERR_NOMEM, "pack: no memory for the insertion grid");
    k->grid_ok[z] = 1;
    ad_vec3 lo, hi;
    ad_region_bounds(&d->container, &lo, &hi);
    if (d->zones[z].region.type != AD_REGION_ALL) {
        ad_vec3 zl0, zh0;
        ad_region_bounds(&d->zones[z].region, &zl0, &zh0);
        double mg = k->margin;
        lo = v3(fmax(lo.x, zl0.x - mg), fmax(lo.y, zl0.y - mg), fmax(lo.z, zl0.z - mg));
        hi = v3(fmin(hi.x, zh0.x + mg), fmin(hi.y, zh0.y + mg), fmin(hi.z, zh0.z + mg));
    }
    enum { HEADS = 4096 };
    int32_t *heads = malloc(HEADS * sizeof *heads);
    if (!heads)
        return ad_fail(&b->err, AD_ERR_NOMEM, "pack: no memory");
    const long max_attempts = 200000;
    ad_status st = AD_OK;
    for (size_t q = first; q < k->n && st == AD_OK; q++) {
        const double r = k->s * k->list[q].r;
        long a;
        for (a = 0; a < max_attempts; a++) {
            ad_vec3 p = v3(gsl_ran_flat(rng, lo.x, hi.x), gsl_ran_flat(rng, lo.y, hi.y),
                           gsl_ran_flat(rng, lo.z, hi.z));
            if (!inside_inset(&d->container, p, r) || !may_host(k, z, p, k->list[q].r) ||
                touches_bed_wall(b, p, r))
                continue;
            int clash = 0;
            for (int gz = 0; gz < d->n_zones && !clash && st == AD_OK; gz++) {
                if (!k->grid_ok[gz])
                    continue;
                const ad_hgrid *g = &k->grid[gz];
                for (int l = 0; l < g->n_levels && !clash; l++) {
                    int nb = ad_hgrid_buckets(g, l, p.x, p.y, p.z, r + g->r_max[l], heads, HEADS);
                    if (nb > HEADS || nb < 0) {
                        st = ad_fail(&b->err, AD_ERR_CAPACITY, "pack: radius ratio too wide for insertion");
                        break;
                    }
                    for (int h = 0; h < nb && !clash; h++)
                        for (int32_t j = heads[h]; j >= 0; j = g->next[j]) {
                            double dx = p.x - k->px[j], dy = p.y - k->py[j], dz = p.z - k->pz[j];
                            double c = r + k->s * k->list[j].r;
                            if (dx * dx + dy * dy + dz * dz < c * c) {
                                clash = 1;
                                break;
                            }
                        }
                }
            }
            if (st != AD_OK)
                break;
            if (!clash) {
                k->px[q] = p.x;
                k->py[q] = p.y;
                k->pz[q] = p.z;
                ad_hgrid_insert(&k->grid[z], (int32_t)q, r, p.x, p.y, p.z);
                break;
            }
        }
        if (st == AD_OK && a == max_attempts)
            st = ad_fail(&b->err, AD_ERR_NOT_CONVERGED,
                         "pack: could not place particle %zu of zone %d (radius %g m) in %ld attempts; "
                         "lower solid_fraction or enlarge the zone",
                         q - first, z, k->list[q].r, max_attempts);
    }
    free(heads);
    k->done[z] = 1;
    for (size_t q = first; q < k->n; q++)
        k->margin = fmax(k->margin, k->list[q].r);
    return st;
}

static void packer_free(packer *k)
{
    for (int z = 0; z < AD_MAX_ZONES; z++)
        if (k->grid_ok[z])
            ad_hgrid_free(&k->grid[z]);
    free(k->list);
    free(k->px);
    free(k->py);
    free(k->pz);
}

/* Zones by decreasing largest radius (ties: zone order). */
static void zone_order(const ad_pack_def *d, int *order)
{
    for (int z = 0; z < d->n_zones; z++)
        order[z] = z;
    for (int a = 1; a < d->n_zones; a++)
        for (int c = a; c > 0 && ad_radius_dist_max(&d->zones[order[c]].radius) >
                                     ad_radius_dist_max(&d->zones[order[c - 1]].radius); c--) {
            int t = order[c];
            order[c] = order[c - 1];
            order[c - 1] = t;
        }
}

/* Temporary walls matching the container; returns their count. */
static ad_status add_confinement(ad_bed *b, const ad_region *c, int material)
{
    ad_wall_def w = ad_wall_def_default();
    w.material = material;
    if (c->type == AD_REGION_BOX) {
        w.type = AD_WALL_BOX;
        w.lo_m = c->lo;
        w.hi_m = c->hi;
        w.faces_mask = 0x3f;
        return ad_bed_add_wall(b, &w, NULL);
    }
    ad_vec3 u = v3_unit(c->axis);
    w.type = AD_WALL_CYLINDER;
    w.point_m = c->base;
    w.normal = u;
    w.radius_m = c->radius_m;
    w.height_m = c->height_m;
    AD_TRY(ad_bed_add_wall(b, &w, NULL));
    w.type = AD_WALL_DISK;
    AD_TRY(ad_bed_add_wall(b, &w, NULL));
    w.point_m = v3_add(c->base, v3_scale(u, c->height_m));
    return ad_bed_add_wall(b, &w, NULL);
}

/* Largest overlaps now: particle pairs over the smaller radius (the neighbour list holds
 * every touching pair), particle–wall over the particle's radius (enabled walls). */
static void largest_overlaps(const ad_bed *b, double *pair, double *wall)
{
    double op = 0, ow = 0;
    const ad_nlist *l = &b->list;
    if (b->list_valid)
        for (size_t i = 0; i < b->n && i < l->n_rows; i++)
            for (uint32_t p = l->row_start[i]; p < l->row_start[i + 1]; p++) {
                const size_t j = l->partner[p];
                const double dx = b->x[i] - b->x[j], dy = b->y[i] - b->y[j], dz = b->z[i] - b->z[j];
                const double rs = b->r[i] + b->r[j], dd = dx * dx + dy * dy + dz * dz;
                if (dd < rs * rs)
                    op = fmax(op, (rs - sqrt(dd)) / fmin(b->r[i], b->r[j]));
            }
    for (size_t i = 0; i < b->n; i++)
        for (int w = 0; w < b->n_wall; w++) {
            if (!b->wall[w].enabled)
                continue;
            ad_wall_hit hits[6];
            const int nh = ad_wall_contacts(&b->wall[w], v3(b->x[i], b->y[i], b->z[i]), b->r[i], hits);
            for (int q = 0; q < nh; q++)
                ow = fmax(ow, hits[q].overlap / b->r[i]);
        }
    *pair = op;
    *wall = ow;
}

static void remove_walls_from(ad_bed *b, int first)
{
    b->n_wall = first;
    for (size_t i = 0; i < b->n * AD_WALL_SLOTS; i++)
        if (b->wkey[i] >= first * 8)
            b->wkey[i] = -1;
    b->forces_valid = 0;
}

ad_status ad_bed_pack(ad_bed *b, const ad_pack_def *d, ad_pack_report *rep)
{
    if (!b)
        return ad_fail(NULL, AD_ERR_NULL, "ad_bed_pack: bed is NULL");
    if (!d)
        return ad_fail(&b->err, AD_ERR_NULL, "ad_bed_pack: def is NULL");
    AD_TRY(check_pack(b, d));
    if (b->n_wall + 3 > AD_MAX_WALLS)
        return ad_fail(&b->err, AD_ERR_CAPACITY, "pack: needs 3 free wall slots; %d of %d used",
                       b->n_wall, AD_MAX_WALLS);
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    if (!rng)
        return ad_fail(&b->err, AD_ERR_NOMEM, "pack: no memory for the random generator");
    gsl_rng_set(rng, d->seed);
    packer k;
    memset(&k, 0, sizeof k);
    k.d = d;
    /* insertion scale: random insertion stays easy below a solid fraction of ≈ 0.25 */
    k.s = fmin(1.0, cbrt(0.25 / d->solid_fraction));
    const double s = k.s;
    int order[AD_MAX_ZONES];
    zone_order(d, order);
    ad_status st = AD_OK;
    for (int q = 0; q < d->n_zones && st == AD_OK; q++)
        st = pack_zone(b, &k, order[q], rng);
    gsl_rng_free(rng);
    const int64_t id0 = b->next_id;
    const size_t n = k.n;
    double rmax = 0;
    for (size_t q = 0; q < n && st == AD_OK; q++) {
        ad_particle_def p = ad_particle_def_default();
        p.position_m = v3(k.px[q], k.py[q], k.pz[q]);
        p.radius_m = s * k.list[q].r;
        p.material = d->zones[k.list[q].zone].material;
        p.zone = k.list[q].zone;
        st = ad_bed_add_particle(b, &p, NULL);
        rmax = fmax(rmax, k.list[q].r);
    }
    draw *list = k.list;
    k.list = NULL;
    packer_free(&k);
    if (st != AD_OK) {
        free(list);
        return st;
    }
    /* full radius of each particle by id */
    double *target = malloc((n ? n : 1) * sizeof *target);
    if (!target) {
        free(list);
        return ad_fail(&b->err, AD_ERR_NOMEM, "pack: no memory");
    }
    for (size_t k = 0; k < n; k++)
        target[k] = list[k].r;
    if (rep) {
        memset(rep, 0, sizeof *rep);
        for (size_t k = 0; k < n; k++)
            rep->inserted[list[k].zone]++;
        rep->insertion_scale = s;
    }
    free(list);
    st = ad_bed_sort_spatial(b);
    /* time step from the final radii, and the guard checked against them */
    if (st == AD_OK && !b->dt_set && n > 0) {
        double tr = s < 1.0 ? ad_bed_min_rayleigh(b) / s : ad_bed_min_rayleigh(b);
        b->dt = b->def.auto_rayleigh_fraction * tr;
        b->dt_set = 1;
    }
    const ad_vec3 g_saved = b->g;
    const double fs_saved = b->friction_scale;
    const int unsafe_saved = b->def.allow_unsafe_time_step;
    const int wall0 = b->n_wall;
    if (st == AD_OK && n > 0) {
        double tr_final = ad_bed_min_rayleigh(b) / s;
        if (!unsafe_saved && b->dt > b->def.max_rayleigh_fraction * tr_final)
            st = ad_fail(&b->err, AD_ERR_TIMESTEP,
                         "pack: time step %g s exceeds the guard %g x Rayleigh step %g s of the packed bed",
                         b->dt, b->def.max_rayleigh_fraction, tr_final);
    }
    if (st == AD_OK)
        st = add_confinement(b, &d->container, d->zones[0].material);
    long grow_steps = 0, relax_done = 0;
    double ov_pair = 0, ov_wall = 0;
    if (st == AD_OK) {
        const double damping_saved = b->local_damping;
        b->g = v3(0, 0, 0);
        b->friction_scale = d->growth_friction_scale;
        b->local_damping = d->damping;
        b->def.allow_unsafe_time_step = 1; /* scaled radii: the guard was checked above */
        b->forces_valid = 0;
        /* growth schedule: the largest radius grows by at most max_growth_per_step × the
         * smallest final radius per step, so no contact closes faster than the stiffest
         * (smallest) one can push its particles apart (docs/model.md §11) */
        double rmin = INFINITY;
        for (size_t q = 0; q < n; q++)
            rmin = fmin(rmin, target[q]);
        const double grow_total = (1.0 - s) * rmax;
        grow_steps = d->growth_steps;
        if (n > 0 && grow_total > 0) {
            const double need = ceil(grow_total / (d->max_growth_per_step * rmin));
            if (need > (double)grow_steps)
                grow_steps = need < 1e9 ? (long)need : 1000000000L;
        }
        const double dr_step = grow_total / (double)grow_steps;
        for (long k = 1; k <= grow_steps && st == AD_OK; k++) {
            const double scale = s + (1.0 - s) * (double)k / (double)grow_steps;
            for (size_t i = 0; i < b->n; i++) {
                int64_t q = b->id[i] - id0;
                b->r[i] = scale * target[q];
                ad_bed_update_mass(b, i);
            }
            b->growth_since_build += dr_step;
            b->tr_dirty = 1;
            st = ad_bed_step(b, 1);
        }
        /* relaxation at full size, damped and still at the growth friction (jammed pockets, a
         * small particle wedged between large ones, slide apart instead of locking in): at
         * least relax_steps, then until the largest overlap is within the bound */
        if (st == AD_OK) {
            st = ad_bed_step(b, d->relax_steps);
            relax_done = d->relax_steps;
        }
        const long chunk = 200;
        while (st == AD_OK) {
            largest_overlaps(b, &ov_pair, &ov_wall);
            if (fmax(ov_pair, ov_wall) <= d->max_overlap_ratio)
                break;
            if (relax_done >= d->relax_max_steps) {
                st = ad_fail(&b->err, AD_ERR_NOT_CONVERGED,
                             "pack: after %ld relaxation steps the largest overlap is %.3g of the smaller "
                             "radius (particles) and %.3g of the radius (walls), above max_overlap_ratio = %g: "
                             "the bed is jammed (over-full for its container, walls and shapes); lower "
                             "solid_fraction, or raise relax_max_steps",
                             relax_done, ov_pair, ov_wall, d->max_overlap_ratio);
                break;
            }
            const long m = chunk < d->relax_max_steps - relax_done ? chunk : d->relax_max_steps - relax_done;
            st = ad_bed_step(b, m);
            relax_done += m;
        }
        b->friction_scale = fs_saved;
        b->local_damping = damping_saved;
        remove_walls_from(b, wall0);
        b->g = g_saved;
        b->def.allow_unsafe_time_step = unsafe_saved;
        ad_bed_zero_velocities(b);
        b->forces_valid = 0;
        b->tr_dirty = 1;
    }
    free(target);
    if ((st == AD_OK || st == AD_ERR_NOT_CONVERGED) && rep) {
        ad_bed_stats s2;
        ad_bed_stats_get(b, &s2);
        rep->max_overlap_ratio = s2.max_overlap_ratio;
        largest_overlaps(b, &ov_pair, &ov_wall); /* the bed's own walls only, now */
        rep->max_wall_overlap_ratio = ov_wall;
        rep->growth_steps = grow_steps;
        rep->relax_steps = relax_done;
    }
    return st;
}
