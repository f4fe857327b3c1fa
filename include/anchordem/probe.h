/* libanchordem — ad_probe: the probe as a small multibody system.
 *
 * A probe is a set of rigid bodies (body, legs, footpads, anchors) joined by joints
 * (spherical, fixed, prismatic, planar), each rigid or compliant. All joint constraints are
 * solved together each step as one sparse symmetric positive-definite system
 * (J M⁻¹ Jᵀ + C) λ = b with CHOLMOD (analysed once per probe, factorised per step), with
 * drift stabilisation. Shapes fixed to bodies (rods with tips, disks, caps, boxes, meshes)
 * touch the bed's particles through the Hertz–Mindlin law once the probe is attached to a
 * bed (ad_probe_attach).
 *
 * Frames: world axes; each body has a body frame fixed to it with its origin at the centre
 * of mass, oriented by a unit quaternion (body → world). Loads are world-frame; torques are
 * about the centre of mass unless a name says otherwise.
 *
 * Lifetime: ad_probe_create/destroy (NULL accepted); ad_probe_clone deep-copies (a clone is
 * not attached to any bed). A probe is driven by one thread.
 *
 * Copyright (C) 2026 the libanchordem authors. GPL-3.0-or-later. */
#ifndef ANCHORDEM_PROBE_H
#define ANCHORDEM_PROBE_H

#include "base.h"
#include "bed.h"
#include "bond.h"
#include "types.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct ad_probe ad_probe;

/* ---- bodies and joints ---- */
#define AD_MAX_BODIES 64
#define AD_MAX_JOINTS 128

typedef struct ad_body_def {
    double mass_kg;                 /* > 0 */
    /* inertia tensor about the centre of mass, in world axes at the initial pose, row-major,
       symmetric positive definite (kg m²) */
    double inertia_kg_m2[9];
    ad_vec3 position_m;             /* centre of mass */
    ad_quat orientation;            /* body → world; the body frame is what shapes are
                                       placed in */
    ad_vec3 velocity_m_s;
    ad_vec3 angular_velocity_rad_s;
} ad_body_def;
/* Unit mass, unit isotropic inertia, at the origin, identity orientation, at rest. */
ad_body_def ad_body_def_default(void);

typedef enum ad_joint_type {
    /* point coincidence: 3 translational rows (footpad on a leg, a pendulum) */
    AD_JOINT_SPHERICAL = 1,
    /* point coincidence and relative rotation held: 6 rows */
    AD_JOINT_FIXED = 2,
    /* sliding along axis only: 2 translational + 3 rotational rows; axial_stiffness_N_m > 0
       adds a spring along the axis (a drill feed holding the anchor) */
    AD_JOINT_PRISMATIC = 3,
    /* body_a moves in the plane normal to axis and turns about axis only: holds the
       out-of-plane translation and the two tilts (3 rows); the air-floating platform.
       body_b must be the ground (−1). */
    AD_JOINT_PLANAR = 4
} ad_joint_type;

typedef struct ad_joint_def {
    ad_joint_type type;
    int body_a;                     /* body index */
    int body_b;                     /* body index or −1 for the ground (world) */
    ad_vec3 anchor_m;               /* joint point, world frame, at the initial pose */
    ad_vec3 axis;                   /* prismatic: slide axis; planar: plane normal (world,
                                       initial pose; normalised on use) */
    /* compliance: 0 = rigid; > 0 = a spring–damper in place of the rigid rows */
    double stiffness_N_m;           /* translational rows */
    double damping_N_s_m;
    double rot_stiffness_Nm_rad;    /* rotational rows (fixed, prismatic, planar) */
    double rot_damping_Nm_s_rad;
    double axial_stiffness_N_m;     /* prismatic: spring along the axis (0 = free) */
    double axial_damping_N_s_m;
} ad_joint_def;
ad_joint_def ad_joint_def_default(void);

ad_status ad_probe_create(ad_probe **out);
void ad_probe_destroy(ad_probe *probe);
ad_status ad_probe_clone(const ad_probe *probe, ad_probe **out);
/* Message of the last failing call on this probe ("" if none). */
const char *ad_probe_errmsg(const ad_probe *probe);

/* AD_ERR_INVALID: mass ≤ 0, an inertia tensor not symmetric positive definite, a
 * non-finite value; AD_ERR_CAPACITY beyond AD_MAX_BODIES; AD_ERR_STATE once stepped or
 * attached. */
ad_status ad_probe_add_body(ad_probe *probe, const ad_body_def *def, int *body);
/* AD_ERR_INVALID: unknown body, a joint between a body and itself, a zero axis, negative
 * stiffness or damping; AD_ERR_STATE once stepped. A clone counts as not stepped: joints may
 * be added to it (anchor_m and axis are then read at its bodies' current poses). */
