/* libanchordem — ad_bed: the particle bed.
 *
 * A bed owns spherical particles (structure of arrays), materials and per-pair contact
 * parameters, walls, gravity, the neighbour search and the time integration. Contacts are
 * Hertz–Mindlin (no slip) with tangential history and optional rolling resistance
 * (docs/model.md). Results are bit-identical whatever the number of OpenMP threads.
 *
 * Lifetime rules:
 *  1. ad_bed_create copies its def; the def may be reused or freed afterwards.
 *  2. ad_bed_destroy accepts NULL.
 *  3. Views (ad_bed_view) are valid until the next mutating call on the same bed.
 *  4. A bed is not thread-safe: one thread drives it (it uses OpenMP internally).
 *     Different beds may be used from different threads.
 *
 * Copyright (C) 2026 the libanchordem authors. GPL-3.0-or-later. */
#ifndef ANCHORDEM_BED_H
#define ANCHORDEM_BED_H

#include "base.h"
#include "types.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct ad_bed ad_bed;

typedef struct ad_bed_def {
    ad_vec3 gravity_m_s2;      /* default (0, 0, −9.81) */
    double time_step_s;        /* 0: auto = auto_rayleigh_fraction × Rayleigh step of the
                                  smallest particle, set at the first step */
    double auto_rayleigh_fraction;  /* default 0.2 (EDEM's auto step) */
    double max_rayleigh_fraction;   /* guard: Δt above this × T_R is refused; default 0.4 */
    double max_bond_step_fraction;  /* bonded beds: Δt above this × the bond critical step
                                       2√(m/Σk) is refused; default 0.25 */
    int allow_unsafe_time_step;     /* 1: neither guard refuses a step */
    double skin_m;             /* Verlet skin; 0: auto = 0.5 × smallest radius */
    int threads;               /* OpenMP threads; 0 = the OpenMP default */
    long parallel_min_particles; /* below this count the step runs on one thread (thread
                                    start-up costs more than it saves); default 4096;
                                    results are identical either way */
    int sort_every_rebuilds;   /* re-sort particles along a Morton curve every k list
                                  rebuilds (0 = never after packing); default 50 */
} ad_bed_def;
ad_bed_def ad_bed_def_default(void);

ad_status ad_bed_create(const ad_bed_def *def, ad_bed **out);
void ad_bed_destroy(ad_bed *bed);
/* Deep copy: particles, histories, walls, materials, clock. */
ad_status ad_bed_clone(const ad_bed *bed, ad_bed **out);
/* Message of the last failing call on this bed ("" if none). Never NULL for a valid bed. */
const char *ad_bed_errmsg(const ad_bed *bed);

/* ---- materials and contact parameters ---- */
#define AD_MAX_MATERIALS 16
/* Adds a material; writes its index to *id. AD_ERR_INVALID if G ≤ 0, ν ∉ (−1, 0.5), ρ ≤ 0;
 * AD_ERR_CAPACITY beyond AD_MAX_MATERIALS. A new material's pairs get
 * ad_contact_def_default() until set. */
ad_status ad_bed_add_material(ad_bed *bed, const ad_material_def *def, int *id);
/* Sets the contact parameters of the pair (a, b) (symmetric). AD_ERR_INVALID if
 * e ∉ (0, 1], μ_s < 0, μ_r < 0, η_r < 0, unknown model or index. */
ad_status ad_bed_set_contact(ad_bed *bed, int material_a, int material_b,
                             const ad_contact_def *def);
ad_status ad_bed_get_contact(const ad_bed *bed, int material_a, int material_b,
                             ad_contact_def *out);

/* ---- particles ---- */
typedef struct ad_particle_def {
    ad_vec3 position_m;
    ad_vec3 velocity_m_s;
    ad_vec3 angular_velocity_rad_s;
    double radius_m;  /* > 0 */
    int material;     /* index from ad_bed_add_material */
    int zone;         /* ≥ 0, free label (the regional model's zone) */
} ad_particle_def;
ad_particle_def ad_particle_def_default(void);
/* Adds one particle; *index (may be NULL) receives its current index. Indices change when
 * the bed re-sorts; ids (ad_particle_view.id) never do. */
