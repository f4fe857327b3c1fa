/* The force evaluation: pair contacts from the Verlet list, then a per-particle gather of
 * the partner-side loads, wall contacts and gravity, fused with the closing half kick of the
 * step and the next step's opening kick and drift. Each particle sums its contributions in a
 * fixed order (own pairs by ascending partner, reverse pairs by ascending owner, walls by
 * index, then gravity), so the result is bit-identical for any thread count. A bond is
 * evaluated in the contact batch of its pair (the contact list holds every intact bonded
 * pair, lib/bed/neighbour.c), on the pair's geometry, and its loads are added to the pair's
 * (Hertz–Mindlin + bond, one slot, one row sum).
 * Pair p stores its partner-side load at slot jslot[p], sorted by partner, so a particle's
 * reverse loads are contiguous; slots of pairs not in contact hold +0.0.
 *
 * The pair phase works on fixed blocks of rows. Per block, the pairs in contact are
 * compacted into a batch of structure-of-arrays scratch (pass A), the Hertz–Mindlin law is
 * evaluated over the batch in one branch-free loop the compiler vectorises (pass B; the same
 * operations in the same order as ad_contact_eval, selects in place of branches), pairs whose
 * properties ask for rolling resistance are redone with the scalar ad_contact_eval, and the
 * results are summed per row in order and stored (pass C). Pass B runs on the packed
 * particle state (pos4, kin8: one cache line per partner) with software prefetch of the
 * lines a batch will need. Which thread runs a block, and the batch boundaries, change no
 * value: pass B is element-wise and every sum runs in the order above. */
#include <math.h>
#include <string.h>

#include "bed/bed_internal.h"
#include "bond/bonds.h"
#include "common/parallel.h"
#include "common/vec3.h"

/* A hint to fetch a cache line ahead of use (no effect on results; empty elsewhere). */
#if defined(__GNUC__)
#define AD_PREFETCH(addr, rw) __builtin_prefetch((addr), (rw), 3)
#else
#define AD_PREFETCH(addr, rw) ((void)(addr))
#endif

enum {
    ROW_BLOCK = 64,  /* rows per pair-phase block */
    BATCH = 128      /* contacts per batch (scratch ≈ 40 kB per thread, on its stack) */
};

/* Pair constants in the form pass B uses them (same roundings as ad_contact_eval). */
typedef struct vprops {
    double sn_c;   /* 2E*: Sn = 2E*√(R*δ) */
    double st_c;   /* 8G*: St = 8G*√(R*δ) */
    double damp;   /* −2√(5/6)β */
    double ton;    /* η_t/η_n */
    double mu;     /* μ_s × friction scale */
    double floor;  /* 0 with the clamp, −∞ without: F_n = max(F_n, floor) */
    int scalar;    /* rolling resistance: evaluate with ad_contact_eval */
} vprops;

typedef struct batch {
    _Alignas(64) double dx[BATCH];
    _Alignas(64) double dy[BATCH];
    _Alignas(64) double dz[BATCH];
    _Alignas(64) double d2[BATCH];
    _Alignas(64) double ri[BATCH];
    _Alignas(64) double rj[BATCH];
    _Alignas(64) double mi[BATCH];
    _Alignas(64) double mj[BATCH];
    _Alignas(64) double dvx[BATCH];
    _Alignas(64) double dvy[BATCH];
    _Alignas(64) double dvz[BATCH];
    _Alignas(64) double wix[BATCH];
    _Alignas(64) double wiy[BATCH];
    _Alignas(64) double wiz[BATCH];
    _Alignas(64) double wjx[BATCH];
    _Alignas(64) double wjy[BATCH];
    _Alignas(64) double wjz[BATCH];
    _Alignas(64) double hx[BATCH]; /* tangential history, in and out */
    _Alignas(64) double hy[BATCH];
    _Alignas(64) double hz[BATCH];
    _Alignas(64) double sn_c[BATCH];
    _Alignas(64) double st_c[BATCH];
    _Alignas(64) double damp[BATCH];
    _Alignas(64) double ton[BATCH];
    _Alignas(64) double mu[BATCH];
    _Alignas(64) double floor[BATCH];
    _Alignas(64) double fx[BATCH]; /* out: force on i */
    _Alignas(64) double fy[BATCH];
    _Alignas(64) double fz[BATCH];
    _Alignas(64) double tix[BATCH]; /* out: torque on i */
    _Alignas(64) double tiy[BATCH];
    _Alignas(64) double tiz[BATCH];
    _Alignas(64) double tjx[BATCH]; /* out: torque on j */
    _Alignas(64) double tjy[BATCH];
    _Alignas(64) double tjz[BATCH];
    uint32_t p[BATCH], i[BATCH], j[BATCH];
    uint16_t scal[BATCH];
    /* bonded beds only: the pair geometry pass B leaves for the bond law (unit normal j → i,
     * distance, lever arms, velocity of i relative to j at the contact point) */
    _Alignas(64) double gnx[BATCH];
    _Alignas(64) double gny[BATCH];
    _Alignas(64) double gnz[BATCH];
    _Alignas(64) double gd[BATCH];
    _Alignas(64) double gai[BATCH];
    _Alignas(64) double gaj[BATCH];
    _Alignas(64) double gvx[BATCH];
    _Alignas(64) double gvy[BATCH];
    _Alignas(64) double gvz[BATCH];
    /* the pair's bond: +1 (i is its pa), −1 (i is its pb) or 0 (none); its state (in and
     * out), r0, constants when not shared, damping inputs; stress ratios, break flag */
    _Alignas(64) double bsg[BATCH];
    _Alignas(64) double bst[BS_COUNT][BATCH];
    _Alignas(64) double br0[BATCH];
    _Alignas(64) double bcst[8][BATCH]; /* BF_KN..BF_KTOR, BF_SA..BF_TB */
    _Alignas(64) double bdmp[3][BATCH]; /* ζ, m*, I* */
    _Alignas(64) double brs[BATCH];
    _Alignas(64) double brt[BATCH];
    uint32_t bk[BATCH];
    uint8_t tch[BATCH]; /* 1: the pair touches */
    uint8_t bbrk[BATCH];
} batch;

/* The running sum of the row whose contacts are being stored (rows may span batches). */
typedef struct row_acc {
    size_t row;
    int open;
    double s[6];
} row_acc;

/* Pass B: Hertz–Mindlin without rolling resistance over the batch, branch-free. Operation
 * by operation the same as ad_contact_eval (and the geometry of pair_phase before it). With
 * uniform set, every contact has the pair constants u; otherwise they are in the batch. */