ad_status ad_probe_add_joint(ad_probe *probe, const ad_joint_def *def, int *joint);
int ad_probe_body_count(const ad_probe *probe);
int ad_probe_joint_count(const ad_probe *probe);

ad_status ad_probe_set_gravity(ad_probe *probe, ad_vec3 gravity_m_s2);
/* Constant external force at the body's centre of mass and torque about it (N, N m),
 * acting until changed. */
ad_status ad_probe_set_body_load(ad_probe *probe, int body, ad_vec3 force_N, ad_vec3 torque_Nm);

/* Advances n steps of Δt without a bed (loads: gravity and body loads only). When the probe
 * is attached, the bed drives it instead (ad_bed_step); then this is AD_ERR_STATE. */
ad_status ad_probe_step(ad_probe *probe, double dt_s, long n_steps);

typedef struct ad_body_state {
    ad_vec3 position_m;             /* centre of mass */
    ad_quat orientation;
    ad_vec3 velocity_m_s;
    ad_vec3 angular_velocity_rad_s;
    ad_vec3 angular_momentum_kg_m2_s; /* about the centre of mass */
} ad_body_state;
ad_status ad_probe_body_state(const ad_probe *probe, int body, ad_body_state *out);
/* Kinetic energy of all bodies (J). */
double ad_probe_kinetic_energy(const ad_probe *probe);
/* Constraint force the joint applied on body_a during the last step (N) and its torque
 * about body_a's centre of mass (N m); body_b feels the opposite. */
ad_status ad_probe_joint_reaction(const ad_probe *probe, int joint, ad_vec3 *force_N,
                                  ad_vec3 *torque_Nm);

/* ---- shapes and the bed (lib/probe/couple.c) ---- */
#define AD_MAX_SHAPES 24
/* Fixes a shape to a body: local frame placed at offset_m (body frame, from the centre of
 * mass) with orientation (shape local → body). */
ad_status ad_probe_add_shape(ad_probe *probe, int body, const ad_shape_def *def, ad_vec3 offset_m,
                             ad_quat orientation, int *shape);
int ad_probe_shape_count(const ad_probe *probe);
/* Adds every shape to the bed as a shape wall and installs the probe as the bed's step
 * hook: from now on ad_bed_step advances the probe too, with the particles' reaction loads
 * on its shapes. A probe is attached to at most one bed; the bed must outlive it. */
ad_status ad_probe_attach(ad_probe *probe, ad_bed *bed);
/* Deep copy of an attached probe together with its bed, the copy attached to the bed copy
 * (histories, bonds, clock: everything). Each trial of a study runs on such a copy. */
ad_status ad_probe_clone_attached(const ad_probe *probe, ad_bed **bed_copy, ad_probe **probe_copy);
/* held ≠ 0: the bodies keep their poses, at rest, while the bed steps (a fixture: the probe
 * held in place while particles are packed and settled around it); 0 releases it. */
ad_status ad_probe_set_held(ad_probe *probe, int held);
/* Translates every body by d (m). AD_ERR_STATE for a probe with a joint to the ground. */
ad_status ad_probe_move(ad_probe *probe, ad_vec3 displacement_m);
/* Load the particles exerted on a shape during the last step: force (N) and torque about
 * the centre of mass of its body (N m). */
ad_status ad_probe_shape_load(const ad_probe *probe, int shape, ad_vec3 *force_N,
                              ad_vec3 *torque_Nm);

/* Called at the start of each attached step, before the probe advances, with the bed time
 * t_n: a scenario sets time-dependent loads here (ad_probe_set_body_load). Non-OK stops the
 * step with that status. NULL removes it. */
typedef ad_status (*ad_probe_load_fn)(ad_probe *probe, double time_s, void *user);
ad_status ad_probe_set_load_fn(ad_probe *probe, ad_probe_load_fn fn, void *user);
/* The bed a probe is attached to (NULL if none). */
ad_bed *ad_probe_bed(const ad_probe *probe);

/* ---- the anchoring probe builder (lib/probe/builder.c) ----
 * The paper gives no probe dimensions; every default below is our choice, with its reason in
 * docs/probe.md. Frame: the footprint centre on the ground surface is centre_m, the ground's
 * outward normal is +z, leg k (k = 0 … legs−1) points from the centre along azimuth
 * leg1_azimuth_deg + k·360°/legs in the xy plane. */
