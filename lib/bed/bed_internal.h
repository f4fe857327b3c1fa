/* Internal: the ad_bed struct and what the bed's files share. */
#ifndef AD_BED_INTERNAL_H
#define AD_BED_INTERNAL_H

#include <stddef.h>
#include <stdint.h>

#include "anchordem/bed.h"
#include "common/error.h"
#include "bed/hgrid.h"
#include "contact/contact.h"

#define AD_WALL_SLOTS 4       /* wall contacts with history per particle */
#define AD_BLOCK 512          /* fixed reduction block (thread-count independent sums) */

/* Verlet half list in CSR form: row i holds partners j (ascending) of the pairs i owns.
 * Pair p's history lives at index p; its j-side load (force on i, torque on j) lives at
 * slot jslot[p] of jload, where the slots are ordered by partner, then by pair index, so that
 * particle j's loads sit contiguously at rev_start[j] .. rev_start[j+1]. A slot holds zeros
 * while its pair is not in contact. */
typedef struct ad_nlist {
    size_t n_rows, rows_cap;
    size_t n_pairs, cap;
    uint32_t *row_start;   /* n_rows + 1 */
    uint32_t *partner;     /* cap */
    uint8_t *touch;        /* cap: in contact at the last force evaluation */
    double *xi;            /* cap × 3: tangential history */
    double *mr;            /* cap × 3: rolling spring (NULL unless a pair uses type C) */
    double *jload;         /* cap × 6 by slot: force on i, torque on j */
    uint32_t *rev_start;   /* n_rows + 1: slots of the pairs in which a particle is the partner */
    uint32_t *jslot;       /* cap: slot of pair p */
    /* per gather block of AD_BLOCK particles: the lowest and highest row whose pairs its
     * particles take part in (their own rows included), and a scratch flag of the pass */
    size_t n_gblocks;
    uint32_t *glo, *ghi;
    uint8_t *gdone;
} ad_nlist;

/* The Verlet list proper (pairs within the bed's skin at the last grid search), CSR, rows
 * ascending: the candidates from which the contact list (ad_nlist) is filtered. */
typedef struct ad_cand {
    size_t n_rows, rows_cap;
    size_t n_pairs, cap;
    uint32_t *row_start;   /* n_rows + 1 */
    uint32_t *partner;     /* cap */
} ad_cand;

/* One piece of the meridional profile (ρ, z) of a shape of revolution (rod, disk, cap). */
typedef struct ad_profile_piece {
    int arc;               /* 0: segment (r0, z0)–(r1, z1); 1: circular arc */
    double r0, z0, r1, z1; /* segment ends; arc: centre (0, z0), radius r0, angles r1..z1
                              from +z (point = (R sin φ, z0 + R cos φ)) */
    double nr, nz;         /* segment: outward unit normal */
} ad_profile_piece;

/* An AD_WALL_SHAPE wall's geometry and pose (the wall's point is the local origin). */
typedef struct ad_shape {
    ad_shape_def def;      /* def.mesh points at mesh below */
    ad_mesh *mesh;         /* owned copy (AD_SHAPE_MESH), else NULL */
    ad_quat q;             /* local → world */
    double rot[9];         /* the same rotation as a row-major matrix */
    ad_vec3 velocity, omega; /* of the local origin, world frame */
    ad_vec3 lo, hi;        /* local bounding box */
    double bound_radius;   /* largest distance of the solid from the local origin, m */
    int n_piece;
    ad_profile_piece piece[4];
} ad_shape;

typedef struct ad_wall {
    ad_wall_def def;
    ad_vec3 point, axis;   /* current reference point, unit normal/axis */
    ad_vec3 lo, hi;        /* current box corners */
    int enabled;
    ad_vec3 force, torque; /* load of the last step */
    ad_shape shape;        /* AD_WALL_SHAPE only */
} ad_wall;

