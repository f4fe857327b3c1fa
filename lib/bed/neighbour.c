/* Two-level half list. The Verlet list of the skin (b->cand) comes from the hierarchical
 * grid; the contact list (b->list) is filtered from it with a smaller inner skin, carries the
 * contact history across rebuilds and refilters (and across re-orderings), and holds the
 * reverse index for the deterministic gather. The force pass walks the contact list only. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "bed/bed_internal.h"
#include "bed/hgrid.h"
#include "bond/bonds.h"
#include "common/parallel.h"
#include "common/sort.h"

void ad_nlist_free(ad_nlist *l)
{
    free(l->row_start);
    free(l->partner);
    free(l->touch);
    free(l->xi);
    free(l->mr);
    free(l->jload);
    free(l->rev_start);
    free(l->jslot);
    free(l->glo);
    free(l->ghi);
    free(l->gdone);
    memset(l, 0, sizeof *l);
}

static int nlist_reserve_rows(ad_nlist *l, size_t n_rows)
{
    if (n_rows <= l->rows_cap && l->row_start) { /* no allocation in steady state */
        l->n_rows = n_rows;
        l->n_gblocks = (n_rows + AD_BLOCK - 1) / AD_BLOCK;
        return 0;
    }
    uint32_t *a = realloc(l->row_start, (n_rows + 1) * sizeof *a);
    if (!a)
        return -1;
    l->row_start = a;
    uint32_t *c = realloc(l->rev_start, (n_rows + 1) * sizeof *c);
    if (!c)
        return -1;
    l->rev_start = c;
    l->n_rows = n_rows;
    const size_t ng = (n_rows + AD_BLOCK - 1) / AD_BLOCK + 1;
    uint32_t *lo = realloc(l->glo, ng * sizeof *lo);
    if (!lo)
        return -1;
    l->glo = lo;
    uint32_t *hi = realloc(l->ghi, ng * sizeof *hi);
    if (!hi)
        return -1;
    l->ghi = hi;
    uint8_t *dn = realloc(l->gdone, ng);
    if (!dn)
        return -1;
    l->gdone = dn;
    l->n_gblocks = ng - 1;
    l->rows_cap = n_rows;
    return 0;
}

static int nlist_reserve_pairs(ad_nlist *l, size_t n_pairs, int want_mr)
{
    /* the rolling springs grow with the rest whenever the list has them: a list that kept
       them after its bed stopped wanting them (or read them from a checkpoint) must not
       fall behind the other arrays; and the arrays exist even for no pairs, so that a row
       pointer is never an offset from NULL */
    if (n_pairs <= l->cap && l->partner && (!want_mr || l->mr))
        return 0;
    size_t c = l->cap > n_pairs ? l->cap : n_pairs + n_pairs / 4 + 64;
#define GROW(ptr, per)                                  \
    do {                                                \
        void *q_ = realloc((ptr), c * (per));           \
        if (!q_)                                        \
            return -1;                                  \
        (ptr) = q_;                                     \
    } while (0)
    GROW(l->partner, sizeof(uint32_t));
    GROW(l->touch, sizeof(uint8_t));
    GROW(l->xi, 3 * sizeof(double));
    GROW(l->jload, 6 * sizeof(double));
    GROW(l->jslot, sizeof(uint32_t));
    if (want_mr || l->mr)
        GROW(l->mr, 3 * sizeof(double));
#undef GROW
    l->cap = c;
    return 0;
}

ad_status ad_nlist_copy(ad_nlist *dst, const ad_nlist *src)
{
    memset(dst, 0, sizeof *dst);
    if (!src->row_start)
        return AD_OK;
    if (nlist_reserve_rows(dst, src->n_rows) || nlist_reserve_pairs(dst, src->cap, src->mr != NULL))
        return AD_ERR_NOMEM;
    memcpy(dst->row_start, src->row_start, (src->n_rows + 1) * sizeof(uint32_t));
    memcpy(dst->rev_start, src->rev_start, (src->n_rows + 1) * sizeof(uint32_t));
    if (src->n_gblocks) { /* memcpy of zero bytes from NULL is still undefined */
        memcpy(dst->glo, src->glo, src->n_gblocks * sizeof(uint32_t));
        memcpy(dst->ghi, src->ghi, src->n_gblocks * sizeof(uint32_t));
    }
    size_t np = src->n_pairs;
    if (np) {
        memcpy(dst->partner, src->partner, np * sizeof(uint32_t));
        memcpy(dst->touch, src->touch, np);
        memcpy(dst->xi, src->xi, np * 3 * sizeof(double));
        memcpy(dst->jload, src->jload, np * 6 * sizeof(double));
        memcpy(dst->jslot, src->jslot, np * sizeof(uint32_t));
        if (src->mr)
            memcpy(dst->mr, src->mr, np * 3 * sizeof(double));
    }
    dst->n_pairs = np;
    return AD_OK;
}