static AD_ALWAYS_INLINE void batch_eval_impl(batch *restrict bt, int nb, double dt, int uniform,
                                             vprops u, int bonded)
{
#pragma omp simd
    for (int k = 0; k < nb; k++) {
        const double sn_c = uniform ? u.sn_c : bt->sn_c[k];
        const double st_c = uniform ? u.st_c : bt->st_c[k];
        const double damp = uniform ? u.damp : bt->damp[k];
        const double ton = uniform ? u.ton : bt->ton[k];
        const double mu = uniform ? u.mu : bt->mu[k];
        const double floor_n = uniform ? u.floor : bt->floor[k];
        const double ri = bt->ri[k], rj = bt->rj[k], mi = bt->mi[k], mj = bt->mj[k];
        const double d = sqrt(bt->d2[k]);
        const double rs = ri + rj, msum = mi + mj;
        /* one division serves 1/d, R* = r_i r_j/(r_i + r_j) and m* = m_i m_j/(m_i + m_j) */
        const double q = 1.0 / (d * rs * msum);
        const double inv_d = q * rs * msum;
        const double r_eff = ri * rj * d * msum * q;
        const double m_eff = mi * mj * d * rs * q;
        const double nx = bt->dx[k] * inv_d, ny = bt->dy[k] * inv_d, nz = bt->dz[k] * inv_d;
        const double overlap = rs - d;
        const double a_i = ri - 0.5 * overlap, a_j = rj - 0.5 * overlap;
        /* v_rel = (v_i − v_j) − (a_i ω_i + a_j ω_j) × n */
        const double wsx = a_i * bt->wix[k] + a_j * bt->wjx[k];
        const double wsy = a_i * bt->wiy[k] + a_j * bt->wjy[k];
        const double wsz = a_i * bt->wiz[k] + a_j * bt->wjz[k];
        const double vrx = bt->dvx[k] - (wsy * nz - wsz * ny);
        const double vry = bt->dvy[k] - (wsz * nx - wsx * nz);
        const double vrz = bt->dvz[k] - (wsx * ny - wsy * nx);
        if (bonded) { /* the geometry for the bond law; a bonded pair may have a gap */
            bt->gnx[k] = nx;
            bt->gny[k] = ny;
            bt->gnz[k] = nz;
            bt->gd[k] = d;
            bt->gai[k] = a_i;
            bt->gaj[k] = a_j;
            bt->gvx[k] = vrx;
            bt->gvy[k] = vry;
            bt->gvz[k] = vrz;
        }
        /* in a bonded bed the batch also holds bonded pairs with a gap: no contact load,
         * no history (overlap < 0 makes the values below NaN, not selected) */
        const int on = bonded ? bt->d2[k] < rs * rs : 1; /* pass A's test */

        const double sqrt_rd = sqrt(r_eff * overlap);
        const double sn = sn_c * sqrt_rd;
        const double st = st_c * sqrt_rd;
        const double fn_el = (2.0 / 3.0) * sn * overlap;
        const double eta_n = damp * sqrt(sn * m_eff);
        const double eta_t = eta_n * ton;
        const double vn = vrx * nx + vry * ny + vrz * nz;
        double fn = fn_el - eta_n * vn;
        fn = fn < floor_n ? floor_n : fn;
        const double vtx = vrx - vn * nx, vty = vry - vn * ny, vtz = vrz - vn * nz;

        /* frame correction (ad_project_rescale), increment, trial force, Coulomb cap */
        double hx = bt->hx[k], hy = bt->hy[k], hz = bt->hz[k];
        const double hn = hx * nx + hy * ny + hz * nz;
        const double h2 = hx * hx + hy * hy + hz * hz;
        const double px = hx - hn * nx, py = hy - hn * ny, pz = hz - hn * nz;
        const double p2 = px * px + py * py + pz * pz;
        /* computed unconditionally (NaN when p2 = 0, then not selected), so the loop has no
         * conditional division for the vectoriser to refuse */
        const double sr_all = sqrt(h2 / p2);
        const double sr = p2 > 0.0 ? sr_all : 0.0;
        hx = hn == 0.0 ? hx : px * sr;
        hy = hn == 0.0 ? hy : py * sr;
        hz = hn == 0.0 ? hz : pz * sr;
        hx += vtx * dt;
        hy += vty * dt;
        hz += vtz * dt;
        double ftx = -st * hx - eta_t * vtx;
        double fty = -st * hy - eta_t * vty;
        double ftz = -st * hz - eta_t * vtz;
        const double fpos = fn > 0.0 ? fn : 0.0;
        const double fc = mu * fpos;
        const double ft2 = ftx * ftx + fty * fty + ftz * ftz;
        const int slide = ft2 > fc * fc;
        const double sc_all = fc / sqrt(ft2);
        const double sc = slide ? (ft2 > 0.0 ? sc_all : 0.0) : 1.0;
        ftx *= sc;
        fty *= sc;
        ftz *= sc;
        /* sliding: spring consistent with the capped force, ξ = −(Ft + η_t v_t)/St */
        const double inv_st = 1.0 / st;
        const double hox = slide ? -(ftx + eta_t * vtx) * inv_st : hx;
        const double hoy = slide ? -(fty + eta_t * vty) * inv_st : hy;
        const double hoz = slide ? -(ftz + eta_t * vtz) * inv_st : hz;
        bt->hx[k] = on ? hox : 0.0;
        bt->hy[k] = on ? hoy : 0.0;
        bt->hz[k] = on ? hoz : 0.0;

        const double ofx = fn * nx + ftx, ofy = fn * ny + fty, ofz = fn * nz + ftz;
        bt->fx[k] = on ? ofx : 0.0;
        bt->fy[k] = on ? ofy : 0.0;
        bt->fz[k] = on ? ofz : 0.0;
        /* n × Ft; T_i = −a_i n × Ft, T_j = −a_j n × Ft (physics.md §0) */
        const double cx = ny * ftz - nz * fty;
        const double cy = nz * ftx - nx * ftz;
        const double cz = nx * fty - ny * ftx;
        bt->tix[k] = on ? -a_i * cx : 0.0;
        bt->tiy[k] = on ? -a_i * cy : 0.0;
        bt->tiz[k] = on ? -a_i * cz : 0.0;
        bt->tjx[k] = on ? -a_j * cx : 0.0;
        bt->tjy[k] = on ? -a_j * cy : 0.0;
        bt->tjz[k] = on ? -a_j * cz : 0.0;
    }
}

static void batch_eval_mixed(batch *restrict bt, int nb, double dt)
{
    const vprops none = {0, 0, 0, 0, 0, 0, 0};
    batch_eval_impl(bt, nb, dt, 0, none, 0);
}

static void batch_eval_uniform(batch *restrict bt, int nb, double dt, const vprops *u)
{
    batch_eval_impl(bt, nb, dt, 1, *u, 0);
}

static void batch_eval_mixed_bonded(batch *restrict bt, int nb, double dt)
{
    const vprops none = {0, 0, 0, 0, 0, 0, 0};
    batch_eval_impl(bt, nb, dt, 0, none, 1);
}

static void batch_eval_uniform_bonded(batch *restrict bt, int nb, double dt, const vprops *u)
{
    batch_eval_impl(bt, nb, dt, 1, *u, 1);
}

/* The bond law over the batch's bonded pairs (lanes with bsg = 0 compute on zeros and are
 * not selected), branch-free: the pair geometry turned into the bond's frame (n from pb to
 * pa: the sign bsg, exact), the parallel-bond law of ad_bond_eval (lib/bond/bond_law.h)
 * with the breakage stresses as ratios to their critical values (precomputed factors), the
 * loads turned back and added to the pair's contact loads unless the bond breaks now.
 * Operation by operation the same as the separate bond pass before (docs/model.md §16), so
 * a bond's result differs from then only through the pair geometry it is given. */
