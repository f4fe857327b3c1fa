/* Internal: the probe multibody system (include/anchordem/probe.h, docs/probe.md).
 * Bodies: rigid_body.c (leapfrog with a symplectic free-rotation splitting); joint rows:
 * joint_rows.c (Jacobians, position errors, soft-constraint coefficients); the joint solve:
 * joint_solve.c (CHOLMOD, the only file of lib/ that includes cholmod.h); the public
 * functions: probe.c. The shapes and the coupling to a bed live in couple.c. */
#ifndef AD_PROBE_INTERNAL_H
#define AD_PROBE_INTERNAL_H

#include "anchordem/probe.h"
#include "common/error.h"

/* Largest number of constraint rows: 6 per joint (fixed; prismatic with an axial spring). */
#define AD_MAX_ROWS (6 * AD_MAX_JOINTS)

typedef struct ad_rbody {
    /* constants */
    double mass;             /* kg */
    double inv_mass;         /* 1/kg */
    double inertia_p[3];     /* principal moments, kg m² */
    ad_vec3 axis_p[3];       /* principal axes in the body frame (a right-handed set) */
    /* state: centre of mass, orientation (body → world), velocity of the last half step,
       world angular momentum about the centre of mass of the last half step */
    ad_vec3 x;
    ad_quat q;
    ad_vec3 v;
    ad_vec3 L;
    /* loads (world): body load (constant until changed), contact load (next advance only) */
    ad_vec3 force, torque;
    ad_vec3 contact_force, contact_torque;
} ad_rbody;

typedef struct ad_rjoint {
    ad_joint_def def;        /* as given; axis normalised */
    int first_row, n_rows;
    ad_vec3 ra_local;        /* anchor in body_a's frame (from its centre of mass) */
    ad_vec3 rb_local;        /* anchor in body_b's frame, or the world point for the ground */
    ad_vec3 axis_b;          /* axis in body_b's frame (world for the ground) */
    ad_vec3 t1_b, t2_b;      /* two unit vectors ⊥ axis, body_b's frame (world for ground) */
    ad_vec3 axis_a;          /* planar: the plane normal in body_a's frame */
    ad_quat q_rel0;          /* conj(q_a0) ⊗ q_b0: the relative rotation held */
    ad_vec3 react_f, react_t; /* last step: force on body_a (N), torque about its COM (N m) */
} ad_rjoint;

/* One scalar constraint row between body a and body b (b < 0: the ground). */
typedef struct ad_row {
    int joint;
    int ba, bb;
    double ja[6], jb[6];     /* Jacobian: [velocity (3), angular velocity (3)] per body */
    double wa[6], wb[6];     /* M⁻¹ Jᵀ per body */
    double err;              /* position error C(x) */
    double k, c;             /* spring (N/m or N m/rad) and damper; k = c = 0: rigid */
    double gamma;            /* soft-constraint diagonal (0: rigid) */
    double bias;             /* soft-constraint position term in the velocity equation */
    double rhs;
    double lambda;           /* impulse of the last step (N s or N m s) */
} ad_row;

struct ad_probe {
    int n_bodies, n_joints, n_rows;
    ad_rbody body[AD_MAX_BODIES];
    ad_rbody backup[AD_MAX_BODIES]; /* state at the start of a step, restored on failure */
    ad_rjoint joint[AD_MAX_JOINTS];
    ad_row row[AD_MAX_ROWS];
    ad_vec3 gravity;         /* m/s² */
    double h_prev;           /* last step (s); 0 before the first: the first kick is h/2 */
    double h_kick;           /* kick duration of the last step, (h_prev + h)/2 (s) */
    int stepped;             /* 1 once advanced: no more bodies or joints */
    void *solver;            /* opaque CHOLMOD workspace (joint_solve.c); NULL until used */
    ad_errbuf err;
    void *ext;
    void (*ext_free)(void *ext);
    int (*ext_clone)(const void *src, void **dst); /* coupling data (lib/probe/couple.c); NULL
        until used; destroy calls ext_free, clone calls ext_clone (non-zero = no memory) */
    int attached;            /* 1: driven by a bed hook; ad_probe_step refuses */
};

/* ---- for the coupler (couple.c) ---- */
/* Error buffer of the probe (for ad_fail). */
ad_errbuf *ad_probe_err(ad_probe *p);
/* Extra load on a body for the next ad_probe_advance only: force at the centre of mass and
 * torque about it (world). Each call replaces that body's previous contact load; the
 * advance clears all contact loads after using them. Body index unchecked (0 ≤ body < n). */
