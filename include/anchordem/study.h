/* libanchordem — studies: the critical anchoring force per direction, direction sweeps, the
 * stable anchoring region, and the force-closure limit analysis.
 *
 * Copyright (C) 2026 the libanchordem authors. GPL-3.0-or-later. */
#ifndef ANCHORDEM_STUDY_H
#define ANCHORDEM_STUDY_H

#include "base.h"
#include "materials.h"
#include "scenario.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---- bracket search (the algorithm, separated from DEM so it can be checked alone) ----
 * trial(F) returns 1 if the probe holds the load F (stable), 0 if it fails, or a negative
 * ad_status. Loads are multiples of resolution_N (the paper reports ranges such as
 * 80–90 N). The search brackets from initial_N (growing or shrinking in steps of 1, 2, 4 …
 * resolutions), then bisects on the grid until failed − stable = resolution. A load of
 * 0 N counts as stable without a trial; above max_N the search stops with
 * AD_ERR_NOT_CONVERGED (failed_N = INFINITY). */
typedef int (*ad_trial_fn)(double force_N, void *user);
typedef struct ad_bracket {
    double stable_N;    /* largest load that held */
    double failed_N;    /* smallest load that failed */
    int trials;         /* trial calls made */
} ad_bracket;
ad_status ad_bracket_search(ad_trial_fn trial, void *user, double initial_N, double resolution_N,
                            double max_N, ad_bracket *out);

/* ---- critical anchoring force for one direction ---- */
typedef struct ad_critical_def {
    ad_scenario_def trial;          /* template; the load becomes a step of the searched size */
    double resolution_N;            /* bracket width; default 10 (the paper's ranges) */
    double initial_N;               /* first trial load; 0: the ramp estimate divided by
                                       step_amplification (or 5 resolutions without a ramp) */
    double max_N;                   /* default 1e4 */
    int ramp_estimate;              /* 1 (default): one ramp run first */
    double ramp_rate_N_s;           /* default 200 */
    /* ≥ 1, default 2: a load applied at once (a step) strains the probe's support as much as
       about twice that load applied slowly: the undamped step response of a linear elastic
       system peaks at twice its static deflection (any damping lowers the factor towards 1).
       So the step bracket starts from ramp estimate / step_amplification (docs/study.md §5) */
    double step_amplification;
    /* 1 (default): a trial that reaches its time limit still moving (AD_OUTCOME_MOVING: the
       probe's mean speed over the last stable_hold_s above stable_speed_m_s) has not held its
       load — it is creeping or running away, and counts as failing. 0: it counts as held, as a
       trial that merely ran out of time at rest does (AD_OUTCOME_TIME_LIMIT); docs/study.md §5 */
    int moving_fails;
    /* called after every trial run (ramp and steps) with its load and result (not for trials
       taken from the journal); may be NULL */
    void (*on_trial)(double force_N, const ad_scenario_result *result, void *user);
    void *on_trial_user;
    /* NULL (default): no journal. Else the path of the journal of finished trials (created if
       absent): each finished trial (ramp, step) is appended as one line, and a trial found
       there is not run again but its result read back, bit for bit, so that a search killed
       half-way and started again with the same arguments ends as an uninterrupted one
       (docs/study.md, "Resuming"). A journal written for another bed, probe or trial
       template is refused (AD_ERR_INVALID); the search settings are not part of that check
       (each trial's key holds its load, direction and, for the ramp, rate and duration). */
    const char *journal_path;
} ad_critical_def;
ad_critical_def ad_critical_def_default(void);

typedef struct ad_critical_result {
    double horizontal_deg, vertical_deg;
    ad_bracket bracket;
    double ramp_estimate_N;         /* load when the ramp run failed (NaN if not run or held) */
    ad_scenario_result stable, failed; /* the two bracketing trials (no traces) */
    int journaled;                  /* trials (ramp and steps) taken from the journal, not run */
} ad_critical_result;
/* Ramp estimate (if ramp_estimate), then the step-load bracket along (horizontal_deg,
 * vertical_deg), every trial on a fresh copy of bed and probe. AD_ERR_NOT_CONVERGED when
 * max_N still holds; errors of ad_scenario_run; with a journal also AD_ERR_INVALID (a
 * journal of another study), AD_ERR_FORMAT (not a journal), AD_ERR_STATE (in use by
 * another process) and AD_ERR_IO. */