ad_status ad_bed_add_particle(ad_bed *bed, const ad_particle_def *def, size_t *index);
size_t ad_bed_count(const ad_bed *bed);
ad_status ad_bed_view(const ad_bed *bed, ad_particle_view *out);
/* Removes every particle for which keep[index] == 0 (array of ad_bed_count entries). */
ad_status ad_bed_remove_particles(ad_bed *bed, const unsigned char *keep);
/* Sets one particle's velocity (m/s) and angular velocity (rad/s). */
ad_status ad_bed_set_particle_velocity(ad_bed *bed, size_t index, ad_vec3 velocity_m_s,
                                       ad_vec3 angular_velocity_rad_s);
/* Holds a particle in place (fixed != 0: its velocity is zeroed and it never moves; contacts
 * still see its real mass) or releases it. A rough base: a layer of fixed particles. */
ad_status ad_bed_set_particle_fixed(ad_bed *bed, size_t index, int fixed);
/* A constant external force on one particle (N), added at every step until changed. */
ad_status ad_bed_set_particle_force(ad_bed *bed, size_t index, ad_vec3 force_N);
/* Sets the velocity and angular velocity of every particle to zero. */
void ad_bed_zero_velocities(ad_bed *bed);

/* ---- walls ---- */
typedef enum ad_wall_type {
    /* infinite plane through point with unit normal pointing to the particle side */
    AD_WALL_PLANE = 1,
    /* container box lo..hi, particles inside; faces_mask selects the faces
       (bit 0: x=lo, 1: x=hi, 2: y=lo, 3: y=hi, 4: z=lo, 5: z=hi) */
    AD_WALL_BOX = 2,
    /* thin surfaces of revolution about axis through point, two-sided:
       cylinder of radius radius_m from axial 0 to height_m */
    AD_WALL_CYLINDER = 3,
    /* cone (funnel): radius radius_m at axial 0, radius2_m at axial height_m */
    AD_WALL_CONE = 4,
    /* disk of radius radius_m, normal = axis, at point */
    AD_WALL_DISK = 5,
    /* a rigid shape with a pose (ad_bed_add_shape, below); not for ad_bed_add_wall */
    AD_WALL_SHAPE = 6
} ad_wall_type;

typedef struct ad_wall_def {
    ad_wall_type type;
    int material;             /* index from ad_bed_add_material */
    ad_vec3 point_m;          /* plane point / cylinder, cone, disk axis point */
    ad_vec3 normal;           /* plane normal or axis direction (normalised on use) */
    ad_vec3 lo_m, hi_m;       /* box corners */
    unsigned faces_mask;      /* box faces; default 0x3f (all six) */
    double radius_m;          /* cylinder/disk radius; cone radius at axial 0 */
    double radius2_m;         /* cone radius at axial height_m */
    double height_m;          /* cylinder/cone axial length (> 0) */
    ad_vec3 velocity_m_s;     /* prescribed translation velocity */
    double spin_rad_s;        /* cylinder/cone/disk: spin about own axis (contact velocity
                                 only; the shape is unchanged by it) */
} ad_wall_def;
ad_wall_def ad_wall_def_default(void);

#define AD_MAX_WALLS 32
ad_status ad_bed_add_wall(ad_bed *bed, const ad_wall_def *def, int *id);
ad_status ad_bed_wall_set_velocity(ad_bed *bed, int wall, ad_vec3 velocity_m_s);
/* A disabled wall exerts no force (a removed mould, an opened orifice). */
ad_status ad_bed_wall_set_enabled(ad_bed *bed, int wall, int enabled);
/* Current reference point of a wall (it moves with the wall's velocity). */
ad_status ad_bed_wall_position(const ad_bed *bed, int wall, ad_vec3 *point_m);
/* Removes every particle that overlaps the wall or shape, or lies within clearance_m ≥ 0
 * of it (a drilled hole's annulus); *removed (may be NULL) receives the count. */
ad_status ad_bed_remove_touching(ad_bed *bed, int wall, double clearance_m, size_t *removed);
/* Removes only the particles that overlap the wall or shape by more than max_overlap_m ≥ 0
 * (keeps those merely in contact with it: grains settled against a wished-in-place anchor). */
ad_status ad_bed_remove_overlapping(ad_bed *bed, int wall, double max_overlap_m, size_t *removed);
/* A drilled hole of clearance_m ≥ 0: removes the particles that overlap the wall or shape
 * grown by clearance_m by more than max_overlap_m ≥ 0 (those nearer its surface than
 * clearance_m − max_overlap_m). Continuous in clearance_m: at 0 it is
 * ad_bed_remove_overlapping. */
