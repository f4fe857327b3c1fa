/* Bond model recipes, bond formation on a bed, per-step evaluation, breakage log, flags. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <gsl/gsl_sf_gamma.h>

#include "bed/bed_internal.h"
#include "bed/hgrid.h"
#include "bond/bonds.h"
#include "common/parallel.h"
#include "common/sort.h"
#include "common/vec3.h"

struct ad_bond_model {
    ad_bond_model_def def;
};

ad_bond_model_def ad_bond_model_def_default(void)
{
    ad_bond_model_def d;
    memset(&d, 0, sizeof d);
    d.disk_scale = 1.0;
    d.contact_radius_ratio = 1.0002;
    d.seed = 1;
    d.stressed_fraction = 0.5;
    for (int z = 0; z < AD_MAX_ZONES; z++)
        d.zone_strength_factor[z] = d.zone_stiffness_factor[z] = 1.0;
    return d;
}

#define POSITIVE(v) ((v) > 0 && isfinite(v))

ad_status ad_bond_model_create(const ad_bond_model_def *d, ad_bond_model **out)
{
    if (!out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_bond_model_create: out is NULL");
    *out = NULL;
    if (!d)
        return ad_fail(NULL, AD_ERR_NULL, "ad_bond_model_create: def is NULL");
    if (!POSITIVE(d->normal_stiffness_N_m3))
        return ad_fail(NULL, AD_ERR_INVALID, "bond: normal_stiffness_N_m3 = %g N/m^3; must be > 0",
                       d->normal_stiffness_N_m3);
    if (!POSITIVE(d->shear_stiffness_N_m3))
        return ad_fail(NULL, AD_ERR_INVALID, "bond: shear_stiffness_N_m3 = %g N/m^3; must be > 0",
                       d->shear_stiffness_N_m3);
    if (!POSITIVE(d->critical_normal_stress_Pa))
        return ad_fail(NULL, AD_ERR_INVALID, "bond: critical_normal_stress_Pa = %g Pa; must be > 0",
                       d->critical_normal_stress_Pa);
    if (!POSITIVE(d->critical_shear_stress_Pa))
        return ad_fail(NULL, AD_ERR_INVALID, "bond: critical_shear_stress_Pa = %g Pa; must be > 0",
                       d->critical_shear_stress_Pa);
    if (!(d->disk_scale > 0 && d->disk_scale <= 2))
        return ad_fail(NULL, AD_ERR_INVALID, "bond: disk_scale = %g; must be in (0, 2]", d->disk_scale);
    if (!(d->contact_radius_ratio >= 1 && d->contact_radius_ratio <= 2))
        return ad_fail(NULL, AD_ERR_INVALID, "bond: contact_radius_ratio = %g; must be in [1, 2]",
                       d->contact_radius_ratio);
    if (!(d->damping_ratio >= 0 && d->damping_ratio <= 10))
        return ad_fail(NULL, AD_ERR_INVALID, "bond: damping_ratio = %g; must be in [0, 10]", d->damping_ratio);
    if (!(d->weibull_modulus >= 0 && d->weibull_modulus <= 1000))
        return ad_fail(NULL, AD_ERR_INVALID, "bond: weibull_modulus = %g; must be 0 (off) or in (0, 1000]",
                       d->weibull_modulus);
    if (!(d->stressed_fraction > 0 && d->stressed_fraction <= 1))
        return ad_fail(NULL, AD_ERR_INVALID, "bond: stressed_fraction = %g; must be in (0, 1]",
                       d->stressed_fraction);
    for (int z = 0; z < AD_MAX_ZONES; z++)
        if (!POSITIVE(d->zone_strength_factor[z]) || !POSITIVE(d->zone_stiffness_factor[z]))
            return ad_fail(NULL, AD_ERR_INVALID, "bond: zone %d factors (%g, %g); must be > 0", z,
                           d->zone_strength_factor[z], d->zone_stiffness_factor[z]);
    if (d->n_regions < 0 || d->n_regions > AD_MAX_BOND_REGIONS)
        return ad_fail(NULL, AD_ERR_INVALID, "bond: n_regions = %d; must be in 0..%d", d->n_regions,
                       AD_MAX_BOND_REGIONS);
    for (int k = 0; k < d->n_regions; k++) {
        const ad_bond_region *r = &d->regions[k];
        if (r->region.type != AD_REGION_BOX && r->region.type != AD_REGION_CYLINDER)
            return ad_fail(NULL, AD_ERR_INVALID, "bond: region %d type %d; must be a box or a cylinder", k,
                           (int)r->region.type);
        if (!POSITIVE(r->strength_factor) || !POSITIVE(r->stiffness_factor))
            return ad_fail(NULL, AD_ERR_INVALID, "bond: region %d factors (%g, %g); must be > 0", k,
                           r->strength_factor, r->stiffness_factor);
    }
    ad_bond_model *m = malloc(sizeof *m);
    if (!m)
        return ad_fail(NULL, AD_ERR_NOMEM, "ad_bond_model_create: out of memory");
    m->def = *d;
    *out = m;
    return AD_OK;
}

void ad_bond_model_destroy(ad_bond_model *m) { free(m); }

void ad_bonds_free(ad_bonds *bs)
{
    if (!bs)
        return;
    free(bs->pa);
    free(bs->pb);
    free(bs->c);
    free(bs->st);
    free(bs->alive);
    free(bs->broke_now);
    free(bs->ratio);
    for (int q = 0; q < BF_COUNT; q++)
        free(bs->fv[q]);
    free(bs->pbond);
    free(bs->brk_pos);
    free(bs->inc_start);
    free(bs->inc);
    free(bs->log);
    free(bs);
}

static int reserve(ad_bonds *bs, size_t cap)
{
    if (cap <= bs->cap)
        return 0;
    size_t c = bs->cap ? bs->cap : 256;
    while (c < cap)
        c *= 2;
#define GROW(p, per)                             \
    do {                                         \
        void *q_ = realloc((p), c * (per));      \
        if (!q_)                                 \
            return -1;                           \
        (p) = q_;                                \
    } while (0)
    GROW(bs->pa, sizeof(uint32_t));
    GROW(bs->pb, sizeof(uint32_t));
    GROW(bs->c, sizeof(ad_bond_const));
    { /* the state records on cache lines */
        double *q_ = aligned_alloc(64, c * BS_COUNT * sizeof(double));
        if (!q_)
            return -1;
        if (bs->n)
            memcpy(q_, bs->st, bs->n * BS_COUNT * sizeof(double));
        free(bs->st);
        bs->st = q_;
    }
    GROW(bs->alive, 1);
    GROW(bs->broke_now, 1);
    GROW(bs->ratio, sizeof(float));
    for (int q = 0; q < BF_COUNT; q++)
        GROW(bs->fv[q], sizeof(double));
