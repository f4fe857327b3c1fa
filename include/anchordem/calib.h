/* libanchordem — calibration tests: uniaxial compression of a bonded cylinder (UCS, E50).
 *
 * ad_ucs_run builds a cylindrical specimen (packed in a rigid mould by ad_bed_pack, whose
 * temporary walls are the mould and are gone when packing ends), bonds it with a bond model,
 * relaxes it between two steel disk platens, then drives the top platen down (bottom fixed)
 * and records the axial stress σ = (F_top + F_bottom)/(2A0), A0 = πD²/4, against the strain
 * ε = Δh/H0 (physics.md §7.2). The run stops after the peak once σ falls below
 * post_peak_fraction × peak, or at max_strain.
 *
 * Quasi-static checks reported with every result (physics.md §7.2): the inertial number
 * I = ε̇·d·√(ρ_p/σ_peak) (GDR MiDi 2004), which should be ≲ 1e-3, and the platen balance
 * |F_top − F_bottom|/mean at the peak, which should be < 5%. Rate independence (halving
 * the platen speed changes UCS by < 3%) must be shown by the caller with a second run.
 *
 * Lifetime: ad_ucs_run fills a result the caller owns; ad_ucs_result_free releases its
 * arrays and specimen (it accepts a zeroed or already freed result). The def is copied.
 *
 * Copyright (C) 2026 the libanchordem authors. GPL-3.0-or-later. */
#ifndef ANCHORDEM_CALIB_H
#define ANCHORDEM_CALIB_H

#include "base.h"
#include "bed.h"
#include "bond.h"
#include "types.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct ad_ucs_def {
    /* specimen: a cylinder of H/D = 2 (ISRM; the paper's φ50 × 100 mm) */
    double diameter_m;             /* D > 0; default 0.05; must be ≥ 4 × the largest radius */
    double height_m;               /* H > 0; default 0.10 */
    ad_radius_dist radius;         /* particle radii; default constant 2 mm */
    double solid_fraction;         /* packing target in (0, 0.62]; default 0.58 */
    unsigned long seed;            /* packing seed (the bond model has its own); default 1 */
    long pack_growth_steps;        /* > 0; default 4000 (ad_pack_def) */
    long pack_relax_steps;         /* ≥ 0; default 2000 */
    /* genesis (P&C 2004): the packing leaves a jamming pressure far above the bond strength;
     * the mould's lid rises (friction off) until the axial pressure is genesis_pressure_Pa,
     * then friction returns and the specimen rests genesis_rest_steps before bonding */
    double genesis_pressure_Pa;    /* ≥ 0; 0 = auto: 0.5% of min(σ_c, τ_c) */
    double genesis_lid_speed_m_s;  /* > 0; default 0.02 */
    long genesis_rest_steps;       /* ≥ 0; default 1000 */

    /* materials and contacts */
    ad_material_def particle;      /* default virtual regolith: G 1e8 Pa, ν 0.3, ρ 2600 kg/m³ */
    ad_material_def platen;        /* default steel: G 7.9e10 Pa, ν 0.3, ρ 7850 kg/m³ */
    ad_contact_def contact;        /* particle–particle; default e 0.4, μ_s 0.6, μ_r 0.3 (C) */
    ad_contact_def platen_contact; /* particle–platen; default e 0.4, μ_s 0.5, μ_r 0.05 (C) */
    int frictionless_platens;      /* 1: μ_s = μ_r = 0 on the platens (no end effects);
                                      default 0 (steel platens as in the lab) */
    ad_bond_model_def bond;        /* default Sn 5e9 N/m³, St 2e9 N/m³, σ_c = τ_c = 1e5 Pa,
                                      λ 1, contact radius ratio 1.0002, ζ_b 0.1 */

    /* loading */
    double platen_speed_m_s;       /* top platen speed v_p > 0; default 0.01 (ε̇ = 0.1 /s for
                                      the default specimen; check with a halved speed) */
    double ramp_strain;            /* the speed rises smoothly (half cosine) from 0 to v_p
                                      while the platen travels ramp_strain × H0; in [0, 0.1];
                                      default 5e-4 (1% of max_strain) */
    double max_strain;             /* stop at this strain, in (0, 0.5]; default 0.05 */
    double post_peak_fraction;     /* stop when σ < this × peak after the peak (once bonds
                                      have broken and the ramp is over), in (0, 1);
                                      default 0.7 */
    double unload_at_strain;       /* 0: off. > 0: at this strain the platen reverses (same
                                      ramp) and the run ends when it is back at its start
                                      (elastic unloading check); must be < max_strain */
    double gravity_m_s2;           /* along −z, ≥ 0; default 0: the lab-scale test ignores
                                      self-weight (ρ_bulk g H ≈ 1.8 kPa at 1 g) */
    double sample_interval_s;      /* curve sampling (loads averaged over each interval);
                                      0 = auto: the time for 5e-5 strain; default 0 */
    double relax_max_time_s;       /* bonded relaxation between the platens before loading;
                                      ≥ 0; default 0.02 s (ends early when KE is small) */

    /* run */
    double time_step_s;            /* 0 = the bed's auto step; default 0 */
    int threads;                   /* OpenMP threads, ≥ 0 (0 = default) */
    long parallel_min_particles;   /* ≥ 0; as ad_bed_def; default 4096 */
    ad_progress_fn progress;       /* may be NULL; called per sample with strain/max_strain;
                                      non-zero return → AD_ERR_CANCELLED */
    void *user;
    /* ad_ucs_calibrate_strength only (ad_ucs_run ignores it). NULL (default): no journal.
       Else the journal of finished compression runs (created if absent): each run's σ_c and
       UCS are appended as one line, and a σ_c found there is not run again (its UCS read
       back bit for bit), so that a calibration killed half-way and started again with the
       same arguments ends as an uninterrupted one (docs/study.md, "Resuming"). A journal
       of another specimen def is refused (AD_ERR_INVALID). */
    const char *journal_path;
} ad_ucs_def;
ad_ucs_def ad_ucs_def_default(void);