void ad_probe_set_contact_load(ad_probe *p, int body, ad_vec3 force_N, ad_vec3 torque_about_com_Nm);
/* One step of dt with gravity, body loads and contact loads, joints solved; dt > 0 is not
 * checked here, nor the attached flag. On failure (AD_ERR_NUMERIC, AD_ERR_DIVERGED, a
 * message on the probe) the bodies are left as they were before the call. */
ad_status ad_probe_advance(ad_probe *p, double dt);
/* Current pose: centre of mass and orientation (body → world). */
void ad_probe_body_pose(const ad_probe *p, int body, ad_vec3 *com, ad_quat *q);
/* Velocity of the centre of mass and angular velocity (world) of the last step: those
 * with which the pose was reached (the leapfrog half-step velocities), so a point r of the
 * body moves at v + w × (r − com). */
void ad_probe_body_velocity(const ad_probe *p, int body, ad_vec3 *v, ad_vec3 *w);

/* ---- for the insertion (insert.c) ---- */
/* Sets a body's pose (centre of mass, orientation body → world) and zeroes its velocities;
 * the joints are not projected (rebase them, or the next step's projection pulls the body
 * back). Body index unchecked. */
void ad_probe_body_set_pose(ad_probe *p, int body, ad_vec3 com, ad_quat q);
/* Makes the bodies' current relative pose the rest pose of a joint (C = 0 now): its point
 * is taken where body_a carries it, and the relative rotation held is the current one. The
 * rows and their pattern are unchanged. Joint index unchecked. */
void ad_probe_joint_rebase(ad_probe *p, int joint);

/* ---- checkpoints (probe_checkpoint.c, docs/checkpoints.md) ---- */
struct ad_ck;
/* Writes the probe section: bodies, joints, constraint rows, shapes and coupling. The probe
 * must be attached to the bed written with it. */
ad_status ad_probe_ck_write(struct ad_ck *c, const ad_probe *p);
/* Reads it into a new probe attached to bed (whose shape walls it refers to); *out is NULL
 * on failure. The load function is not saved: NULL until set again. */
ad_status ad_probe_ck_read(struct ad_ck *c, ad_bed *bed, ad_probe **out);

/* ---- test hook ---- */
/* Builds the joint system at the current state for a step dt, solves it with CHOLMOD and
 * with a dense GSL Cholesky solve of the same matrix, and writes max|λ_chol − λ_dense| /
 * max|λ_dense|. The probe's state is left unchanged (the factorisation workspace is set up
 * as for a step). */
ad_status ad_probe_solve_check(ad_probe *p, double dt, double *max_rel_diff);

/* ---- between the files of lib/probe ---- */
/* rigid_body.c */
ad_status ad_rbody_init(ad_rbody *b, const ad_body_def *def, ad_errbuf *err);
/* World inverse inertia tensor (row-major) at the current orientation. */
void ad_rbody_inv_inertia(const ad_rbody *b, double inv_i[9]);
ad_vec3 ad_rbody_omega(const ad_rbody *b);
double ad_rbody_kinetic_energy(const ad_rbody *b);
/* Free rotation over h with the body's angular momentum (exact principal-axis
 * sub-rotations, symmetric splitting), and translation x += h v. */
void ad_rbody_drift(ad_rbody *b, double h);

/* joint_rows.c */
int ad_joint_row_count(const ad_joint_def *def);
/* Joint frames from the current (initial) poses. */
void ad_joint_init(ad_rjoint *j, const ad_joint_def *def, const ad_rbody *bodies);
/* Fills Jacobians, M⁻¹Jᵀ and position errors of every row at the current poses. */
void ad_rows_build(ad_probe *p);
/* Position errors only (for the projection). */
void ad_rows_errors(ad_probe *p);
/* Soft-constraint coefficients γ and bias for step h and kick duration hk. */
void ad_rows_soft(ad_probe *p, double h, double hk);

/* joint_solve.c */
/* Assembles A = J M⁻¹ Jᵀ + Γ from the rows, factorises it (analysing the pattern on the
 * first call) and solves A λ = rhs (row[i].rhs) into out[i]. */
ad_status ad_joint_factor(ad_probe *p);
ad_status ad_joint_solve(ad_probe *p, double *out);
void ad_joint_solver_free(void *solver);

#endif