#undef GROW
    bs->cap = c;
    return 0;
}

/* The step's form of the bond constants: the stiffnesses as ad_bond_eval computes them,
 * and the breakage stresses divided by their critical values. */
static void derive_fast(ad_bonds *bs)
{
    bs->damped = 0;
    for (size_t k = 0; k < bs->n; k++) {
        const ad_bond_const *c = &bs->c[k];
        double *const *f = bs->fv;
        f[BF_KN][k] = c->sn * c->area;
        f[BF_KT][k] = c->st * c->area;
        f[BF_KTOR][k] = c->st * c->polar;
        f[BF_KBEND][k] = c->sn * 0.5 * c->polar;
        f[BF_R0][k] = c->r0;
        const double inertia = 0.5 * c->polar;
        f[BF_SA][k] = 1.0 / (c->area * c->sigma_c);
        f[BF_SB][k] = c->radius / (inertia * c->sigma_c);
        f[BF_TA][k] = 1.0 / (c->area * c->tau_c);
        f[BF_TB][k] = c->radius / (c->polar * c->tau_c);
        bs->damped |= c->damping > 0.0;
    }
    /* a bed of one bond recipe shares its constants: the step then reads one copy */
    bs->uniform_k = bs->uniform_s = bs->n > 0;
    for (int q = 0; q < BF_COUNT; q++)
        bs->ufv[q] = bs->n > 0 ? bs->fv[q][0] : 0.0;
    for (size_t k = 1; k < bs->n; k++) {
        for (int q = BF_KN; q <= BF_KTOR; q++)
            bs->uniform_k &= memcmp(&bs->fv[q][k], &bs->ufv[q], sizeof(double)) == 0;
        for (int q = BF_SA; q <= BF_TB; q++)
            bs->uniform_s &= memcmp(&bs->fv[q][k], &bs->ufv[q], sizeof(double)) == 0;
    }
}

