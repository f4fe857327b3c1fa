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
    for (int q = 0; q < BS_COUNT; q++)
        free(bs->sv[q]);
    free(bs->alive);
    free(bs->broke_now);
    free(bs->ratio);
    for (int q = 0; q < BF_COUNT; q++)
        free(bs->fv[q]);
    free(bs->slot_b);
    free(bs->bload);
    free(bs->bown);
    free(bs->brk_pos);
    free(bs->own_start);
    free(bs->rev_start);
    free(bs->bglo);
    free(bs->bghi);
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
    for (int q = 0; q < BS_COUNT; q++)
        GROW(bs->sv[q], sizeof(double));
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
    for (int q = 0; q < BS_COUNT; q++)
        PERMUTE(bs->sv[q], double);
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

/* The bonds in order by pa, then every index: the incident index (for each particle its
 * bonds by ascending bond index), the step's owner and pb-slot index, the gather blocks'
 * spans, the derived constants. */
static int build_incidence(ad_bonds *bs, size_t n_rows)
{
    for (size_t k = 0; k < bs->n; k++)
        if (bs->pa[k] >= n_rows || bs->pb[k] >= n_rows)
            return -1;
    if (order_by_owner(bs, n_rows))
        return -1;
    const size_t n = bs->n, ng = (n_rows + AD_BLOCK - 1) / AD_BLOCK;
    REALLOC(bs->inc_start, n_rows + 2);
    REALLOC(bs->inc, 2 * n + 1);
    REALLOC(bs->own_start, n_rows + 1);
    REALLOC(bs->rev_start, n_rows + 2);
    REALLOC(bs->slot_b, n + 1);
    REALLOC(bs->bload, 6 * (n + 1));
    REALLOC(bs->bown, 6 * (n_rows + 1));
    REALLOC(bs->brk_pos, 3 * (n + 1));
    REALLOC(bs->bglo, ng + 1);
    REALLOC(bs->bghi, ng + 1);
    uint32_t *st = bs->inc_start, *inc = bs->inc, *os = bs->own_start, *rs = bs->rev_start;
    memset(bs->bload, 0, 6 * (n + 1) * sizeof *bs->bload); /* every intact bond's are rewritten */
    memset(bs->bown, 0, 6 * (n_rows + 1) * sizeof *bs->bown);
    bs->n_rows = n_rows;
    bs->n_gblocks = ng;
    memset(st, 0, (n_rows + 2) * sizeof *st);
    memset(os, 0, (n_rows + 1) * sizeof *os);
    memset(rs, 0, (n_rows + 2) * sizeof *rs);
    for (size_t k = 0; k < n; k++) {
        st[bs->pa[k] + 2]++;
        st[bs->pb[k] + 2]++;
        os[bs->pa[k] + 1]++;
        rs[bs->pb[k] + 2]++;
    }
    for (size_t i = 0; i < n_rows; i++) {
        st[i + 2] += st[i + 1];
        os[i + 1] += os[i];
        rs[i + 2] += rs[i + 1];
    }
    for (size_t k = 0; k < n; k++) { /* bonds in index order: each row stays sorted */
        inc[st[bs->pa[k] + 1]++] = (uint32_t)(2 * k);
        inc[st[bs->pb[k] + 1]++] = (uint32_t)(2 * k + 1);
        bs->slot_b[k] = rs[bs->pb[k] + 1]++;
    }
    for (size_t q = 0; q < ng; q++) {
        bs->bglo[q] = UINT32_MAX;
        bs->bghi[q] = 0;
    }
    for (size_t k = 0; k < n; k++) {
        const uint32_t a = bs->pa[k];
        const size_t qa = a / AD_BLOCK, qb = bs->pb[k] / AD_BLOCK;
        bs->bglo[qa] = a < bs->bglo[qa] ? a : bs->bglo[qa];
        bs->bghi[qa] = a > bs->bghi[qa] ? a : bs->bghi[qa];
        bs->bglo[qb] = a < bs->bglo[qb] ? a : bs->bglo[qb];
        bs->bghi[qb] = a > bs->bghi[qb] ? a : bs->bghi[qb];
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
    for (int q = 0; q < BS_COUNT; q++)
        memcpy(bs->sv[q], src->sv[q], src->n * sizeof(double));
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
        for (int q = 0; q < BS_COUNT; q++)
            bs->sv[q][m] = bs->sv[q][k];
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

/* A hint to fetch a cache line ahead of use (no effect on results; empty elsewhere). */
#if defined(__GNUC__)
#define AD_PREFETCH(addr, rw) __builtin_prefetch((addr), (rw), 3)
#else
#define AD_PREFETCH(addr, rw) ((void)(addr))
#endif

enum { BOND_BATCH = 64 }; /* bonds per batch (scratch ≈ 25 kB per thread, on its stack) */

/* The kinematics and outputs of one chunk of bonds, in structure-of-arrays form. */
typedef struct bond_batch {
    _Alignas(64) double dx[BOND_BATCH];
    _Alignas(64) double dy[BOND_BATCH];
    _Alignas(64) double dz[BOND_BATCH];
    _Alignas(64) double ri[BOND_BATCH];
    _Alignas(64) double rj[BOND_BATCH];
    _Alignas(64) double dvx[BOND_BATCH];
    _Alignas(64) double dvy[BOND_BATCH];
    _Alignas(64) double dvz[BOND_BATCH];
    _Alignas(64) double wix[BOND_BATCH];
    _Alignas(64) double wiy[BOND_BATCH];
    _Alignas(64) double wiz[BOND_BATCH];
    _Alignas(64) double wjx[BOND_BATCH];
    _Alignas(64) double wjy[BOND_BATCH];
    _Alignas(64) double wjz[BOND_BATCH];
    _Alignas(64) double zeta[BOND_BATCH]; /* damped only */
    _Alignas(64) double meff[BOND_BATCH];
    _Alignas(64) double ieff[BOND_BATCH];
    /* out: force on i, torques on i and j, stress ratios */
    _Alignas(64) double fx[BOND_BATCH];
    _Alignas(64) double fy[BOND_BATCH];
    _Alignas(64) double fz[BOND_BATCH];
    _Alignas(64) double tix[BOND_BATCH];
    _Alignas(64) double tiy[BOND_BATCH];
    _Alignas(64) double tiz[BOND_BATCH];
    _Alignas(64) double tjx[BOND_BATCH];
    _Alignas(64) double tjy[BOND_BATCH];
    _Alignas(64) double tjz[BOND_BATCH];
    _Alignas(64) double rs[BOND_BATCH];
    _Alignas(64) double rt[BOND_BATCH];
    _Alignas(64) uint8_t brk[BOND_BATCH]; /* 1: breaks in this step */
} bond_batch;

/* The parallel-bond law over bonds [k0, k0 + nb), branch-free: the operations of bond_kin +
 * ad_bond_eval in the same order, except one reciprocal for the unit normal and the breakage
 * stresses as ratios to their critical values (precomputed factors), so results differ only
 * by rounding. The state is updated in place for the intact bonds only. */
static AD_ALWAYS_INLINE void bond_batch_eval_impl(bond_batch *restrict bt, ad_bonds *bs, size_t k0, int nb,
                                                  double dt, int damped, int uni_k, int uni_s)
{
    const uint8_t *restrict alive = bs->alive + k0;
    const double *restrict U = bs->ufv;
    const double ukn = U[BF_KN], ukt = U[BF_KT], ukb = U[BF_KBEND], ukr = U[BF_KTOR];
    const double usa = U[BF_SA], usb = U[BF_SB], uta = U[BF_TA], utb = U[BF_TB];
    const double *restrict KN = bs->fv[BF_KN] + k0, *restrict KT = bs->fv[BF_KT] + k0;
    const double *restrict KB = bs->fv[BF_KBEND] + k0, *restrict KR = bs->fv[BF_KTOR] + k0;
    const double *restrict R0 = bs->fv[BF_R0] + k0;
    const double *restrict SA = bs->fv[BF_SA] + k0, *restrict SB = bs->fv[BF_SB] + k0;
    const double *restrict TA = bs->fv[BF_TA] + k0, *restrict TB = bs->fv[BF_TB] + k0;
    double *restrict SFN = bs->sv[BS_FN] + k0, *restrict SMN = bs->sv[BS_MN] + k0;
    double *restrict SFX = bs->sv[BS_FTX] + k0, *restrict SFY = bs->sv[BS_FTY] + k0;
    double *restrict SFZ = bs->sv[BS_FTZ] + k0, *restrict SMX = bs->sv[BS_MTX] + k0;
    double *restrict SMY = bs->sv[BS_MTY] + k0, *restrict SMZ = bs->sv[BS_MTZ] + k0;
    float *restrict RATIO = bs->ratio + k0;
#pragma omp simd
    for (int q = 0; q < nb; q++) {
        const int on = alive[q];
        const double dx = bt->dx[q], dy = bt->dy[q], dz = bt->dz[q];
        const double d = sqrt(dx * dx + dy * dy + dz * dz);
        const double inv_d = 1.0 / d;
        const double nx = dx * inv_d, ny = dy * inv_d, nz = dz * inv_d;
        const double ov = bt->ri[q] + bt->rj[q] - d; /* negative for a gap */
        const double a_i = bt->ri[q] - 0.5 * ov, a_j = bt->rj[q] - 0.5 * ov;
        const double wsx = a_i * bt->wix[q] + a_j * bt->wjx[q];
        const double wsy = a_i * bt->wiy[q] + a_j * bt->wjy[q];
        const double wsz = a_i * bt->wiz[q] + a_j * bt->wjz[q];
        /* v_rel = (v_i − v_j) − ws × n; w_rel = ω_i − ω_j */
        const double vrx = bt->dvx[q] - (wsy * nz - wsz * ny);
        const double vry = bt->dvy[q] - (wsz * nx - wsx * nz);
        const double vrz = bt->dvz[q] - (wsx * ny - wsy * nx);
        const double wrx = bt->wix[q] - bt->wjx[q];
        const double wry = bt->wiy[q] - bt->wjy[q];
        const double wrz = bt->wiz[q] - bt->wjz[q];
        const double kn = uni_k ? ukn : KN[q], kt = uni_k ? ukt : KT[q];
        const double kbend = uni_k ? ukb : KB[q], ktor = uni_k ? ukr : KR[q];
        /* ad_project_rescale of F_t and M_t into the new tangent plane */
        const double ftx0 = SFX[q], fty0 = SFY[q], ftz0 = SFZ[q];
        const double mtx0 = SMX[q], mty0 = SMY[q], mtz0 = SMZ[q], mn0 = SMN[q];
        double ftx, fty, ftz, mtx, mty, mtz;
        {
            const double hn = ftx0 * nx + fty0 * ny + ftz0 * nz;
            const double h2 = ftx0 * ftx0 + fty0 * fty0 + ftz0 * ftz0;
            const double px = ftx0 - hn * nx, py = fty0 - hn * ny, pz = ftz0 - hn * nz;
            const double p2 = px * px + py * py + pz * pz;
            const double sr_all = sqrt(h2 / p2); /* NaN when p2 = 0, then not selected */
            const double sr = p2 > 0.0 ? sr_all : 0.0;
            ftx = hn == 0.0 ? ftx0 : px * sr;
            fty = hn == 0.0 ? fty0 : py * sr;
            ftz = hn == 0.0 ? ftz0 : pz * sr;
        }
        {
            const double hn = mtx0 * nx + mty0 * ny + mtz0 * nz;
            const double h2 = mtx0 * mtx0 + mty0 * mty0 + mtz0 * mtz0;
            const double px = mtx0 - hn * nx, py = mty0 - hn * ny, pz = mtz0 - hn * nz;
            const double p2 = px * px + py * py + pz * pz;
            const double sr_all = sqrt(h2 / p2);
            const double sr = p2 > 0.0 ? sr_all : 0.0;
            mtx = hn == 0.0 ? mtx0 : px * sr;
            mty = hn == 0.0 ? mty0 : py * sr;
            mtz = hn == 0.0 ? mtz0 : pz * sr;
        }
        const double vn = vrx * nx + vry * ny + vrz * nz;
        const double vtx = vrx - vn * nx, vty = vry - vn * ny, vtz = vrz - vn * nz;
        const double wn = wrx * nx + wry * ny + wrz * nz;
        const double wtx = wrx - wn * nx, wty = wry - wn * ny, wtz = wrz - wn * nz;
        const double fn_s = -kn * (d - R0[q]);
        ftx -= kt * vtx * dt;
        fty -= kt * vty * dt;
        ftz -= kt * vtz * dt;
        mtx -= kbend * wtx * dt;
        mty -= kbend * wty * dt;
        mtz -= kbend * wtz * dt;
        const double mn_s = mn0 - ktor * wn * dt;
        /* a broken bond's state stays as it was */
        SFN[q] = on ? fn_s : SFN[q];
        SFX[q] = on ? ftx : ftx0;
        SFY[q] = on ? fty : fty0;
        SFZ[q] = on ? ftz : ftz0;
        SMN[q] = on ? mn_s : mn0;
        SMX[q] = on ? mtx : mtx0;
        SMY[q] = on ? mty : mty0;
        SMZ[q] = on ? mtz : mtz0;
        double fn = fn_s, mn = mn_s;
        double gx = ftx, gy = fty, gz = ftz, ux = mtx, uy = mty, uz = mtz;
        if (damped) { /* c = 2ζ√(m* k) for forces, 2ζ√(I* k) for moments */
            const double z = bt->zeta[q], me = bt->meff[q], ie = bt->ieff[q];
            const double cn = 2 * z * sqrt(me * kn), ct = 2 * z * sqrt(me * kt);
            const double ctor = 2 * z * sqrt(ie * ktor), cb = 2 * z * sqrt(ie * kbend);
            fn -= cn * vn;
            mn -= ctor * wn;
            gx -= ct * vtx;
            gy -= ct * vty;
            gz -= ct * vtz;
            ux -= cb * wtx;
            uy -= cb * wty;
            uz -= cb * wtz;
        }
        /* breakage on the elastic state, as ratios σ_max/σ_c and τ_max/τ_c */
        const double ftm = sqrt(ftx * ftx + fty * fty + ftz * ftz);
        const double mtm = sqrt(mtx * mtx + mty * mty + mtz * mtz);
        const double mna = mn_s < 0.0 ? -mn_s : mn_s;
        const double rs = -fn_s * (uni_s ? usa : SA[q]) + mtm * (uni_s ? usb : SB[q]);
        const double rt = ftm * (uni_s ? uta : TA[q]) + mna * (uni_s ? utb : TB[q]);
        bt->rs[q] = rs;
        bt->rt[q] = rt;
        /* an intact bond's last stress ratio (finite here, else the step fails), and whether
         * it breaks now */
        RATIO[q] = on ? (float)(rs > rt ? rs : rt) : RATIO[q];
        bt->brk[q] = (uint8_t)(on & ((rs >= 1.0) | (rt >= 1.0)));
        bt->fx[q] = fn * nx + gx;
        bt->fy[q] = fn * ny + gy;
        bt->fz[q] = fn * nz + gz;
        const double cx = ny * gz - nz * gy, cy = nz * gx - nx * gz, cz = nx * gy - ny * gx;
        /* on i: −a_i n × F_t + M_n n + M_t ; on j: −a_j n × F_t − M_n n − M_t */
        bt->tix[q] = -a_i * cx + mn * nx + ux;
        bt->tiy[q] = -a_i * cy + mn * ny + uy;
        bt->tiz[q] = -a_i * cz + mn * nz + uz;
        bt->tjx[q] = -a_j * cx - mn * nx - ux;
        bt->tjy[q] = -a_j * cy - mn * ny - uy;
        bt->tjz[q] = -a_j * cz - mn * nz - uz;
    }
}

/* The variants of the law: damping, shared stiffnesses, shared breakage factors. */
#define BOND_EVAL_VARIANT(name, dmp, uk, us)                                                   \
    static void name(bond_batch *restrict bt, ad_bonds *bs, size_t k0, int nb, double dt)    \
    {                                                                                          \
        bond_batch_eval_impl(bt, bs, k0, nb, dt, dmp, uk, us);                                 \
    }
BOND_EVAL_VARIANT(bond_eval_000, 0, 0, 0)
BOND_EVAL_VARIANT(bond_eval_001, 0, 0, 1)
BOND_EVAL_VARIANT(bond_eval_010, 0, 1, 0)
BOND_EVAL_VARIANT(bond_eval_011, 0, 1, 1)
BOND_EVAL_VARIANT(bond_eval_100, 1, 0, 0)
BOND_EVAL_VARIANT(bond_eval_101, 1, 0, 1)
BOND_EVAL_VARIANT(bond_eval_110, 1, 1, 0)
BOND_EVAL_VARIANT(bond_eval_111, 1, 1, 1)
#undef BOND_EVAL_VARIANT
typedef void (*bond_eval_fn)(bond_batch *restrict, ad_bonds *, size_t, int, double);
static const bond_eval_fn bond_eval_variants[8] = {bond_eval_000, bond_eval_001, bond_eval_010, bond_eval_011,
                                                   bond_eval_100, bond_eval_101, bond_eval_110, bond_eval_111};

/* The running sum of the loads on the particle whose own bonds are being stored (a row's
 * bonds may span batches). */
typedef struct own_acc {
    size_t row;
    int open;
    double s[6];
} own_acc;

static AD_ALWAYS_INLINE void own_flush(ad_bonds *bs, const own_acc *acc)
{
    if (acc->open) {
        double *o = bs->bown + 6 * acc->row;
        o[0] = acc->s[0];
        o[1] = acc->s[1];
        o[2] = acc->s[2];
        o[3] = acc->s[3];
        o[4] = acc->s[4];
        o[5] = acc->s[5];
    }
}

/* Bonds [k0, k1): the kinematics, the law, the stores. Returns the breaks. */
static AD_ALWAYS_INLINE size_t bond_chunk(ad_bed *b, ad_bonds *bs, bond_batch *restrict bt, size_t k0, size_t k1,
                         size_t k_end, own_acc *acc)
{
    const double *restrict P4 = b->pos4, *restrict K8 = b->kin8, *restrict INERTIA = b->inertia;
    const uint32_t *restrict PA = bs->pa, *restrict PB = bs->pb;
    uint8_t *restrict ALIVE = bs->alive;
    double *restrict BL = bs->bload;
    const int damped = bs->damped;
    const int nb = (int)(k1 - k0);
    /* the partners of the next chunk of the range, fetched while this one is worked on: the
     * pb side is scattered over the neighbourhood of pa */
    for (size_t k = k1; k < k1 + BOND_BATCH && k < k_end; k++) {
        AD_PREFETCH(P4 + 4 * (size_t)PB[k], 0);
        AD_PREFETCH(K8 + 8 * (size_t)PB[k], 0);
        AD_PREFETCH(BL + 6 * (size_t)bs->slot_b[k], 1);
    }
    for (int q = 0; q < nb; q++) {
        const size_t k = k0 + (size_t)q, i = PA[k], j = PB[k];
        const double *pi = P4 + 4 * i, *pj = P4 + 4 * j;
        const double *ki = K8 + 8 * i, *kj = K8 + 8 * j;
        bt->dx[q] = pi[0] - pj[0];
        bt->dy[q] = pi[1] - pj[1];
        bt->dz[q] = pi[2] - pj[2];
        bt->ri[q] = pi[3];
        bt->rj[q] = pj[3];
        bt->dvx[q] = ki[0] - kj[0];
        bt->dvy[q] = ki[1] - kj[1];
        bt->dvz[q] = ki[2] - kj[2];
        bt->wix[q] = ki[4];
        bt->wiy[q] = ki[5];
        bt->wiz[q] = ki[6];
        bt->wjx[q] = kj[4];
        bt->wjy[q] = kj[5];
        bt->wjz[q] = kj[6];
        if (damped) {
            bt->zeta[q] = bs->c[k].damping;
            bt->meff[q] = ki[3] * kj[3] / (ki[3] + kj[3]);
            bt->ieff[q] = INERTIA[i] * INERTIA[j] / (INERTIA[i] + INERTIA[j]);
        }
    }
    bond_eval_variants[4 * (damped != 0) + 2 * (bs->uniform_k != 0) + (bs->uniform_s != 0)](bt, bs, k0, nb, b->dt);
    size_t broke = 0;
    for (int q = 0; q < nb; q++) {
        const size_t k = k0 + (size_t)q, i = PA[k];
        if (!acc->open || acc->row != i) {
            own_flush(bs, acc);
            acc->open = 1;
            acc->row = i;
            acc->s[0] = acc->s[1] = acc->s[2] = acc->s[3] = acc->s[4] = acc->s[5] = 0.0;
        }
        if (!ALIVE[k])
            continue;
        double *lb = BL + 6 * (size_t)bs->slot_b[k];
        if (bt->brk[q]) { /* a broken bond carries nothing, from this step on */
            memset(lb, 0, 6 * sizeof(double));
            ALIVE[k] = 0;
            bs->broke_now[k] = (uint8_t)(bt->rs[q] >= 1.0 ? AD_BOND_BROKE_TENSION : AD_BOND_BROKE_SHEAR);
            /* where, for the log: neither particle has moved on yet */
            const size_t j = PB[k];
            for (int c = 0; c < 3; c++)
                bs->brk_pos[3 * k + (size_t)c] = 0.5 * (P4[4 * i + (size_t)c] + P4[4 * j + (size_t)c]);
            broke++;
            continue;
        }
        /* on pa: summed in bond order; the pb slot holds what its gather subtracts, (F, −T_j) */
        acc->s[0] += bt->fx[q];
        acc->s[1] += bt->fy[q];
        acc->s[2] += bt->fz[q];
        acc->s[3] += bt->tix[q];
        acc->s[4] += bt->tiy[q];
        acc->s[5] += bt->tiz[q];
        lb[0] = bt->fx[q];
        lb[1] = bt->fy[q];
        lb[2] = bt->fz[q];
        lb[3] = -bt->tjx[q];
        lb[4] = -bt->tjy[q];
        lb[5] = -bt->tjz[q];
    }
    return broke;
}

size_t ad_bonds_eval_rows(ad_bed *b, size_t r0, size_t r1)
{
    ad_bonds *bs = b->bonds;
    bond_batch bt;
    own_acc acc = {0, 0, {0, 0, 0, 0, 0, 0}};
    size_t broke = 0;
    /* rows without intact bonds sum to +0.0 */
    memset(bs->bown + 6 * r0, 0, 6 * (r1 - r0) * sizeof(double));
    const size_t k_end = bs->own_start[r1];
    for (size_t k0 = bs->own_start[r0]; k0 < k_end; k0 += BOND_BATCH)
        broke += bond_chunk(b, bs, &bt, k0, k0 + BOND_BATCH < k_end ? k0 + BOND_BATCH : k_end, k_end, &acc);
    own_flush(bs, &acc);
    return broke;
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
    for (uint32_t q = bs->inc_start[i]; q < bs->inc_start[i + 1]; q++) {
        size_t k = bs->inc[q] >> 1;
        if ((bs->pa[k] == i && bs->pb[k] == j) || (bs->pa[k] == j && bs->pb[k] == i))
            return 1;
    }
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
                bs->sv[q][k] = 0.0;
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
