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
 * non-finite value; AD_ERR_CAPACITY beyond AD_MAX_BODIES; AD_ERR_STATE once stepped. */
ad_status ad_probe_add_body(ad_probe *probe, const ad_body_def *def, int *body);
/* AD_ERR_INVALID: unknown body, a joint between a body and itself, a zero axis, negative
 * stiffness or damping; AD_ERR_STATE once stepped. */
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
/* Load the particles exerted on a shape during the last step: force (N) and torque about
 * the centre of mass of its body (N m). */
ad_status ad_probe_shape_load(const ad_probe *probe, int shape, ad_vec3 *force_N,
                              ad_vec3 *torque_Nm);

#ifdef __cplusplus
}
#endif
#endif