/* Restores the order by pa (stable, so bonds of one particle keep their order): a counting
 * sort applied to every per-bond array. 0, or -1 without memory. */
static int order_by_owner(ad_bonds *bs, size_t n_rows)
{
    const size_t n = bs->n;
    int sorted = 1;
    for (size_t k = 1; k < n && sorted; k++)
        sorted = bs->pa[k - 1] <= bs->pa[k];
    if (sorted)
        return 0;
    uint32_t *start = calloc(n_rows + 1, sizeof *start);
    size_t *old_of_new = malloc(n * sizeof *old_of_new);
    void *tmp = malloc(n * sizeof(ad_bond_const));
    if (!start || !old_of_new || !tmp) {
        free(start);
        free(old_of_new);
        free(tmp);
        return -1;
    }
    for (size_t k = 0; k < n; k++)
        start[bs->pa[k] + 1]++;
    for (size_t i = 0; i < n_rows; i++)
        start[i + 1] += start[i];
    for (size_t k = 0; k < n; k++)
        old_of_new[start[bs->pa[k]]++] = k;
#define PERMUTE(arr, type)                                        \
    do {                                                          \
        type *t_ = tmp;                                           \
        for (size_t k = 0; k < n; k++)                            \
            t_[k] = (arr)[old_of_new[k]];                         \
        memcpy((arr), t_, n * sizeof(type));                      \
    } while (0)
    PERMUTE(bs->pa, uint32_t);
    PERMUTE(bs->pb, uint32_t);
    PERMUTE(bs->c, ad_bond_const);
    {
        double *t_ = tmp; /* n × BS_COUNT fits: an ad_bond_const has more doubles */
        for (size_t k = 0; k < n; k++)
            memcpy(t_ + BS_COUNT * k, bs->st + BS_COUNT * old_of_new[k], BS_COUNT * sizeof(double));
        memcpy(bs->st, t_, n * BS_COUNT * sizeof(double));
    }
    PERMUTE(bs->alive, uint8_t);
    PERMUTE(bs->broke_now, uint8_t);
    PERMUTE(bs->ratio, float);
#undef PERMUTE
    free(start);
    free(old_of_new);
    free(tmp);
    return 0;
}

#define REALLOC(p, count)                                  \
    do {                                                   \
        void *q_ = realloc((p), (count) * sizeof *(p));    \
        if (!q_)                                           \
            return -1;                                     \
        (p) = q_;                                          \
    } while (0)

/* The bonds in order by pa, then the incident index (for each particle its bonds by
 * ascending bond index) and the derived constants; the pair map is to be rebuilt. */
static int build_incidence(ad_bonds *bs, size_t n_rows)
{
    for (size_t k = 0; k < bs->n; k++)
        if (bs->pa[k] >= n_rows || bs->pb[k] >= n_rows)
            return -1;
    if (order_by_owner(bs, n_rows))
        return -1;
    const size_t n = bs->n;
    REALLOC(bs->inc_start, n_rows + 2);
    REALLOC(bs->inc, 2 * n + 1);
    REALLOC(bs->brk_pos, 3 * (n + 1));
    uint32_t *st = bs->inc_start, *inc = bs->inc;
    bs->n_rows = n_rows;
    bs->map_gen = -1;
    memset(st, 0, (n_rows + 2) * sizeof *st);
    for (size_t k = 0; k < n; k++) {
        st[bs->pa[k] + 2]++;
        st[bs->pb[k] + 2]++;
    }
    for (size_t i = 0; i < n_rows; i++)
        st[i + 2] += st[i + 1];
    for (size_t k = 0; k < n; k++) { /* bonds in index order: each row stays sorted */
        inc[st[bs->pa[k] + 1]++] = (uint32_t)(2 * k);
        inc[st[bs->pb[k] + 1]++] = (uint32_t)(2 * k + 1);
    }
    derive_fast(bs);
    return 0;
}
#undef REALLOC

