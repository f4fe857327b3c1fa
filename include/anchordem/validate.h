/* libanchordem — the validation rig: a two-leg probe on an air-floating platform (3 degrees
 * of freedom: the two in-plane translations and the turn about the plane normal) anchored in
 * a gypsum wall and pulled off it through a rope with a force sensor, as in the paper's
 * validation (gypsum, anchors at 45°, depths 10–40 mm, Ø 4 mm cylinders).
 *
 * Frame: the terrain wall is the bed's free surface, its outward normal +z; the legs lie
 * along ±x, so the platform plane is the xz plane and its normal y. The platform's weight
 * acts along −y (normal to its plane) and is carried by the air bearings (a planar joint);
 * the cast wall feels no gravity during a test. The rope pulls along +z, normal to the wall,
 * from the probe body's centre of mass.
 *
 * Copyright (C) 2026 the libanchordem authors. GPL-3.0-or-later. */
#ifndef ANCHORDEM_VALIDATE_H
#define ANCHORDEM_VALIDATE_H

#include "base.h"
#include "bed.h"
#include "materials.h"
#include "probe.h"
#include "recording.h"
#include "scenario.h"
#include "study.h"
#include "types.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct ad_rig_def {
    ad_scale scale;
    ad_material_record soil;        /* the wall's medium (gypsum from the materials file) */
    ad_material_def steel;          /* probe and anchors */
    ad_anchor_bed_def bed;          /* .bond is set to &soil.bond by ad_rig_prepare */
    ad_probe_def probe;             /* two legs along ±x, 45°, Ø 4 mm, the test's depth */
    double platform_gravity_m_s2;   /* weight normal to the platform plane (−y), carried by
                                       the air bearings; default 9.81 */
    double tilt_deg;                /* platform tilt toward the wall: an in-plane gravity
                                       component g sin(tilt) along −z on the probe; default 0 */
    double bearing_coulomb;         /* air-bearing friction coefficient; default 0 */
    double bearing_viscous_N_s_m;   /* air-film drag; default 0 */
    double rope_slack_m;            /* slack in the loading line; default 0 */
    double rope_stiffness_N_m;      /* rope, sensor and loading device in series; default 2e5 */
    double rope_speed_m_s;          /* the loading device's far end; default per scale */
    double sample_rate_Hz;          /* force sensor; default 2000 */
    double max_time_s;              /* longest pull; default per scale */
    ad_critical_def critical;       /* the step-force bracket (the paper's simulated range);
                                       resolution 10 N (test scale: 40 N) */
    double hold_after_s, hold_s;    /* a step load holds if the probe's speed stays below
                                       1 mm/s for hold_s, hold_after_s after it is applied;
                                       defaults 0.03 and 0.02 s (test: 0.015 and 0.01 s);
                                       the hold is judged once the load is fully on */
    double step_rise_s;             /* each step of the bracket rises linearly over this
                                       (0: sudden, the study's "impacting" load); default
                                       0.02 s, a few of the rig's ring periods (test: 0, as
                                       fast as its pull): a sudden step overshoots and breaks
                                       the wall at a third of what a quasi-static pull holds
                                       (docs/validation.md §2) */
    int threads;                    /* OpenMP threads per trial (0: all) */
} ad_rig_def;

/* Defaults for a scale and one anchoring depth (m, along the anchor axis, in (0, 0.1]).
 * Every scale keeps the paper's anchor (Ø 4 mm, 45°) and fine radius (2 mm); the scales
 * differ in the coarse radius, the bed's size and the loading speed (docs/validation.md).
 * AD_ERR_INVALID for a depth out of range or a material without bond parameters. */
ad_status ad_rig_def_init(ad_rig_def *def, ad_scale scale, const ad_material_record *soil,
                          double depth_m);

/* The model of a recorded rig test: ad_rig_def_init at the recording's depth_m, with its
 * inclination_deg and anchor_diameter_m when it has them. AD_ERR_INVALID (the message names
 * the key) for a recording without depth_m or with a value out of range. */
ad_status ad_rig_def_from_recording(ad_rig_def *def, ad_scale scale, const ad_material_record *soil,
                                    const ad_recording *rec);

/* Packs, settles and bonds the wall around the two-leg probe (ad_probe_insert) and mounts the
 * probe on the platform (a planar joint, normal y, at the body's centre of mass). The probe
 * is attached to the bed on return and held until a test starts. */
ad_status ad_rig_prepare(const ad_rig_def *def, ad_bed **bed, ad_probe **probe,
                         ad_insert_report *report);

/* The trial template of a rig test: platform gravity on the probe only, the wall without
 * gravity, the anchors-out and displacement stop rules of a pull-out. */