ad_status ad_bed_remove_within(ad_bed *bed, int wall, double clearance_m, double max_overlap_m, size_t *removed);
/* Force the particles exerted on the wall during the last step (N) and the torque about
 * the wall's current reference point (N·m). */
ad_status ad_bed_wall_load(const ad_bed *bed, int wall, ad_vec3 *force_N,
                           ad_vec3 *torque_Nm);

/* ---- rigid shapes (probe parts) and the step hook ----
 * A shape is a wall (AD_WALL_SHAPE) whose geometry is an ad_shape_def in its local frame and
 * whose pose is set by the caller: it moves only through ad_bed_shape_set_pose (its velocity
 * and angular velocity enter the contact's relative velocity). Contacts use the Hertz–Mindlin
 * law of the pair (particle material, shape material) with tangential history, like every
 * wall; ad_bed_wall_load gives the force on the shape and the torque about its local origin.
 * ad_bed_add_shape returns the wall index in *wall. Shapes count against AD_MAX_WALLS.
 * ad_bed_wall_set_velocity refuses a shape (AD_ERR_INVALID). Geometry, mesh contacts and
 * the effective radius: docs/model.md §15. */
ad_status ad_bed_add_shape(ad_bed *bed, const ad_shape_def *def, ad_vec3 position_m,
                           ad_quat orientation, int *wall);
/* Pose (local origin, rotation local → world), velocity of the local origin and angular
 * velocity, all world frame. AD_ERR_INVALID if not a shape wall, non-finite values or a
 * quaternion whose norm differs from 1 by more than 1e-6 (it is renormalised otherwise).
 * Forces are not re-evaluated: the new pose acts from the next force evaluation on (inside a
 * hook: the one that ends the current step, at t_n + Δt). The pose change counts as wall
 * travel for the wall-near bookkeeping, so jumps of any size are safe. */
ad_status ad_bed_shape_set_pose(ad_bed *bed, int wall, ad_vec3 position_m, ad_quat orientation,
                                ad_vec3 velocity_m_s, ad_vec3 angular_velocity_rad_s);
ad_status ad_bed_shape_pose(const ad_bed *bed, int wall, ad_vec3 *position_m, ad_quat *orientation);

/* Called at the start of every time step of ad_bed_step (and ad_bed_settle), before the
 * forces of the step are evaluated, when ad_bed_wall_load holds the loads of the previous
 * force evaluation and ad_bed_time the time t_n. A rigid-body integrator (ad_probe) uses it
 * to advance its bodies and set its shapes' poses for the step. A non-OK return stops the
 * step loop with that status. ad_bed_clone does not copy the hook (the clone has none).
 * Details: the first force evaluation of an ad_bed_step call (when forces are not valid, e.g.
 * after adding a shape or a particle) happens before the first hook call. The forces of a
 * step are evaluated at t_n + Δt, so a hook sets poses for that time. A failing hook leaves
 * the bed at t_n, exactly as after the steps completed (a hook that set no message on the bed
 * gets one naming it). During the hook only pose calls and read-outs of loads, poses and time
 * are meaningful (the particle view is current only once ad_bed_step returns); ad_bed_step
 * from a hook is AD_ERR_STATE. hook = NULL removes it. */
typedef ad_status (*ad_step_hook)(ad_bed *bed, void *user);
ad_status ad_bed_set_step_hook(ad_bed *bed, ad_step_hook hook, void *user);

/* ---- triangle meshes (for AD_SHAPE_MESH) ---- */
/* Reads an STL file, ASCII or binary (detected from the content). Strict: a truncated file,
 * a wrong triangle count, non-finite coordinates, a malformed keyword or number, or a
 * degenerate (zero-area) facet is AD_ERR_FORMAT with the file and line (or facet index).
 * scale converts file units to metres (1e-3 for millimetres); must be > 0 (AD_ERR_INVALID).
 * The file is binary exactly when its size is 84 + 50 n for the count n it declares. AD_ERR_IO
 * if it cannot be read. Messages: ad_last_error(). */
ad_status ad_mesh_read_stl(const char *path, double scale, ad_mesh **out);
/* From a vertex array (n_vertices × 3, m) and triangles (n_triangles × 3 vertex indices,
 * counter-clockwise seen from outside). Copies both. AD_ERR_INVALID for fewer than 3
 * vertices or 1 triangle, an index out of range, a non-finite or huge (> 1e15 m) coordinate
 * or a zero-area triangle. */
