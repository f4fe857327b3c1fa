/* Read-outs of a bed: energy, contact statistics, solid fraction, state hash. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "bed/bed_internal.h"
#include "bed/hgrid.h"
#include "common/region.h"
#include "common/vec3.h"

ad_status ad_bed_energy(const ad_bed *b, ad_energy *e)
{
    if (!b || !e)
        return ad_fail(NULL, AD_ERR_NULL, "ad_bed_energy: NULL argument");
    memset(e, 0, sizeof *e);
    for (size_t i = 0; i < b->n; i++) {
        e->kinetic_J += 0.5 * b->m[i] * (b->vx[i] * b->vx[i] + b->vy[i] * b->vy[i] + b->vz[i] * b->vz[i]);
        e->rotational_J += 0.5 * b->inertia[i] *
                           (b->wx[i] * b->wx[i] + b->wy[i] * b->wy[i] + b->wz[i] * b->wz[i]);
        e->potential_J -= b->m[i] * (b->g.x * b->x[i] + b->g.y * b->y[i] + b->g.z * b->z[i]);
    }
    if (!b->list_valid)
        return AD_OK;
    const ad_nlist *l = &b->list;
    for (size_t i = 0; i < b->n && i < l->n_rows; i++)
        for (uint32_t p = l->row_start[i]; p < l->row_start[i + 1]; p++) {
            size_t j = l->partner[p];
            double dx = b->x[i] - b->x[j], dy = b->y[i] - b->y[j], dz = b->z[i] - b->z[j];
            double rs = b->r[i] + b->r[j], d = sqrt(dx * dx + dy * dy + dz * dz);
            if (d >= rs)
                continue;
            const ad_pair_props *pp = &b->props[b->mat[i]][b->mat[j]];
            double reff = b->r[i] * b->r[j] / rs, ov = rs - d;
            const double *xi = l->xi + 3 * p;
            e->elastic_J += ad_hertz_elastic_energy(pp->e_star, reff, ov) +
                            0.5 * 8.0 * pp->g_star * sqrt(reff * ov) *
                                (xi[0] * xi[0] + xi[1] * xi[1] + xi[2] * xi[2]);
        }
    for (size_t i = 0; i < b->n; i++)
        for (int k = 0; k < b->n_wall; k++) {
            if (!b->wall[k].enabled)
                continue;
            ad_wall_hit hits[6];
            int nh = ad_wall_contacts(&b->wall[k], v3(b->x[i], b->y[i], b->z[i]), b->r[i], hits);
            const ad_pair_props *pp = &b->props[b->mat[i]][b->wall[k].def.material];
            for (int q = 0; q < nh; q++)
                e->elastic_J += ad_hertz_elastic_energy(pp->e_star, ad_wall_hit_r_eff(&hits[q], b->r[i]),
                                                        hits[q].overlap);
        }
    return AD_OK;
}

ad_status ad_bed_stats_get(const ad_bed *b, ad_bed_stats *s)
{
    if (!b || !s)
        return ad_fail(NULL, AD_ERR_NULL, "ad_bed_stats_get: NULL argument");
    memset(s, 0, sizeof *s);
    s->particles = b->n;
    s->rebuilds = b->rebuilds;
    s->steps = b->steps;
    s->time_step_s = b->dt;
    s->rayleigh_time_step_s = b->n ? ad_bed_min_rayleigh(b) : 0.0;
    if (b->list_valid) {
        const ad_nlist *l = &b->list;
        s->list_pairs = b->cand.n_pairs; /* the Verlet list of the skin */
        for (size_t i = 0; i < b->n && i < l->n_rows; i++)
            for (uint32_t p = l->row_start[i]; p < l->row_start[i + 1]; p++) {
                size_t j = l->partner[p];
                double dx = b->x[i] - b->x[j], dy = b->y[i] - b->y[j], dz = b->z[i] - b->z[j];
                double rs = b->r[i] + b->r[j], d = sqrt(dx * dx + dy * dy + dz * dz);
                if (d < rs) {
                    s->contacts++;
                    double ratio = (rs - d) / fmin(b->r[i], b->r[j]);
                    if (ratio > s->max_overlap_ratio)
                        s->max_overlap_ratio = ratio;
                }
            }
    }
    for (size_t i = 0; i < b->n; i++)
        for (int k = 0; k < b->n_wall; k++) {
            if (!b->wall[k].enabled)
                continue;
            ad_wall_hit hits[6];
            s->wall_contacts += (size_t)ad_wall_contacts(&b->wall[k], v3(b->x[i], b->y[i], b->z[i]),
                                                         b->r[i], hits);
        }
    s->coordination = b->n ? 2.0 * (double)s->contacts / (double)b->n : 0.0;
    return AD_OK;
}