ad_scenario_def ad_rig_scenario(const ad_rig_def *def);
/* One step of the bracket (ad_rig_bracket's trial): ad_rig_scenario with a step load of
 * magnitude_N along +z risen over step_rise_s, held to the hold rule (probe speed below
 * 1 mm/s for hold_s, hold_after_s after the load is fully on), max_time_s lengthened by the
 * rise. */
ad_scenario_def ad_rig_step_scenario(const ad_rig_def *def, double magnitude_N);

/* ---- failure surface (the paper's Fig 8), from the broken-bond log ---- */
typedef struct ad_failure_surface {
    size_t broken;                  /* bonds broken during the test */
    double face_area_m2;            /* damaged area on the wall face: the xy cells (cell_m
                                       square) holding a bond broken within face_layer_m of
                                       the surface */
    double depth_m;                 /* damage depth: the 95th percentile of the broken bonds'
                                       depths below the surface */
    double max_depth_m;             /* the deepest broken bond */
    double cell_m, face_layer_m;    /* the measuring grid used */
} ad_failure_surface;

/* Measures the failure surface of a bed after a test: broken bonds logged after time
 * since_s (the test's start), the surface at height surface_z_m. cell_m and face_layer_m:
 * 0 for two fine particle diameters (fine_radius_m). */
ad_status ad_failure_surface_measure(const ad_bed *bed, double since_s, double surface_z_m,
                                     double fine_radius_m, double cell_m, double face_layer_m,
                                     ad_failure_surface *out);

/* ---- one rope pull-out ---- */
typedef struct ad_rig_pull {
    ad_scenario_result result;      /* the trial (result.trace is owned by this struct) */
    double peak_N;                  /* largest rope tension: the recorded critical force */
    double peak_time_s;
    double displacement_at_peak_m;  /* probe displacement along the rope */
    double initial_stiffness_N_m;   /* slope of tension vs displacement, 10–50 % of the peak */
    double inertial_swing_N;        /* v sqrt(k m): the most the probe's inertia can add to the
                                       rope force (quasi-static while ≪ peak_N) */
    double probe_mass_kg;           /* the floating probe's mass m */
    ad_failure_surface surface;
} ad_rig_pull;

/* Pulls the probe off the wall through the rope until the anchors are out (or max_time_s).
 * If broken_csv is not NULL the test's broken-bond log is written there (time_s, x_m, y_m,
 * z_m, mode). Free with ad_rig_pull_free. */
ad_status ad_rig_pull_run(const ad_rig_def *def, const ad_bed *bed, const ad_probe *probe,
                          const char *broken_csv, ad_rig_pull *out);
void ad_rig_pull_free(ad_rig_pull *pull);

/* The step-force bracket along the rope's direction (+z): the paper's simulated range. */
ad_status ad_rig_bracket(const ad_rig_def *def, const ad_bed *bed, const ad_probe *probe,
                         ad_critical_result *out);


/* ---- a rig test as a recording (docs/recordings.md's format) ---- */
/* Columns time_s, force_N (the rope tension: the force sensor), displacement_m (the probe's
 * centre of mass along the rope), anchor1_force_N and anchor2_force_N (magnitudes of the bed's
 * reaction on each anchor); metadata source, depth_m, inclination_deg, anchor_diameter_m,
 * sample_rate_Hz, rope_stiffness_N_m, rope_speed_m_s, rope_slack_m, probe_mass_kg,
 * platform_gravity_m_s2, packing_seed (the cast), scale. The caller destroys *out. */
ad_status ad_rig_pull_recording(const ad_rig_def *def, const ad_rig_pull *pull, const char *source,
                                ad_recording **out);

/* Prepares the rig (ad_rig_prepare), pulls it (ad_rig_pull_run) and returns the pull as a
 * recording (ad_rig_pull_recording, labelled source): one simulated rig test. pull_out (may
 * be NULL) receives the pull's numbers (its trace is freed). */
ad_status ad_rig_simulate(const ad_rig_def *def, const char *source, ad_recording **out,
                          ad_rig_pull *pull_out);

/* ---- synthetic recordings (no lab recordings of this rig are public) ---- */
/* A force sensor on the rope: gain, offset, a delay, Gaussian noise (white, or
 * AR(1)-correlated from sample to sample), read at sample_rate_Hz by linear interpolation of
 * the simulated curves. The anchor gauges (anchor_channels) carry the same noise but not the
 * rope sensor's gain, offset or delay.
 * The last group are disturbances that no simulator option models, for testing a diagnosis
 * on effects outside its catalogue (docs/diagnosis.md): a reading clipped at ±clip_N (a
 * saturated amplifier), a stick-slip sawtooth while the rope is loaded, and creep (the
 * loaded reading relaxing toward (1 − creep_fraction) of the force with time constant
 * creep_time_s). */