typedef enum ad_ucs_stop {
    AD_UCS_STOP_POST_PEAK = 1,  /* σ fell below post_peak_fraction × peak */
    AD_UCS_STOP_MAX_STRAIN = 2, /* reached max_strain */
    AD_UCS_STOP_UNLOADED = 3    /* unload_at_strain: the platen returned to its start */
} ad_ucs_stop;

typedef struct ad_ucs_result {
    double ucs_Pa;                 /* max σ */
    double strain_at_peak;
    double e50_Pa;                 /* secant modulus from the origin at 50% UCS on the rising
                                      branch, E50 = 0.5 UCS / ε(0.5 UCS) (ISRM secant) */
    double inertial_number;        /* I = (v_p/H0)·d_mean·√(ρ_p/UCS) (GDR MiDi 2004) */
    double platen_imbalance;       /* |F_top − F_bottom| / mean at the peak sample */
    double strain_rate_per_s;      /* v_p / H0 */
    double initial_height_m;       /* H0: platen gap at the start of loading */
    double area_m2;                /* A0 = πD²/4 of the nominal diameter */
    double mean_radius_m;          /* of the particles in the specimen */
    double bulk_density_kg_m3;     /* particle mass / (A0 H0) */
    double final_stress_Pa;        /* σ of the last sample */
    double pack_max_overlap_ratio; /* largest overlap / smaller radius in the mould */
    double time_step_s;
    long steps;                    /* loading steps */
    size_t particles;
    size_t bonds_formed, broken_tension, broken_shear;
    ad_ucs_stop stop;
    /* the curve: n samples; arrays owned by the result */
    size_t n;
    double *time_s;                /* loading time since the platen started */
    double *strain;
    double *stress_Pa;
    double *force_top_N, *force_bottom_N; /* compressive loads, averaged over the sample */
    double *broken_bonds;          /* cumulative broken bonds (tension + shear) */
    ad_bed *specimen;              /* the specimen at the end (walls: 0 the disabled mould,
                                      1 the bottom platen, 2 the top); owned, for the
                                      failure-pattern output */
    ad_ucs_def def;                /* the def of the run (for the metadata) */
} ad_ucs_result;