ad_bonds *ad_bonds_clone(const ad_bonds *src)
{
    ad_bonds *bs = calloc(1, sizeof *bs);
    if (!bs)
        return NULL;
    bs->stressed_fraction = src->stressed_fraction;
    bs->critical_step = src->critical_step;
    bs->broken_tension = src->broken_tension;
    bs->broken_shear = src->broken_shear;
    if (reserve(bs, src->n ? src->n : 1)) {
        ad_bonds_free(bs);
        return NULL;
    }
    bs->n = src->n;
    memcpy(bs->pa, src->pa, src->n * sizeof(uint32_t));
    memcpy(bs->pb, src->pb, src->n * sizeof(uint32_t));
    memcpy(bs->c, src->c, src->n * sizeof(ad_bond_const));
    memcpy(bs->st, src->st, src->n * BS_COUNT * sizeof(double));
    memcpy(bs->alive, src->alive, src->n);
    memcpy(bs->broke_now, src->broke_now, src->n);
    memcpy(bs->ratio, src->ratio, src->n * sizeof(float));
    if (src->n_log) {
        bs->log = malloc(src->n_log * sizeof *bs->log);
        if (!bs->log) {
            ad_bonds_free(bs);
            return NULL;
        }
        memcpy(bs->log, src->log, src->n_log * sizeof *bs->log);
        bs->n_log = bs->cap_log = src->n_log;
    }
    if (build_incidence(bs, src->n_rows)) {
        ad_bonds_free(bs);
        return NULL;
    }
    return bs;
}

int ad_bonds_remap(ad_bonds *bs, const size_t *old_of_new, size_t n_new, size_t n_old)
{
    uint32_t *new_of_old = malloc((n_old ? n_old : 1) * sizeof *new_of_old);
    if (!new_of_old)
        return -1;
    for (size_t i = 0; i < n_old; i++)
        new_of_old[i] = UINT32_MAX;
    for (size_t i = 0; i < n_new; i++)
        new_of_old[old_of_new[i]] = (uint32_t)i;
    size_t m = 0;
    for (size_t k = 0; k < bs->n; k++) {
        uint32_t a = new_of_old[bs->pa[k]], b = new_of_old[bs->pb[k]];
        if (a == UINT32_MAX || b == UINT32_MAX)
            continue; /* a particle of the bond was removed */
        bs->pa[m] = a;
        bs->pb[m] = b;
        bs->c[m] = bs->c[k];
        memmove(bs->st + BS_COUNT * m, bs->st + BS_COUNT * k, BS_COUNT * sizeof(double));
        bs->alive[m] = bs->alive[k];
        bs->broke_now[m] = 0;
        bs->ratio[m] = bs->ratio[k];
        m++;
    }
    bs->n = m;
    free(new_of_old);
    return build_incidence(bs, n_new);
}

int ad_bonds_resize_rows(ad_bonds *bs, size_t n_rows) { return build_incidence(bs, n_rows); }

long ad_bonds_map(ad_bed *b)
{
    ad_bonds *bs = b->bonds;
    const ad_nlist *l = &b->list;
    const size_t np = l->n_pairs;
    if (np + 1 > bs->pbond_cap) {
        const size_t c = np + np / 4 + 64;
        uint32_t *q = realloc(bs->pbond, c * sizeof *q);
        if (!q)
            return -1;
        bs->pbond = q;
        bs->pbond_cap = c;
    }
    uint32_t *pbond = bs->pbond;
    for (size_t p = 0; p < np; p++)
        pbond[p] = AD_NO_BOND;
    long orphans = 0;
    const size_t nr = l->n_rows < bs->n_rows ? l->n_rows : bs->n_rows;
    for (size_t k = 0; k < bs->n; k++) {
        if (!bs->alive[k])
            continue;
        const size_t a = bs->pa[k], c = bs->pb[k];
        long found = -1;
        uint32_t side = 0;
        if (a < nr)
            for (uint32_t p = l->row_start[a]; p < l->row_start[a + 1] && found < 0; p++)
                if (l->partner[p] == c)
                    found = (long)p;
        if (found < 0 && c < nr)
            for (uint32_t p = l->row_start[c]; p < l->row_start[c + 1] && found < 0; p++)
                if (l->partner[p] == a) {
                    found = (long)p;
                    side = 1;
                }
        if (found < 0)
            orphans++;
        else
            pbond[found] = (uint32_t)(2 * k) + side;
    }
    bs->map_gen = orphans ? -1 : b->list_gen;
    return orphans;
}

