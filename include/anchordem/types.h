/* libanchordem — plain value types shared by the modules: vectors, materials, contact
 * parameters, regions, radius distributions and the particle read-out view.
 * SI units throughout (m, kg, s, N, Pa). Copyright (C) 2026 the libanchordem authors.
 * GPL-3.0-or-later. */
#ifndef ANCHORDEM_TYPES_H
#define ANCHORDEM_TYPES_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct ad_vec3 {
    double x, y, z;
} ad_vec3;

/* Elastic solid a particle or a wall is made of. */
typedef struct ad_material_def {
    double shear_modulus_Pa; /* G > 0; E = 2G(1+ν) */
    double poisson_ratio;    /* ν in (-1, 0.5) */
    double density_kg_m3;    /* ρ > 0 (for walls only used for nothing but checks) */
} ad_material_def;
/* Zeros: a def must be filled in (no universal material). */
ad_material_def ad_material_def_default(void);

typedef enum ad_rolling_model {
    AD_ROLLING_NONE = 0,
    /* Type A, EDEM "standard rolling friction": each body gets τ = −μ_r F_n a ω̂ of its own
     * angular velocity, limited so that one step never reverses ω (no jitter). */
    AD_ROLLING_A = 1,
    /* Type C, elastic–plastic spring–dashpot (Ai et al. 2011; EDEM "Type C"). */
    AD_ROLLING_C = 2
} ad_rolling_model;

/* Contact parameters of one material pair (Hertz–Mindlin no slip + rolling resistance). */
typedef struct ad_contact_def {
    double restitution;       /* e in (0, 1] */
    double sliding_friction;  /* μ_s ≥ 0 (Coulomb) */
    double rolling_friction;  /* μ_r ≥ 0 (dimensionless, lever = μ_r · contact radius) */
    ad_rolling_model rolling_model;
    double rolling_damping_ratio; /* η_r ≥ 0, type C only (Ai et al. suggest 0.3) */
    /* 1: clamp the total normal force at ≥ 0 (LIGGGHTS limitForce). Off by default: the
     * clamp ends contacts early and the measured restitution exceeds e (docs/model.md). */
    int clamp_attractive_normal;
} ad_contact_def;
/* e = 0.5, μ_s = 0.5, no rolling resistance, η_r = 0.3, no clamp. */
ad_contact_def ad_contact_def_default(void);

typedef enum ad_region_type {
    AD_REGION_ALL = 0,      /* everything (the "elsewhere" zone) */
    AD_REGION_BOX = 1,      /* axis-aligned box lo..hi */
    AD_REGION_CYLINDER = 2  /* circular cylinder: base centre, unit axis, radius, height */
} ad_region_type;

typedef struct ad_region {
    ad_region_type type;
    ad_vec3 lo, hi;        /* box corners, m */
    ad_vec3 base;          /* cylinder: centre of the base disk, m */
    ad_vec3 axis;          /* cylinder: axis direction (normalised on use) */
    double radius_m;       /* cylinder radius */
    double height_m;       /* cylinder height along axis */
} ad_region;
ad_region ad_region_box(ad_vec3 lo, ad_vec3 hi);
ad_region ad_region_cylinder(ad_vec3 base, ad_vec3 axis, double radius_m, double height_m);
/* 1 if point p lies inside the region. */
int ad_region_contains(const ad_region *r, ad_vec3 p);

typedef enum ad_radius_dist_type {
    AD_RADIUS_CONSTANT = 0,  /* radius_m */
    AD_RADIUS_UNIFORM = 1,   /* flat in [min_m, max_m] */
    AD_RADIUS_NORMAL = 2,    /* mean_m, sd_m, truncated to [min_m, max_m] */
    AD_RADIUS_LOGNORMAL = 3, /* median mean_m, log-sd sd_m (dimensionless), truncated */
    AD_RADIUS_DISCRETE = 4   /* n_discrete radii with number fractions */
} ad_radius_dist_type;