struct ad_bed {
    ad_errbuf err;
    ad_bed_def def;
    /* particles, structure of arrays */
    size_t n, cap;
    double *x, *y, *z, *vx, *vy, *vz, *wx, *wy, *wz;
    double *fx, *fy, *fz, *tx, *ty, *tz;
    double *r, *m, *inv_m, *inertia, *inv_inertia;
    double *x0, *y0, *z0;      /* positions at the last grid search (Verlet list) */
    double *x1, *y1, *z1;      /* positions at the last contact-list filter */
    int32_t *mat, *zone;
    uint8_t *fixed;            /* 1: held in place (infinite mass and inertia) */
    double *fext;              /* n × 3 external force, N (read only when has_fext) */
    int has_fext;
    double local_damping;      /* Cundall γ (0 = off) */
    int64_t *id;
    int32_t *wkey;             /* n × AD_WALL_SLOTS: wall·8 + feature, −1 empty */
    double *whist;             /* n × AD_WALL_SLOTS × 6: ξ, rolling spring */
    int64_t next_id;
    /* materials */
    int n_mat;
    ad_material_def mat_def[AD_MAX_MATERIALS];
    ad_contact_def contact[AD_MAX_MATERIALS][AD_MAX_MATERIALS];
    ad_pair_props props[AD_MAX_MATERIALS][AD_MAX_MATERIALS];
    int uses_type_c;
    /* walls */
    int n_wall;
    ad_wall wall[AD_MAX_WALLS];
    double *wall_block;        /* blocks × AD_MAX_WALLS × 6 partial loads */
    size_t wall_block_cap;
    /* 1: particle may touch a wall (within 1.5 skin at the last refresh, or has wall history);
     * 0: it cannot before the next refresh. Only skips work, never changes a result. */
    uint8_t *wnear;
    size_t wnear_cap;
    double wall_drift;         /* largest wall travel summed since the last refresh, m */
    /* packed particle state for the step loop (one cache line per partner): pos4 = x, y, z,
     * r; kin8 = vx, vy, vz, m, wx, wy, wz, 0. Filled from the arrays when a step call
     * begins; during the loop it is the current state (the position and velocity arrays
     * are brought up to date before a list rebuild and when the call returns). */
    double *pos4, *kin8;
    size_t packed_cap;
    /* Two-level neighbour list. cand: the Verlet list of the skin, from the grid, rebuilt
     * when a particle has moved half the skin. list: the pairs of cand within the smaller
     * inner skin at its last filter, with the history, walked by the force pass; filtered
     * anew from cand when a particle has moved half the inner skin (double-buffered for the
     * history transfer). Which non-touching pairs a list holds changes no result. */
    ad_cand cand;
    ad_nlist list, spare;
    double inner_frac;         /* inner skin / skin, adapted to the filter interval */
    double growth_at_inner;    /* growth_since_build at the last filter, m */
    long inner_step;           /* b->steps at the last filter */
    ad_hgrid grid;             /* neighbour grid, reused across rebuilds */
    uint32_t *cursor;          /* rebuild scratch (reverse index) */
    size_t cursor_cap;
    int list_valid;            /* b->list describes the current indices (history source) */
    long list_gen;             /* counts the contact lists built (the bonds' pair map follows) */
    int list_dirty;            /* rebuild before the next force evaluation */
    double growth_since_build; /* radius growth since the last build (packing), m */
    long rebuilds;
    int rebuilds_since_sort;
    /* clock and settings */
    ad_vec3 g;
    double dt;
    int dt_set;
    double skin;
    double time;
    long steps;
    int threads;
    size_t par_min;            /* parallel loops only from this many particles */
    double friction_scale;
    int forces_valid;
    double t_rayleigh;         /* cached smallest Rayleigh step, s */
    int tr_dirty;              /* radii or materials changed since t_rayleigh */
    int failed;
    struct ad_bonds *bonds;    /* NULL until bonds are formed (lib/bond/) */
    ad_step_hook hook;         /* ad_bed_set_step_hook (not cloned) */
    void *hook_user;
    int in_hook;               /* 1 while the hook runs (ad_bed_step refuses re-entry) */
};

/* Parameter validation shared with the materials reader (messages name field and range). */
ad_status ad_material_check(ad_errbuf *e, const ad_material_def *d);
ad_status ad_contact_check(ad_errbuf *e, const ad_contact_def *c);

/* Per-particle array table (bed.c): realloc, permute, copy all arrays alike. */
ad_status ad_bed_reserve(ad_bed *b, size_t cap);
/* Reorders particles: new index i takes old index old_of_new[i] (n_new entries, no
 * duplicates); history is carried by the next list build. */
ad_status ad_bed_permute(ad_bed *b, const size_t *old_of_new, size_t n_new);
/* Morton-order sort of the particles. */
ad_status ad_bed_sort_spatial(ad_bed *b);
/* Recomputes pair constants after a material/contact change. */
void ad_bed_update_props(ad_bed *b);
/* Mass and inertia from radius and density. */
void ad_bed_update_mass(ad_bed *b, size_t i);

/* neighbour.c */
void ad_nlist_free(ad_nlist *l);
/* Builds b->cand anew from the position arrays (grid search), then b->list from it,
 * carrying history from the previous list through old_of_new (NULL: indices unchanged since
 * the previous build). */