typedef struct ad_sensor_def {
    double gain;                    /* default 1 */
    double offset_N;                /* default 0 */
    double delay_s;                 /* default 0 */
    double noise_sd_N;              /* default 0.2 */
    double noise_ar1;               /* correlation of successive noise samples, [0, 1); default 0 */
    double sample_rate_Hz;          /* default 5000 (the rig's pull is sped up, its sampling too) */
    int anchor_channels;            /* 1: also anchor1_force_N and anchor2_force_N (strain gauges
                                       on the drill connections, same noise); default 0 */
    unsigned long seed;             /* default 1 */
    double clip_N;                  /* > 0: readings limited to ±clip_N; default 0 (none) */
    double stick_slip_N;            /* sawtooth amplitude, >= 0; default 0 */
    double stick_slip_period_s;     /* > 0 when stick_slip_N > 0 */
    double creep_fraction;          /* [0, 1); default 0 */
    double creep_time_s;            /* > 0 when creep_fraction > 0 */
} ad_sensor_def;
ad_sensor_def ad_sensor_def_default(void);

/* Reads a simulated recording (ad_rig_pull_recording's columns) through the sensor: a new
 * recording with time_s, force_N, displacement_m (the displacement is read exactly, without
 * noise or delay) and, with anchor_channels, the two anchor forces; sim's metadata are kept,
 * plus sensor (its settings) and note (when given). AD_ERR_INVALID names a sensor field out
 * of range, or a missing column. */
ad_status ad_sensor_read(const ad_sensor_def *sensor, const ad_recording *sim, const char *note,
                         ad_recording **out);
/* The instrument's catalogue effects applied to a simulated recording at its own times, for a
 * model curve (the diagnosis's final run of a sensor effect): force_N becomes
 * gain·F(t − delay_s) + offset_N (0 before the start), the other columns are copied. Unlike
 * ad_sensor_read nothing is resampled, so the curve keeps the run's whole span (read at k/rate
 * it ends up to one sample early, and a model held past its end misses the probe's last
 * motion). noise_sd_N and the disturbances (clip, stick-slip, creep) must be 0
 * (AD_ERR_INVALID names the field); sample_rate_Hz, anchor_channels and seed are not used. */
ad_status ad_sensor_apply(const ad_sensor_def *sensor, const ad_recording *sim, ad_recording **out);

/* Runs the rig def as the "laboratory" (prepare, rope pull) and reads the rope tension
 * through the sensor (ad_sensor_read): a recording labelled synthetic in its metadata
 * (source, note). */
ad_status ad_rig_record_synthetic(const ad_rig_def *lab, const ad_sensor_def *sensor,
                                  const char *note, ad_recording **out);

/* ---- validation of one recorded test ---- */
typedef struct ad_rig_validation {
    char name[128];                 /* the recording's name (file name) */
    double depth_m;                 /* from its depth_m metadata */
    ad_bracket bracket;             /* the simulated step-force range */
    double rope_peak_N;             /* the simulated rope pull's peak */
    double inertial_swing_N;
    double recorded_N;              /* the recorded critical force: the peak of force_N */
    double error_pct;               /* 100 (simulated − recorded)/recorded, simulated = the
                                       bracket's midpoint */
    int inside;                     /* recorded within [stable_N, failed_N] */
    ad_compare_result compare;      /* simulated rope curve against the recorded curve */
    ad_failure_surface surface;
    size_t particles, bonds;
} ad_rig_validation;

/* Simulates the recorded test rec with def (whose depth the caller set from the recording;
 * ad_rig_def_init): prepares the rig, pulls it through the rope, finds the step-force
 * bracket (first guess the rope peak), compares the rope curve with the recording and
 * measures the failure surface. Writes into out_dir (may be NULL): <tag>_sim.csv (the
 * simulated recording), <tag>_broken.csv (the broken-bond log) and <tag>_residual.csv. */
ad_status ad_rig_validate(const ad_rig_def *def, const ad_recording *rec, const char *name,
                          const char *out_dir, const char *tag, ad_rig_validation *out);

/* Writes validation.md into dir with its plots (PNG via gnuplot, scripts kept): per test the
 * overlay of simulated and recorded curves and the broken bonds seen on the wall face and in
 * section; across tests the simulated range against the recorded force per depth (the
 * paper's Fig 7), the error trend with depth, and the failure-surface table. tags[i] is
 * the tag test i was validated with. */
ad_status ad_rig_validation_write(const ad_rig_validation *tests, const char *const *tags, int n,
                                  const char *scale_name, const char *dir);

#ifdef __cplusplus
}
#endif
#endif