ad_status ad_mesh_create(const double *vertices_m, size_t n_vertices, const uint32_t *triangles,
                         size_t n_triangles, ad_mesh **out);
void ad_mesh_destroy(ad_mesh *mesh);
size_t ad_mesh_triangle_count(const ad_mesh *mesh);
/* Volume and centroid (closed, consistently oriented mesh; divergence theorem).
 * AD_ERR_STATE if the volume is not positive (open or inside-out mesh). */
ad_status ad_mesh_volume(const ad_mesh *mesh, double *volume_m3, ad_vec3 *centroid_m);

/* ---- time step and stepping ---- */
/* Rayleigh time step of the smallest particle, T_R = πR√(ρ/G)/(0.1631ν + 0.8766) (EDEM).
 * AD_ERR_STATE if the bed has no particle. */
ad_status ad_bed_rayleigh_time_step(const ad_bed *bed, double *t_R_s);
/* Sets Δt. AD_ERR_INVALID if dt ≤ 0 or non-finite; AD_ERR_TIMESTEP if
 * dt > max_rayleigh_fraction × T_R and unsafe steps are not allowed. The guard is checked
 * again at each step (particles added later may be smaller). */
ad_status ad_bed_set_time_step(ad_bed *bed, double dt_s);
double ad_bed_time_step(const ad_bed *bed);
double ad_bed_time(const ad_bed *bed);
ad_status ad_bed_set_gravity(ad_bed *bed, ad_vec3 gravity_m_s2);
ad_status ad_bed_set_threads(ad_bed *bed, int threads);
/* Advances n_steps velocity-Verlet steps. AD_ERR_DIVERGED if any position, velocity or
 * force becomes non-finite (the bed is then marked failed: every later step returns the
 * same error); AD_ERR_TIMESTEP per the guard. */
ad_status ad_bed_step(ad_bed *bed, long n_steps);

/* Cundall local (non-viscous) damping, for quasi-static preparation and slow tests only
 * (specimen genesis, relaxation, calibration): each component of every particle's net force
 * and torque is reduced by γ|F_k| against its velocity, F_k ← F_k − γ|F_k| sign(v_k)
 * (Cundall 1987; PFC uses γ = 0.7). It vanishes at equilibrium but depends on the frame:
 * never use it for dynamic anchoring or impact runs. γ in [0, 1); 0 switches it off. */
ad_status ad_bed_set_local_damping(ad_bed *bed, double gamma);

/* Scales every sliding and rolling friction coefficient by factor ≥ 0 (1 = as set).
 * Used by packing to reach dense states; exposed for preparation protocols. */
ad_status ad_bed_set_friction_scale(ad_bed *bed, double factor);

/* ---- packing and settling ---- */
#define AD_MAX_ZONES 8
typedef struct ad_zone_def {
    ad_region region;        /* where centres of this zone go (AD_REGION_ALL: the rest) */
    ad_radius_dist radius;   /* radius distribution */
    int material;
} ad_zone_def;

typedef struct ad_pack_def {
    ad_region container;     /* box or cylinder holding the whole bed */
    int n_zones;             /* 1..AD_MAX_ZONES; a point belongs to the first zone that
                                contains it */
    ad_zone_def zones[AD_MAX_ZONES];
    double solid_fraction;   /* target solid fraction per zone, (0, 0.62]; default 0.58 */
    long count;              /* > 0: total particle count instead (single-zone beds only) */
    unsigned long seed;      /* GSL mt19937 seed; same seed, same bed */
    long growth_steps;       /* least number of radius-growth steps; default 4000 (more are
                                taken when max_growth_per_step asks for them) */
    double growth_friction_scale; /* friction during growth; default 0 (dense packing) */
    long relax_steps;        /* least number of steps after growth at full radius; default 2000 */
    double max_growth_per_step; /* largest radius growth per step, as a fraction of the
                                   smallest full radius, (0, 0.01]; default 1e-4 (a contact
                                   closing at this rate overlaps ≈ 0.1 % of the radius) */
    double damping;          /* Cundall local damping γ during growth and relaxation, [0, 1);
                                default 0.7 */
    double max_overlap_ratio; /* relaxation goes on until the largest overlap (particle pairs:
                                 over the smaller radius; walls: over the radius) is at most
                                 this, (0, 0.5); default 0.001 */
    long relax_max_steps;    /* cap on the relaxation steps (≥ relax_steps); default 50000 */
} ad_pack_def;
ad_pack_def ad_pack_def_default(void);