ad_status ad_critical_force(const ad_critical_def *def, const ad_bed *bed, const ad_probe *probe,
                            double horizontal_deg, double vertical_deg, ad_critical_result *out);

/* Did this trial hold its load, as the search counts it? STABLE and TIME_LIMIT hold; FAILED
 * does not; MOVING holds only if def->moving_fails is 0. */
int ad_critical_trial_held(const ad_critical_def *def, const ad_scenario_result *result);

/* Pull-out sequence of a failed trial from the anchors' out times: "all-together",
 * "two-then-one", "one-then-two", "one-by-one" (three legs), "together"/"one-by-one" (two),
 * or "none". Anchors closer in time than window_s count as together. */
const char *ad_pullout_sequence(const ad_scenario_result *failed, int legs, double window_s);

/* ---- the stable anchoring region ---- */
typedef struct ad_region_point {
    double horizontal_deg, vertical_deg;
    ad_vec3 direction;
    ad_critical_result critical;
    double closure_N;               /* force-closure prediction (NaN if not computed) */
} ad_region_point;

typedef struct ad_stable_region {
    int n;
    ad_region_point *point;         /* n entries, owned */
    int has_closure;                /* 1: closure_N and the capacities below are set */
    double pullout_N, lateral_N;    /* single-anchor capacities used by the closure model */
    double closure_ms;              /* wall time of the closure predictions, all directions */
    long trials_run;                /* trials run (ramp and steps, all directions) */
    long trials_journaled;          /* trials (and anchor capacity pulls) taken from the journal */
} ad_stable_region;
void ad_stable_region_free(ad_stable_region *r);

/* Writes the region: CSV (one line per direction), a Markdown table of the paper's
 * Table 4 layout (rows vertical angle, columns horizontal angle), a VTK polydata surface of
 * critical-force vectors (radius = critical force) replicated over the three-fold symmetry,
 * and gnuplot PNGs of its horizontal and vertical projections and a 3-D view, under prefix. */
ad_status ad_stable_region_write(const ad_stable_region *r, const char *dir);

/* ---- the anchoring study at a scale (lib/study/setup.c, region.c) ---- */
typedef enum ad_scale { AD_SCALE_TEST = 0, AD_SCALE_DEMO = 1, AD_SCALE_PAPER = 2 } ad_scale;
/* "test", "demo", "paper" → scale; AD_ERR_INVALID otherwise (message lists the three). */
ad_status ad_scale_parse(const char *name, ad_scale *out);
const char *ad_scale_name(ad_scale s);

#define AD_MAX_DIRECTIONS 128
typedef struct ad_anchoring_study_def {
    ad_scale scale;
    ad_material_record soil;        /* particle material, contacts and bond (materials file) */
    ad_material_def steel;          /* probe material */
    ad_anchor_bed_def bed;          /* .bond is set to &soil.bond by the prepare call */
    ad_probe_def probe;
    ad_critical_def critical;
    int n_directions;
    double horizontal_deg[AD_MAX_DIRECTIONS], vertical_deg[AD_MAX_DIRECTIONS];
    int closure;                    /* 1: force-closure prediction per direction too */
    int threads;                    /* threads (0: all): directions run in parallel on
                                       min(threads, n_directions) of them, and the rest go into
                                       each trial (nested OpenMP over particles) */
    /* NULL (default): critical.journal_path (usually NULL: no journal). Else the journal of
       the sweep's finished trials (see ad_critical_def.journal_path), shared by all
       directions, plus the closure's anchor capacity pulls. The list of directions is not
       part of the journal's def check, so one journal serves any subset of the directions
       (a process's share of a sweep spread over MPI ranks, docs/cluster.md). */
    const char *journal_path;
} ad_anchoring_study_def;
/* The paper's three-leg study at a scale (docs/study.md gives every number and why): Table 4
 * directions, horizontal {0, 30, 60} × vertical {0, 30, 60, 90} (vertical 0 once). soil must
 * hold a bond (has_bond). */
ad_status ad_anchoring_study_def_init(ad_anchoring_study_def *def, ad_scale scale,
                                      const ad_material_record *soil);
/* Creates the bed (materials: 0 soil, 1 steel), packs it, inserts the probe (see
 * ad_probe_insert). */
/* An empty bed for an anchoring set-up: material 0 the soil of a materials record, material 1
 * steel (probe, anchors, container), with the record's particle–particle and particle–steel
 * contacts; threads as ad_bed_def.threads. */