void ad_bonds_log_breaks(ad_bed *b)
{
    ad_bonds *bs = b->bonds;
    const size_t nb = bs->n;
    size_t broke = 0;
    for (size_t k = 0; k < nb; k++)
        broke += bs->broke_now[k] != 0;
    if (broke == 0)
        return;
    if (bs->n_log + broke > bs->cap_log) {
        size_t c = bs->cap_log ? bs->cap_log : 256;
        while (c < bs->n_log + broke)
            c *= 2;
        ad_broken_bond *l = realloc(bs->log, c * sizeof *l);
        if (l) { /* the log is best effort under memory exhaustion; counts stay right */
            bs->log = l;
            bs->cap_log = c;
        }
    }
    for (size_t k = 0; k < nb; k++) {
        if (!bs->broke_now[k])
            continue;
        const uint8_t mode = bs->broke_now[k];
        bs->broke_now[k] = 0; /* so the next step starts clean without a pass over all bonds */
        if (mode == AD_BOND_BROKE_TENSION)
            bs->broken_tension++;
        else
            bs->broken_shear++;
        if (bs->n_log < bs->cap_log)
            bs->log[bs->n_log++] = (ad_broken_bond){
                .time_s = b->time,
                .position_m = v3(bs->brk_pos[3 * k], bs->brk_pos[3 * k + 1], bs->brk_pos[3 * k + 2]),
                .id_a = b->id[bs->pa[k]],
                .id_b = b->id[bs->pb[k]],
                .mode = mode};
    }
}

/* Per-particle stiffness-sum bound (physics.md §4.3): 2√(m/Σk) and 2√(I/Σk_rot), times
 * √(1 + ζ²) − ζ for bond dashpots of ratio ζ (the explicit central-difference limit of a
 * damped oscillator: Δt ≤ (2/ω)(√(1 + ζ²) − ζ)). */
static double critical_step(const ad_bed *b, const ad_bonds *bs)
{
    double t = INFINITY, zeta = 0;
    for (size_t k = 0; k < bs->n; k++)
        zeta = fmax(zeta, bs->c[k].damping);
    for (size_t i = 0; i < b->n; i++) {
        double kl = 0, kr = 0;
        for (uint32_t q = bs->inc_start[i]; q < bs->inc_start[i + 1]; q++) {
            const ad_bond_const *c = &bs->c[bs->inc[q] >> 1];
            if (!bs->alive[bs->inc[q] >> 1])
                continue;
            /* shear couples with rotation: effective inertia 0.4 m (physics.md §4.3) */
            kl += fmax(c->sn * c->area, c->st * c->area / 0.4);
            kr += fmax(c->sn * 0.5 * c->polar, c->st * c->polar);
        }
        if (kl > 0)
            t = fmin(t, fmin(2 * sqrt(b->m[i] / kl), 2 * sqrt(b->inertia[i] / kr)));
    }
    return t * (sqrt(1 + zeta * zeta) - zeta);
}

static int bonded_already(const ad_bonds *bs, size_t i, size_t j)
{
    if (!bs || i >= bs->n_rows)
        return 0;
    for (uint32_t q = bs->inc_start[i]; q < bs->inc_start[i + 1]; q++)
        if (ad_bonds_joins(bs, bs->inc[q] >> 1, i, j))
            return 1;
    return 0;
}

