/* Internal: the bonds of a bed — storage (structure of arrays), formation, the per-step
 * evaluation and the per-particle gather. The bed owns one ad_bonds (NULL until bonds are
 * formed) and calls these from its force pass. */
#ifndef AD_BOND_BONDS_H
#define AD_BOND_BONDS_H

#include <stddef.h>
#include <stdint.h>

#include "anchordem/bond.h"
#include "bond/bond_law.h"

struct ad_bed;

/* Bond constants derived at formation (the same expressions as ad_bond_eval's), with the
 * breakage tests scaled to ratios: σ/σ_c = −F_n·sa + |M_t|·sb, τ/τ_c = |F_t|·ta + |M_n|·tb;
 * one array each, indexed by bond. */
enum { BF_KN, BF_KT, BF_KBEND, BF_KTOR, BF_R0, BF_SA, BF_SB, BF_TA, BF_TB, BF_COUNT };
/* The bond state (ad_bond_state) as one array per component, indexed by bond. */
enum { BS_FN, BS_FTX, BS_FTY, BS_FTZ, BS_MN, BS_MTX, BS_MTY, BS_MTZ, BS_COUNT };

typedef struct ad_bonds {
    size_t n, cap;
    /* particle indices; the bond's normal points from pb to pa. The bonds are kept ordered
     * by pa (then by formation): build_incidence restores the order after a change */
    uint32_t *pa, *pb;
    ad_bond_const *c;
    double *sv[BS_COUNT];     /* state of the intact bonds, by component */
    uint8_t *alive;           /* 1 intact, 0 broken */
    uint8_t *broke_now;       /* mode of a break in the current step */
    float *ratio;             /* max(σ/σ_c, τ/τ_c) of the last step */
    double *fv[BF_COUNT];     /* per-bond constants in the form the step uses (from c) */
    /* 1: every bond has the same stiffnesses (BF_KN..BF_KTOR), or the same breakage factors
     * (BF_SA..BF_TB), equal bit for bit to ufv; the step then reads ufv, not the arrays */
    int uniform_k, uniform_s;
    double ufv[BF_COUNT];
    int damped;               /* some bond has damping > 0 */
    /* incident bonds per particle (CSR): entry = 2·bond + (1 if the particle is pb); read
     * off the step only (time-step bound, formation, flags) */
    size_t n_rows;
    uint32_t *inc_start, *inc;
    /* The step's index (docs/model.md, "Bond pass"). Particle i owns the bonds
     * own_start[i] .. own_start[i+1] (those with pa = i); the force pass evaluates them with
     * i's contact rows and sums their loads on i, in bond order, into bown (force, torque on
     * i; +0.0 for a particle without intact bonds). The pb side of bond k is stored at slot
     * slot_b[k] of bload as the load the gather subtracts, (force, −torque on pb) (+0.0 for
     * a broken bond); slots are ordered by pb, then by bond, so particle j's are
     * rev_start[j] .. rev_start[j+1]. */
    uint32_t *own_start, *rev_start; /* n_rows + 1 each */
    uint32_t *slot_b;
    double *bload;            /* n × 6, by slot */
    double *bown;             /* n_rows × 6 */
    double *brk_pos;          /* n × 3: the bond's midpoint when it broke in this step, m */
    /* per gather block of AD_BLOCK particles: the lowest and highest pa of the bonds its
     * particles take part in (UINT32_MAX and 0 for none): the rows a gather waits for */
    size_t n_gblocks;
    uint32_t *bglo, *bghi;
    ad_broken_bond *log;
    size_t n_log, cap_log;
    size_t broken_tension, broken_shear;
    double stressed_fraction;
    double critical_step;     /* per-particle stiffness-sum bound, s */
} ad_bonds;

void ad_bonds_free(ad_bonds *bs);
/* bond_checkpoint.c (docs/checkpoints.md): the bonds section of a checkpoint. Reading
 * validates it against a bed of n_particles and writes a new ad_bonds to *out (NULL on
 * failure). */
struct ad_ck;
void ad_bonds_ck_write(struct ad_ck *c, const ad_bonds *bs);
ad_status ad_bonds_ck_read(struct ad_ck *c, size_t n_particles, ad_bonds **out);
ad_bonds *ad_bonds_clone(const ad_bonds *bs);
/* After the bed reorders particles (new i ← old old_of_new[i], n_new entries out of n_old):
 * remap indices, drop bonds of removed particles, rebuild the incident index. */
int ad_bonds_remap(ad_bonds *bs, const size_t *old_of_new, size_t n_new, size_t n_old);
/* Re-sizes the incident index after particles were appended. */
int ad_bonds_resize_rows(ad_bonds *bs, size_t n_rows);
/* Evaluates the intact bonds owned by particles [r0, r1) (any thread, any order of disjoint
 * row ranges, as long as none of their particles has been kicked yet): state update, loads,
 * breakage. Returns the number of bonds broken; ad_bonds_log_breaks logs them, in bond
 * order, once every range is done. */
size_t ad_bonds_eval_rows(struct ad_bed *b, size_t r0, size_t r1);
void ad_bonds_log_breaks(struct ad_bed *b);
/* Adds particle i's bond loads in a fixed order: its bonds as pb by bond index, then the
 * sum over its own bonds. */
static inline void ad_bonds_gather(const ad_bonds *bs, size_t i, ad_vec3 *fv, ad_vec3 *tv)
{
    double f[3] = {fv->x, fv->y, fv->z}, t[3] = {tv->x, tv->y, tv->z};
    const double *ld = bs->bload + 6 * (size_t)bs->rev_start[i];
    const double *end = bs->bload + 6 * (size_t)bs->rev_start[i + 1];
    for (; ld < end; ld += 6) {
        f[0] -= ld[0];
        f[1] -= ld[1];
        f[2] -= ld[2];
        t[0] -= ld[3];
        t[1] -= ld[4];
        t[2] -= ld[5];
    }
    const double *own = bs->bown + 6 * i;
    *fv = (ad_vec3){f[0] + own[0], f[1] + own[1], f[2] + own[2]};
    *tv = (ad_vec3){t[0] + own[3], t[1] + own[4], t[2] + own[5]};
}

#endif