/* Runs the test. out is always initialised (zeroed on failure, nothing to free).
 * AD_ERR_NULL for a NULL argument; AD_ERR_INVALID for a def field out of range (the
 * message names it); AD_ERR_TIMESTEP, AD_ERR_DIVERGED from the bed; AD_ERR_CANCELLED from
 * progress; AD_ERR_NOMEM. */
ad_status ad_ucs_run(const ad_ucs_def *def, ad_ucs_result *out);
void ad_ucs_result_free(ad_ucs_result *r);

/* The curve as CSV (time_s, strain, stress_Pa, force_top_N, force_bottom_N, broken_bonds)
 * with `# key: value` metadata (speed, seed, radii, UCS, E50, I, …). AD_ERR_STATE for an
 * empty result; AD_ERR_IO. */
ad_status ad_ucs_write_csv(const ad_ucs_result *r, const char *path);
/* Stress–strain PNG (and its gnuplot script) from a CSV written by ad_ucs_write_csv;
 * *rendered (may be NULL) is 1 if gnuplot made the PNG. */
ad_status ad_ucs_plot(const char *csv_path, const char *png_path, int *rendered);
/* Failure pattern: a one-snapshot VTK series "<dir>/<basename>.pvd" of the final specimen
 * with the bond flags "stressed" and "broken" as point scalars. AD_ERR_STATE without a
 * specimen; AD_ERR_IO. */
ad_status ad_ucs_write_vtk(const ad_ucs_result *r, const char *dir, const char *basename);

/* ---- strength calibration (physics.md §7.2, domain.md §3.2 step 3) ---- */
typedef struct ad_ucs_calibration {
    double critical_stress_Pa;     /* σ_c = τ_c found */
    double ucs_Pa;                 /* UCS of the specimen at it */
    int runs;                      /* compression runs made (with those from the journal) */
    int journaled;                 /* of them, taken from the journal (not run) */
    ad_ucs_def def;                /* the def that reproduces it with ad_ucs_run (bond
                                      strengths and genesis_pressure_Pa filled in) */
} ad_ucs_calibration;

/* Finds the bond strengths σ_c = τ_c for which the specimen's UCS is target_ucs_Pa, at the
 * def's stiffnesses: Brent's method (gsl_root_fsolver_brent) on UCS(σ_c) − target, bracketed
 * around the linear estimate from the def's σ_c (UCS ≈ proportional to σ_c, P&C 2004). The
 * specimen is packed once and every run bonds a copy of it; with genesis_pressure_Pa = 0 the
 * genesis pressure is fixed at 0.5% of the target (P&C: 0.1–1%). Stops when
 * |UCS − target| ≤ rel_tol × target. AD_ERR_INVALID for a bad def, target ≤ 0,
 * rel_tol ∉ (0, 0.5) or max_runs ∉ 3..64; AD_ERR_NOT_CONVERGED after max_runs runs or without a
 * bracket (out then holds the closest run); errors of ad_ucs_run. */
ad_status ad_ucs_calibrate_strength(const ad_ucs_def *def, double target_ucs_Pa, double rel_tol,
                                    int max_runs, ad_ucs_calibration *out);

