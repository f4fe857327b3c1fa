/* libanchordem — diagnosis (Step 7): given recorded pull-out curves and simulated (DEM)
 * curves of the same tests, locate where they differ, name the left-out physics from a
 * catalogue, fit it, select it by a calibrated criterion and report (docs/diagnosis.md).
 *
 * Curves are ad_recording handles with the rig's columns (ad_rig_pull_recording): time_s,
 * force_N (rope tension), displacement_m (probe centre of mass along the rope),
 * anchor1_force_N, anchor2_force_N; only time_s and force_N are required, the other
 * channels are used when both the recording and the simulation have them. Rig quantities
 * come from metadata (rope_stiffness_N_m, rope_speed_m_s, depth_m, probe_mass_kg) or from
 * ad_diag_rig.
 *
 * Use:
 *   ad_diagnosis_def def = ad_diagnosis_def_default();
 *   ad_diagnosis *d; ad_diagnosis_create(&def, &d);
 *   for each test: ad_diagnosis_add_condition(d, name, recorded, seeds, n_seeds);
 *                  ad_diagnosis_add_bank(d, cond, AD_EFFECT_CLEARANCE, runs, values, K);
 *   ad_diagnosis_run(d);          locate, fit every candidate, bootstrap threshold, verdict
 *   ad_diagnosis_summary(d, &s);  ad_diagnosis_candidate(d, i, &c); ad_diagnosis_map_entry(...)
 *   ad_diagnosis_check_at_rest(d, z, &a)  a named sensor judged where the model carries no
 *                                 load (the reading there: its offset and the noise)
 *   ad_diagnosis_rescore_at(d, ...)  DEM re-runs at the fitted values (strength included)
 *   ad_diagnosis_confirm(d, ...)  they judge: an explained fit must improve in DEM too, and
 *                                 the structure an accepted option's transform left
 *   ad_diagnosis_write(d, dir);   diagnosis.md, curve CSVs, PNG overlays
 *   ad_diagnosis_destroy(d);
 *
 * Copyright (C) 2026 the libanchordem authors. GPL-3.0-or-later. */
#ifndef ANCHORDEM_DIAGNOSE_H
#define ANCHORDEM_DIAGNOSE_H

#include <stddef.h>

#include "base.h"
#include "recording.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---- the catalogue of candidate effects ---- */
typedef enum ad_effect {
    AD_EFFECT_SENSOR = 0,         /* T: offset_N, gain — force sensor offset and gain */
    AD_EFFECT_DELAY = 1,          /* T: delay_s — the force channel lags */
    AD_EFFECT_ROPE = 2,           /* T: stiffness_factor, slack_m — loading line in series */
    AD_EFFECT_ANCHOR_COMPLIANCE = 3, /* T: compliance_m_N = 1/k_a (k_a the anchor joint
                                        stiffness, N/m) — a series spring at the anchor joints,
                                        seen in displacement_m too */
    AD_EFFECT_BEARING = 4,        /* T: coulomb, viscous_N_s_m — air-bearing friction, drag */
    AD_EFFECT_TILT = 5,           /* T: tilt_deg — platform tilt toward the wall */
    AD_EFFECT_RATE = 6,           /* R: damping_factor — the bond damping ratio over the
                                     baseline's (loading-rate dependence) */
    AD_EFFECT_CLEARANCE = 7,      /* R: clearance_m — drilled-hole clearance */
    AD_EFFECT_SITE_STRENGTH = 8,  /* R: anchor2_factor — strength factor at anchor 2 */
    AD_EFFECT_ANCHOR_BENDING = 9, /* R: rot_compliance_rad_N_m = 1/k_r (k_r the anchor joint's
                                     rotational stiffness, N m/rad) — the anchor rotates at
                                     its drill connection and loads the bed along another
                                     path */
    AD_EFFECT_COUNT = 10
} ad_effect;
#define AD_EFFECT_NONE (-1)             /* no effect: the null model / "no mismatch" */
#define AD_EFFECT_OUT_OF_CATALOGUE (-2) /* a truth label for ad_score_add */
#define AD_EFFECT_MAX_PARAMS 2
#define AD_EFFECT_ALL ((1u << AD_EFFECT_COUNT) - 1u)

typedef enum ad_effect_kind {
    AD_EFFECT_TRANSFORM = 0, /* T: an exact transform of a baseline trace */
    AD_EFFECT_RERUN = 1      /* R: changes the granular mechanics; fitted through an
                                emulator built from a bank of DEM runs */
} ad_effect_kind;

/* One parameter of an effect. Bounds are lo·reference .. hi·reference, the reference being a
 * quantity of the condition's baseline (its peak force, the time and displacement of the
 * peak, its initial stiffness) so that one catalogue serves every scale. */
typedef struct ad_effect_param {
    const char *name;      /* "offset_N" */
    const char *unit;      /* "N" ("1" for a ratio) */
    const char *reference; /* "1" (absolute), "peak_N", "peak_time_s", "peak_displacement_m",
                              "1/stiffness_N_m", "peak_N/rope_speed_m_s" */
    double lo, hi;         /* default bounds, in units of the reference */
    double null_value;     /* the value at which the effect is absent (absolute) */
    int log_scale;         /* 1: a positive factor, fitted on a log scale */
} ad_effect_param;

/* "sensor", "delay", "rope", "anchor_compliance", "bearing", "tilt", "rate", "clearance",
 * "site_strength", "anchor_bending"; "none" for AD_EFFECT_NONE, "out_of_catalogue", "?"
 * otherwise. */