void ad_cand_free(ad_cand *c)
{
    free(c->row_start);
    free(c->partner);
    memset(c, 0, sizeof *c);
}

int ad_cand_reserve(ad_cand *c, size_t n_rows, size_t n_pairs)
{
    if (n_rows + 1 > c->rows_cap) {
        uint32_t *a = realloc(c->row_start, (n_rows + 1) * sizeof *a);
        if (!a)
            return -1;
        c->row_start = a;
        c->rows_cap = n_rows + 1;
    }
    c->n_rows = n_rows;
    if (n_pairs > c->cap || !c->partner) {
        size_t cap = n_pairs + n_pairs / 4 + 64;
        uint32_t *q = realloc(c->partner, cap * sizeof *q);
        if (!q)
            return -1;
        c->partner = q;
        c->cap = cap;
    }
    return 0;
}

ad_status ad_cand_copy(ad_cand *dst, const ad_cand *src)
{
    memset(dst, 0, sizeof *dst);
    if (!src->row_start)
        return AD_OK;
    if (ad_cand_reserve(dst, src->n_rows, src->n_pairs))
        return AD_ERR_NOMEM;
    memcpy(dst->row_start, src->row_start, (src->n_rows + 1) * sizeof(uint32_t));
    if (src->n_pairs)
        memcpy(dst->partner, src->partner, src->n_pairs * sizeof(uint32_t));
    dst->n_pairs = src->n_pairs;
    return AD_OK;
}

/* Partners of particle i (pairs it owns): j on a higher level, or on the same level with
 * j > i. Writes up to cap partners to out (if non-NULL); returns the count. */
static size_t find_partners(const ad_bed *b, const ad_hgrid *g, size_t i, uint32_t *out)
{
    const double xi = b->x[i], yi = b->y[i], zi = b->z[i], ri = b->r[i];
    const double skin = b->skin;
    const int li = ad_hgrid_level_of(g->r_min, ri);
    size_t cnt = 0;
    int32_t heads[27];
    for (int l = li; l < g->n_levels; l++) {
        int nb = ad_hgrid_buckets(g, l, xi, yi, zi, ri + g->r_max[l] + skin, heads, 27);
        for (int k = 0; k < nb && k < 27; k++)
            for (int32_t j = heads[k]; j >= 0; j = g->next[j]) {
                if (l == li && (size_t)j <= i)
                    continue;
                double dx = xi - b->x[j], dy = yi - b->y[j], dz = zi - b->z[j];
                double cut = ri + b->r[j] + skin;
                if (dx * dx + dy * dy + dz * dz < cut * cut) {
                    if (out)
                        out[cnt] = (uint32_t)j;
                    cnt++;
                }
            }
    }
    return cnt;
}

/* Index of partner j in row i of list l, or −1. */
static long find_pair(const ad_nlist *l, size_t i, size_t j)
{
    if (i >= l->n_rows)
        return -1;
    for (uint32_t p = l->row_start[i]; p < l->row_start[i + 1]; p++)
        if (l->partner[p] == j)
            return (long)p;
    return -1;
}

