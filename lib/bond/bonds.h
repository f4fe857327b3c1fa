/* Internal: the bonds of a bed — storage (structure of arrays), formation, the pair map the
 * force pass evaluates them through (lib/bed/forces.c), the breakage log. The bed owns one
 * ad_bonds (NULL until bonds are formed). */
#ifndef AD_BOND_BONDS_H
#define AD_BOND_BONDS_H

#include <stddef.h>
#include <stdint.h>

#include "anchordem/bond.h"
#include "bond/bond_law.h"

#define AD_NO_BOND UINT32_MAX

struct ad_bed;

/* Bond constants derived at formation (the same expressions as ad_bond_eval's), with the
 * breakage tests scaled to ratios: σ/σ_c = −F_n·sa + |M_t|·sb, τ/τ_c = |F_t|·ta + |M_n|·tb;
 * one array each, indexed by bond. */
enum { BF_KN, BF_KT, BF_KBEND, BF_KTOR, BF_R0, BF_SA, BF_SB, BF_TA, BF_TB, BF_COUNT };
/* The components of a bond's state (ad_bond_state), one 64-byte record per bond. */
enum { BS_FN, BS_FTX, BS_FTY, BS_FTZ, BS_MN, BS_MTX, BS_MTY, BS_MTZ, BS_COUNT };

typedef struct ad_bonds {
    size_t n, cap;
    /* particle indices; the bond's normal points from pb to pa. The bonds are kept ordered
     * by pa (then by formation): build_incidence restores the order after a change */
    uint32_t *pa, *pb;
    ad_bond_const *c;
    double *st;               /* n × BS_COUNT: state of the intact bonds (64-byte aligned) */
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
     * off the force pass only (contact-list filter, time-step bound, formation, flags) */
    size_t n_rows;
    uint32_t *inc_start, *inc;
    /* The step's index (docs/model.md, "Bond pass"): every intact bond is evaluated with
     * the contact-list pair of its two particles, inside that pair's contact batch (the
     * contact list always holds the intact bonded pairs, ad_bed_build_list). pbond[p] for
     * pair p of the bed's current contact list: 2·k + (1 if the pair's row particle is pb
     * of bond k, else 0), or AD_NO_BOND; built by ad_bonds_map for list generation map_gen
     * (−1: to be built), cleared for a bond when it breaks. */
    uint32_t *pbond;
    size_t pbond_cap;
    long map_gen;
    double *brk_pos;          /* n × 3: the bond's midpoint when it broke in this step, m */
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
/* Builds pbond for the bed's current contact list (b->list, generation b->list_gen).
 * Returns the number of intact bonds whose pair is not in the list (0 after any list build
 * since the bonds last changed), or −1 without memory. */
long ad_bonds_map(struct ad_bed *b);
/* Logs the bonds that broke in this force evaluation (broke_now), in bond order. */
void ad_bonds_log_breaks(struct ad_bed *b);
/* 1 if bond k (intact) joins particles i and j, in either order. */
static inline int ad_bonds_joins(const ad_bonds *bs, uint32_t k, size_t i, size_t j)
{
    return (bs->pa[k] == i && bs->pb[k] == j) || (bs->pa[k] == j && bs->pb[k] == i);
}

#endif