const char *ad_effect_name(int effect);
/* The effect's kind; AD_EFFECT_TRANSFORM for an unknown effect. */
ad_effect_kind ad_effect_kind_of(int effect);
/* 1 if the effect's first parameter takes a bank of DEM runs (ad_diagnosis_add_bank): the R
 * effects, and the rope's stiffness. The rope is a T effect: without a bank its stiffness is
 * the exact series-spring transform; with one, the stiffness is emulated over the DEM runs
 * (a softer rope loads a bonded bed along another path, and the bed fails lower: 15-20 % at
 * a rope 0.4-0.7 as stiff on the test-scale rig, docs/diagnosis.md §13), the slack stays a
 * transform. 0 otherwise. */
int ad_effect_banked(int effect);
/* Number of parameters (1 or 2); 0 for an unknown effect. */
int ad_effect_param_count(int effect);
/* Parameter k of effect. AD_ERR_INVALID naming the range for a bad effect or k; AD_ERR_NULL. */
ad_status ad_effect_param_info(int effect, int k, ad_effect_param *out);
/* One line each: the effect's signature in the record, its main confound, and the channel
 * or test that tells it from its confound. Static strings; "" for an unknown effect. */
const char *ad_effect_signature(int effect);
const char *ad_effect_confound(int effect);
const char *ad_effect_discriminator(int effect);

/* ---- known rig quantities ---- */
typedef struct ad_diag_rig {
    double probe_mass_kg;      /* platform + probe mass (tilt force, bearing normal load); 0:
                                  the recording's probe_mass_kg metadata */
    double gravity_m_s2;       /* gravity normal to the platform; default 9.81 */
    double rope_stiffness_N_m; /* rope, sensor, loading device; 0: rope_stiffness_N_m metadata */
    double rope_speed_m_s;     /* the loading device's far end; 0: rope_speed_m_s metadata */
    double bearing_v0_m_s;     /* tanh regularisation of Coulomb friction; default 1e-4 (as
                                  ad_scenario_def) */
} ad_diag_rig;
ad_diag_rig ad_diag_rig_default(void);

/* Applies a T effect with its parameters (absolute values, ad_effect_param_info order) to a
 * baseline curve, as the fitter does (formulas in lib/diagnose/transform.c and
 * docs/diagnosis.md). The result has the baseline's columns and sample times; past the end of
 * the baseline's states a channel holds its last value. baseline needs time_s and force_N;
 * displacement_m for ANCHOR_COMPLIANCE and BEARING. Rope quantities and the probe mass come
 * from rig, else from the baseline's metadata. AD_ERR_NULL, AD_ERR_INVALID (an R effect, a
 * parameter outside its physical range, a missing column or rig quantity; the message names
 * it), AD_ERR_NOMEM. The caller destroys *out. */
ad_status ad_effect_apply(int effect, const double *params, const ad_diag_rig *rig,
                          const ad_recording *baseline, ad_recording **out);

/* ---- statistical building blocks (also used by the pipeline) ---- */
/* Noise of a series y[0..n) sampled at equal steps, from second differences (Gasser, Sroka
 * & Jennen-Steinmetz 1986) at lags 1 and 2, which cancel a smooth signal; the two lags give
 * the AR(1) coefficient as well. Points whose second difference exceeds 5 robust standard
 * deviations (a snap, a kink) are left out. n >= 8. sigma: marginal standard deviation of
 * the noise; rho (may be NULL): its AR(1) coefficient in [0, 0.95]. */
ad_status ad_noise_estimate(const double *y, size_t n, double *sigma, double *rho);
/* Lag-1 autocorrelation of r[0..n) about its mean (the AR(1) Yule–Walker estimate). n >= 3. */
ad_status ad_ar1_estimate(const double *r, size_t n, double *rho);
/* Ljung–Box portmanteau test of r[0..n) for autocorrelation up to lag h (1 <= h < n/2):
 * Q = n(n+2) Σ ρ_k²/(n−k), p = P(χ²_h > Q). */
ad_status ad_ljung_box(const double *r, size_t n, int h, double *q, double *p);

typedef enum ad_pelt_cost {
    AD_PELT_MEAN = 0,      /* segments of constant mean */
    AD_PELT_MEAN_SLOPE = 1 /* segments of a straight line */
} ad_pelt_cost;
/* Optimal segmentation of y[0..n) (noise sd sigma > 0) by PELT (Killick, Fearnhead &
 * Eckley 2012): minimises Σ cost(segment)/σ² + β·(segments − 1) with β = penalty, or the BIC
 * penalty (q + 1)·ln n (q parameters per segment) when penalty <= 0; segments at least
 * min_len (>= 2 for a slope) points. Writes the change points (index of each segment's first
 * point, ascending, 0 excluded) into cp[0..cap) and their number into *n_cp; AD_ERR_CAPACITY
 * if more than cap (*n_cp then says how many). */
ad_status ad_pelt(const double *y, size_t n, double sigma, ad_pelt_cost cost, double penalty,
                  size_t min_len, size_t *cp, size_t cap, size_t *n_cp);

/* ---- the diagnosis ---- */
typedef enum ad_verdict {
    AD_VERDICT_NO_MISMATCH = 0, /* residual at the noise level; nothing accepted */
    AD_VERDICT_EXPLAINED = 1,   /* one effect accepted, residual unstructured after it */
    AD_VERDICT_AMBIGUOUS = 2,   /* top candidates within ambiguity_delta_bic, or the accepted
                                   one is not identifiable with these channels */
    AD_VERDICT_UNEXPLAINED = 3  /* residual structured, and no effect accounts for it */
} ad_verdict;
/* "no_mismatch", "explained", "ambiguous", "unexplained" ("?" otherwise). */
const char *ad_verdict_name(int verdict);