void ad_nlist_derive_index(ad_nlist *nl, uint32_t *cursor)
{
    const size_t n = nl->n_rows, np = nl->n_pairs;
    /* reverse index: for each particle, the slots of the pairs where it is the partner,
     * ordered by pair index (stable counting sort; serial, O(pairs), only at rebuilds) */
    memset(nl->rev_start, 0, (n + 1) * sizeof(uint32_t));
    for (size_t p = 0; p < np; p++)
        nl->rev_start[nl->partner[p] + 1]++;
    for (size_t i = 0; i < n; i++)
        nl->rev_start[i + 1] += nl->rev_start[i];
    memcpy(cursor, nl->rev_start, (n + 1) * sizeof *cursor);
    for (size_t p = 0; p < np; p++)
        nl->jslot[p] = cursor[nl->partner[p]]++;
    /* gather blocks: the span of rows whose pairs touch the block's particles */
    for (size_t gb = 0; gb < nl->n_gblocks; gb++) {
        const size_t i0 = gb * AD_BLOCK, i1 = i0 + AD_BLOCK < n ? i0 + AD_BLOCK : n;
        nl->glo[gb] = (uint32_t)i0;
        nl->ghi[gb] = (uint32_t)(i1 - 1);
    }
    for (size_t i = 0; i < n; i++)
        for (uint32_t p = nl->row_start[i]; p < nl->row_start[i + 1]; p++) {
            const size_t gb = nl->partner[p] / AD_BLOCK;
            if (i < nl->glo[gb])
                nl->glo[gb] = (uint32_t)i;
            if (i > nl->ghi[gb])
                nl->ghi[gb] = (uint32_t)i;
        }
}

/* Positions the filter reads: the arrays (stride 1) or the packed state (stride 4). */
typedef struct pos_src {
    const double *x, *y, *z, *r;
    size_t stride;
} pos_src;

/* 1 if particles i and j (i < bs->n_rows) are joined by an intact bond. */
static int bonded_intact(const ad_bonds *bs, size_t i, size_t j)
{
    for (uint32_t q = bs->inc_start[i]; q < bs->inc_start[i + 1]; q++) {
        const uint32_t k = bs->inc[q] >> 1;
        if (bs->alive[k] && ad_bonds_joins(bs, k, i, j))
            return 1;
    }
    return 0;
}

/* 1 if j is in cand row i (rows ascending). */
static int in_cand_row(const ad_cand *c, size_t i, size_t j)
{
    for (uint32_t p = c->row_start[i]; p < c->row_start[i + 1]; p++)
        if (c->partner[p] >= j)
            return c->partner[p] == j;
    return 0;
}

/* Pairs of cand row i within the inner skin at positions ps, and the pairs of i joined by
 * an intact bond (bs, may be NULL) whatever their distance, so that the force pass meets
 * every intact bond in the contact batch of its pair: a bonded pair in cand keeps cand's
 * orientation, one not in cand (stretched past the skin, or bonded after the grid search)
 * goes to the row of its bond's pa. Writes up to the row's count (if out is non-NULL);
 * returns the count. Rows stay ascending. */
static size_t filter_row(const ad_cand *c, pos_src ps, size_t i, double skin_in, const ad_bonds *bs,
                         uint32_t *out)
{
    const size_t s = ps.stride;
    const double xi = ps.x[s * i], yi = ps.y[s * i], zi = ps.z[s * i], ri = ps.r[s * i];
    const int bonded = bs && i < bs->n_rows && bs->inc_start[i] < bs->inc_start[i + 1];
    size_t cnt = 0;
    for (uint32_t p = c->row_start[i]; p < c->row_start[i + 1]; p++) {
        const size_t j = c->partner[p];
        const double dx = xi - ps.x[s * j], dy = yi - ps.y[s * j], dz = zi - ps.z[s * j];
        const double cut = ri + ps.r[s * j] + skin_in;
        if (dx * dx + dy * dy + dz * dz < cut * cut || (bonded && bonded_intact(bs, i, j))) {
            if (out)
                out[cnt] = (uint32_t)j;
            cnt++;
        }
    }
    if (!bonded)
        return cnt;
    for (uint32_t q = bs->inc_start[i]; q < bs->inc_start[i + 1]; q++) {
        const uint32_t k = bs->inc[q] >> 1;
        if (!bs->alive[k] || bs->pa[k] != i)
            continue;
        const size_t j = bs->pb[k];
        if ((i < c->n_rows && in_cand_row(c, i, j)) || (j < c->n_rows && in_cand_row(c, j, i)))
            continue;
        if (out) { /* insert, keeping the row ascending */
            size_t m = cnt;
            while (m > 0 && out[m - 1] > j)
                m--;
            memmove(out + m + 1, out + m, (cnt - m) * sizeof *out);
            out[m] = (uint32_t)j;
        }
        cnt++;
    }
    return cnt;
}