ad_status ad_bed_build_list(ad_bed *b, const size_t *old_of_new);
/* Filters b->list anew from b->cand at the packed positions (b->pos4), indices unchanged;
 * adapts the inner skin to the interval since the last filter. */
ad_status ad_bed_refilter_list(ad_bed *b);
/* The same filter without adapting the inner skin (to take in newly formed bonds). */
ad_status ad_bed_filter_list(ad_bed *b);
/* The inner skin, m. */
static inline double ad_bed_inner_skin(const ad_bed *b) { return b->inner_frac * b->skin; }
void ad_cand_free(ad_cand *c);
/* Room for n_rows rows (n_rows set) and n_pairs pairs (n_pairs left as it was); 0 or -1. */
int ad_cand_reserve(ad_cand *c, size_t n_rows, size_t n_pairs);
ad_status ad_cand_copy(ad_cand *dst, const ad_cand *src);
/* The index arrays the force pass uses, derived from l's row_start and partner: the reverse
 * index (rev_start, jslot) and each gather block's span of owner rows (glo, ghi). cursor:
 * scratch of n_rows + 1. */
void ad_nlist_derive_index(ad_nlist *l, uint32_t *cursor);
ad_status ad_nlist_copy(ad_nlist *dst, const ad_nlist *src);

/* forces.c */
void ad_bed_compute_forces(ad_bed *b);
/* Forces at the current positions, then the closing half kick v += h F/m, ω += h T/I
 * fused into the same per-particle pass; if maxd2_next is not NULL, also the next step's
 * opening half kick and drift, with the largest squared displacements since the grid search
 * and since the contact-list filter written to *maxd2_next and *maxd2_in_next. Returns
 * non-zero if some particle's position, velocity or angular velocity is not finite after the
 * closing kick. */
int ad_bed_forces_kick(ad_bed *b, double h, double *maxd2_next, double *maxd2_in_next);
/* Copies positions, radii, velocities, masses into b->pos4 and b->kin8 (cap ≥ b->n). */
void ad_bed_refresh_packed(ad_bed *b);
/* Copies positions and velocities from b->pos4, b->kin8 back into the arrays. */
void ad_bed_sync_from_packed(ad_bed *b);
/* Recomputes b->wnear from b->pos4 (b->wnear_cap ≥ b->n) and resets b->wall_drift. */
void ad_bed_refresh_wall_near(ad_bed *b);
/* Contact geometry of particle (x, r) with wall w, feature by feature. Returns the number
 * of contacts written (≤ 6). */
typedef struct ad_wall_hit {
    int feature;      /* 0..7 (history key wall·8 + feature) */
    ad_vec3 n;        /* from wall to particle */
    double overlap;
    ad_vec3 point;    /* closest point on the wall */
    double curvature_radius; /* > 0: a convex spherical surface of this radius (R* of two
                                spheres); 0: R* = R_p (flat, edges, cylinder sides) */
} ad_wall_hit;
int ad_wall_contacts(const ad_wall *w, ad_vec3 x, double r, ad_wall_hit hits[6]);
/* R* of a hit for a particle of radius r. */
static inline double ad_wall_hit_r_eff(const ad_wall_hit *h, double r)
{
    return h->curvature_radius > 0 ? r * h->curvature_radius / (r + h->curvature_radius) : r;
}
/* shapes.c: contact geometry of an AD_WALL_SHAPE wall (same contract). */
int ad_shape_contacts(const ad_wall *w, ad_vec3 x, double r, ad_wall_hit hits[6]);
ad_vec3 ad_wall_point_velocity(const ad_wall *w, ad_vec3 c);

/* step.c */
ad_status ad_bed_check_time_step(ad_bed *b);
double ad_bed_min_rayleigh(const ad_bed *b);

/* bed_checkpoint.c (docs/checkpoints.md). A field added to struct ad_bed (or to the
 * per-particle array table of bed.c) that the step reads must be added there too. */
struct ad_ck;
/* Writes the bed's sections (and, through lib/bond, its bonds). AD_ERR_STATE from inside the
 * step hook, AD_ERR_DIVERGED for a failed or non-finite bed. */
ad_status ad_bed_ck_write(struct ad_ck *c, const ad_bed *b);
/* Reads them into a new bed (*out; NULL on failure). */
ad_status ad_bed_ck_read(struct ad_ck *c, ad_bed **out);
/* Sets the bed's last-failure message (a checkpoint write failing on the bed's account). */
void ad_bed_set_errmsg(const ad_bed *b, const char *msg);

#endif