/* ---- angle of repose: measuring a heap (physics.md §7.1) ---- */
typedef struct ad_repose_measure_def {
    double floor_z_m;         /* height of the base plate; the heap stands on it */
    int auto_axis;            /* 1 (default): heap axis through the centroid of the particles
                                 above the floor; 0: through axis_x_m, axis_y_m */
    double axis_x_m, axis_y_m;
    int n_azimuths;           /* viewing planes / sectors, 4..72; default 12 */
    double bin_m;             /* outline bin width; 0 (default) = the mean particle diameter */
    double fit_lo, fit_hi;    /* flank band, as fractions of the heap height (leaves out the
                                 toe and the rounded top); defaults 0.2 and 0.8 */
} ad_repose_measure_def;
ad_repose_measure_def ad_repose_measure_def_default(void);

typedef struct ad_repose_measure {
    /* as the paper measures from images: the heap's outline projected on vertical planes at
     * n_azimuths azimuths over 180°, a line fitted to each flank, the two flanks averaged */
    double angle_deg, angle_spread_deg;            /* mean and standard deviation */
    /* independent: surface height h(r) = max(z + R) per radial bin in 120° sectors centred
     * on n_azimuths azimuths over 360°, fitted as h = h0 − r tan θ */
    double height_fit_angle_deg, height_fit_spread_deg;
    double heap_height_m;      /* top above the floor */
    double axis_x_m, axis_y_m;
    int fits;                  /* flank fits that had enough points (of 2 n_azimuths) */
} ad_repose_measure;

/* Measures the angle of repose of the heap in the view (GSL least squares, gsl_fit_linear).
 * AD_ERR_INVALID for a bad def; AD_ERR_STATE when fewer than 10 particles stand above the
 * floor or no flank has 3 bins in the band. */
ad_status ad_repose_measure_heap(const ad_particle_view *view, const ad_repose_measure_def *def,
                                 ad_repose_measure *out);

/* ---- angle of repose: the fixed-funnel test ---- */
typedef struct ad_repose_def {
    ad_material_def particle;     /* default virtual regolith (G 1e8 Pa, ν 0.3, ρ 2600); the
                                     angle depends on E/(ρ g d) only weakly (the g/10 check
                                     raises it tenfold), so heaps may use reduced G */
    ad_material_def wall;         /* funnel and plate: steel */
    ad_contact_def contact;       /* particle–particle (the parameters being calibrated) */
    ad_contact_def wall_contact;  /* particle–funnel */
    ad_contact_def plate_contact; /* particle–base plate: rough (default μ_s 1.5, μ_r 1.0) so
                                     the toe does not slide (physics.md §7.1) */
    ad_radius_dist radius;        /* default uniform 1.8–2.2 mm */
    long count;                   /* particles, ≥ 50; default 3000 */
    unsigned long seed;
    double orifice_radius_m;      /* funnel outlet, > largest radius × 2.5; default 0.012 */
    double top_radius_m;          /* funnel mouth, > orifice; default 0.05 */
    double funnel_height_m;       /* axial length of the cone; default 0.05 */
    double orifice_height_m;      /* outlet above the plate (sets the heap height); default 0.04 */
    double gravity_m_s2;          /* along −z, > 0; default 9.81 (see ad_repose_def_set_gravity) */
    double fill_time_s;           /* settling in the closed funnel; default 0.15 */
    double max_flow_time_s;       /* flow and rest after opening; default 1.5 */
    double min_flow_time_s;       /* the rest criterion is not tested before; default 0.3 */
    double rest_ke_ratio;         /* at rest when the translational kinetic energy of the
                                     particles below the outlet is < this × their potential
                                     energy above the plate (physics.md §7.1); default 1e-6 */
    double rest_hold_s;           /* … held this long; default 0.1 */
    double check_interval_s;      /* rest test interval; default 0.01 */
    double time_step_s;           /* 0 = rayleigh_fraction × the Rayleigh step */
    double rayleigh_fraction;     /* used when time_step_s = 0, in (0, 0.4]; default 0.2 */
    int threads;                  /* OpenMP threads, ≥ 0 (0 = default); results do not depend on it */
    long parallel_min_particles;  /* ≥ 0; as ad_bed_def; default 4096 */
    ad_repose_measure_def measure;
} ad_repose_def;
ad_repose_def ad_repose_def_default(void);

