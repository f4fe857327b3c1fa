/* Hierarchical spatial hash grid (see hgrid.h). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "bed/hgrid.h"

int ad_hgrid_level_of(double r_min, double r)
{
    int l = 0;
    double top = 2.0 * r_min;
    while (r >= top && l < AD_HGRID_MAX_LEVELS - 1) {
        top *= 2.0;
        l++;
    }
    return l;
}

static uint64_t table_size_for(size_t members)
{
    uint64_t t = 64;
    while (t < 2 * (uint64_t)members)
        t <<= 1;
    return t;
}

int ad_hgrid_prepare(ad_hgrid *g, const double *radius, size_t n, double skin, size_t capacity)
{
    double rmin = INFINITY;
    for (size_t i = 0; i < n; i++)
        if (radius[i] < rmin)
            rmin = radius[i];
    if (!(rmin < INFINITY))
        rmin = 1.0;
    g->r_min = rmin;
    g->n_levels = 0;
    size_t members[AD_HGRID_MAX_LEVELS] = {0};
    for (int l = 0; l < AD_HGRID_MAX_LEVELS; l++)
        g->r_max[l] = 0.0;
    for (size_t i = 0; i < n; i++) {
        int l = ad_hgrid_level_of(rmin, radius[i]);
        members[l]++;
        if (radius[i] > g->r_max[l])
            g->r_max[l] = radius[i];
        if (l + 1 > g->n_levels)
            g->n_levels = l + 1;
    }
    if (g->n_levels == 0)
        g->n_levels = 1;
    for (int l = 0; l < g->n_levels; l++) {
        if (g->r_max[l] == 0.0)
            g->r_max[l] = rmin * (double)(2 << l); /* empty level: its top radius */
        g->cell[l] = 2.0 * g->r_max[l] + skin;
        g->inv_cell[l] = 1.0 / g->cell[l];
        uint64_t t = table_size_for(members[l] ? members[l] : 1);
        g->mask[l] = t - 1;
        if (t > g->table_cap[l]) {
            int32_t *h = realloc(g->head[l], t * sizeof(int32_t));
            if (!h)
                return -1;
            g->head[l] = h;
            g->table_cap[l] = t;
        }
    }
    if (capacity > g->cap || !g->next) {
        size_t c = capacity ? capacity : 1;
        int32_t *nx = realloc(g->next, c * sizeof(int32_t));
        if (!nx)
            return -1;
        g->next = nx;
        g->cap = c;
    }
    ad_hgrid_clear(g);
    return 0;
}

int ad_hgrid_init(ad_hgrid *g, const double *radius, size_t n, double skin, size_t capacity)
{
    memset(g, 0, sizeof *g);
    if (ad_hgrid_prepare(g, radius, n, skin, capacity)) {
        ad_hgrid_free(g);
        return -1;
    }
    return 0;
}

void ad_hgrid_free(ad_hgrid *g)
{
    for (int l = 0; l < AD_HGRID_MAX_LEVELS; l++)
        free(g->head[l]);
    free(g->next);
    memset(g, 0, sizeof *g);
}

void ad_hgrid_clear(ad_hgrid *g)
{
    for (int l = 0; l < g->n_levels; l++) {
        memset(g->head[l], 0xff, (g->mask[l] + 1) * sizeof(int32_t));
        g->count[l] = 0;
    }
}

static inline uint64_t cell_hash(int64_t ix, int64_t iy, int64_t iz)
{
    /* Teschner et al. (2003) spatial hash primes */
    return ((uint64_t)ix * 73856093u) ^ ((uint64_t)iy * 19349663u) ^ ((uint64_t)iz * 83492791u);
}

/* The cell of coordinate v at inverse cell size ic, clamped to ±2^60 so that the conversion
 * is defined for any finite coordinate and radius (far-out cells share the end cells: the
 * hash only groups candidates, the distance test decides) and differences of two cells
 * cannot overflow; 0 where 0 × ∞ leaves no cell (a cell size that underflows). */
static inline int64_t cell_of(double v, double ic)
{
    const double c = floor(v * ic), lim = 1152921504606846976.0; /* 2^60 */
    if (c != c) /* 0 × ∞: a radius so small that its inverse cell size overflows */
        return 0;
    return c < -lim ? -(int64_t)1152921504606846976 : c > lim ? (int64_t)1152921504606846976 : (int64_t)c;
}

void ad_hgrid_insert(ad_hgrid *g, int32_t k, double r, double x, double y, double z)
{
    int l = ad_hgrid_level_of(g->r_min, r);
    if (l >= g->n_levels)
        l = g->n_levels - 1;
    double ic = g->inv_cell[l];
    uint64_t b = cell_hash(cell_of(x, ic), cell_of(y, ic), cell_of(z, ic)) & g->mask[l];
    g->next[k] = g->head[l][b];
    g->head[l][b] = k;
    g->count[l]++;
}

static int cmp_u64(const void *a, const void *b)
{
    uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
    return (x > y) - (x < y);
}

int ad_hgrid_buckets(const ad_hgrid *g, int level, double x, double y, double z, double reach,
                     int32_t *heads, int cap)
{
    if (level >= g->n_levels || g->count[level] == 0)
        return 0;
    const double ic = g->inv_cell[level];
    const int64_t x0 = cell_of(x - reach, ic), x1 = cell_of(x + reach, ic);
    const int64_t y0 = cell_of(y - reach, ic), y1 = cell_of(y + reach, ic);
    const int64_t z0 = cell_of(z - reach, ic), z1 = cell_of(z + reach, ic);
    uint64_t small[64];
    uint64_t *ids = small;
    /* a reach over more cells than the level has buckets visits every bucket once instead */
    const size_t nbucket = (size_t)g->mask[level] + 1;
    const double ncell_d = (double)(x1 - x0 + 1) * (double)(y1 - y0 + 1) * (double)(z1 - z0 + 1);
    const int all = ncell_d > (double)nbucket;
    const size_t ncell = all ? nbucket : (size_t)ncell_d;
    if (ncell > 64) {
        ids = malloc(ncell * sizeof *ids);
        if (!ids)
            return -1;
    }
    size_t m = 0;
    if (all) {
        for (size_t b = 0; b < nbucket; b++)
            if (g->head[level][b] >= 0)
                ids[m++] = b;
    } else {
        for (int64_t iz = z0; iz <= z1; iz++)
            for (int64_t iy = y0; iy <= y1; iy++)
                for (int64_t ix = x0; ix <= x1; ix++) {
                    uint64_t b = cell_hash(ix, iy, iz) & g->mask[level];
                    if (g->head[level][b] >= 0)
                        ids[m++] = b;
                }
    }
    if (m > 1) {
        if (m <= 32) { /* insertion sort for the common 27-cell case */
            for (size_t a = 1; a < m; a++) {
                uint64_t v = ids[a];
                size_t c = a;
                while (c > 0 && ids[c - 1] > v) {
                    ids[c] = ids[c - 1];
                    c--;
                }
                ids[c] = v;
            }
        } else {
            qsort(ids, m, sizeof *ids, cmp_u64);
        }
    }
    int out = 0;
    for (size_t a = 0; a < m; a++) {
        if (a > 0 && ids[a] == ids[a - 1])
            continue;
        if (out < cap)
            heads[out] = g->head[level][ids[a]];
        out++;
    }
    if (ids != small)
        free(ids);
    return out;
}