typedef enum ad_phase {
    AD_PHASE_TOE = 0,       /* before the force reaches onset_fraction of its peak (slack) */
    AD_PHASE_LOADING = 1,   /* onset to 90 % of the peak */
    AD_PHASE_PEAK = 2,      /* above 90 % of the peak, around it */
    AD_PHASE_SOFTENING = 3, /* after the peak, down to the residual level */
    AD_PHASE_RESIDUAL = 4,  /* within 10 % of the peak of the final level */
    AD_PHASE_COUNT = 5
} ad_phase;
const char *ad_phase_name(int phase); /* "toe", "loading", "peak", "softening", "residual" */

typedef struct ad_diagnosis_def {
    ad_diag_rig rig;
    unsigned effects;           /* bit (1u << e) enables candidate e; default AD_EFFECT_ALL
                                   (an R effect without a bank is skipped) */
    double strength_prior_sd;   /* sd of the baseline's strength scale from the calibration,
                                   relative; default 0.05; in (0, 0.5] */
    int bootstrap_sets;         /* null datasets for the threshold; default 200; >= 10 */
    double threshold;           /* >= 0: use this ΔBIC threshold and skip the bootstrap (one
                                   calibrated on a representative case, to save time in a proof
                                   run); default NaN: bootstrap */
    unsigned long seed;         /* bootstrap generator seed (gsl_rng_mt19937); default 1 */
    int starts;                 /* fit starts per candidate: the null point + Sobol points;
                                   default 4; 1..64 */
    size_t max_points;          /* grid points per condition (the recording decimated);
                                   default 1000; >= 50 */
    double min_threshold;       /* the threshold is at least this ΔBIC; default 2 (Kass &
                                   Raftery "positive"); >= 0 */
    double feature_sigma;       /* an accepted effect moves a feature by > this many σ;
                                   default 2 */
    double ljung_box_p;         /* structured residual: Ljung–Box p below this; default 0.01 */
    double segment_sigma;       /* structured residual: a PELT segment whose mean is beyond
                                   this many noise σ; default 3 */
    double ambiguity_delta_bic; /* candidates within this ΔBIC of the best tie; default 2 */
    double corr_limit;          /* |corr| with the strength scale beyond → not identifiable;
                                   default 0.95 */
    double cond_limit;          /* condition number of the scaled Jacobian beyond → not
                                   identifiable; default 1e8 */
    double sigma_floor_rel;     /* noise sd at least this fraction of a channel's range;
                                   default 1e-3 */
    double onset_fraction;      /* loading onset: force reaches this fraction of its peak;
                                   default 0.05 */
    int second_effect;          /* 1: when the chosen effect leaves a structured residual, try a
                                   second one on top of it (forward step); default 1 */
    int emulator_noise;         /* 1: the strength emulator's realisation error, measured by a
                                   leave-one-out of the strength bank, is a term of the noise
                                   model (docs/diagnosis.md §2); 0: not; default 1 */
    double emulator_noise_scale; /* the term's amplitude × this: a calibration of the
                                   leave-one-out's size on a held-out strength run (a DEM lab
                                   without effects: ad_diagnosis_null_excess); default 1; in
                                   (0, 100] */
    int emulator_noise_pool_anchors; /* 1: the two anchor channels share one term (the mean of
                                   their leave-one-out squared errors and ρ_e): on a symmetric
                                   rig which anchor lets go first is itself a realisation;
                                   0: each its own; default 1 */
    double bound_lo[AD_EFFECT_COUNT][AD_EFFECT_MAX_PARAMS]; /* absolute bounds replacing the
                                   catalogue's; NaN (the default) keeps the catalogue's */
    double bound_hi[AD_EFFECT_COUNT][AD_EFFECT_MAX_PARAMS];
} ad_diagnosis_def;
ad_diagnosis_def ad_diagnosis_def_default(void);

typedef struct ad_diagnosis ad_diagnosis;

/* Checks and copies the def. AD_ERR_NULL, AD_ERR_INVALID (the message names the field, its
 * value and the valid range), AD_ERR_NOMEM. */
ad_status ad_diagnosis_create(const ad_diagnosis_def *def, ad_diagnosis **out);
void ad_diagnosis_destroy(ad_diagnosis *d); /* accepts NULL */
/* The last failing call's message on this handle ("" if none). */
const char *ad_diagnosis_errmsg(const ad_diagnosis *d);

/* Adds one test (a condition, e.g. one depth): the recorded curve and n_seeds >= 1 simulated
 * curves of it at the calibrated parameters (packing seeds). Copies what it needs: the
 * recording decimated onto at most max_points of its own times within the span of the
 * simulations, the mean simulated curve, the seed scatter. Needs time_s and force_N in all;
 * the simulations must share their columns. AD_ERR_NULL, AD_ERR_INVALID (a missing column, a
 * flat or non-positive force, fewer than 50 recorded points in the simulated span, a rope
 * quantity missing from rig and metadata), AD_ERR_STATE (after ad_diagnosis_run),
 * AD_ERR_CAPACITY (more than 64 conditions), AD_ERR_NOMEM. */
ad_status ad_diagnosis_add_condition(ad_diagnosis *d, const char *name, const ad_recording *recorded,
                                     const ad_recording *const *baseline, int n_seeds);
int ad_diagnosis_condition_count(const ad_diagnosis *d);

/* Adds the bank of a banked effect (ad_effect_banked: an R effect, or the rope's stiffness)
 * for condition (0-based, in order of adding): k >= 2 DEM runs at parameter values
 * values[0..k) of its first parameter (distinct, within the catalogue's bounds; the rope's
 * slack 0), with the baseline's columns. The baseline itself stands for the null value when
 * no run has it. The emulator interpolates the curves in the parameter (the rope's: in 1/f)
 * (gsl_interp_steffen with >= 3 values, linear otherwise) at each point of a grid of
 * normalised time (t/t_peak before each run's force peak, 1 + (t − t_peak)/(t_end − t_peak)
 * after it), and the peak time and duration themselves; the fit may go 10 % of the bank's span beyond it. AD_ERR_INVALID (an effect
 * without a bank, k < 2, a value out of bounds or repeated, a missing column), AD_ERR_STATE
 * (a bank for this effect and condition exists; after run), AD_ERR_NULL, AD_ERR_NOMEM. */