static AD_ALWAYS_INLINE void bond_batch_impl(batch *restrict bt, int nb, double dt, const double *ufv, int damped,
                                             int uni_k, int uni_s)
{
    const double ukn = ufv[BF_KN], ukt = ufv[BF_KT], ukb = ufv[BF_KBEND], ukr = ufv[BF_KTOR];
    const double usa = ufv[BF_SA], usb = ufv[BF_SB], uta = ufv[BF_TA], utb = ufv[BF_TB];
#pragma omp simd
    for (int k = 0; k < nb; k++) {
        const double sg = bt->bsg[k];
        const int on = sg != 0.0, fw = sg > 0.0;
        const double nx = sg * bt->gnx[k], ny = sg * bt->gny[k], nz = sg * bt->gnz[k];
        const double d = bt->gd[k];
        const double a_a = fw ? bt->gai[k] : bt->gaj[k], a_b = fw ? bt->gaj[k] : bt->gai[k];
        /* velocity of pa relative to pb at the contact point; ω_pa − ω_pb */
        const double vrx = sg * bt->gvx[k], vry = sg * bt->gvy[k], vrz = sg * bt->gvz[k];
        const double wrx = sg * (bt->wix[k] - bt->wjx[k]);
        const double wry = sg * (bt->wiy[k] - bt->wjy[k]);
        const double wrz = sg * (bt->wiz[k] - bt->wjz[k]);
        const double kn = uni_k ? ukn : bt->bcst[0][k], kt = uni_k ? ukt : bt->bcst[1][k];
        const double kbend = uni_k ? ukb : bt->bcst[2][k], ktor = uni_k ? ukr : bt->bcst[3][k];
        /* ad_project_rescale of F_t and M_t into the new tangent plane */
        const double ftx0 = bt->bst[BS_FTX][k], fty0 = bt->bst[BS_FTY][k], ftz0 = bt->bst[BS_FTZ][k];
        const double mtx0 = bt->bst[BS_MTX][k], mty0 = bt->bst[BS_MTY][k], mtz0 = bt->bst[BS_MTZ][k];
        const double mn0 = bt->bst[BS_MN][k];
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
        /* ΔF_n = −S_n A v_n Δt, integrated exactly: F_n = −S_n A (d − r0) (physics.md §3.3) */
        const double fn_s = -kn * (d - bt->br0[k]);
        ftx -= kt * vtx * dt; /* ΔF_t = −S_t A v_t Δt */
        fty -= kt * vty * dt;
        ftz -= kt * vtz * dt;
        mtx -= kbend * wtx * dt; /* ΔM_t = −S_n (J/2) ω_t Δt */
        mty -= kbend * wty * dt;
        mtz -= kbend * wtz * dt;
        const double mn_s = mn0 - ktor * wn * dt; /* ΔM_n = −S_t J ω_n Δt */
        bt->bst[BS_FN][k] = fn_s;
        bt->bst[BS_FTX][k] = ftx;
        bt->bst[BS_FTY][k] = fty;
        bt->bst[BS_FTZ][k] = ftz;
        bt->bst[BS_MN][k] = mn_s;
        bt->bst[BS_MTX][k] = mtx;
        bt->bst[BS_MTY][k] = mty;
        bt->bst[BS_MTZ][k] = mtz;
        double fn = fn_s, mn = mn_s;
        double gx = ftx, gy = fty, gz = ftz, ux = mtx, uy = mty, uz = mtz;
        if (damped) { /* c = 2ζ√(m* k) for forces, 2ζ√(I* k) for moments */
            const double z = bt->bdmp[0][k], me = bt->bdmp[1][k], ie = bt->bdmp[2][k];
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
        const double rs = -fn_s * (uni_s ? usa : bt->bcst[4][k]) + mtm * (uni_s ? usb : bt->bcst[5][k]);
        const double rt = ftm * (uni_s ? uta : bt->bcst[6][k]) + mna * (uni_s ? utb : bt->bcst[7][k]);
        bt->brs[k] = rs;
        bt->brt[k] = rt;
        const int brk = on & ((rs >= 1.0) | (rt >= 1.0));
        bt->bbrk[k] = (uint8_t)brk;
        const int live = on & !brk; /* a broken bond carries nothing, from this step on */
        const double bfx = fn * nx + gx, bfy = fn * ny + gy, bfz = fn * nz + gz;
        const double cx = ny * gz - nz * gy, cy = nz * gx - nx * gz, cz = nx * gy - ny * gx;
        /* on pa: −a_a n × F_t + M_n n + M_t ; on pb: −a_b n × F_t − M_n n − M_t */
        const double tax = -a_a * cx + mn * nx + ux, tay = -a_a * cy + mn * ny + uy;
        const double taz = -a_a * cz + mn * nz + uz;
        const double tbx = -a_b * cx - mn * nx - ux, tby = -a_b * cy - mn * ny - uy;
        const double tbz = -a_b * cz - mn * nz - uz;
        /* force on i: ±F on pa; torques on i and j: those on pa and pb, or swapped */
        bt->fx[k] = live ? bt->fx[k] + sg * bfx : bt->fx[k];
        bt->fy[k] = live ? bt->fy[k] + sg * bfy : bt->fy[k];
        bt->fz[k] = live ? bt->fz[k] + sg * bfz : bt->fz[k];
        bt->tix[k] = live ? bt->tix[k] + (fw ? tax : tbx) : bt->tix[k];
        bt->tiy[k] = live ? bt->tiy[k] + (fw ? tay : tby) : bt->tiy[k];
        bt->tiz[k] = live ? bt->tiz[k] + (fw ? taz : tbz) : bt->tiz[k];
        bt->tjx[k] = live ? bt->tjx[k] + (fw ? tbx : tax) : bt->tjx[k];
        bt->tjy[k] = live ? bt->tjy[k] + (fw ? tby : tay) : bt->tjy[k];
        bt->tjz[k] = live ? bt->tjz[k] + (fw ? tbz : taz) : bt->tjz[k];
    }
}

/* The variants of the bond law: damping, shared stiffnesses, shared breakage factors. */
#define BOND_BATCH_VARIANT(name, dmp, uk, us)                                  \
    static void name(batch *restrict bt, int nb, double dt, const double *ufv) \
    {                                                                          \
        bond_batch_impl(bt, nb, dt, ufv, dmp, uk, us);                         \
    }
BOND_BATCH_VARIANT(bond_batch_000, 0, 0, 0)
BOND_BATCH_VARIANT(bond_batch_001, 0, 0, 1)
BOND_BATCH_VARIANT(bond_batch_010, 0, 1, 0)
BOND_BATCH_VARIANT(bond_batch_011, 0, 1, 1)
BOND_BATCH_VARIANT(bond_batch_100, 1, 0, 0)
BOND_BATCH_VARIANT(bond_batch_101, 1, 0, 1)
BOND_BATCH_VARIANT(bond_batch_110, 1, 1, 0)
BOND_BATCH_VARIANT(bond_batch_111, 1, 1, 1)
#undef BOND_BATCH_VARIANT
typedef void (*bond_batch_fn)(batch *restrict, int, double, const double *);
static const bond_batch_fn bond_batch_variants[8] = {bond_batch_000, bond_batch_001, bond_batch_010,
                                                     bond_batch_011, bond_batch_100, bond_batch_101,
                                                     bond_batch_110, bond_batch_111};

/* The scalar kernel for batch entry k (pairs with rolling resistance). */
static void batch_eval_scalar(const ad_bed *b, batch *restrict bt, int k)
{
    const uint32_t i = bt->i[k], j = bt->j[k], p = bt->p[k];
    double *MR = b->list.mr;
    const double ri = bt->ri[k], rj = bt->rj[k], rs = ri + rj;
    const double mi = bt->mi[k], mj = bt->mj[k], msum = mi + mj;
    const double d = sqrt(bt->d2[k]);
    const double q = 1.0 / (d * rs * msum);
    const double inv_d = q * rs * msum;
    ad_contact_state c;
    c.r_eff = ri * rj * d * msum * q;
    c.m_eff = mi * mj * d * rs * q;
    c.n = (ad_vec3){bt->dx[k] * inv_d, bt->dy[k] * inv_d, bt->dz[k] * inv_d};
    c.overlap = rs - d;
    c.a_i = ri - 0.5 * c.overlap;
    c.a_j = rj - 0.5 * c.overlap;
    c.w_i = (ad_vec3){bt->wix[k], bt->wiy[k], bt->wiz[k]};
    c.w_j = (ad_vec3){bt->wjx[k], bt->wjy[k], bt->wjz[k]};
    const ad_vec3 ws = {c.a_i * c.w_i.x + c.a_j * c.w_j.x, c.a_i * c.w_i.y + c.a_j * c.w_j.y,
                        c.a_i * c.w_i.z + c.a_j * c.w_j.z};
    c.v_rel.x = bt->dvx[k] - (ws.y * c.n.z - ws.z * c.n.y);
    c.v_rel.y = bt->dvy[k] - (ws.z * c.n.x - ws.x * c.n.z);
    c.v_rel.z = bt->dvz[k] - (ws.x * c.n.y - ws.y * c.n.x);
    c.mass_i = mi;
    c.mass_j = mj;
    c.inertia_i = b->inertia[i];
    c.inertia_j = b->inertia[j];
    c.dt = b->dt;
    c.friction_scale = b->friction_scale;
    /* from the list: pass B has already overwritten the batch's copy */
    const double *xi = b->list.xi + 3 * (size_t)p;
    ad_contact_history h;
    h.xi[0] = xi[0];
    h.xi[1] = xi[1];
    h.xi[2] = xi[2];
    if (MR) {
        h.mr[0] = MR[3 * (size_t)p];
        h.mr[1] = MR[3 * (size_t)p + 1];
        h.mr[2] = MR[3 * (size_t)p + 2];
    } else {
        h.mr[0] = h.mr[1] = h.mr[2] = 0.0;
    }
    ad_contact_result res;
    ad_contact_eval(&b->props[b->mat[i]][b->mat[j]], &c, &h, &res);
    bt->hx[k] = h.xi[0];
    bt->hy[k] = h.xi[1];
    bt->hz[k] = h.xi[2];
    if (MR) {
        MR[3 * (size_t)p] = h.mr[0];
        MR[3 * (size_t)p + 1] = h.mr[1];
        MR[3 * (size_t)p + 2] = h.mr[2];
    }
    bt->fx[k] = res.force.x;
    bt->fy[k] = res.force.y;
    bt->fz[k] = res.force.z;
    bt->tix[k] = res.torque_i.x;
    bt->tiy[k] = res.torque_i.y;
    bt->tiz[k] = res.torque_i.z;
    bt->tjx[k] = res.torque_j.x;
    bt->tjy[k] = res.torque_j.y;
    bt->tjz[k] = res.torque_j.z;
}

/* Pads the batch's inputs (nb ≥ 1 entries) to a whole number of vectors by repeating the
 * last entry; returns the padded count. props: the pair constants are per entry; bconst:
 * the bond constants are; damped: the bond damping inputs are filled. */
static int nb_whole(batch *restrict bt, int nb, int props, int bconst, int damped)
{
    enum { VEC = 8 };
    const int nbv = (nb + VEC - 1) / VEC * VEC, l = nb - 1;
    for (int k = nb; k < nbv; k++) {
        double *const in[] = {bt->dx, bt->dy, bt->dz, bt->d2, bt->ri, bt->rj, bt->mi, bt->mj, bt->dvx, bt->dvy,
                              bt->dvz, bt->wix, bt->wiy, bt->wiz, bt->wjx, bt->wjy, bt->wjz, bt->hx, bt->hy,
                              bt->hz, bt->bsg, bt->br0};
        for (size_t q = 0; q < sizeof in / sizeof in[0]; q++)
            in[q][k] = in[q][l];
        for (int c = 0; c < BS_COUNT; c++)
            bt->bst[c][k] = bt->bst[c][l];
        if (props) {
            bt->sn_c[k] = bt->sn_c[l];
            bt->st_c[k] = bt->st_c[l];
            bt->damp[k] = bt->damp[l];
            bt->ton[k] = bt->ton[l];
            bt->mu[k] = bt->mu[l];
            bt->floor[k] = bt->floor[l];
        }
        if (bconst)
            for (int c = 0; c < 8; c++)
                bt->bcst[c][k] = bt->bcst[c][l];
        if (damped)
            for (int c = 0; c < 3; c++)
                bt->bdmp[c][k] = bt->bdmp[c][l];
    }
    return nbv;
}

/* Gathers the rest of each compacted contact's inputs, evaluates the batch and stores. uni:
 * the pair constants of every contact (one material pair, no rolling resistance), or NULL.
 * bonded: the bed has bonds (b->bonds, its pair map current); the batch then also holds the
 * bonded pairs with a gap, and the bonds are evaluated with their pairs. Adds the bonds
 * broken now to *broke. */
static AD_ALWAYS_INLINE void batch_flush_impl(ad_bed *b, const vprops *vp, const vprops *uni, batch *restrict bt,
                                              int nb, row_acc *acc, int bonded, size_t *broke)
{
    ad_nlist *l = &b->list;
    const double *restrict K8 = b->kin8;
    const int32_t *restrict MAT = b->mat;
    double *restrict XI = l->xi, *restrict JL = l->jload;
    const uint32_t *restrict JSLOT = l->jslot;
    int ns = 0;
    if (!uni)
        for (int k = 0; k < nb; k++) {
            const vprops *pp = &vp[MAT[bt->i[k]] * AD_MAX_MATERIALS + MAT[bt->j[k]]];
            bt->sn_c[k] = pp->sn_c;
            bt->st_c[k] = pp->st_c;
            bt->damp[k] = pp->damp;
            bt->ton[k] = pp->ton;
            bt->mu[k] = pp->mu;
            bt->floor[k] = pp->floor;
            bt->scal[ns] = (uint16_t)k;
            ns += pp->scalar & (bonded ? bt->tch[k] : 1); /* not across a bonded gap */
        }
    for (int k = 0; k < nb; k++) {
        const uint32_t p = bt->p[k];
        const double *ki = K8 + 8 * (size_t)bt->i[k], *kj = K8 + 8 * (size_t)bt->j[k];
        bt->dvx[k] = ki[0] - kj[0];
        bt->dvy[k] = ki[1] - kj[1];
        bt->dvz[k] = ki[2] - kj[2];
        bt->mi[k] = ki[3];
        bt->mj[k] = kj[3];
        bt->wix[k] = ki[4];
        bt->wiy[k] = ki[5];
        bt->wiz[k] = ki[6];
        bt->wjx[k] = kj[4];
        bt->wjy[k] = kj[5];
        bt->wjz[k] = kj[6];
        bt->hx[k] = XI[3 * (size_t)p];
        bt->hy[k] = XI[3 * (size_t)p + 1];
        bt->hz[k] = XI[3 * (size_t)p + 2];
    }
    ad_bonds *const bs = bonded ? b->bonds : NULL;
    int n_bonded = 0, nbv = nb;
    if (bonded) {
        const int uk = bs->uniform_k, us = bs->uniform_s, dmp = bs->damped;
        const double *restrict R0 = bs->fv[BF_R0];
        const double *restrict INERTIA = b->inertia;
        for (int k = 0; k < nb; k++) {
            const uint32_t e = bt->bk[k];
            if (e == AD_NO_BOND) {
                bt->bsg[k] = 0.0;
                for (int c = 0; c < BS_COUNT; c++)
                    bt->bst[c][k] = 0.0;
                bt->br0[k] = 0.0;
                if (!uk || !us)
                    for (int c = 0; c < 8; c++)
                        bt->bcst[c][k] = 0.0;
                if (dmp)
                    bt->bdmp[0][k] = bt->bdmp[1][k] = bt->bdmp[2][k] = 0.0;
                continue;
            }
            const size_t kb = e >> 1;
            n_bonded++;
            bt->bsg[k] = e & 1 ? -1.0 : 1.0;
            const double *restrict rec = bs->st + BS_COUNT * kb;
            for (int c = 0; c < BS_COUNT; c++)
                bt->bst[c][k] = rec[c];
            bt->br0[k] = R0[kb];
            if (!uk)
                for (int c = 0; c < 4; c++)
                    bt->bcst[c][k] = bs->fv[BF_KN + c][kb];
            if (!us)
                for (int c = 0; c < 4; c++)
                    bt->bcst[4 + c][k] = bs->fv[BF_SA + c][kb];
            if (dmp) { /* m* and I* of the bond's particles, as the bond pass computed them */
                const size_t i = bt->i[k], j = bt->j[k];
                const double mi = bt->mi[k], mj = bt->mj[k];
                bt->bdmp[0][k] = bs->c[kb].damping;
                bt->bdmp[1][k] = e & 1 ? mj * mi / (mj + mi) : mi * mj / (mi + mj);
                bt->bdmp[2][k] = e & 1 ? INERTIA[j] * INERTIA[i] / (INERTIA[j] + INERTIA[i])
                                       : INERTIA[i] * INERTIA[j] / (INERTIA[i] + INERTIA[j]);
            }
        }
        /* the vector loops run over whole vectors: the last entry repeated (computed, not
         * stored) so that no scalar remainder loop runs */
        nbv = nb_whole(bt, nb, uni == NULL, !uk || !us, dmp);
        if (uni)
            batch_eval_uniform_bonded(bt, nbv, b->dt, uni);
        else
            batch_eval_mixed_bonded(bt, nbv, b->dt);
    } else if (uni) {
        batch_eval_uniform(bt, nb, b->dt, uni);
    } else {
        batch_eval_mixed(bt, nb, b->dt);
    }
    for (int s = 0; s < ns; s++)
        batch_eval_scalar(b, bt, bt->scal[s]);
    if (n_bonded)
        bond_batch_variants[4 * (bs->damped != 0) + 2 * (bs->uniform_k != 0) + (bs->uniform_s != 0)](
            bt, nbv, b->dt, bs->ufv);
    for (int k = 0; k < nb; k++) {
        const uint32_t i = bt->i[k], p = bt->p[k];
        if (!acc->open || acc->row != i) {
            if (acc->open) {
                b->fx[acc->row] = acc->s[0];
                b->fy[acc->row] = acc->s[1];
                b->fz[acc->row] = acc->s[2];
                b->tx[acc->row] = acc->s[3];
                b->ty[acc->row] = acc->s[4];
                b->tz[acc->row] = acc->s[5];
            }
            acc->open = 1;
            acc->row = i;
            acc->s[0] = acc->s[1] = acc->s[2] = acc->s[3] = acc->s[4] = acc->s[5] = 0.0;
        }
        acc->s[0] += bt->fx[k];
        acc->s[1] += bt->fy[k];
        acc->s[2] += bt->fz[k];
        acc->s[3] += bt->tix[k];
        acc->s[4] += bt->tiy[k];
        acc->s[5] += bt->tiz[k];
        double *ld = JL + 6 * (size_t)JSLOT[p];
        ld[0] = bt->fx[k];
        ld[1] = bt->fy[k];
        ld[2] = bt->fz[k];
        /* −T_j, so the gather subtracts all six: adding an empty (+0.0) slot is then an
         * exact no-op, as if the pair were not listed */
        ld[3] = -bt->tjx[k];
        ld[4] = -bt->tjy[k];
        ld[5] = -bt->tjz[k];
        XI[3 * (size_t)p] = bt->hx[k];
        XI[3 * (size_t)p + 1] = bt->hy[k];
        XI[3 * (size_t)p + 2] = bt->hz[k];
        if (bonded && bt->bk[k] != AD_NO_BOND) {
            const size_t kb = bt->bk[k] >> 1;
            double *restrict rec = bs->st + BS_COUNT * kb;
            for (int c = 0; c < BS_COUNT; c++)
                rec[c] = bt->bst[c][k];
            const double rs = bt->brs[k], rt = bt->brt[k];
            /* the last stress ratio (finite here, else the step fails) */
            bs->ratio[kb] = (float)(rs > rt ? rs : rt);
            if (bt->bbrk[k]) {
                bs->alive[kb] = 0;
                bs->broke_now[kb] = (uint8_t)(rs >= 1.0 ? AD_BOND_BROKE_TENSION : AD_BOND_BROKE_SHEAR);
                /* where, for the log: neither particle has moved on yet */
                const double *pa = b->pos4 + 4 * (size_t)bs->pa[kb], *pb = b->pos4 + 4 * (size_t)bs->pb[kb];
                for (int c = 0; c < 3; c++)
                    bs->brk_pos[3 * kb + (size_t)c] = 0.5 * (pa[c] + pb[c]);
                bs->pbond[p] = AD_NO_BOND; /* from the next step on, a contact pair only */
                (*broke)++;
            }
        }
    }
}

static void batch_flush(ad_bed *b, const vprops *vp, const vprops *uni, batch *restrict bt, int nb, row_acc *acc)
{
    batch_flush_impl(b, vp, uni, bt, nb, acc, 0, NULL);
}

static void batch_flush_bonded(ad_bed *b, const vprops *vp, const vprops *uni, batch *restrict bt, int nb,
                               row_acc *acc, size_t *broke)
{
    batch_flush_impl(b, vp, uni, bt, nb, acc, 1, broke);
}

/* Pass A over rows [i0, i1): contact test of every list pair, compaction of the contacts
 * (and, bonded, of the pairs with an intact bond), history deletion of the contacts that
 * ended. Returns the bonds broken. */
static AD_ALWAYS_INLINE size_t pair_block_impl(ad_bed *b, const vprops *vp, const vprops *uni, batch *restrict bt,
                                               size_t i0, size_t i1, int bonded)
{
    ad_nlist *l = &b->list;
    const double *restrict P4 = b->pos4, *restrict K8 = b->kin8;
    const uint32_t *restrict row_start = l->row_start, *restrict partner = l->partner;
    const size_t n_pairs = l->n_pairs;
    enum { AHEAD = 32 }; /* pairs */
    const uint32_t *restrict JSLOT = l->jslot;
    uint8_t *restrict touch = l->touch;
    double *restrict XI = l->xi, *restrict MR = l->mr, *restrict JL = l->jload;
    /* rows without contacts sum to +0.0; the zero is read through a volatile so that the
     * compiler keeps one loop of stores instead of six memset calls per block */
    static const volatile double zero_v = 0.0;
    const double zero = zero_v;
    for (size_t i = i0; i < i1; i++)
        b->fx[i] = b->fy[i] = b->fz[i] = b->tx[i] = b->ty[i] = b->tz[i] = zero;
    row_acc acc = {0, 0, {0, 0, 0, 0, 0, 0}};
    int nb = 0;
    size_t broke = 0;
    const uint32_t *restrict PBOND = bonded ? b->bonds->pbond : NULL;
    const double *BST = bonded ? b->bonds->st : NULL;
    for (size_t i = i0; i < i1; i++) {
        const double *pi = P4 + 4 * i;
        const double xi = pi[0], yi = pi[1], zi = pi[2], ri = pi[3];
        const uint32_t p_end = row_start[i + 1];
        for (uint32_t p = row_start[i]; p < p_end; p++) {
            if (nb == BATCH) {
                if (bonded)
                    batch_flush_bonded(b, vp, uni, bt, nb, &acc, &broke);
                else
                    batch_flush(b, vp, uni, bt, nb, &acc);
                nb = 0;
            }
            const uint32_t j = partner[p];
            /* and the position of a partner some rows ahead */
            AD_PREFETCH(P4 + 4 * (size_t)partner[p + AHEAD < n_pairs ? p + AHEAD : p], 0);
            const double *pj = P4 + 4 * (size_t)j;
            const double dx = xi - pj[0], dy = yi - pj[1], dz = zi - pj[2];
            const double rj = pj[3], rs = ri + rj;
            const double d2 = dx * dx + dy * dy + dz * dz;
            const int in = d2 < rs * rs;
            /* the partner's velocities and the j-side slot are needed when the batch is
             * flushed, some fifty rows on: start fetching them now */
            AD_PREFETCH(K8 + 8 * (size_t)j, 0);
            AD_PREFETCH(JL + 6 * (size_t)JSLOT[p], 1);
            bt->p[nb] = p;
            bt->i[nb] = (uint32_t)i;
            bt->j[nb] = j;
            bt->dx[nb] = dx;
            bt->dy[nb] = dy;
            bt->dz[nb] = dz;
            bt->d2[nb] = d2;
            bt->ri[nb] = ri;
            bt->rj[nb] = rj;
            if (bonded) {
                const uint32_t e = PBOND[p];
                /* the bond's state record, needed when the batch is flushed */
                AD_PREFETCH(BST + BS_COUNT * (size_t)(e != AD_NO_BOND ? e >> 1 : 0), 1);
                bt->bk[nb] = e;
                bt->tch[nb] = (uint8_t)in;
                nb += in | (e != AD_NO_BOND);
            } else {
                nb += in;
            }
            /* branch only on the rare event (a branch on in would be mispredicted often) */
            const int was = touch[p];
            touch[p] = (uint8_t)in;
            if (was > in) { /* contact ended: history and j-side load are deleted */
                XI[3 * (size_t)p] = XI[3 * (size_t)p + 1] = XI[3 * (size_t)p + 2] = 0.0;
                if (MR)
                    MR[3 * (size_t)p] = MR[3 * (size_t)p + 1] = MR[3 * (size_t)p + 2] = 0.0;
                memset(JL + 6 * (size_t)JSLOT[p], 0, 6 * sizeof(double));
            }
        }
    }
    if (nb) {
        if (bonded)
            batch_flush_bonded(b, vp, uni, bt, nb, &acc, &broke);
        else
            batch_flush(b, vp, uni, bt, nb, &acc);
    }
    if (acc.open) {
        b->fx[acc.row] = acc.s[0];
        b->fy[acc.row] = acc.s[1];
        b->fz[acc.row] = acc.s[2];
        b->tx[acc.row] = acc.s[3];
        b->ty[acc.row] = acc.s[4];
        b->tz[acc.row] = acc.s[5];
    }
    return broke;
}

static void pair_block(ad_bed *b, const vprops *vp, const vprops *uni, batch *restrict bt, size_t i0, size_t i1)
{
    (void)pair_block_impl(b, vp, uni, bt, i0, i1, 0);
}

static size_t pair_block_bonded(ad_bed *b, const vprops *vp, const vprops *uni, batch *restrict bt, size_t i0,
                                size_t i1)
{
    return pair_block_impl(b, vp, uni, bt, i0, i1, 1);
}

/* Fills vp; returns the one entry every pair uses if all entries are alike and need no
 * scalar path, else NULL. */
static const vprops *make_vprops(const ad_bed *b, vprops *vp)
{
    int same = 1;
    for (int a = 0; a < b->n_mat; a++)
        for (int c = 0; c < b->n_mat; c++) {
            const ad_pair_props *p = &b->props[a][c];
            vprops *v = &vp[a * AD_MAX_MATERIALS + c];
            v->sn_c = 2.0 * p->e_star;
            v->st_c = 8.0 * p->g_star;
            v->damp = p->damp;
            v->ton = p->t_over_n;
            v->mu = p->mu_s * b->friction_scale;
            v->floor = p->clamp ? 0.0 : -INFINITY;
            v->scalar = (p->rolling == AD_ROLLING_A || p->rolling == AD_ROLLING_C) && p->mu_r > 0.0;
            same = same && !v->scalar && v->sn_c == vp[0].sn_c && v->st_c == vp[0].st_c &&
                   v->damp == vp[0].damp && v->ton == vp[0].ton && v->mu == vp[0].mu &&
                   v->floor == vp[0].floor;
        }
    return same && b->n_mat > 0 ? &vp[0] : NULL;
}

static ad_vec3 wall_ref(const ad_wall *w)
{
    return w->def.type == AD_WALL_BOX ? v3_scale(v3_add(w->lo, w->hi), 0.5) : w->point;
}

/* Wall contacts of particle i; adds to its force/torque and to the block's wall loads. */
static void particle_walls(ad_bed *b, size_t i, ad_vec3 *f, ad_vec3 *t, double *block_loads)
{
    int32_t *keys = b->wkey + i * AD_WALL_SLOTS;
    double *hist = b->whist + i * AD_WALL_SLOTS * 6;
    int32_t nkeys[AD_WALL_SLOTS];
    double nhist[AD_WALL_SLOTS][6];
    int ns = 0;
    const double *p4 = b->pos4 + 4 * i, *k8 = b->kin8 + 8 * i;
    const ad_vec3 x = {p4[0], p4[1], p4[2]};
    const ad_vec3 v = {k8[0], k8[1], k8[2]};
    const ad_vec3 w = {k8[4], k8[5], k8[6]};
    const double r = p4[3];
    int had_history = keys[0] >= 0;
    for (int k = 0; k < b->n_wall; k++) {
        const ad_wall *wl = &b->wall[k];
        if (!wl->enabled)
            continue;
        ad_wall_hit hits[6];
        int nh = ad_wall_contacts(wl, x, r, hits);
        for (int q = 0; q < nh; q++) {
            const int32_t key = k * 8 + hits[q].feature;
            ad_contact_history h;
            memset(&h, 0, sizeof h);
            for (int s = 0; s < AD_WALL_SLOTS; s++)
                if (keys[s] == key) {
                    memcpy(h.xi, hist + 6 * s, 3 * sizeof(double));
                    memcpy(h.mr, hist + 6 * s + 3, 3 * sizeof(double));
                    break;
                }
            ad_contact_state c;
            c.n = hits[q].n;
            c.overlap = hits[q].overlap;
            c.a_i = r - 0.5 * c.overlap;
            c.a_j = 0.0;
            c.w_i = w;
            c.w_j = wl->def.type == AD_WALL_SHAPE
                        ? wl->shape.omega
                        : v3_scale(wl->axis, wl->def.type == AD_WALL_PLANE || wl->def.type == AD_WALL_BOX
                                                 ? 0.0
                                                 : wl->def.spin_rad_s);
            const ad_vec3 vc = ad_wall_point_velocity(wl, hits[q].point);
            c.v_rel = v3_sub(v3_sub(v, vc), v3_cross(v3_scale(w, c.a_i), c.n));
            /* flat geometry, R* = R_p (EDEM parity); spherical shape surfaces: two spheres */
            c.r_eff = ad_wall_hit_r_eff(&hits[q], r);
            c.m_eff = b->m[i];
            c.mass_i = b->m[i];
            c.mass_j = 0.0;
            c.inertia_i = b->inertia[i];
            c.inertia_j = 0.0;
            c.dt = b->dt;
            c.friction_scale = b->friction_scale;
            ad_contact_result res;
            ad_contact_eval(&b->props[b->mat[i]][wl->def.material], &c, &h, &res);
            *f = v3_add(*f, res.force);
            *t = v3_add(*t, res.torque_i);
            /* reaction on the wall at the contact point c = x − a_i n */
            const ad_vec3 cp = v3_sub(x, v3_scale(c.n, c.a_i));
            const ad_vec3 tw = v3_sub(v3_cross(v3_sub(cp, wall_ref(wl)), v3_scale(res.force, -1.0)),
                                      res.rolling_moment);
            double *bl = block_loads + 6 * k;
            bl[0] -= res.force.x;
            bl[1] -= res.force.y;
            bl[2] -= res.force.z;
            bl[3] += tw.x;
            bl[4] += tw.y;
            bl[5] += tw.z;
            if (ns < AD_WALL_SLOTS) {
                nkeys[ns] = key;
                memcpy(nhist[ns], h.xi, 3 * sizeof(double));
                memcpy(nhist[ns] + 3, h.mr, 3 * sizeof(double));
                ns++;
            }
        }
    }
    if (ns == 0 && !had_history)
        return; /* the common case: no wall contact now or before */
    for (int s = 0; s < AD_WALL_SLOTS; s++) {
        if (s < ns) {
            keys[s] = nkeys[s];
            memcpy(hist + 6 * s, nhist[s], 6 * sizeof(double));
        } else {
            keys[s] = -1;
        }
    }
}

void ad_bed_refresh_packed(ad_bed *b)
{
    const size_t n = b->n;
    double *restrict P4 = b->pos4, *restrict K8 = b->kin8;
#pragma omp parallel for schedule(static) num_threads(ad_threads(b->threads)) if (n >= b->par_min)
    for (size_t i = 0; i < n; i++) {
        double *p4 = P4 + 4 * i, *k8 = K8 + 8 * i;
        p4[0] = b->x[i];
        p4[1] = b->y[i];
        p4[2] = b->z[i];
        p4[3] = b->r[i];
        k8[0] = b->vx[i];
        k8[1] = b->vy[i];
        k8[2] = b->vz[i];
        k8[3] = b->m[i];
        k8[4] = b->wx[i];
        k8[5] = b->wy[i];
        k8[6] = b->wz[i];
        k8[7] = 0.0;
    }
}

void ad_bed_sync_from_packed(ad_bed *b)
{
    const size_t n = b->n;
    const double *restrict P4 = b->pos4, *restrict K8 = b->kin8;
#pragma omp parallel for schedule(static) num_threads(ad_threads(b->threads)) if (n >= b->par_min)
    for (size_t i = 0; i < n; i++) {
        const double *p4 = P4 + 4 * i, *k8 = K8 + 8 * i;
        b->x[i] = p4[0];
        b->y[i] = p4[1];
        b->z[i] = p4[2];
        b->vx[i] = k8[0];
        b->vy[i] = k8[1];
        b->vz[i] = k8[2];
        b->wx[i] = k8[4];
        b->wy[i] = k8[5];
        b->wz[i] = k8[6];
    }
}

void ad_bed_refresh_wall_near(ad_bed *b)
{
    /* a particle further than 1.5 skin from every wall cannot reach one while it stays
     * within half a skin of its list position and the walls travel less than half a skin */
    const double margin = 1.5 * b->skin;
    for (size_t i = 0; i < b->n; i++) {
        int near = b->wkey[i * AD_WALL_SLOTS] >= 0;
        const double *p4 = b->pos4 + 4 * i;
        const ad_vec3 x = {p4[0], p4[1], p4[2]};
        for (int k = 0; k < b->n_wall && !near; k++) {
            ad_wall_hit hits[6];
            near = ad_wall_contacts(&b->wall[k], x, p4[3] + margin, hits) > 0;
        }
        b->wnear[i] = (uint8_t)near;
    }
    b->wall_drift = 0.0;
}

/* What the per-particle pass of one force evaluation needs. */
typedef struct pass_ctx {
    ad_vec3 g;
    double h, dt;
    int kick, drift, nw;
} pass_ctx;

/* Per particle of gather block blk: own sum − partner-side loads + walls + gravity, then
 * the kicks (see forces). Adds to *bad and raises *maxd2. */
static void gather_block(ad_bed *b, const pass_ctx *c, size_t blk, int *bad, double *maxd2,
                         double *maxd2_in)
{
    const size_t n = b->n;
    const ad_nlist *l = &b->list;
    const uint32_t *restrict rev_start = l->rev_start;
    const double *restrict JL = l->jload;
    const uint8_t *restrict wnear = b->wnear;
    double *restrict FX = b->fx, *restrict FY = b->fy, *restrict FZ = b->fz;
    double *restrict TX = b->tx, *restrict TY = b->ty, *restrict TZ = b->tz;
    const double *restrict IM = b->inv_m, *restrict II = b->inv_inertia;
    const double *restrict X0 = b->x0, *restrict Y0 = b->y0, *restrict Z0 = b->z0;
    const double *restrict X1 = b->x1, *restrict Y1 = b->y1, *restrict Z1 = b->z1;
    double *restrict P4 = b->pos4, *restrict K8 = b->kin8;
    const ad_vec3 g = c->g;
    const double h = c->h, dt = c->dt;
    const int kick = c->kick, drift = c->drift, nw = c->nw;
    const double *restrict fext = b->has_fext ? b->fext : NULL;
    const double ldamp = b->local_damping;
    double *bl = b->wall_block + blk * AD_MAX_WALLS * 6;
    memset(bl, 0, (size_t)nw * 6 * sizeof(double));
    const size_t i_end = (blk + 1) * AD_BLOCK < n ? (blk + 1) * AD_BLOCK : n;
    int bad_b = 0; /* local, so they stay in registers */
    double maxd2_b = 0.0, maxd2_in_b = 0.0;
    for (size_t i = blk * AD_BLOCK; i < i_end; i++) {
        /* the wall history of a particle some places ahead (sparse, so the hardware does not
         * fetch it): its key line and first slot; a far particle fetches the block's start */
        enum { WALL_AHEAD = 8 };
        const size_t ia = i + WALL_AHEAD < i_end ? i + WALL_AHEAD : i;
        const size_t iw = nw && wnear[ia] ? ia : blk * AD_BLOCK;
        AD_PREFETCH(b->wkey + iw * AD_WALL_SLOTS, 1);
        AD_PREFETCH(b->whist + iw * AD_WALL_SLOTS * 6, 1);
        AD_PREFETCH(b->whist + iw * AD_WALL_SLOTS * 6 + 6, 1);
        ad_vec3 f = {FX[i], FY[i], FZ[i]};
        ad_vec3 t = {TX[i], TY[i], TZ[i]};
        for (uint32_t q = rev_start[i]; q < rev_start[i + 1]; q++) {
            const double *ld = JL + 6 * (size_t)q;
            f.x -= ld[0];
            f.y -= ld[1];
            f.z -= ld[2];
            t.x -= ld[3]; /* t + T_j, exactly */
            t.y -= ld[4];
            t.z -= ld[5];
        }
        if (nw && wnear[i])
            particle_walls(b, i, &f, &t, bl);
        if (fext) {
            f.x += fext[3 * i];
            f.y += fext[3 * i + 1];
            f.z += fext[3 * i + 2];
        }
        double *restrict p4 = P4 + 4 * i, *restrict k8 = K8 + 8 * i;
        const double m = k8[3];
        f.x += m * g.x;
        f.y += m * g.y;
        f.z += m * g.z;
        if (ldamp > 0.0) { /* Cundall: F_k −= γ|F_k| sign(v_k), on the half-step velocity */
            f.x -= ldamp * fabs(f.x) * ((k8[0] > 0) - (k8[0] < 0));
            f.y -= ldamp * fabs(f.y) * ((k8[1] > 0) - (k8[1] < 0));
            f.z -= ldamp * fabs(f.z) * ((k8[2] > 0) - (k8[2] < 0));
            t.x -= ldamp * fabs(t.x) * ((k8[4] > 0) - (k8[4] < 0));
            t.y -= ldamp * fabs(t.y) * ((k8[5] > 0) - (k8[5] < 0));
            t.z -= ldamp * fabs(t.z) * ((k8[6] > 0) - (k8[6] < 0));
        }
        FX[i] = f.x;
        FY[i] = f.y;
        FZ[i] = f.z;
        TX[i] = t.x;
        TY[i] = t.y;
        TZ[i] = t.z;
        if (kick) {
            /* v^{n+1} = v^{n+½} + Δt/2 F^{n+1}/m */
            const double im = IM[i], ii = II[i];
            double vx = k8[0], vy = k8[1], vz = k8[2], wx = k8[4], wy = k8[5], wz = k8[6];
            double x = p4[0], y = p4[1], z = p4[2];
            vx += h * f.x * im;
            vy += h * f.y * im;
            vz += h * f.z * im;
            wx += h * t.x * ii;
            wy += h * t.y * ii;
            wz += h * t.z * ii;
            const double chk = x + y + z + vx + vy + vz + wx + wy + wz;
            bad_b |= !isfinite(chk);
            if (drift) {
                /* next step: v^{n+½} = v^n + Δt/2 F/m, x^{n+1} = x^n + Δt v^{n+½} */
                vx += h * f.x * im;
                vy += h * f.y * im;
                vz += h * f.z * im;
                wx += h * t.x * ii;
                wy += h * t.y * ii;
                wz += h * t.z * ii;
                x += dt * vx;
                y += dt * vy;
                z += dt * vz;
                const double dx = x - X0[i], dy = y - Y0[i], dz = z - Z0[i];
                const double d2 = dx * dx + dy * dy + dz * dz;
                maxd2_b = d2 > maxd2_b ? d2 : maxd2_b;
                const double ex = x - X1[i], ey = y - Y1[i], ez = z - Z1[i];
                const double e2 = ex * ex + ey * ey + ez * ez;
                maxd2_in_b = e2 > maxd2_in_b ? e2 : maxd2_in_b;
                p4[0] = x;
                p4[1] = y;
                p4[2] = z;
            }
            k8[0] = vx;
            k8[1] = vy;
            k8[2] = vz;
            k8[4] = wx;
            k8[5] = wy;
            k8[6] = wz;
        }
    }
    *bad |= bad_b;
    *maxd2 = maxd2_b > *maxd2 ? maxd2_b : *maxd2;
    *maxd2_in = maxd2_in_b > *maxd2_in ? maxd2_in_b : *maxd2_in;
}

/* Pair phase, then per particle: own sum − partner-side loads + walls + gravity; with kick,
 * the closing half kick of the step; with drift also, the next step's opening half kick and
 * drift, and *maxd2 = the largest squared displacement since the list build. Returns
 * non-zero for a non-finite particle state after the closing kick.
 *
 * Pipelined for the cache: each thread takes a contiguous range of gather blocks and walks
 * it, computing the pairs of one block's rows, then gathering every block whose rows and
 * owner rows (l->glo, l->ghi) are all done, while their loads are still in cache. Blocks that
 * depend on another thread's rows are gathered after a barrier. Which thread gathers a block,
 * and when, changes no value: a block is gathered only once all its inputs are final. */
static int forces(ad_bed *b, int kick, int drift, double h, double *maxd2_out, double *maxd2_in_out)
{
    const size_t n = b->n;
    const size_t nblocks = (n + AD_BLOCK - 1) / AD_BLOCK;
    vprops vp[AD_MAX_MATERIALS * AD_MAX_MATERIALS];
    const vprops *uni = make_vprops(b, vp);
    const pass_ctx ctx = {b->g, h, b->dt, kick, drift, b->n_wall};
    ad_nlist *l = &b->list;
    int bad = 0;
    double maxd2 = 0.0, maxd2_in = 0.0;
    /* the bonds are evaluated with their pairs (their map is current: lib/bed/step.c) */
    ad_bonds *const bonds = b->bonds && b->bonds->n ? b->bonds : NULL;
    size_t broke = 0;
#pragma omp parallel num_threads(ad_threads(b->threads)) reduction(| : bad) reduction(max : maxd2, maxd2_in) reduction(+ : broke) if (b->n >= b->par_min)
    {
        batch bt;
        size_t t = 0, nt = 1;
#ifdef _OPENMP
        t = (size_t)omp_get_thread_num();
        nt = (size_t)omp_get_num_threads();
#endif
        /* this thread's blocks [g0, g1): equal shares of the pairs */
        const size_t np = l->n_pairs;
        size_t g0 = 0, g1 = 0;
        for (size_t k = 0; k <= nblocks; k++) {
            const size_t ps = l->row_start[k * AD_BLOCK < n ? k * AD_BLOCK : n];
            if (k > 0 && (double)ps <= (double)np * (double)t / (double)nt)
                g0 = k;
            if ((double)ps <= (double)np * (double)(t + 1) / (double)nt)
                g1 = k;
        }
        if (t == 0)
            g0 = 0; /* the ranges cover every block, even with no pairs */
        if (t + 1 == nt)
            g1 = nblocks;
        if (g0 > g1)
            g0 = g1;
        const size_t own_lo = g0 * AD_BLOCK, own_hi = g1 * AD_BLOCK < n ? g1 * AD_BLOCK : n;
        size_t q = g0;
        for (size_t gb = g0; gb < g1; gb++) {
            const size_t r_end = (gb + 1) * AD_BLOCK < n ? (gb + 1) * AD_BLOCK : n;
            for (size_t i0 = gb * AD_BLOCK; i0 < r_end; i0 += ROW_BLOCK) {
                const size_t i1 = i0 + ROW_BLOCK < r_end ? i0 + ROW_BLOCK : r_end;
                if (bonds)
                    broke += pair_block_bonded(b, vp, uni, &bt, i0, i1);
                else
                    pair_block(b, vp, uni, &bt, i0, i1);
            }
            for (; q < g1; q++) {
                const uint32_t lo = l->glo[q], hi = l->ghi[q];
                if (lo < own_lo || hi >= own_hi) {
                    l->gdone[q] = 0; /* needs another thread's rows */
                    continue;
                }
                if (hi >= r_end)
                    break;
                gather_block(b, &ctx, q, &bad, &maxd2, &maxd2_in);
                l->gdone[q] = 1;
            }
        }
#pragma omp barrier
#pragma omp for schedule(dynamic)
        for (size_t k = 0; k < nblocks; k++)
            if (!l->gdone[k])
                gather_block(b, &ctx, k, &bad, &maxd2, &maxd2_in);
    }
    if (broke) /* in bond order, once every row is done */
        ad_bonds_log_breaks(b);
    for (int k = 0; k < b->n_wall; k++) {
        double s[6] = {0, 0, 0, 0, 0, 0};
        for (size_t blk = 0; blk < nblocks; blk++)
            for (int c = 0; c < 6; c++)
                s[c] += b->wall_block[(blk * AD_MAX_WALLS + (size_t)k) * 6 + c];
        b->wall[k].force = v3(s[0], s[1], s[2]);
        b->wall[k].torque = v3(s[3], s[4], s[5]);
    }
    b->forces_valid = 1;
    if (maxd2_out)
        *maxd2_out = maxd2;
    if (maxd2_in_out)
        *maxd2_in_out = maxd2_in;
    return bad;
}

void ad_bed_compute_forces(ad_bed *b) { (void)forces(b, 0, 0, 0.0, NULL, NULL); }

int ad_bed_forces_kick(ad_bed *b, double h, double *maxd2_next, double *maxd2_in_next)
{
    return forces(b, 1, maxd2_next != NULL, h, maxd2_next, maxd2_in_next);
}