/* Builds b->list from b->cand at positions ps (history from the previous list through
 * old_of_new), the reverse index and the gather blocks; records ps as the filter's
 * reference positions. */
static ad_status build_inner(ad_bed *b, const size_t *old_of_new, pos_src ps)
{
    const size_t n = b->n;
    ad_nlist *nl = &b->spare;
    const ad_nlist *ol = &b->list;
    const ad_cand *cd = &b->cand;
    const int have_old = b->list_valid && ol->row_start != NULL;
    const double skin_in = ad_bed_inner_skin(b);
    const ad_bonds *bs = b->bonds && b->bonds->n && b->bonds->n_rows == n ? b->bonds : NULL;
    if (n + 1 > b->cursor_cap) { /* a clone starts without one */
        uint32_t *c = realloc(b->cursor, (n + 1) * sizeof *c);
        if (!c)
            return ad_fail(&b->err, AD_ERR_NOMEM, "bed: no memory for the reverse index");
        b->cursor = c;
        b->cursor_cap = n + 1;
    }
    if (nlist_reserve_rows(nl, n))
        return ad_fail(&b->err, AD_ERR_NOMEM, "bed: no memory for the neighbour list");
    const int nth = b->threads;
    nl->row_start[0] = 0;
#pragma omp parallel for schedule(static) num_threads(ad_threads(nth)) if (n >= b->par_min)
    for (size_t i = 0; i < n; i++)
        nl->row_start[i + 1] = (uint32_t)filter_row(cd, ps, i, skin_in, bs, NULL);
    for (size_t i = 0; i < n; i++)
        nl->row_start[i + 1] += nl->row_start[i];
    size_t np = nl->row_start[n];
    if (np >= UINT32_MAX || nlist_reserve_pairs(nl, np, b->uses_type_c))
        return ad_fail(&b->err, AD_ERR_NOMEM, "bed: no memory for %zu neighbour pairs", np);
    nl->n_pairs = np;
    const int want_mr = nl->mr != NULL, old_mr = have_old && ol->mr != NULL;
#pragma omp parallel for schedule(static) num_threads(ad_threads(nth)) if (n >= b->par_min)
    for (size_t i = 0; i < n; i++) {
        uint32_t *row = nl->partner + nl->row_start[i];
        size_t m = filter_row(cd, ps, i, skin_in, bs, row);
        for (size_t k = 0; k < m; k++) {
            size_t p = nl->row_start[i] + k, j = row[k];
            double *xi = nl->xi + 3 * p;
            double sign = 1.0;
            long q = -1;
            xi[0] = xi[1] = xi[2] = 0.0;
            nl->touch[p] = 0;
            if (want_mr)
                nl->mr[3 * p] = nl->mr[3 * p + 1] = nl->mr[3 * p + 2] = 0.0;
            if (have_old) {
                size_t oi = old_of_new ? old_of_new[i] : i, oj = old_of_new ? old_of_new[j] : j;
                q = find_pair(ol, oi, oj);
                if (q < 0) {
                    q = find_pair(ol, oj, oi);
                    sign = -1.0; /* pair seen from the other side: ξ and M flip */
                }
            }
            if (q >= 0 && ol->touch[q]) {
                nl->touch[p] = 1;
                for (int c = 0; c < 3; c++)
                    xi[c] = sign * ol->xi[3 * q + c];
                if (want_mr && old_mr)
                    for (int c = 0; c < 3; c++)
                        nl->mr[3 * p + c] = sign * ol->mr[3 * q + c];
            }
        }
    }
    ad_nlist_derive_index(nl, b->cursor);
    /* j-side loads: zero until the pair is next evaluated in contact */
    if (np)
        memset(nl->jload, 0, np * 6 * sizeof(double));
    /* swap buffers: the new list becomes current, the old one the spare */
    ad_nlist t = b->list;
    b->list = b->spare;
    b->spare = t;
    for (size_t i = 0; i < n; i++) {
        b->x1[i] = ps.x[ps.stride * i];
        b->y1[i] = ps.y[ps.stride * i];
        b->z1[i] = ps.z[ps.stride * i];
    }
    b->list_valid = 1;
    b->list_gen++;
    b->growth_at_inner = b->growth_since_build;
    b->inner_step = b->steps;
    return AD_OK;
}