ad_status ad_diagnosis_add_bank(ad_diagnosis *d, int condition, int effect,
                                const ad_recording *const *runs, const double *values, int k);
/* As ad_diagnosis_add_bank for the rope, with the runs made on another cast than the
 * condition's: bank_baseline is that cast's run without the effect (the bank's null). The
 * condition's own curve then reaches the rope through its transform: the model is
 *     T'(E(f)) + T(S) - T(B),
 * E(f) the bank emulated at stiffness f, B = bank_baseline, S the condition's curve at its
 * strength (its strength bank at s, else its baseline), T the transform of every fitted T
 * parameter (the rope's stiffness f included), T' the same with the stiffness left to E. At
 * f = 1 (E = B) this is T(S): the model without a bank. bank_baseline NULL: the condition's
 * baseline. Errors as ad_diagnosis_add_bank; AD_ERR_INVALID also for an effect other than the
 * rope with a bank_baseline. */
ad_status ad_diagnosis_add_bank_on(ad_diagnosis *d, int condition, int effect, const ad_recording *bank_baseline,
                                   const ad_recording *const *runs, const double *values, int k);

/* Adds the strength bank of condition (0-based): k >= 1 DEM runs of the condition at the
 * calibrated parameters but the bond strengths (critical normal and shear stress) scaled by
 * factors[0..k) (distinct, in [0.5, 2], not 1: the baseline stands for 1), with the
 * baseline's columns (and, for a condition compared with one cast, on that cast). The null
 * then re-tunes the calibrated strength through DEM: its strength s (and every candidate's)
 * is the bond-strength factor, the curve at s emulated over the bank as an R effect's is
 * (ad_diagnosis_add_bank), with the prior (s − 1)/strength_prior_sd and the fit range the
 * bank's span and 10 % beyond; an R effect's emulated curve carries the strength's change
 * on top, to first order in normalised time. Without it s is a force scale (F' = sF).
 * AD_ERR_NULL, AD_ERR_INVALID, AD_ERR_STATE (a strength bank exists; after run),
 * AD_ERR_NOMEM. */
ad_status ad_diagnosis_add_strength_bank(ad_diagnosis *d, int condition, const ad_recording *const *runs,
                                         const double *factors, int k);

/* Runs the pipeline (docs/diagnosis.md): noise and AR(1) ρ per channel from the residual's
 * second differences (plus seed scatter), the mismatch map (phases, feature deltas / σ, PELT
 * change points of the residual), the null fit (strength scale s with its Gaussian prior)
 * and every enabled candidate fitted jointly with s over all conditions (gsl_multifit_nlinear
 * trust region, Sobol multi-start, bounded by logit transforms), ΔBIC against the null with
 * n_eff = n(1−ρ)/(1+ρ), the threshold from bootstrap_sets null datasets (95th percentile of
 * max ΔBIC, or def.threshold), the verdict, a second effect by a forward step when the first
 * leaves a structured residual (def.second_effect) and, with >= 2 conditions, a
 * leave-one-condition-out check of the chosen effect. Deterministic for a given def. AD_ERR_STATE (no condition; run twice),
 * AD_ERR_NUMERIC, AD_ERR_NOMEM. */
ad_status ad_diagnosis_run(ad_diagnosis *d);