/* Sets the gravity of the def to g_m_s2 > 0 and scales every time (fill, flow, rest hold,
 * check interval) by √(g_old/g), the free-fall time scale √(d/g), so that a heap at g/10 is
 * given the same dimensionless time. AD_ERR_NULL; AD_ERR_INVALID for g ≤ 0 or non-finite. */
ad_status ad_repose_def_set_gravity(ad_repose_def *def, double g_m_s2);

typedef struct ad_repose_result {
    ad_repose_measure angle;      /* of the heap below the outlet */
    size_t heap_particles;        /* measured (particles left in the funnel are not) */
    double time_s;                /* simulated */
    int at_rest;                  /* the heap came to rest within max_flow_time_s */
    double ke_ratio;              /* heap KE / PE at the end */
    long steps;
    double time_step_s;
    ad_bed *heap;                 /* the final bed (owned; ad_repose_result_free) */
    ad_repose_def def;            /* the def of the run */
} ad_repose_result;

/* Fills the funnel (orifice closed), opens it, lets the heap form on the plate under the
 * outlet and come to rest (rest_ke_ratio held for rest_hold_s, or max_flow_time_s), removes
 * what is still in the funnel and measures the heap (ad_repose_measure_heap). A heap not at
 * rest is still measured (at_rest = 0). A layer too thin for flank fits (frictionless grains
 * spread out) gets the cone estimate tan θ = 2H/D_base with angle.fits = 0. AD_ERR_NULL; AD_ERR_INVALID for a bad def (the
 * message names the field); AD_ERR_STATE when no heap formed; errors of the bed. */
ad_status ad_repose_run(const ad_repose_def *def, ad_repose_result *out);
void ad_repose_result_free(ad_repose_result *r);

/* Side view of a heap: "<png_path>.dat" (gnuplot data blocks: the particles projected on the vertical plane
 * through the heap axis at azimuth 0, the outline and the two flank lines fitted as in
 * ad_repose_measure_heap), a gnuplot script "<png_path>.gp" and, if gnuplot is on PATH, the
 * PNG. *rendered (may be NULL) is 1 if the PNG was made. AD_ERR_STATE without a heap;
 * AD_ERR_IO. */
ad_status ad_repose_plot(const ad_repose_result *r, const char *png_path, int *rendered);
/* The heap as a one-snapshot VTK series "<dir>/<basename>.pvd". AD_ERR_STATE; AD_ERR_IO. */
ad_status ad_repose_write_vtk(const ad_repose_result *r, const char *dir, const char *basename);

/* ---- angle of repose over seeds, and the contact-parameter calibration ---- */
#define AD_REPOSE_MAX_SEEDS 16
typedef struct ad_repose_stats {
    int seeds;                            /* runs: seeds def.seed, def.seed + 1, … */
    double angle_deg;                     /* mean over seeds of the image-method angle */
    double angle_spread_deg;              /* sample standard deviation over seeds */
    double azimuth_spread_deg;            /* mean over seeds of the spread over azimuths */
    double height_fit_angle_deg;          /* mean over seeds of the height-vs-radius angle */
    double seed_angle_deg[AD_REPOSE_MAX_SEEDS];
    int all_at_rest;
    double heap_particles;                /* mean */
} ad_repose_stats;

/* Runs n_seeds (1..AD_REPOSE_MAX_SEEDS) heaps and averages them. first (may be NULL)
 * receives the result of the first seed (the caller frees it). Errors of ad_repose_run. */
ad_status ad_repose_run_seeds(const ad_repose_def *def, int n_seeds, ad_repose_stats *out,
                              ad_repose_result *first);