#define AD_RADIUS_DISCRETE_MAX 16
typedef struct ad_radius_dist {
    ad_radius_dist_type type;
    double radius_m;
    double min_m, max_m;
    double mean_m, sd_m;
    int n_discrete;
    double discrete_radius_m[AD_RADIUS_DISCRETE_MAX];
    double discrete_fraction[AD_RADIUS_DISCRETE_MAX]; /* by number; normalised on use */
} ad_radius_dist;
ad_radius_dist ad_radius_constant(double radius_m);
ad_radius_dist ad_radius_uniform(double min_m, double max_m);

/* Read-only view of the particles in structure-of-arrays form. Valid until the next call
 * that mutates the bed (step, add, pack, settle, remove). */
typedef struct ad_particle_view {
    size_t n;
    const double *x, *y, *z;       /* position, m */
    const double *vx, *vy, *vz;    /* velocity, m/s */
    const double *wx, *wy, *wz;    /* angular velocity, rad/s */
    const double *fx, *fy, *fz;    /* total force of the last step, N */
    const double *radius;          /* m */
    const double *mass;            /* kg */
    const int32_t *material;       /* material index */
    const int32_t *zone;           /* zone index (packing), 0 if none */
    const int64_t *id;             /* stable particle id */
    double time_s;                 /* bed time */
} ad_particle_view;

/* ---- rigid shapes (probe parts) ----
 * A shape is defined in its own local frame; a pose (position of the local origin and a
 * rotation, local → world) places it. Every shape is a closed solid: a particle touches it
 * from outside. */
typedef enum ad_shape_type {
    /* Rod (an anchor): circular cylinder of radius_m about local +z from z = 0 (root, flat
       end) to z = length_m, the last tip_length_m of which is the tip (tip). */
    AD_SHAPE_ROD = 1,
    /* Disk (a flat footpad): solid cylinder of radius_m, thickness length_m, from local
       z = −length_m to z = 0 (the contact face is the z = −length_m face). */
    AD_SHAPE_DISK = 2,
    /* Spherical cap (a rounded footpad): the part z ≤ 0 of the sphere of radius
       sphere_radius_m centred at (0, 0, sphere_radius_m − cap_height_m); its flat face is
       at z = 0 and its pole at z = −cap_height_m. */
    AD_SHAPE_CAP = 3,
    /* Box (a probe body): centred at the local origin, half extents half_extent_m. */
    AD_SHAPE_BOX = 4,
    /* Triangle mesh (ad_mesh, e.g. read from STL), vertices in the local frame. */
    AD_SHAPE_MESH = 5
} ad_shape_type;

typedef enum ad_tip_type {
    AD_TIP_FLAT = 0,        /* flat end (tip_length_m ignored) */
    AD_TIP_CONE = 1,        /* cone of height tip_length_m to a point on the axis */
    AD_TIP_HEMISPHERE = 2   /* hemisphere of radius radius_m (tip_length_m = radius_m) */
} ad_tip_type;

typedef struct ad_mesh ad_mesh; /* triangle mesh, include/anchordem/bed.h */

typedef struct ad_shape_def {
    ad_shape_type type;
    int material;              /* bed material index (steel, aluminium …) */
    double radius_m;           /* rod, disk */
    double length_m;           /* rod length (tip included), disk thickness */
    ad_tip_type tip;           /* rod */
    double tip_length_m;       /* rod, cone tip */
    double sphere_radius_m;    /* cap */
    double cap_height_m;       /* cap, 0 < h ≤ sphere radius */
    ad_vec3 half_extent_m;     /* box */
    const ad_mesh *mesh;       /* mesh (copied on use) */
} ad_shape_def;
/* Zeros with type AD_SHAPE_ROD and tip AD_TIP_FLAT: fill in the sizes. */
ad_shape_def ad_shape_def_default(void);

/* Unit quaternion w + xi + yj + zk (a rotation, local → world). */
typedef struct ad_quat {
    double w, x, y, z;
} ad_quat;

#ifdef __cplusplus
}
#endif
#endif