typedef struct ad_diagnosis_summary {
    ad_verdict verdict;
    int effect;                  /* EXPLAINED: the effect; AMBIGUOUS: the best ranked;
                                    else AD_EFFECT_NONE */
    int n_tied;                  /* AMBIGUOUS: candidates listed in tied[] (effect first) */
    int tied[AD_EFFECT_COUNT];
    double params[AD_EFFECT_MAX_PARAMS], ci_lo[AD_EFFECT_MAX_PARAMS], ci_hi[AD_EFFECT_MAX_PARAMS];
    int n_params;                /* of effect (0 for none) */
    int effect2;                 /* a second effect added by the forward step (fitted with
                                    the first held, then both refitted in turn; params then
                                    holds the first's refit); AD_EFFECT_NONE if none */
    int n_params2;
    double params2[AD_EFFECT_MAX_PARAMS], ci_lo2[AD_EFFECT_MAX_PARAMS], ci_hi2[AD_EFFECT_MAX_PARAMS];
    double delta_bic2;           /* BIC(first alone) − BIC(first + second) */
    unsigned skipped;            /* enabled effects not fitted (bit 1u << e): an R effect
                                    without a bank for every condition, tilt and bearing without
                                    the probe mass, a bound that cannot be resolved */
    double threshold;            /* ΔBIC an effect must exceed */
    double bootstrap_q95;        /* 95th percentile of max_k ΔBIC_k on null data (NaN when
                                    def.threshold was given) */
    int bootstrap_sets;          /* 0 when def.threshold was given */
    double strength_scale;       /* the null fit's s: the bond-strength factor with strength
                                    banks, else a force scale */
    double rms_before_N;         /* force_N RMS of rec − baseline over all conditions, N */
    double rms_null_N;           /* after the null fit (re-tuned baseline), N */
    double rms_after_N;          /* after the final model, N */
    double ljung_box_p;          /* whitened force residual of the final model, the smallest
                                    over the conditions × their number (Bonferroni); conditions
                                    with >= 2 seeds are not tested (their residual holds the
                                    realisation's smooth difference from the seeds' mean) */
    double max_segment_sigma;    /* largest |mean| / σ of its PELT segments */
    int residual_structured;     /* ljung_box_p < def or max_segment_sigma > def */
    int strength_banked;         /* every condition has a strength bank: s (here and in each
                                    candidate) is a bond-strength factor, not a force scale */
    int partial_effect;          /* UNEXPLAINED: an accepted candidate whose fit through its
                                    transform (or emulator) leaves the structure, for a DEM
                                    re-run to judge (ad_diagnosis_confirm); EXPLAINED after such
                                    a confirmation: the same effect; else AD_EFFECT_NONE */
    int confirmed_by_rerun;      /* EXPLAINED by ad_diagnosis_confirm: the DEM re-run at the
                                    fitted values left the residual unstructured */
    int refuted_by_rerun;        /* UNEXPLAINED by ad_diagnosis_confirm: the effect explained
                                    the recording through its transform or emulator, but its
                                    DEM re-run fits no better than the calibrated simulation
                                    (force RMS not below rms_before_N); partial_effect names it */
    int refuted_by_null_run;     /* by ad_diagnosis_judge_by_null_run: the model's DEM run with
                                    no effect at the effect's fitted strength fits the recording
                                    as well, within the threshold: the effect does not beat the
                                    re-tuning in DEM; the verdict NO_MISMATCH (that run's residual
                                    unstructured) or UNEXPLAINED, partial_effect the effect */
    double null_run_margin_bic;  /* ΔBIC of the effect's DEM re-runs less that of the null's
                                    runs at the same strength (NaN: not judged) */
    double rms_null_run_N;       /* force RMS of the null's DEM runs (NaN: not judged) */
    double null_run_strength;    /* the bond-strength factor of those runs: the effect's, or
                                    the null's searched in DEM (ad_diagnosis_strength_secant;
                                    NaN: not judged) */
    double residual_term_kappa;  /* with the emulator's term, where the term as estimated finds
                                    structure: the residual is read a second time with the
                                    term at the final model's strength and the amplitude the
                                    residual supports (maximum likelihood, a fraction in
                                    [0, 1]); structured only if both readings say so. The
                                    fraction where the second reading cleared it (the largest
                                    over such conditions), else NaN */
    int loco_conditions;         /* conditions held out (0: fewer than 2 conditions or none
                                    chosen) */
    double loco_rms_null_N;      /* held-out force RMS: re-tuned baseline fitted without it */
    double loco_rms_effect_N;    /* held-out force RMS: the effect fitted without it */
    char message[320];           /* one sentence: the verdict and why */
    char advice[320];            /* AMBIGUOUS / warnings: the measurement that would resolve */
    double at_rest_z;            /* by ad_diagnosis_check_at_rest: the largest |z| of the reading
                                    where the model carries no load, against the sensor's offset
                                    (level and trend; NaN: not checked); also by
                                    ad_diagnosis_judge_by_null_run where it reads the final model
                                    there (a null's run refuted at rest) */
    int refuted_at_rest;         /* by ad_diagnosis_check_at_rest: the sensor named, the reading
                                    at rest not its offset and noise; the verdict UNEXPLAINED,
                                    partial_effect the sensor */
    double null_at_rest_z;       /* by ad_diagnosis_judge_by_null_run: the null's runs' at_rest_z
                                    (ad_rescore; NaN: not judged, or not read) */
    int null_refuted_at_rest;    /* by ad_diagnosis_judge_by_null_run: the null's runs fit as
                                    well, but the reading at rest refutes them (null_at_rest_z
                                    beyond the limit) and not the final model: the effect stands */
} ad_diagnosis_summary;
ad_status ad_diagnosis_summary_get(const ad_diagnosis *d, ad_diagnosis_summary *out);

typedef struct ad_candidate {
    int effect;                  /* ad_effect; AD_EFFECT_NONE for the null */
    int n_params;
    double params[AD_EFFECT_MAX_PARAMS];  /* fitted, absolute units */
    double ci_lo[AD_EFFECT_MAX_PARAMS], ci_hi[AD_EFFECT_MAX_PARAMS]; /* 95 % Wald CI, mapped
                                    through the bounded transform */
    double strength_scale, strength_scale_sd;
    double chi2;                 /* Σ whitened residual² + prior term */
    double bic, delta_bic;       /* delta_bic = BIC(null) − BIC(candidate) */
    double max_corr;             /* largest |corr| of an effect parameter with s */
    double condition_number;     /* of the scaled Jacobian, 1/rcond */
    int identifiable;
    int ci_excludes_null;        /* some parameter's CI excludes its null value */
    int in_bounds;               /* estimates within the physical (not the fit) bounds */
    double feature_sigma;        /* largest feature shift vs the null fit, in σ */
    char feature[48];            /* that feature ("peak_N@cond0") */
    int accepted;
    double rms_after_N;          /* force RMS over all conditions after this candidate */
    char warning[320];           /* identifiability warning, naming the resolving channel */
} ad_candidate;
/* Candidates are the null (index 0) then each fitted effect in catalogue order. */
int ad_diagnosis_candidate_count(const ad_diagnosis *d);
ad_status ad_diagnosis_candidate_get(const ad_diagnosis *d, int index, ad_candidate *out);

/* One line of the mismatch map. */
typedef struct ad_mismatch {
    int condition;
    char channel[AD_RECORDING_NAME_MAX];
    ad_phase phase;
    char kind[40];       /* "peak_N", "stiffness_N_m", "peak_displacement_m", "peak_time_s",
                            "offset_before_contact", "onset_delay_s", "anchor_asymmetry",
                            "residual_segment", "depth_trend_peak" */
    double delta;        /* recorded − simulated, in the feature's unit */
    double sigma;        /* its standard error */
    double size_sigma;   /* delta / sigma */
    double t_start_s, t_end_s; /* where on the curve (time) */
} ad_mismatch;
size_t ad_diagnosis_map_count(const ad_diagnosis *d);
ad_status ad_diagnosis_map_get(const ad_diagnosis *d, size_t index, ad_mismatch *out);

