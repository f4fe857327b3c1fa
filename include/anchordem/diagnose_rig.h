/* libanchordem — the diagnosis on the validation rig: the catalogue's effects as simulator
 * options, the DEM runs a diagnosis of rig recordings needs (baseline seeds, the banks of
 * the effects that change the granular mechanics, a final run at the fitted values), and
 * the proof on recordings with planted, concealed effects (docs/diagnosis.md §6–§7).
 *
 * The statistics (ad_diagnosis, diagnose.h) never see a simulator; this side never fits.
 * The proof's generator plants an effect by switching the simulator option on and running
 * the full DEM; the diagnosis fits the effect by its own transform of a baseline curve or
 * through an emulator over the bank — two code paths, so no "inverse crime".
 *
 * Copyright (C) 2026 the libanchordem authors. GPL-3.0-or-later. */
#ifndef ANCHORDEM_DIAGNOSE_RIG_H
#define ANCHORDEM_DIAGNOSE_RIG_H

#include <stdio.h>

#include "diagnose.h"
#include "validate.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Switches a catalogue effect on in the rig simulator with its parameters (absolute values in
 * ad_effect_param_info order):
 *   sensor             sensor->offset_N, sensor->gain
 *   delay              sensor->delay_s
 *   rope               rope_stiffness_N_m × stiffness_factor, rope_slack_m = slack_m;
 *                      max_time_s ÷ stiffness_factor (below 1) + slack_m/rope_speed_m_s, so
 *                      that the pull reaches the states the model's does
 *   anchor_compliance  compliant anchor mounts: translational stiffness k = 1/(2 c) per
 *                      anchor (two anchors in parallel give the probe the series compliance
 *                      c), damped at 0.3 of critical for the probe's body on the two mounts
 *                      (c = 0.3 sqrt(2 k m_body) each); the rotations left as they are
 *   bearing            bearing_coulomb, bearing_viscous_N_s_m
 *   tilt               tilt_deg
 *   rate               the bond damping ratio × damping_factor
 *   clearance          bed.clearance_m (a drilled-hole gap)
 *   site_strength      bed.site_strength_factor[1] (anchor 2's site) = anchor2_factor
 *   anchor_bending     each anchor's rotational stiffness 1/rot_compliance_rad_N_m about
 *                      its root (0: rigid), damped at 0.3 of critical for the rod about its
 *                      root, 0.6 sqrt(k_r I), I = m (L²/3 + r²/4); the translation left as
 *                      it is; max_time_s × (1 + rope_stiffness_N_m c L_a²/2), L_a = stickout
 *                      + depth/2, so that the pull passes the peak
 * sensor may be NULL unless the effect is sensor or delay. Parameters out of the effect's
 * physical range (a gain <= 0, a negative slack, ...) are AD_ERR_INVALID, naming them. */
ad_status ad_rig_set_effect(ad_rig_def *rig, ad_sensor_def *sensor, int effect, const double *params);

/* Progress lines ("what is being simulated") for long runs; may be NULL. */
typedef void (*ad_log_fn)(const char *line, void *user);

typedef struct ad_rig_diagnosis_def {
    ad_diagnosis_def diagnosis;  /* the statistics; default ad_diagnosis_def_default() */
    int seeds;                   /* baseline packing seeds per condition, 1..16 (>= 2 gives the
                                    realisation scatter); default 3 */
    unsigned long first_seed;    /* seeds first_seed, first_seed + 1, ...; default 1 */
    int bank_runs;               /* DEM runs per R effect and condition, 2..8; default 3 */
    int strength_runs;           /* DEM runs per packing seed at perturbed bond strengths (the
                                    null re-tunes the calibrated strength through them,
                                    ad_diagnosis_add_strength_bank), 0..8; 0: the null
                                    re-tunes by a force scale; default 4: factors exp(±1.25 sd)
                                    and exp(±2.5 sd), sd = strength_prior_sd (2: the outer pair
                                    alone; nodes that far apart left the emulator's realisation
                                    error large between them, docs/diagnosis.md §13) */
    int final_run;               /* 1 (default): a real DEM run at the fitted values of the
                                    chosen effect, and the fit re-scored on it (an instrument's
                                    partial effect too, with null_run: the null's run at the
                                    fitted strength read through it; session 22) */
    int rope_bank;               /* 1: the rope's stiffness emulated over a bank of DEM runs
                                    (ad_rig_rope_bank_runs per seed; docs/diagnosis.md §3);
                                    0 (default): through its transform alone. Off by default
                                    until the proof's floors are measured with it: on the
                                    session-14 labs it names 9 ropes of 26 against 4, but on
                                    two of the three pilots it does not accept a rope 0.09 as
                                    stiff (docs/diagnosis.md §13, session 15) */
    int threads;                 /* OpenMP threads per DEM run (0: all) */
    ad_log_fn log;
    void *user;
    int null_run;                /* 1 (default): with final_run and strength banks, the model
                                    is run in DEM without the effect too, at the effect's fitted
                                    strength (and at the null's own: null_strength_runs), and an explained or ambiguous effect stands only if
                                    its own run beats that one by the threshold
                                    (ad_diagnosis_judge_by_null_run; the instrument's effects are
                                    then read off that run, not the baseline); 0: not (the
                                    behaviour until 2026-12-24, session 19). Last in the struct:
                                    the proof's floors, whose pilots make no final run, hash the
                                    fields before it alone */
    int null_strength_runs;      /* 0..8 (default 2): where the effect stands against the null's
                                    run at its strength, the null's strength is searched in DEM
                                    by up to this many more runs per condition, secant steps
                                    from the effect's strength toward the null's own fitted one
                                    (ad_diagnosis_strength_secant); the best runs judge. 0: the
                                    effect's strength alone (session 19). After null_run, also
                                    outside the floors' hash */
    double at_rest_z;            /* 0 or in [1, 1000] (default 4): a verdict naming the sensor
                                    is judged by the reading where the model carries no load
                                    (ad_diagnosis_check_at_rest) before any DEM re-run, and the
                                    null's run is judged there before it refutes an effect
                                    (ad_diagnosis_judge_by_null_run; session 22); 0: neither
                                    (session 20). Outside the floors' hash too */
} ad_rig_diagnosis_def;
ad_rig_diagnosis_def ad_rig_diagnosis_def_default(void);

/* The model's bank for one condition: the baseline runs at the calibrated parameters
 * (def->seeds packing seeds) and, for every R effect enabled in def->diagnosis.effects,
 * def->bank_runs runs at values spread over the effect's bounds (the null value left out:
 * the baseline stands for it). Owned by the caller: ad_rig_bank_free. */
typedef struct ad_rig_bank {
    int seeds;
    ad_recording *baseline[16];
    /* the R effects' bank, on every seed as the rope's and the strength's are, so that a lab
       of a model's cast is compared with its own cast's runs (the test-scale rig's response to
       a joint of 830 N m/rad: a peak 1.08, 1.03 and 2.06 times the rigid one on casts 1, 2
       and 3; docs/diagnosis.md §13): runs[e] per seed at the values ad_rig_bank_values gives */
    int runs[AD_EFFECT_COUNT];               /* 0 for T effects and disabled ones */
    double value[AD_EFFECT_COUNT][8];
    ad_recording *run[AD_EFFECT_COUNT][16][8]; /* [effect][seed][value] */
    int strength_runs;                       /* per seed; 0 if none */
    double strength_value[8];                /* the bond-strength factors */
    ad_recording *strength_run[16][8];       /* [seed][value] */
    /* the rope's bank (ad_effect_banked: a T effect whose stiffness is emulated over DEM
       runs), on every seed so that a lab of a model's cast is compared with its own cast's
       runs: ad_rig_rope_bank_runs per seed at the stiffness factors ad_rig_bank_values gives,
       slack 0; 0 runs when the rope is not enabled */
    int rope_runs;
    double rope_value[8];
    ad_recording *rope_run[16][8];           /* [seed][value] */
} ad_rig_bank;
/* The rope's runs per seed: 2 bank_runs, at most 8 (its bank spans a factor 20 in stiffness,
 * and a softer rope changes the curve's shape along all of it: nodes 0.5 apart in ln f at the
 * default 3); 0 without def->rope_bank or with the rope not in def->diagnosis.effects. */
int ad_rig_rope_bank_runs(const ad_rig_diagnosis_def *def);
ad_status ad_rig_bank_make(const ad_rig_diagnosis_def *def, const ad_rig_def *rig, ad_rig_bank *out);
void ad_rig_bank_free(ad_rig_bank *bank);
/* Simulates the n rig defs (ad_rig_simulate) into out[0..n): on min(threads, n) of
 * def->threads threads, each run with the threads left over (rigs[i].threads is set so);
 * what[i] is logged (def->log) as run i starts. The results do not depend on the thread
 * count. On failure the message names the run. */
ad_status ad_rig_simulate_many(const ad_rig_diagnosis_def *def, ad_rig_def *rigs, const char *const *what,
                               int n, ad_recording **out);

/* The strength part of a bank alone (bank->baseline and the R runs left as they are):
 * def->strength_runs runs per seed at the factors ad_rig_strength_values gives for
 * def->diagnosis.strength_prior_sd, the critical normal and shear stresses of the bonds
 * scaled. */
ad_status ad_rig_strength_bank_make(const ad_rig_diagnosis_def *def, const ad_rig_def *rig, ad_rig_bank *bank);
/* The rope part of a bank alone (the rest left as it is): ad_rig_rope_bank_runs runs per
 * seed, at the stiffness factors ad_rig_bank_values gives for the rope, slack 0; none when the
 * rope is not enabled in def->diagnosis.effects. */
ad_status ad_rig_rope_bank_make(const ad_rig_diagnosis_def *def, const ad_rig_def *rig, ad_rig_bank *bank);
/* The strength bank's factors: k points evenly spaced in ln(factor) over ±2.5 sd from k + 1
 * candidates, the one nearest 1 left out (the baseline stands for it); k in 1..8. */
ad_status ad_rig_strength_values(double sd, int k, double *factors);

/* The bank's values for an R effect: k points evenly spaced over its bounds (on a log scale
 * for a factor) from k + 1 candidates, the one nearest the null value left out. For an effect
 * absent at zero, its lower bound (the bending's compliance, the clearance): k points
 * geometric from 1/16 of the upper bound up to it (hi/16, hi/4, hi at k = 3). For the rope
 * (its stiffness factor): k points evenly in ln f from the soft bound 0.05 up to the null 1
 * left out, the soft side only (a rig adds compliance in series; it does not stiffen the
 * rope). */
ad_status ad_rig_bank_values(int effect, int k, double *values);

/* Diagnoses n recorded rig tests: rigs[i] is the model of test i (ad_rig_def_init with the
 * recording's depth, the calibrated material), banks[i] its bank (ad_rig_bank_make). Adds
 * each as a condition, runs the diagnosis and, with def->final_run and a chosen effect,
 * simulates every condition again with the effect switched on at its fitted values and
 * re-scores on those runs (final may be NULL; final->effect is AD_EFFECT_NONE when there was
 * nothing to re-run). An UNEXPLAINED verdict with a simulator option as its partial_effect
 * (accepted, its transform leaving structure) is re-run the same way and judged by
 * ad_diagnosis_confirm: it may become EXPLAINED on the DEM run. Writes diagnosis.md and its curves into out_dir when not NULL. The
 * caller destroys *out. */
ad_status ad_rig_diagnose(const ad_rig_diagnosis_def *def, const ad_rig_def *rigs,
                          const ad_rig_bank *banks, const ad_recording *const *recordings,
                          const char *const *names, int n, const char *out_dir,
                          ad_diagnosis **out, ad_rescore *final);

/* ---- the proof: planted, concealed effects ---- */
#define AD_RIG_PROOF_MAX_PILOTS 8
typedef struct ad_rig_proof_def {
    ad_rig_diagnosis_def diagnose; /* the model side and the statistics */
    ad_scale scale;                /* default test */
    double depth_m;                /* the proof's condition; default 0.01 */
    int cases;                     /* 4..1000; default 40 */
    unsigned long seed;            /* case generator (gsl_rng_mt19937); default 1 */
    double null_fraction;          /* of the cases; default 0.25 */
    double pair_fraction;          /* two effects at once; default 0.10 */
    double outside_fraction;       /* stick-slip, creep or clipping; default 0.15 */
    double strength_lo, strength_hi; /* planted strength / detection floor, drawn
                                      log-uniformly; default 0.3 and 3 */
    double theta_sd;               /* the lab's bond strength differs from the calibration
                                      by a factor exp(N(0, theta_sd)); default: the
                                      diagnosis's strength_prior_sd */
    ad_sensor_def sensor;          /* the lab's sensor: noise 0.2 N with AR(1) 0.3, 5 kHz */
    /* the labs' casts: 0 (default) = each its own packing seed, lab_seed0 + case (never one
       of the model's); 1 = drawn in turn from the model's seeds (a lab whose cast is one of
       the model's realisations: the realisation scatter is then what the model's seeds say
       it is, and the proof measures the diagnosis rather than the scatter between casts) */
    int lab_casts_from_model;
    unsigned long lab_seed0;       /* default 1000 */
    /* the model's rig: NULL (default) = ad_rig_def_init(scale, soil, depth_m); else this def
       is the model (its own scale, soil and depth; scale and depth_m above and the soil
       argument of ad_rig_prove are then not used, and soil may be NULL), e.g. a smaller or
       shorter rig than a scale's. Its bytes (pointers and threads cleared) enter the key
       under which a stopped proof's bank and labs are kept, so a resumed proof must be given
       the same def. */
    const ad_rig_def *model;
    /* Spreading the labs over processes (examples/diagnose over MPI ranks, docs/cluster.md),
       all on one out_dir: stop_after_bank = 1 returns once the model's bank is kept and
       answers.csv written (the report holds the floors and the answers' hash). Then with
       lab_share_count = K > 1 each process runs the missing labs of the cases i with
       i mod K = lab_share_index only, and returns once their case files are written, before
       any diagnosis; it reads the kept bank back (AD_ERR_STATE if there is none: it never
       makes one, so that K processes do not write it at once) and writes no file another
       share writes. A proof then started with the default (0, 0) finds every lab kept and
       diagnoses. Defaults 0: the whole proof. */
    int stop_after_bank;
    int lab_share_index, lab_share_count;
    /* 1: before the floors, the strength emulator's noise term is calibrated on the pilot
       casts, held-out DEM labs without effects: each diagnosed as a null, what its residual
       leaves beyond the sensor's noise against the term at its re-tuned strength
       (ad_diagnosis_null_excess, pooled over the force channels); the median of the pilots'
       ratios sets diagnose.diagnosis.emulator_noise_scale for the floors and every case
       (raised only: never below the def's); 0: the def's scale as given. On by default since
       2026-12-23: on the test-scale rig (three pilots, scale 2.91, features counted only
       where the recording bears them out) over 120 cases it gave no null false positive
       against 2 of 30 uncalibrated (one of them a site strength explained on a null), one
       misattribution (a slack below its floor taken for a delay) against none, and seven
       effects a floor against five (docs/diagnosis.md §13). The
       report's emulator_noise_scale is then the scale to diagnose a user's recordings with
       (diagnose.diagnosis.emulator_noise_scale, examples/diagnose --noise-scale). */
    int calibrate_emulator_noise;
    /* pilot casts the floors are measured on, 1..AD_RIG_PROOF_MAX_PILOTS (default 3): pilot j
       is a DEM lab without effects on the model's seed j mod seeds (lab_casts_from_model;
       else a seed no case uses), its bonds exp(+θ_sd) stronger for even j and exp(−θ_sd)
       for odd j. A parameter's floor is the median over the pilots (docs/diagnosis.md §12.2);
       with 1, the single pilot of the proofs before 2026-12-23. The emulator noise's
       calibration takes the median of the pilots' ratios. */
    int floor_pilots;
    /* 1 (the default since 2026-12-24): the simulator options' floors (rope, anchor
       compliance, bearing, tilt, and since session 17 the R effects: rate, clearance, site
       strength, bending) measured on pilots made by DEM, as the labs are: at each
       step of the floor search the pilot cast is run again with the option switched on
       (ad_rig_set_effect); 0 applies the catalogue's transform to it (an R effect: the
       emulator over the pilot's cast's bank runs), the fitter's own model, which put the rope
       stiffness's floor 30 times too low (docs/diagnosis.md §12.2, §13).
       One DEM run per step, about 12 per parameter and pilot, the pilots side by side on
       diagnose.threads; the floors are kept with the bank (bank/floors.txt) and read back
       by any proof with the same bank, pilots and settings. */
    int floor_dem;
    /* 1 (the default since 2026-12-24, session 18): a step of the floor search counts as a
       detection when the pilot's diagnosis names the effect (verdict explained as it: accepted
       and its residual unstructured), the same verdict a case is scored on; 0: when the
       effect's candidate is accepted (ΔBIC beyond the threshold, interval excluding the null,
       a feature moved), whatever the verdict. On the test-scale rig the clearance was accepted
       at 17 µm, but its cases at 2× that were named 1 time in 7: the cast's own response to a
       small change of the bed was accepted as the effect, and left the residual structured
       (docs/diagnosis.md §13). A named floor is never below the accepted one (named implies
       accepted at every step of the same bisection). */
    int floor_named;
} ad_rig_proof_def;
ad_rig_proof_def ad_rig_proof_def_default(void);

typedef struct ad_rig_proof_report {
    ad_score_result score;
    /* detection floor of each effect parameter: the smallest distance from its null value
       (on a log scale for a factor: |ln(p / null)|) at which the selection names it (with
       floor_named: explained as it; else accepts it: ΔBIC over the re-tuned null beyond the
       threshold, interval excluding the null, a feature moved) in a pilot (a pilot cast with
       the effect, read through the proof's sensor, diagnosed as a case is with that effect the
       only candidate at that pilot's bootstrap threshold), the median over the pilots
       (below); NaN when there is none (not planted then) */
    double floor[AD_EFFECT_COUNT][AD_EFFECT_MAX_PARAMS];
    /* each pilot's own: the distance, INFINITY when not named (accepted) within the bounds,
       NaN when the pilot's null is already taken for the effect (at 1e-4 of the bound) or an
       R effect's floor is not resolved by its bank. floor is the median of the pilots that
       are not NaN (the upper median of an even count; INFINITY counts as the largest), given
       that they are at least half of the pilots and the median is finite */
    double floor_pilot[AD_RIG_PROOF_MAX_PILOTS][AD_EFFECT_COUNT][AD_EFFECT_MAX_PARAMS];
    int floor_pilots;                /* pilots measured */
    double pilot_strength[AD_RIG_PROOF_MAX_PILOTS]; /* each pilot cast's bond factor */
    unsigned long pilot_seed[AD_RIG_PROOF_MAX_PILOTS]; /* and packing seed */
    double pilot_threshold[AD_RIG_PROOF_MAX_PILOTS]; /* each pilot's bootstrap threshold */
    double floor_threshold;          /* their median (ΔBIC) */
    /* the largest distance from the null value a parameter is planted at (the floors' search
       span: 0.8 of the catalogue's bound, an R effect's bank end): a case's strength is drawn
       in [strength_lo, strength_hi] × floor but capped there, so that no lab is made with a
       parameter the catalogue's bounds exclude (a gain of 1.33 against a bound of 1.25 cannot
       be explained by construction); NaN where there is no floor */
    double plant_max[AD_EFFECT_COUNT][AD_EFFECT_MAX_PARAMS];
    double emulator_noise_scale;     /* the scale the floors and the cases were diagnosed with */
    double pilot_excess_N, pilot_term_N; /* the median pilot's (by their ratio) null residual
                                        beyond the sensor and the emulator's term at its
                                        re-tuned strength, pooled RMS over the force channels,
                                        before the calibration (0 without a term) */
    double pilot_excess_each_N[AD_RIG_PROOF_MAX_PILOTS], pilot_term_each_N[AD_RIG_PROOF_MAX_PILOTS];
                                     /* each pilot's */
    int pair_cases, pair_one_named;  /* two-effect mixtures, and those explained by one of
                                        the two */
    int confirmed_by_rerun;          /* cases explained by their DEM re-run where the
                                        transform left structure (ad_diagnosis_confirm) */
    int refuted_by_rerun;            /* cases whose explanation the DEM re-run did not bear
                                        out (no better than the calibrated simulation) */
    int refuted_by_null_run;         /* cases whose named effect the model's DEM run without it,
                                        at the same strength, fitted as well (the null's judge) */
    int refuted_at_rest;             /* cases whose named sensor the reading at rest refuted
                                        (ad_diagnosis_check_at_rest) */
    int null_refuted_at_rest;        /* cases whose null's run the reading at rest overruled: it
                                        fit as well, and refuted nothing (session 22) */
    double rms_before_median_N, rms_after_median_N; /* over the explained cases */
    double seconds;                  /* wall time of the whole proof */
    char answers_hash[20];           /* FNV-1a 64-bit hash of answers.csv (hex), printed
                                        before the scoring reads it */
} ad_rig_proof_report;

/* Runs the proof into out_dir (created): the model's bank (ad_rig_bank_make at the proof's
 * depth), the floors, then per case a lab (packing seed lab_seed0 + case, bond strength
 * perturbed, the planted effects switched on) simulated in full and read through the
 * sensor into cases/case_NNN.csv (each written as soon as its lab finishes); the truth goes
 * to answers.csv, which the diagnosis never reads. Each case is then diagnosed blind
 * (ad_rig_diagnose, its report in cases/case_NNN/), scored against the answers, and proof.md
 * written with the confusion matrix, the false-positive rate, power against strength,
 * parameter errors and CI coverage. Started again on the same out_dir with the same def
 * (after a crash or a kill), it reads the kept bank back and runs only the labs whose case
 * file is missing, and ends as an uninterrupted proof would (docs/diagnosis.md §12). */
ad_status ad_rig_prove(const ad_rig_proof_def *def, const ad_material_record *soil,
                       const char *out_dir, ad_rig_proof_report *report);
/* The proof's headline as `key: value` lines on f. */
void ad_rig_proof_print(const ad_rig_proof_report *report, FILE *f);

#ifdef __cplusplus
}
#endif
#endif