ad_status ad_bed_solid_fraction(const ad_bed *b, const ad_region *region, int m, double *frac)
{
    if (!b || !region || !frac)
        return ad_fail(NULL, AD_ERR_NULL, "ad_bed_solid_fraction: NULL argument");
    if (region->type != AD_REGION_BOX && region->type != AD_REGION_CYLINDER)
        return ad_fail((ad_errbuf *)&b->err, AD_ERR_INVALID,
                       "solid fraction: region type %d; must be a box or a cylinder", (int)region->type);
    if (m < 2 || m > 2000)
        return ad_fail((ad_errbuf *)&b->err, AD_ERR_INVALID,
                       "solid fraction: samples_per_axis = %d; must be in 2..2000", m);
    ad_vec3 lo, hi;
    ad_region_bounds(region, &lo, &hi);
    ad_hgrid g;
    if (ad_hgrid_init(&g, b->r, b->n, 0.0, b->n))
        return ad_fail((ad_errbuf *)&b->err, AD_ERR_NOMEM, "solid fraction: no memory");
    for (size_t i = 0; i < b->n; i++)
        ad_hgrid_insert(&g, (int32_t)i, b->r[i], b->x[i], b->y[i], b->z[i]);
    size_t inside = 0, covered = 0;
    int32_t heads[64];
    for (int a = 0; a < m; a++)
        for (int c = 0; c < m; c++)
            for (int d = 0; d < m; d++) {
                /* cell-centred lattice */
                ad_vec3 p = v3(lo.x + (hi.x - lo.x) * (a + 0.5) / m, lo.y + (hi.y - lo.y) * (c + 0.5) / m,
                               lo.z + (hi.z - lo.z) * (d + 0.5) / m);
                if (!ad_region_contains(region, p))
                    continue;
                inside++;
                int hit = 0;
                for (int l = 0; l < g.n_levels && !hit; l++) {
                    int nb = ad_hgrid_buckets(&g, l, p.x, p.y, p.z, g.r_max[l], heads, 64);
                    for (int k = 0; k < nb && k < 64 && !hit; k++)
                        for (int32_t j = heads[k]; j >= 0 && !hit; j = g.next[j]) {
                            double dx = p.x - b->x[j], dy = p.y - b->y[j], dz = p.z - b->z[j];
                            hit = dx * dx + dy * dy + dz * dz < b->r[j] * b->r[j];
                        }
                }
                covered += (size_t)hit;
            }
    ad_hgrid_free(&g);
    *frac = inside ? (double)covered / (double)inside : 0.0;
    return AD_OK;
}

typedef struct id_index {
    int64_t id;
    size_t index;
} id_index;

static int cmp_id(const void *a, const void *b)
{
    int64_t x = ((const id_index *)a)->id, y = ((const id_index *)b)->id;
    return (x > y) - (x < y);
}

static uint64_t fnv_bytes(uint64_t h, const void *p, size_t n)
{
    const unsigned char *c = p;
    for (size_t k = 0; k < n; k++) {
        h ^= c[k];
        h *= 1099511628211ULL;
    }
    return h;
}

ad_status ad_bed_state_hash(const ad_bed *b, uint64_t *hash)
{
    if (!b || !hash)
        return ad_fail(NULL, AD_ERR_NULL, "ad_bed_state_hash: NULL argument");
    id_index *k = malloc((b->n ? b->n : 1) * sizeof *k);
    if (!k)
        return ad_fail((ad_errbuf *)&b->err, AD_ERR_NOMEM, "state hash: no memory");
    for (size_t i = 0; i < b->n; i++) {
        k[i].id = b->id[i];
        k[i].index = i;
    }
    qsort(k, b->n, sizeof *k, cmp_id);
    uint64_t h = 1469598103934665603ULL;
    for (size_t q = 0; q < b->n; q++) {
        size_t i = k[q].index;
        const double v[9] = {b->x[i], b->y[i], b->z[i], b->vx[i], b->vy[i], b->vz[i],
                             b->wx[i], b->wy[i], b->wz[i]};
        h = fnv_bytes(h, &b->id[i], sizeof b->id[i]);
        h = fnv_bytes(h, v, sizeof v);
    }
    free(k);
    *hash = h;
    return AD_OK;
}