/* Noise model of one channel of a condition: sigma (N or m) and rho of its AR(1) term (the
 * sensor's noise and the seeds' scatter, which is included in sigma, and given apart as
 * seed_sigma); the emulator's term, where there is one, is apart (ad_diagnosis_emulator_noise).
 * AD_ERR_INVALID if the channel is not used. */
ad_status ad_diagnosis_noise(const ad_diagnosis *d, int condition, const char *channel,
                             double *sigma, double *rho, double *seed_sigma);
/* The second term of that noise model, the strength emulator's realisation error (a condition
 * with a strength bank that has a run on each side of 1, def.emulator_noise on): loo_rms, the
 * RMS over the grid of the bank's leave-one-out prediction error (N or m); sd, the RMS over the
 * grid of the term's sd at the re-tuned strength (after ad_diagnosis_run; before it, at 1,
 * where it is 0); rho, its lag-1 coefficient. All three 0 where the condition has no such
 * term. AD_ERR_INVALID if the channel is not used. */
ad_status ad_diagnosis_emulator_noise(const ad_diagnosis *d, int condition, const char *channel,
                                      double *loo_rms, double *sd, double *rho);
/* What the null leaves beyond the sensor's noise on one channel of a condition (after
 * ad_diagnosis_run): excess_rms = sqrt(max(0, mean_i r_i² − σ²)), r the residual of the
 * re-tuned null, σ the channel's first noise term (ad_diagnosis_noise); term_rms the
 * emulator term's RMS at the re-tuned strength (the sd of ad_diagnosis_emulator_noise). On a
 * held-out DEM lab without effects the excess is the emulator's realisation error itself,
 * so excess_rms / term_rms measures def.emulator_noise_scale (pool the channels as
 * sqrt(Σ excess² / Σ term²)). AD_ERR_STATE before the run, AD_ERR_INVALID (an unused
 * channel), AD_ERR_NULL. */
ad_status ad_diagnosis_null_excess(const ad_diagnosis *d, int condition, const char *channel,
                                   double *excess_rms, double *term_rms);
/* Force RMS of one phase of a condition before (rec − baseline) and after the final model;
 * NaN for an empty phase. */
ad_status ad_diagnosis_phase_rms(const ad_diagnosis *d, int condition, int phase,
                                 double *before_N, double *after_N);

/* Re-scores a candidate on real DEM re-runs at its fitted values (the simulator with the
 * effect switched on: ad_rig_set_effect): runs[i] replaces the emulator or the transform for
 * condition i (n = the condition count); the re-tuned strength scale is fitted again. Fills
 * the delta_bic against the null and rms_after_N on the re-runs, which ad_diagnosis_write
 * reports too. AD_ERR_STATE before run; AD_ERR_INVALID (n, a missing column, an unfitted
 * effect). */
typedef struct ad_rescore {
    int effect;
    double chi2, delta_bic;
    double strength_scale;
    double rms_emulator_N;   /* the candidate's force RMS through the emulator */
    double rms_rerun_N;      /* on the re-runs */
    double rms_null_N;       /* the re-tuned baseline */
    double ljung_box_p;      /* the re-runs' residual structure, read as the summary's is */
    double max_segment_sigma;
    int residual_structured;
    double at_rest_z;        /* by ad_diagnosis_rescore_null: the largest |z| of the reading
                                less the null's runs where those runs and the diagnosis's
                                final curves carry no load (level and trend, as
                                ad_diagnosis_check_at_rest reads them; NaN: fewer than 8 such
                                points, or not a null's re-score) */
    double at_rest_level_N;  /* that condition's level there, N (NaN as at_rest_z) */
} ad_rescore;
ad_status ad_diagnosis_rescore(ad_diagnosis *d, int effect, const ad_recording *const *runs,
                               int n, ad_rescore *out);
/* The same for re-runs made with the bonds' strengths × strength (the candidate's fitted
 * strength_scale, say: a DEM run at every fitted value): the strength is fitted again from
 * there, the strength bank's change from that strength carried on top. strength must lie
 * within the strength banks' span, and be 1 if a condition has no strength bank
 * (AD_ERR_INVALID). ad_diagnosis_rescore is this at 1. */
ad_status ad_diagnosis_rescore_at(ad_diagnosis *d, int effect, const ad_recording *const *runs,
                                  int n, double strength, ad_rescore *out);

/* The DEM re-run as the judge. A transform (or an emulator) is a fast approximation of the
 * simulator's option; runs[i] are DEM runs with the effect at its fitted values, their bonds
 * × strength (the candidate's strength_scale with strength banks, else 1), re-scored as by
 * ad_diagnosis_rescore_at. Two verdicts are judged:
 * - EXPLAINED (not by an earlier confirmation): the fit must improve in DEM too. If the
 *   re-runs' force RMS is not below rms_before_N (the calibrated simulation's), the verdict
 *   becomes UNEXPLAINED (refuted_by_rerun, partial_effect the effect); the curves stay the
 *   fit's either way.
 * - UNEXPLAINED with a partial_effect (accepted, but its fit leaves a structured residual):
 *   if the re-runs' residual is unstructured, they beat the re-tuned baseline by the
 *   threshold and improve on rms_before_N, the verdict becomes EXPLAINED (confirmed_by_rerun,
 *   the final curves the re-runs'); otherwise it stays UNEXPLAINED.
 * The instrument's effects (sensor, delay) are exact transforms, but on the baseline the
 * structure they leave may be the strength emulator's realisation error: their runs are then
 * the null's DEM runs at the fitted strength read through the fitted instrument (the rig
 * side does so with its null's judge). AD_ERR_STATE before run, for any other verdict, or
 * once judged (confirmed or refuted, by a re-run, at rest or by the null's run);
 * AD_ERR_INVALID as ad_diagnosis_rescore. */