#define AD_MAX_LEGS 3
typedef struct ad_probe_def {
    int legs;                       /* 2 or 3; default 3 */
    ad_vec3 centre_m;               /* footprint centre on the surface; default origin */
    double leg1_azimuth_deg;        /* default 0 (leg 1 along +x) */
    double footprint_radius_m;      /* centre → footpad centre; default 0.20 */
    ad_vec3 body_half_extent_m;     /* body box; default (0.10, 0.10, 0.05) */
    double body_mass_kg;            /* body with legs and drills; default 10 */
    double body_inertia_kg_m2[9];   /* all zero: the solid box's */
    double com_height_m;            /* centre of mass above the surface; default 0.15 */
    double footpad_radius_m;        /* default 0.03 */
    double footpad_thickness_m;     /* default 0.01 */
    double footpad_mass_kg;         /* default 0.1 */
    double anchor_diameter_m;       /* default 0.004 (the paper's rig anchor) */
    double anchor_depth_m;          /* length inside the ground, along the axis; default 0.1 */
    double anchor_stickout_m;       /* length above the ground up to the joint; default 0.02 */
    double anchor_inclination_deg;  /* axis angle below the horizontal, (0, 90]; default 60 */
    int anchor_inward;              /* 1: tips toward the centre axis (cross drilling, the
                                       default); 0: outward */
    ad_tip_type anchor_tip;         /* default AD_TIP_CONE */
    double anchor_tip_length_m;     /* default = anchor_diameter_m */
    double anchor_density_kg_m3;    /* default 7850 (steel) */
    int body_material, footpad_material, anchor_material; /* bed material indices */
    /* anchor–body connection (the drill on its flexible connection) */
    double anchor_joint_stiffness_N_m;      /* default 2e5 (0 = rigid) */
    double anchor_joint_damping_N_s_m;      /* default 1000 */
    double anchor_joint_rot_stiffness_Nm_rad; /* default 50 (0 = rigid) */
    double anchor_joint_rot_damping_Nm_s_rad; /* default 1 */
    /* footpad–leg spherical hinge */
    double footpad_joint_stiffness_N_m;     /* default 0 (rigid) */
    double footpad_joint_damping_N_s_m;     /* default 0 */
} ad_probe_def;
ad_probe_def ad_probe_def_default(void);

typedef struct ad_probe_parts {
    int legs;
    int body, body_shape;
    int footpad_body[AD_MAX_LEGS], footpad_shape[AD_MAX_LEGS], footpad_joint[AD_MAX_LEGS];
    int anchor_body[AD_MAX_LEGS], anchor_shape[AD_MAX_LEGS], anchor_joint[AD_MAX_LEGS];
    ad_vec3 leg_direction[AD_MAX_LEGS];     /* unit, horizontal, centre → footpad */
    ad_vec3 anchor_entry_m[AD_MAX_LEGS];    /* where the axis crosses the surface */
    ad_vec3 anchor_axis[AD_MAX_LEGS];       /* unit, into the ground */
    ad_vec3 anchor_tip_body_m[AD_MAX_LEGS]; /* anchor centre of mass → tip, anchor body frame */
    double anchor_depth_m;
    double surface_z_m;
    double total_mass_kg;
} ad_probe_parts;

/* Builds the probe at its initial pose (footpads on the plane z = centre_m.z, anchors wished
 * in place). AD_ERR_INVALID names the parameter and its range. */
ad_status ad_probe_build(const ad_probe_def *def, ad_probe **out);
/* Parts of a built probe (AD_ERR_STATE for a probe not made by ad_probe_build). */
ad_status ad_probe_parts_get(const ad_probe *probe, ad_probe_parts *out);
/* Total mass and centre of mass of all bodies. */
ad_status ad_probe_mass_centre(const ad_probe *probe, double *mass_kg, ad_vec3 *com_m);

/* ---- inserting the probe into a regional bed (lib/probe/insert.c) ----
 * The probe is built at the def's centre (the nominal surface: the fill height), attached
 * and held; the bed (its materials set) is packed around its shapes in a box centred on the
 * footprint, with a fine zone (a cylinder around each anchor's axis) and a coarse zone
 * elsewhere (the paper's regional model), and settled under prep gravity; the probe is
 * lowered gradually until a footpad touches it (at most 4 coarse radii); particles pushed into a shape (overlap > carve_tolerance;
 * grains merely touching it are kept) and, for a drilled hole, those within the clearance of
 * an anchor are removed (docs/probe.md §9); the bed is bonded
 * (wished-in-place anchors, as in the paper), with an optional damaged annulus (bond
 * strength factor) around each anchor; then the probe is released to rest on the bonded bed
 * under rest gravity, held (default) or released (rest_released). The probe is returned
 * held unless rest_released; ad_scenario_run releases its copy. */
