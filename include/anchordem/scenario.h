/* libanchordem — ad_scenario: one loading trial of an anchored probe.
 *
 * A trial runs on its own copy of a prepared bed and probe (ad_probe_insert): an external
 * force at the probe body's centre of mass with a direction given by the paper's two angles
 * and a time profile, a gravity level, stop rules, and recorders. The prepared bed and probe
 * are never changed, so one preparation serves every trial of a study.
 *
 * Copyright (C) 2026 the libanchordem authors. GPL-3.0-or-later. */
#ifndef ANCHORDEM_SCENARIO_H
#define ANCHORDEM_SCENARIO_H

#include "base.h"
#include "bed.h"
#include "probe.h"
#include "types.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The air-bearing friction law of ad_scenario_def.bearing_* as a pure function: the force on
 * a body of velocity v pressed with normal load N_N onto a plane of unit normal n (any
 * length; normalised): −(μ N tanh(|v_t|/v₀) + c |v_t|) v_t/|v_t| with v_t the in-plane part of
 * v; zero at rest. */
ad_vec3 ad_bearing_friction(ad_vec3 velocity_m_s, ad_vec3 normal, double normal_load_N, double mu,
                            double viscous_N_s_m, double regularisation_m_s);

/* Unit load direction from the paper's angles: horizontal_deg is the angle between the
 * force's horizontal projection and landing leg 1 (whose azimuth in the xy plane is
 * leg1_azimuth_deg), vertical_deg the angle between the force and +z (0: straight up, a pure
 * pull-out; 90: horizontal). d = (sin v cos(h + a₁), sin v sin(h + a₁), cos v). */
ad_vec3 ad_load_direction(double horizontal_deg, double vertical_deg, double leg1_azimuth_deg);

typedef enum ad_load_profile {
    /* F(t) = magnitude from start_s on, reached over rise_s (0: sudden, the paper's
       "impacting" load) */
    AD_LOAD_STEP = 0,
    /* F(t) = rate_N_s (t − start_s), held at magnitude_N once reached (if > 0) */
    AD_LOAD_RAMP = 1,
    /* displacement control through a rope: a spring of rope_stiffness_N_m from the point
       rope_attach_m (body frame, from the centre of mass) whose far end moves at rope_speed
       along the load direction from start_s; tension ≥ 0, slack rope pulls nothing */
    AD_LOAD_ROPE = 2
} ad_load_profile;

typedef struct ad_load_def {
    ad_load_profile profile;
    double magnitude_N;
    double horizontal_deg;          /* any; 0–60 covers a three-leg probe by symmetry */
    double vertical_deg;            /* [0, 180] */
    double start_s;                 /* onset after the trial starts; default 0 */
    double rise_s;                  /* step only; default 0 */
    double rate_N_s;                /* ramp only, > 0 */
    double rope_stiffness_N_m;      /* rope only, > 0 */
    double rope_speed_m_s;          /* rope only, > 0 */
    ad_vec3 rope_attach_m;          /* rope only; default the centre of mass */
    double rope_slack_m;            /* rope only: the far end travels this far before the
                                       rope is taut (slack in the loading line); default 0 */
} ad_load_def;
ad_load_def ad_load_def_default(void);
/* Load magnitude of a step or ramp profile at trial time t (rope: 0). */
double ad_load_magnitude_at(const ad_load_def *load, double t_s);

typedef struct ad_stop_def {
    double max_time_s;              /* default 1.0 */
    double fail_displacement_m;     /* probe displacement beyond this: failed; default 0.05 */
    int fail_anchors_out;           /* this many anchors out: failed; 0 = all; default 0 */
    /* an anchor is out once its tip has moved by anchor_out_fraction × its depth
       (default 0.5) from where it was wished in place */
    double anchor_out_fraction;
    double stable_speed_m_s;        /* stable: probe speed below this … default 2e-3 */
    double stable_hold_s;           /* … for this long … default 0.1 */
    double stable_after_s;          /* … not before the load is fully on plus this; default 0.05 */
} ad_stop_def;
ad_stop_def ad_stop_def_default(void);

typedef enum ad_outcome {
    AD_OUTCOME_STABLE = 1,          /* the stability rule held with the load acting */
    AD_OUTCOME_FAILED = 2,          /* anchors out or the probe moved too far */
    AD_OUTCOME_TIME_LIMIT = 3,      /* neither before max_time_s, the probe at rest (its mean
                                       speed over the last stable_hold_s below
                                       stable_speed_m_s) but not yet for the whole hold */
    AD_OUTCOME_MOVING = 4           /* max_time_s reached with the probe still moving: its mean
                                       speed over the last stable_hold_s (end_drift_speed_m_s)
                                       above stable_speed_m_s. Not stability shown: a creeping
                                       or runaway probe (docs/study.md §4) */
} ad_outcome;
const char *ad_outcome_name(ad_outcome o);