ad_status ad_diagnosis_confirm(ad_diagnosis *d, const ad_recording *const *runs, int n,
                               double strength, ad_rescore *out);

/* The null's DEM run as the judge of the chosen effect: "an effect counts only if it beats
 * re-tuning the calibrated parameters" taken in DEM. runs[i] are the model's DEM runs with no
 * effect, bonds × strength (the strength the effect's re-runs were made at, or the null's own
 * searched in DEM: ad_diagnosis_strength_secant), re-scored as the null (its strength fitted
 * again from there; ad_diagnosis_rescore_null). Called after the effect's own re-runs were
 * scored (ad_diagnosis_confirm or ad_diagnosis_rescore_at) on an EXPLAINED or AMBIGUOUS
 * verdict: the effect stands only if its re-runs' ΔBIC exceeds the null runs' by the
 * threshold. An emulator mixes the bank's runs between its nodes; where a bonded bed's break
 * sequence changes between them (cast 1: peak 74 N at 1, 96 N at 1.065), a null recording
 * leaves a residual that an effect's emulated curve absorbs, while the effect's DEM re-run at
 * the fitted strength fits only because the strength is right — the null's run there fits as
 * well. Otherwise the verdict becomes NO_MISMATCH if the null runs leave the residual
 * unstructured (re-tuning explains it), else UNEXPLAINED with the effect as partial_effect;
 * refuted_by_null_run is set and the curves stay the fit's.
 * The reading at rest judges the judge (at_rest_z > 0; 0: not): where the model carries no
 * load the null's runs predict their own reading, nil, and the sensor its offset. A null's
 * run that fits as well by the likelihood but whose at_rest_z (ad_rescore) exceeds at_rest_z
 * is contradicted where the recording shows the instrument alone: it refutes nothing if the
 * final model stands there (its own |z| at rest, read as ad_diagnosis_check_at_rest reads it,
 * within at_rest_z; null_refuted_at_rest), and if neither stands the verdict is UNEXPLAINED,
 * never NO_MISMATCH. The force channel's noise is strongly correlated (ρ ≈ 0.95 at test
 * scale): whitened, a constant level keeps 5 % of itself per sample, so the likelihood
 * hardly sees an offset of 3 N that the reading at rest shows at 80 standard errors (the
 * session-21 proof's seed 4, case 48; docs/diagnosis.md §6). *out (may be NULL) is the null
 * runs' re-score; the diagnosis keeps the effect's. AD_ERR_STATE before run, without a
 * re-score of the effect, for any other verdict, or once judged; AD_ERR_INVALID as
 * ad_diagnosis_rescore, and for at_rest_z not 0 nor in [1, 1000] (checked before the state). */
ad_status ad_diagnosis_judge_by_null_run(ad_diagnosis *d, const ad_recording *const *runs, int n,
                                         double strength, double at_rest_z, ad_rescore *out);

/* The sensor's own signature as the judge of a verdict naming it (catalogue: "the offset
 * shows before contact"). A sensor reads g F + F0: where the model's force is nil (within 1 %
 * of its peak, and so at the two grid points on either side: before contact, after the
 * anchors are out) the reading is its offset F0 and the noise alone, whatever the gain and
 * the strength. On each condition with at least 8 such points, the residual of the final
 * model there (the reading less the fitted sensor) is fitted by a level and a trend in time
 * (gsl_fit_linear), their standard errors inflated for the AR(1) correlation of its scatter
 * (ρ from the lag-1 products, at most 0.9), the level's by the fitted offset's own sd too
 * (its 95 % interval's half width / 1.96: two estimates of one offset); z_level and z_trend
 * are the level and the slope over them. If the largest |z| over the conditions exceeds z_limit, a verdict EXPLAINED or
 * AMBIGUOUS that names the sensor (first or second) becomes UNEXPLAINED, the sensor as its
 * partial_effect (refuted_at_rest; the curves stay the fit's): a reading that drifts at rest
 * (a load cell's creep recovering after the pull) or sits away from the offset is physics
 * the sensor does not hold. On the session-21 proof's labs (test scale, seeds 2-4) the 22
 * cases with a true offset checked reach |z| 1.8 in their level and 3.3 in their trend, the
 * creep named the sensor 14.9 (its trend): the rig side's default z_limit is 4
 * (ad_rig_diagnosis_def.at_rest_z; docs/diagnosis.md §6).
 * Nothing is checked (out->checked 0, the summary left alone) for a verdict not naming the
 * sensor or without 8 points at rest. Call it before the DEM re-runs (it reads the fit's final
 * curves). AD_ERR_STATE before run; AD_ERR_INVALID for z_limit not > 0 and finite. */
typedef struct ad_at_rest {
    int checked;                 /* 1: a verdict naming the sensor, a condition with 8 points */
    int condition;               /* the condition of the largest |z| (-1: none) */
    size_t n_at_rest;            /* its points at rest */
    double level_N;              /* its residual's level there (the reading less the fit), N */
    double z_level, z_trend;     /* the level and the trend over their standard errors */
    double z;                    /* max(|z_level|, |z_trend|) there: the largest over conditions */
} ad_at_rest;
ad_status ad_diagnosis_check_at_rest(ad_diagnosis *d, double z_limit, ad_at_rest *out);

/* The null's re-score on the model's DEM runs with no effect, bonds × strength, as
 * ad_diagnosis_judge_by_null_run reads them (the strength fitted again from there): delta_bic
 * against the emulated null, rms_rerun_N, the residual's structure. The diagnosis's own
 * re-score, verdict and curves are left as they were. AD_ERR_STATE before run; AD_ERR_INVALID
 * as ad_diagnosis_rescore. */