ad_status ad_bed_form_bonds(ad_bed *b, const ad_bond_model *model, ad_bond_report *rep)
{
    if (!b)
        return ad_fail(NULL, AD_ERR_NULL, "ad_bed_form_bonds: bed is NULL");
    if (!model)
        return ad_fail(&b->err, AD_ERR_NULL, "ad_bed_form_bonds: model is NULL");
    const ad_bond_model_def *d = &model->def;
    if (b->n == 0)
        return ad_fail(&b->err, AD_ERR_STATE, "bonds: the bed has no particles");
    ad_bonds *bs = b->bonds;
    if (!bs) {
        bs = calloc(1, sizeof *bs);
        if (!bs || build_incidence(bs, b->n)) {
            ad_bonds_free(bs);
            return ad_fail(&b->err, AD_ERR_NOMEM, "bonds: out of memory");
        }
        b->bonds = bs;
    } else if (bs->n_rows != b->n && build_incidence(bs, b->n)) {
        return ad_fail(&b->err, AD_ERR_NOMEM, "bonds: out of memory");
    }
    bs->stressed_fraction = d->stressed_fraction;
    double rmax = 0;
    for (size_t i = 0; i < b->n; i++)
        rmax = fmax(rmax, b->r[i]);
    const double skin = 2.0 * (d->contact_radius_ratio - 1.0) * rmax;
    ad_hgrid g;
    if (ad_hgrid_init(&g, b->r, b->n, skin, b->n))
        return ad_fail(&b->err, AD_ERR_NOMEM, "bonds: no memory for the grid");
    for (size_t i = 0; i < b->n; i++)
        ad_hgrid_insert(&g, (int32_t)i, b->r[i], b->x[i], b->y[i], b->z[i]);
    gsl_rng *rng = d->weibull_modulus > 0 ? gsl_rng_alloc(gsl_rng_mt19937) : NULL;
    if (d->weibull_modulus > 0 && !rng) {
        ad_hgrid_free(&g);
        return ad_fail(&b->err, AD_ERR_NOMEM, "bonds: no memory for the random generator");
    }
    if (rng)
        gsl_rng_set(rng, d->seed);
    /* Weibull of modulus m with mean 1: scale 1/Γ(1 + 1/m) */
    const double wscale = d->weibull_modulus > 0 ? 1.0 / gsl_sf_gamma(1.0 + 1.0 / d->weibull_modulus) : 1.0;
    const size_t before = bs->n;
    ad_status st = AD_OK;
    int32_t heads[27];
    uint32_t cand[512];
    for (size_t i = 0; i < b->n && st == AD_OK; i++) {
        const int li = ad_hgrid_level_of(g.r_min, b->r[i]);
        size_t nc = 0;
        for (int l = li; l < g.n_levels; l++) {
            int nbk = ad_hgrid_buckets(&g, l, b->x[i], b->y[i], b->z[i], b->r[i] + g.r_max[l] + skin, heads, 27);
            for (int h = 0; h < nbk && h < 27; h++)
                for (int32_t j = heads[h]; j >= 0; j = g.next[j]) {
                    if (l == li && (size_t)j <= i)
                        continue;
                    double dx = b->x[i] - b->x[j], dy = b->y[i] - b->y[j], dz = b->z[i] - b->z[j];
                    double cut = d->contact_radius_ratio * (b->r[i] + b->r[j]);
                    if (dx * dx + dy * dy + dz * dz < cut * cut) {
                        if (nc == 512) { /* never drop a bond silently */
                            st = ad_fail(&b->err, AD_ERR_CAPACITY,
                                         "bonds: particle %zu has more than 512 bond partners", i);
                            break;
                        }
                        cand[nc++] = (uint32_t)j;
                    }
                }
        }
        if (st != AD_OK)
            break;
        /* ascending partner order: formation order independent of the hash layout */
        ad_sort_u32(cand, nc);
        for (size_t q = 0; q < nc; q++) {
            const size_t j = cand[q];
            if (before > 0 && bonded_already(bs, i, j))
                continue;
            if (reserve(bs, bs->n + 1)) {
                st = ad_fail(&b->err, AD_ERR_NOMEM, "bonds: out of memory at %zu bonds", bs->n);
                break;
            }
            const size_t k = bs->n++;
            bs->pa[k] = (uint32_t)i;
            bs->pb[k] = (uint32_t)j;
            ad_bond_const *c = &bs->c[k];
            memset(c, 0, sizeof *c);
            double dx = b->x[i] - b->x[j], dy = b->y[i] - b->y[j], dz = b->z[i] - b->z[j];
            c->r0 = sqrt(dx * dx + dy * dy + dz * dz);
            c->radius = d->disk_scale * fmin(b->r[i], b->r[j]);
            c->area = AD_PI * c->radius * c->radius;
            c->polar = 0.5 * AD_PI * c->radius * c->radius * c->radius * c->radius;
            const int zone = b->zone[i] < b->zone[j] ? b->zone[i] : b->zone[j];
            double fs = d->zone_strength_factor[zone < AD_MAX_ZONES ? zone : AD_MAX_ZONES - 1];
            double fk = d->zone_stiffness_factor[zone < AD_MAX_ZONES ? zone : AD_MAX_ZONES - 1];
            const ad_vec3 mid = v3(0.5 * (b->x[i] + b->x[j]), 0.5 * (b->y[i] + b->y[j]), 0.5 * (b->z[i] + b->z[j]));
            for (int rgn = 0; rgn < d->n_regions; rgn++)
                if (ad_region_contains(&d->regions[rgn].region, mid)) {
                    fs *= d->regions[rgn].strength_factor;
                    fk *= d->regions[rgn].stiffness_factor;
                }
            if (rng)
                fs *= gsl_ran_weibull(rng, wscale, d->weibull_modulus);
            c->sn = d->normal_stiffness_N_m3 * fk;
            c->st = d->shear_stiffness_N_m3 * fk;
            c->sigma_c = d->critical_normal_stress_Pa * fs;
            c->tau_c = d->critical_shear_stress_Pa * fs;
            c->damping = d->damping_ratio;
            for (int q = 0; q < BS_COUNT; q++)
                bs->st[BS_COUNT * k + (size_t)q] = 0.0;
            bs->alive[k] = 1;
            bs->broke_now[k] = 0;
            bs->ratio[k] = 0.0f;
        }
    }
    if (rng)
        gsl_rng_free(rng);
    ad_hgrid_free(&g);
    if (st == AD_OK && build_incidence(bs, b->n))
        st = ad_fail(&b->err, AD_ERR_NOMEM, "bonds: out of memory");
    if (st != AD_OK)
        return st;
    bs->critical_step = critical_step(b, bs);
    b->forces_valid = 0;
    if (rep) {
        rep->bonds = bs->n - before;
        rep->bonds_per_particle = 2.0 * (double)bs->n / (double)b->n;
        rep->critical_step_s = bs->critical_step;
    }
    return AD_OK;
}