ad_status ad_bed_build_list(ad_bed *b, const size_t *old_of_new)
{
    const size_t n = b->n;
    for (size_t i = 0; i < n; i++) /* the grid hashes floor(x/cell): positions must be sane */
        if (!(fabs(b->x[i]) < 1e12 && fabs(b->y[i]) < 1e12 && fabs(b->z[i]) < 1e12)) {
            b->failed = 1;
            return ad_fail(&b->err, AD_ERR_DIVERGED,
                           "bed: particle id %lld has a non-finite or runaway position (%g, %g, %g) m",
                           (long long)b->id[i], b->x[i], b->y[i], b->z[i]);
        }
    /* the bed's own grid and cursor buffers: reallocated only when the bed grows */
    ad_hgrid *const gp = &b->grid;
    if (ad_hgrid_prepare(gp, b->r, n, b->skin, n))
        return ad_fail(&b->err, AD_ERR_NOMEM, "bed: no memory for the neighbour grid");
    for (size_t i = 0; i < n; i++)
        ad_hgrid_insert(gp, (int32_t)i, b->r[i], b->x[i], b->y[i], b->z[i]);
    const ad_hgrid g = *gp; /* a read-only copy for the parallel loops */
    ad_cand *cd = &b->cand;
    if (ad_cand_reserve(cd, n, 0))
        return ad_fail(&b->err, AD_ERR_NOMEM, "bed: no memory for the neighbour list");
    const int nth = b->threads;
    cd->row_start[0] = 0;
#pragma omp parallel for schedule(static) num_threads(ad_threads(nth)) if (n >= b->par_min)
    for (size_t i = 0; i < n; i++)
        cd->row_start[i + 1] = (uint32_t)find_partners(b, &g, i, NULL);
    for (size_t i = 0; i < n; i++)
        cd->row_start[i + 1] += cd->row_start[i];
    const size_t np = cd->row_start[n];
    if (np >= UINT32_MAX || ad_cand_reserve(cd, n, np))
        return ad_fail(&b->err, AD_ERR_NOMEM, "bed: no memory for %zu neighbour pairs", np);
    cd->n_pairs = np;
#pragma omp parallel for schedule(static) num_threads(ad_threads(nth)) if (n >= b->par_min)
    for (size_t i = 0; i < n; i++) {
        uint32_t *row = cd->partner + cd->row_start[i];
        ad_sort_u32(row, find_partners(b, &g, i, row));
    }
    for (size_t i = 0; i < n; i++) {
        b->x0[i] = b->x[i];
        b->y0[i] = b->y[i];
        b->z0[i] = b->z[i];
    }
    b->list_dirty = 0;
    b->growth_since_build = 0.0;
    b->rebuilds++;
    const pos_src ps = {b->x, b->y, b->z, b->r, 1};
    const ad_status st = build_inner(b, old_of_new, ps);
    if (st != AD_OK)
        b->list_dirty = 1; /* b->list no longer matches b->cand */
    return st;
}

ad_status ad_bed_refilter_list(ad_bed *b)
{
    /* adapt the inner skin: a filter costs about one pass over the Verlet list, so one every
     * few steps is too often, and a long interval means the skin could be tighter */
    const long interval = b->steps - b->inner_step;
    if (interval < 16)
        b->inner_frac = fmin(1.0, 2.0 * b->inner_frac);
    else if (interval > 256)
        b->inner_frac = fmax(1.0 / 32.0, 0.5 * b->inner_frac);
    return ad_bed_filter_list(b);
}

ad_status ad_bed_filter_list(ad_bed *b)
{
    const pos_src ps = {b->pos4, b->pos4 + 1, b->pos4 + 2, b->pos4 + 3, 4};
    return build_inner(b, NULL, ps);
}