/* Recorded channels, one row per sample (column names carry units). */
typedef struct ad_trace ad_trace;
void ad_trace_destroy(ad_trace *trace);
size_t ad_trace_rows(const ad_trace *trace);
int ad_trace_columns(const ad_trace *trace);
const char *ad_trace_column_name(const ad_trace *trace, int column);
/* Column index by name, −1 if absent. */
int ad_trace_column(const ad_trace *trace, const char *name);
/* Value at (row, column); NaN outside. */
double ad_trace_value(const ad_trace *trace, size_t row, int column);
/* Writes the trace as CSV with a "# key: value" header (lib/record). */
ad_status ad_trace_write_csv(const ad_trace *trace, const char *path, const char *title);

typedef struct ad_scenario_result ad_scenario_result;

typedef struct ad_scenario_def {
    ad_load_def load;
    ad_stop_def stop;
    ad_vec3 gravity_m_s2;           /* default (0, 0, −9.81e−4): 1e−4 g, our asteroid level
                                       (docs/scenario.md) */
    /* gravity on the probe alone (probe_gravity_own = 1), in place of gravity_m_s2 for it:
       the validation rig, whose weight is normal to the platform plane and carried by the air
       bearings while the cast bed feels none; default 0 (gravity_m_s2 acts on both) */
    int probe_gravity_own;
    ad_vec3 probe_gravity_m_s2;
    /* planar platform friction on the probe body (air bearings; 0 = none): against the body's
       velocity in the plane normal to bearing_normal, F = −(μ N tanh(|v|/v₀) + c |v|) v/|v|
       with N = the probe's mass × |probe gravity · bearing_normal| and v₀ =
       bearing_regularisation_m_s */
    double bearing_coulomb;          /* μ, ≥ 0 */
    double bearing_viscous_N_s_m;    /* c, ≥ 0 */
    double bearing_regularisation_m_s; /* v₀ > 0; default 1e-4 */
    ad_vec3 bearing_normal;          /* default (0, 1, 0), the rig's */
    double sample_interval_s;       /* recorder period; default 1e−3 */
    int record_trace;               /* 1: keep a trace in the result */
    /* VTK snapshots: at these trial times (up to 16) and, if snapshot_events, when each
       anchor comes out and at the end; written into snapshot_dir (NULL: none) */
    int n_snapshots;
    double snapshot_times_s[16];
    int snapshot_events;
    const char *snapshot_dir;
    const char *snapshot_prefix;    /* file name prefix; default "trial" */
    int threads;                    /* 0: the bed's setting */
    ad_progress_fn progress;        /* may be NULL; non-zero return cancels */
    void *user;
    /* called once when the trial has stopped (any outcome), with the trial's own bed and probe
       before they are freed (read the broken-bond log, write extra output); its status, if
       not AD_OK, becomes the trial's. May be NULL. */
    ad_status (*on_end)(const ad_bed *bed, const ad_probe *probe,
                        const ad_scenario_result *result, void *user);
    void *on_end_user;
} ad_scenario_def;
ad_scenario_def ad_scenario_def_default(void);

struct ad_scenario_result {
    ad_outcome outcome;
    double end_time_s;              /* trial time at the stop */
    double failure_time_s;          /* NaN unless failed */
    int anchors_out;
    double anchor_out_time_s[AD_MAX_LEGS]; /* NaN while in */
    int pullout_order[AD_MAX_LEGS]; /* anchor indices by the time they came out (−1 pad) */
    double peak_anchoring_force_N;  /* largest |total bed reaction on the probe| */
    double peak_time_s;
    double max_displacement_m;      /* largest probe centre-of-mass displacement */
    double end_drift_speed_m_s;     /* at the stop: the centre of mass's mean speed over the
                                       last stable_hold_s (displacement / time; over the whole
                                       trial if it is shorter) — what tells MOVING from
                                       TIME_LIMIT */
    size_t bonds_broken;            /* during the trial */
    double peak_rope_tension_N;     /* rope profile */
    ad_trace *trace;                /* owned by the caller (ad_trace_destroy); NULL unless
                                       record_trace */
};

/* Runs one trial on copies of bed and probe (the probe attached to that bed). */
ad_status ad_scenario_run(const ad_scenario_def *def, const ad_bed *bed, const ad_probe *probe,
                          ad_scenario_result *result);

#ifdef __cplusplus
}
#endif
#endif