ad_status ad_bed_bond_counts(const ad_bed *b, ad_bond_counts *out)
{
    if (!b || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_bed_bond_counts: NULL argument");
    memset(out, 0, sizeof *out);
    const ad_bonds *bs = b->bonds;
    if (!bs)
        return AD_OK;
    out->formed = bs->n;
    for (size_t k = 0; k < bs->n; k++)
        out->intact += bs->alive[k];
    out->broken_tension = bs->broken_tension;
    out->broken_shear = bs->broken_shear;
    return AD_OK;
}

ad_status ad_bed_broken_bonds(const ad_bed *b, const ad_broken_bond **log, size_t *n)
{
    if (!b || !log || !n)
        return ad_fail(NULL, AD_ERR_NULL, "ad_bed_broken_bonds: NULL argument");
    *log = b->bonds ? b->bonds->log : NULL;
    *n = b->bonds ? b->bonds->n_log : 0;
    return AD_OK;
}

ad_status ad_bed_bond_flags(const ad_bed *b, double *stressed, double *broken, size_t capacity)
{
    if (!b)
        return ad_fail(NULL, AD_ERR_NULL, "ad_bed_bond_flags: bed is NULL");
    if (capacity < b->n)
        return ad_fail((ad_errbuf *)&b->err, AD_ERR_CAPACITY, "bond flags: capacity %zu < %zu particles",
                       capacity, b->n);
    const ad_bonds *bs = b->bonds;
    for (size_t i = 0; i < b->n; i++) {
        double s = 0, k = 0;
        if (bs && i < bs->n_rows)
            for (uint32_t q = bs->inc_start[i]; q < bs->inc_start[i + 1]; q++) {
                size_t e = bs->inc[q] >> 1;
                if (!bs->alive[e])
                    k = 1;
                else if (bs->ratio[e] >= bs->stressed_fraction)
                    s = 1;
            }
        if (stressed)
            stressed[i] = s;
        if (broken)
            broken[i] = k;
    }
    return AD_OK;
}