ad_status ad_diagnosis_rescore_null(ad_diagnosis *d, const ad_recording *const *runs, int n, double strength,
                                    ad_rescore *out);

/* The null's strength searched in DEM: runs_a[i], runs_b[i] are the model's DEM runs of
 * condition i with no effect, bonds × sa and × sb (distinct, within the strength banks'
 * span). Along the secant F(s) ≈ A + (s − sa)/(sb − sa) (B − A), on each condition's grid,
 * the force channel weighted by 1/σ² of its noise, the least-squares s has a closed form;
 * out->strength is it, clamped to the span (clamped set). chi2_a, chi2_b: Σ ((y − A)/σ)² and
 * Σ ((y − B)/σ)², to keep the better set; strength_sd the step's standard error. A bonded bed's curve is smooth in the strength at a
 * fixed packing, so a step or two finds the strength a null recording was made at, which the
 * strength bank's emulator may miss (docs/diagnosis.md §6). AD_ERR_STATE before run or
 * without strength banks; AD_ERR_INVALID for n, the strengths, a run without time_s and
 * force_N, or two runs with the same curve. */
typedef struct ad_strength_step {
    double strength;
    int clamped;
    double chi2_a, chi2_b;
    double strength_sd;  /* its standard error, |sb − sa| / √(Σ Δ²/σ²) (white noise): above
                            |sb − sa| the two runs differ by less than the noise resolves */
} ad_strength_step;
ad_status ad_diagnosis_strength_secant(ad_diagnosis *d, const ad_recording *const *runs_a, double sa,
                                       const ad_recording *const *runs_b, double sb, int n,
                                       ad_strength_step *out);

/* The size of effect at params (absolute, ad_effect_param_info order) on the conditions added
 * so far: the largest shift of a feature (peak, its time and displacement, stiffness, onset,
 * residual level, offset before contact, anchor asymmetry) of the transformed (or emulated)
 * baseline against the baseline, in units of the feature's σ from the recordings' noise model;
 * *feature (cap bytes, may be NULL) names it ("peak_N@depth_10"). The detection floor of the
 * proof protocol is the strength where this reaches 2. Needs no run. AD_ERR_STATE (no
 * condition), AD_ERR_INVALID (an unknown effect, tilt or bearing without the probe mass, an R
 * effect without a bank), AD_ERR_NULL. */
ad_status ad_diagnosis_effect_shift(ad_diagnosis *d, int effect, const double *params, double *shift_sigma,
                                    char *feature, size_t cap);

/* Writes into dir (created if missing): diagnosis.md (noise model, mismatch map, candidate
 * table with ΔBIC and parameters ± CI, verdict, warnings, per-phase RMS, leave-one-out, the
 * re-score), per condition <name>_curves.csv (time_s, recorded, baseline, null fit, final
 * model and residual of force_N) and, if gnuplot is on PATH, <name>_overlay.png and
 * <name>_residual.png (ad_plot_csv). AD_ERR_STATE before run, AD_ERR_IO, AD_ERR_NULL. */
ad_status ad_diagnosis_write(const ad_diagnosis *d, const char *dir);

/* ---- scoring a proof run: truth label against verdict ---- */
typedef struct ad_score ad_score;
ad_status ad_score_create(ad_score **out);
void ad_score_destroy(ad_score *s); /* accepts NULL */
/* Adds one case. truth: an ad_effect, AD_EFFECT_NONE (null data) or AD_EFFECT_OUT_OF_CATALOGUE;
 * strength: planted strength / detection floor (ignored for none and out-of-catalogue);
 * verdict and named effect from the diagnosis summary; n_params true values and estimates
 * with CIs (may be NULL when n_params = 0; used when the named effect is the truth). */
ad_status ad_score_add(ad_score *s, int truth, double strength, ad_verdict verdict, int effect,
                       int n_params, const double *true_params, const double *null_params,
                       const double *est, const double *ci_lo, const double *ci_hi);
typedef struct ad_score_result {
    size_t cases;
    size_t confusion[AD_EFFECT_COUNT + 2][AD_EFFECT_COUNT + 4]; /* rows: truth (none, E0..,
                        out_of_catalogue); columns: verdict (no_mismatch, explained as E0..,
                        ambiguous, unexplained, explained as none) */
    double attribution_at_2x_floor_pct;  /* EXPLAINED as the truth, strength >= 2 */
    size_t attribution_cases;
    double null_false_positive_pct;      /* null cases EXPLAINED or AMBIGUOUS */
    double null_fp_ci_lo_pct, null_fp_ci_hi_pct; /* Clopper–Pearson 95 % */
    size_t null_cases;
    double misattribution_pct;           /* in-catalogue EXPLAINED as another effect */
    double out_of_catalogue_flagged_pct; /* UNEXPLAINED or AMBIGUOUS */
    size_t out_of_catalogue_cases;
    double median_param_error_pct;       /* 100 |est − true| / |true − null|, correct ones */
    double ci_coverage_pct;              /* CIs covering the truth, correct ones */
    size_t param_cases;
} ad_score_result;
ad_status ad_score_result_get(const ad_score *s, ad_score_result *out);
/* The headline as `key: value` lines (attribution_at_2x_floor_pct, null_false_positive_pct,
 * null_false_positive_ci95_pct, out_of_catalogue_flagged_pct, misattribution_pct,
 * median_param_error_pct, ci_coverage_pct, cases) into buf (cap bytes, NUL-terminated).
 * AD_ERR_CAPACITY if it does not fit. NaN where a class has no case. */
ad_status ad_score_format(const ad_score *s, char *buf, size_t cap);

#ifdef __cplusplus
}
#endif
#endif