ad_status ad_soil_bed_create(const ad_material_record *soil, const ad_material_def *steel, int threads,
                             ad_bed **out);
ad_status ad_anchoring_prepare(const ad_anchoring_study_def *def, ad_bed **bed, ad_probe **probe,
                               ad_insert_report *report);
/* Critical force for every direction of def (trials spread over threads; results do not
 * depend on the thread count). progress (may be NULL) gets the fraction of directions
 * done. With a journal (def->journal_path), journaled trials are not run again: the
 * region equals that of an uninterrupted run bit for bit. Errors of ad_critical_force and
 * of the journal (AD_ERR_INVALID: a journal of another study; AD_ERR_IO; AD_ERR_FORMAT). */
ad_status ad_stable_region_run(const ad_anchoring_study_def *def, const ad_bed *bed,
                               const ad_probe *probe, ad_progress_fn progress, void *user,
                               ad_stable_region *out);

/* ---- the report (lib/study/report.c) ----
 * Re-runs the direction (horizontal 0°, vertical 60°) at the largest stable and the smallest
 * failing load of its bracket with traces and snapshots (the paper's Figs 10–14), writes the
 * region (ad_stable_region_write), the histories as CSV and PNG, and report.md stating each
 * of the paper's findings and whether this run reproduces it. */
#define AD_MAX_FINDINGS 16
typedef struct ad_finding {
    char name[96];
    int reproduced;                 /* 1 yes, 0 no */
    char detail[320];
} ad_finding;
typedef struct ad_study_report {
    int n_findings;
    ad_finding finding[AD_MAX_FINDINGS];
    int reproduced;
} ad_study_report;
ad_status ad_stable_region_report(const ad_anchoring_study_def *def, const ad_stable_region *region,
                                  const ad_bed *bed, const ad_probe *probe, const char *dir,
                                  ad_study_report *out);

/* ---- force-closure limit analysis (GLPK) ----
 * Each anchor resists through a capacity set: along its axis from −pullout_N (pulled out)
 * to +push_N (pushed in), and laterally up to lateral_N in the plane normal to the axis
 * (a regular polygon of sides facets); each footpad through a friction cone of μ
 * (a pyramid of sides facets) with no moment (spherical hinge) and no tension. The
 * critical force along d is the largest λ such that λ·d at the centre of mass plus the
 * weight is balanced (forces and moments) by contact forces in those sets: a linear
 * programme. */
typedef struct ad_closure_def {
    int legs;
    ad_vec3 com_m;
    ad_vec3 anchor_point_m[AD_MAX_LEGS];  /* where each anchor's resultant acts */
    ad_vec3 anchor_axis[AD_MAX_LEGS];     /* unit, into the ground */
    double pullout_N[AD_MAX_LEGS];
    double push_N[AD_MAX_LEGS];
    double lateral_N[AD_MAX_LEGS];
    ad_vec3 footpad_point_m[AD_MAX_LEGS];
    ad_vec3 footpad_normal;               /* unit, out of the ground */
    double footpad_friction;              /* μ ≥ 0 */
    ad_vec3 weight_N;                     /* gravity force on the probe */
    int sides;                            /* polygon facets; default 8 */
} ad_closure_def;
ad_closure_def ad_closure_def_default(void);
/* From a built probe: points, axes, centre of mass (capacities left zero). */
ad_status ad_closure_def_from_probe(const ad_probe *probe, ad_closure_def *out);
/* Single-anchor capacities by DEM (displacement-controlled pulls): on a copy of the prepared
 * bed with every probe shape disabled, a rod like anchor k is driven at speed_m_s (as a
 * kinematic body) out along its axis, then, on a fresh copy, sideways (normal to the axis in
 * its vertical plane, upward); the peak bed reactions are the pull-out and lateral
 * capacities. travel_m: how far each pull goes (0: half the anchor depth). */
typedef struct ad_anchor_capacity {
    double pullout_N;
    double lateral_N;
    double pullout_travel_at_peak_m;
    double lateral_travel_at_peak_m;
} ad_anchor_capacity;
ad_status ad_anchor_capacity_measure(const ad_bed *bed, const ad_probe *probe, int anchor,
                                     double speed_m_s, double travel_m, ad_anchor_capacity *out);

/* Critical force along unit d (N); INFINITY if unbounded, 0 if not even the weight alone
 * is held. */
ad_status ad_closure_critical(const ad_closure_def *def, ad_vec3 d, double *critical_N);

#ifdef __cplusplus
}
#endif
#endif