typedef struct ad_pack_report {
    long inserted[AD_MAX_ZONES];  /* particles per zone */
    double insertion_scale;       /* radius scale used for random insertion */
    double max_overlap_ratio;     /* largest overlap / smaller radius after packing */
    double max_wall_overlap_ratio;/* largest overlap with the bed's walls / radius */
    long growth_steps;            /* growth steps taken */
    long relax_steps;             /* relaxation steps taken */
} ad_pack_report;

/* Fills the container: random sequential insertion without overlap at a reduced radius
 * (seeded GSL generator, largest particles first, clear of the bed's walls and shapes), then
 * radius growth to full size at a rate limited by max_growth_per_step inside temporary
 * confining walls, with gravity off and local damping, then a damped relaxation until the
 * largest overlap is at most max_overlap_ratio. The bed's own walls act too. Particles are
 * sorted along a Morton curve at the end; velocities are zero. Guarantee on AD_OK: no
 * particle pair overlaps by more than max_overlap_ratio × the smaller radius and no particle
 * overlaps a wall by more than max_overlap_ratio × its radius, so releasing the bed frees
 * little elastic energy. AD_ERR_NOT_CONVERGED if relax_max_steps do not bring the overlaps
 * within the bound (a jammed, over-full bed: lower solid_fraction); the bed then holds the
 * packed particles and report is filled. report may be NULL. Procedure: docs/model.md §11. */
ad_status ad_bed_pack(ad_bed *bed, const ad_pack_def *def, ad_pack_report *report);

typedef int (*ad_progress_fn)(double fraction_done, const char *what, void *user);

typedef struct ad_settle_def {
    double max_time_s;          /* default 1.0 */
    double ke_relative;         /* stop when KE < ke_relative × PE above the lowest
                                   particle; default 1e-6 (used when gravity ≠ 0) */
    double ke_absolute_J;       /* or when KE < this (if > 0) */
    double min_time_s;          /* do not stop before; default 0.05 */
    double check_interval_s;    /* default 0.005 */
    ad_progress_fn progress;    /* may be NULL; non-zero return cancels */
    void *user;
} ad_settle_def;
ad_settle_def ad_settle_def_default(void);

typedef struct ad_settle_report {
    double time_s;              /* simulated settling time */
    long steps;
    double kinetic_energy_J;
    double potential_energy_J;
    int converged;
} ad_settle_report;
/* Steps until the kinetic-energy criterion holds; AD_ERR_NOT_CONVERGED at max_time_s
 * (the bed keeps its state); AD_ERR_CANCELLED from progress. report may be NULL. */
ad_status ad_bed_settle(ad_bed *bed, const ad_settle_def *def, ad_settle_report *report);

/* ---- measurement ---- */
typedef struct ad_energy {
    double kinetic_J;      /* translational */
    double rotational_J;
    double potential_J;    /* gravity, relative to the origin: −Σ m g·x */
    double elastic_J;      /* Hertz normal (8/15 E*√R* δ^5/2) + tangential spring ½ St|ξ|² */
} ad_energy;
ad_status ad_bed_energy(const ad_bed *bed, ad_energy *out);

typedef struct ad_bed_stats {
    size_t particles;
    size_t list_pairs;         /* pairs in the Verlet list */
    size_t contacts;           /* particle–particle pairs in contact */
    size_t wall_contacts;
    double coordination;       /* 2 contacts / particles */
    double max_overlap_ratio;  /* max δ / min(R_i, R_j) */
    long rebuilds;             /* neighbour-list rebuilds so far */
    long steps;
    double time_step_s;
    double rayleigh_time_step_s;
} ad_bed_stats;
ad_status ad_bed_stats_get(const ad_bed *bed, ad_bed_stats *out);

/* Solid fraction inside a box or cylinder region, by counting a regular lattice of
 * samples_per_axis³ sample points covered by particles (exact in the limit). */
ad_status ad_bed_solid_fraction(const ad_bed *bed, const ad_region *region,
                                int samples_per_axis, double *fraction);

/* 64-bit FNV-1a hash of the bit patterns of positions, velocities and angular velocities,
 * in id order. Equal hashes ⇔ (with overwhelming probability) bit-identical states. */
ad_status ad_bed_state_hash(const ad_bed *bed, uint64_t *hash);

#ifdef __cplusplus
}
#endif
#endif