typedef struct ad_repose_calibration_def {
    double target_deg;            /* in (5, 60); the paper: 40.02 */
    double tolerance_deg;         /* stop when |mean − target| ≤ this; default 0.5 (1.25 % of
                                     40°; the paper reached 1.5 %) */
    int seeds;                    /* per evaluation, 1..AD_REPOSE_MAX_SEEDS; default 3 */
    double rolling_lo, rolling_hi;/* μ_r search interval, 0 ≤ lo < hi ≤ 2; default 0.05, 1.2
                                     (μ_r is the lever over R* = R/2 for equal spheres: EDEM's
                                     type A μ_r over R is half of it) */
    double sliding_hi;            /* > def's μ_s: when the target lies above the angle at
                                     rolling_hi, a second Brent search on μ_s in [μ_s, sliding_hi]
                                     at μ_r = rolling_hi; 0 = none; default 1.0 */
    int max_evaluations;          /* 3..40; default 12 */
    /* 1: search the restitution e in [restitution_lo, restitution_hi] instead (μ_r and μ_s
       as in the def; one angle fixes one parameter); default 0 */
    int fit_restitution;
    double restitution_lo, restitution_hi; /* 0 < lo < hi ≤ 1; default 0.1, 0.9 */
    ad_progress_fn progress;      /* may be NULL: called after each evaluation */
    void *user;
    /* NULL (default): no journal. Else the journal of finished heaps (created if absent): each
       seed's heap at each evaluated (μ_r, μ_s, e) is appended as one line, and a heap found
       there is not run again (its angles read back bit for bit), so that a calibration
       killed half-way and started again with the same arguments ends as an uninterrupted
       one (docs/study.md, "Resuming"). A journal of another repose def (anything but the
       three searched parameters and the seed, which are in each line's key) is refused
       (AD_ERR_INVALID); the calibration settings are not part of that check. */
    const char *journal_path;
} ad_repose_calibration_def;
ad_repose_calibration_def ad_repose_calibration_def_default(void);

typedef struct ad_repose_calibration {
    double rolling_friction;      /* μ_r found (the evaluation closest to the target) */
    double sliding_friction;      /* μ_s used (the def's, or found by the second search) */
    double restitution;           /* e used (the def's, or found with fit_restitution) */
    ad_repose_stats stats;        /* the angle over seeds at it */
    int evaluations;              /* seed-averaged evaluations made */
    int journaled_runs;           /* heaps (one per seed and evaluation) taken from the journal */
    double eval_rolling[40], eval_sliding[40], eval_restitution[40], eval_angle_deg[40]; /* history */
    ad_repose_def def;            /* the def that reproduces it (contact.rolling_friction set) */
} ad_repose_calibration;

/* Finds the particle–particle rolling friction μ_r for which the seed-averaged angle of
 * repose equals target_deg, at the def's restitution and sliding friction (one measured
 * angle fixes one parameter; e and μ_s come from the domain reference): evaluates the two
 * ends of [rolling_lo, rolling_hi], then Brent's method (gsl_root_fsolver_brent) on
 * angle(μ_r) − target until |angle − target| ≤ tolerance_deg. If the target is above the
 * angle at rolling_hi and sliding_hi > μ_s, Brent's method on μ_s ∈ [μ_s, sliding_hi] at
 * μ_r = rolling_hi follows. AD_ERR_NULL; AD_ERR_INVALID for a bad def or calibration def;
 * AD_ERR_INVALID also when the target lies outside the angles reached at the ends (the
 * message gives them);
 * AD_ERR_NOT_CONVERGED after max_evaluations (out holds the closest evaluation); errors of
 * ad_repose_run. With fit_restitution the same search runs on e instead of μ_r. */
ad_status ad_repose_calibrate(const ad_repose_def *def, const ad_repose_calibration_def *cal,
                              ad_repose_calibration *out);

#ifdef __cplusplus
}
#endif
#endif