#define AD_PRESTRAIN_INCREMENTS 4
typedef struct ad_anchor_bed_def {
    double half_width_m;            /* box half width in x and y about the footprint centre;
                                       default 0.30 */
    double depth_m;                 /* bed depth; default 0.15 */
    ad_radius_dist fine;            /* default 2 mm constant (the paper) */
    ad_radius_dist coarse;          /* default 10 mm constant (the paper) */
    int material;                   /* bed material index (both zones); default 0 */
    int wall_material;              /* container walls; default 0 */
    double fine_zone_radius_m;      /* around each anchor axis; 0: 2 anchor diameters +
                                       6 fine radii */
    double fine_zone_beyond_tip_m;  /* 0: 4 fine radii */
    double solid_fraction;          /* packing target; default 0.58 */
    unsigned long seed;             /* packing seed; default 1 */
    double clearance_m;             /* drilled-hole annulus gap around each anchor; default 0
                                       (wished in place: the grains lie against the anchor) */
    /* carving tolerance as a fraction of the largest fine radius: a grain overlapping a shape
       by more than this is removed, one merely in contact (settled against the held shape)
       is kept; default 0.01; 0: every grain touching a shape is removed (then no anchor keeps
       a contact) */
    double carve_tolerance;
    double damaged_annulus_m;       /* width of a weakened annulus around each anchor (0: none) */
    double damaged_strength_factor; /* bond strength factor inside it, (0, 1]; default 1 */
    /* a strength difference between anchor sites (two casts, moisture, curing): the bond
       strength factor of the medium within site_radius_m of anchor k's axis, (0, 10];
       0 (the default) or 1: none. site_radius_m: 0 = the fine zone's radius */
    double site_strength_factor[AD_MAX_LEGS];
    double site_radius_m;
    ad_vec3 prep_gravity_m_s2;      /* settling gravity; default (0, 0, −9.81) */
    /* gravity while the probe comes to rest on the bonded bed (use the trial's, so that a
       trial does not start with the bed springing back); all zero: prep_gravity_m_s2 */
    ad_vec3 rest_gravity_m_s2;
    /* 0 (default): the probe stays held while the bonded bed comes to rest around it, and is
       released at rest when a trial starts (in microgravity a released probe would drift);
       1: released, so that a real weight settles onto the footpads: the probe first lands on
       its footpads with the anchors out of the bed (the first half of the rest), then the
       anchors are put back in their holes, fixed to the landed legs, pre-strained if asked
       (the cone tip growing with the radius) and the probe rests released (docs/probe.md §11) */
    int rest_released;
    double settle_time_s;           /* longest settling of the loose bed, and the rest of the probe
                                       on the bonded bed (fixed, damped); default 0.3 */
    /* radial pre-strain of the anchors, Δr/r: once the bed is bonded, each anchor rod grows
       from its radius r to r (1 + anchor_prestrain) in AD_PRESTRAIN_INCREMENTS steps against
       the bonded grains around it (a hole drilled undersized, or the cuttings packed around
       the rod: a cavity expansion, docs/probe.md §10), so that the grains press on the rod and
       its shaft friction resists pull-out; 0 (the default of this def): wished in place with
       no contact pressure. The study scales set their own (lib/study/setup.c) */
    double anchor_prestrain;
    const ad_bond_model_def *bond;  /* NULL: the bed is not bonded */
    ad_progress_fn progress;        /* may be NULL */
    void *user;
} ad_anchor_bed_def;
ad_anchor_bed_def ad_anchor_bed_def_default(void);

typedef struct ad_insert_report {
    size_t particles;               /* after carving */
    size_t fine_particles, coarse_particles;
    size_t removed;                 /* carved out */
    double lowered_m;               /* how far the held probe was lowered onto the surface
                                       (negative: raised off a swollen bed) */
    double surface_z_m;             /* measured surface height */
    size_t bonds;
    double settle_time_s;           /* bed + probe */
    ad_vec3 footpad_force_N;        /* total reaction on the footpads after settling */
    ad_vec3 anchor_force_N;         /* total reaction on the anchors after settling */
    ad_vec3 body_force_N;
    size_t prestrain_bonds_broken;  /* bonds broken while the anchors grew (anchor_prestrain) */
    /* rest_released only (the landing, docs/probe.md §11): how far the probe's centre of mass
       sank while it came to rest on its footpads with the anchor walls disabled, and the
       grains carved after it, where the anchors were enabled again */
    double landed_m;
    size_t removed_landing;
    double anchor_shift_m;          /* the largest shift of an anchor relative to its leg
                                       (the anchors stay in their holes while the legs land) */
} ad_insert_report;

/* Prepares bed and probe as above. The probe is attached to the bed on return, and the
 * bed's gravity and the probe's gravity are rest gravity (a scenario sets its own).
 * AD_ERR_INVALID for an anchor deeper than the bed (tip within 2 coarse radii of the
 * base), footpads outside the bed, or bad sizes; report may be NULL. */
ad_status ad_probe_insert(ad_bed *bed, const ad_anchor_bed_def *bed_def,
                          const ad_probe_def *probe_def, ad_probe **probe,
                          ad_insert_report *report);

#ifdef __cplusplus
}
#endif
#endif
