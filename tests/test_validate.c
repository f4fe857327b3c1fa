/* Suite validate: the validation rig (lib/validate): the failure-surface measure against
 * hand-counted broken bonds, and the two-leg rig at test scale — the planar joint holds, the
 * rope force is the spring law, and the rope's peak agrees with the step-force bracket
 * within the probe's inertial swing. */
#include <math.h>
#include <string.h>

#include <anchordem/anchordem.h>

#include "suites.h"

/* ---- failure surface: pairs pulled apart, each bond breaking at its midpoint ---- */
static void add_pair(ad_bed *b, int mat, ad_vec3 mid, double R)
{
    for (int s = -1; s <= 1; s += 2) {
        ad_particle_def p = ad_particle_def_default();
        p.position_m = (ad_vec3){mid.x + s * (R + 1e-6), mid.y, mid.z};
        p.velocity_m_s = (ad_vec3){0.5 * s, 0, 0};
        p.radius_m = R;
        p.material = mat;
        ck_assert_int_eq(ad_bed_add_particle(b, &p, NULL), AD_OK);
    }
}

START_TEST(failure_surface_counts_cells_and_depth)
{
    const double R = 0.002, surface = 0.0;
    ad_bed_def d = ad_bed_def_default();
    d.gravity_m_s2 = (ad_vec3){0, 0, 0};
    d.parallel_min_particles = 0;
    ad_bed *b = NULL;
    ck_assert_int_eq(ad_bed_create(&d, &b), AD_OK);
    ad_material_def m = {.shear_modulus_Pa = 1e8, .poisson_ratio = 0.3, .density_kg_m3 = 2500};
    int mat;
    ck_assert_int_eq(ad_bed_add_material(b, &m, &mat), AD_OK);
    /* 20 pairs far apart: 10 near the face in 5 distinct 16 mm cells (two per cell), 10 deeper
       at depths 20, 22, … 38 mm */
    for (int k = 0; k < 10; k++)
        add_pair(b, mat, (ad_vec3){0.1 * (k / 2) + 0.008, 0.003 + 0.008 * (k % 2), surface - 0.003}, R);
    for (int k = 0; k < 10; k++)
        add_pair(b, mat, (ad_vec3){0.05 + 0.1 * k, 0.5, surface - 0.020 - 0.002 * k}, R);
    ad_bond_model_def bd = ad_bond_model_def_default();
    bd.normal_stiffness_N_m3 = 5e9;
    bd.shear_stiffness_N_m3 = 2e9;
    bd.critical_normal_stress_Pa = bd.critical_shear_stress_Pa = 1e4;
    bd.contact_radius_ratio = 1.001;
    ad_bond_model *model = NULL;
    ck_assert_int_eq(ad_bond_model_create(&bd, &model), AD_OK);
    ck_assert_int_eq(ad_bed_form_bonds(b, model, NULL), AD_OK);
    ck_assert_int_eq(ad_bed_set_time_step(b, 1e-7), AD_OK);
    ck_assert_int_eq(ad_bed_step(b, 2000), AD_OK);
    ad_failure_surface fs;
    ck_assert_int_eq(ad_failure_surface_measure(b, 0.0, surface, R, 0.016, 0.008, &fs), AD_OK);
    ck_assert_uint_eq(fs.broken, 20);
    ck_assert_close(fs.face_area_m2, 5 * 0.016 * 0.016, 1e-12, "five damaged 16 mm cells (m²)");
    /* depths: ten at 3 mm, then 20 … 38 mm; the 95th percentile of 20 sorted values lies
       between the 19th and 20th (GSL: 36 + 0.05·2 mm) */
    ck_assert_close(fs.max_depth_m, 0.038, 1e-9, "deepest broken bond (m)");
    ck_assert_close(fs.depth_m, 0.036 + 0.05 * 0.002, 1e-9, "95th percentile depth (m)");
    /* nothing after a later start time */
    ck_assert_int_eq(ad_failure_surface_measure(b, 1.0, surface, R, 0, 0, &fs), AD_OK);
    ck_assert_uint_eq(fs.broken, 0);
    ck_assert_close(fs.face_area_m2, 0, 0, "no damage after t = 1 s");
    ck_assert_int_eq(ad_failure_surface_measure(b, 0.0, surface, -R, 0, 0, &fs), AD_ERR_INVALID);
    ad_bond_model_destroy(model);
    ad_bed_destroy(b);
}
END_TEST

/* ---- the rig at test scale (one preparation for the cases below) ---- */
static ad_rig_def rig;
static ad_bed *rig_bed;
static ad_probe *rig_probe;
static ad_rig_pull rig_pull;
static ad_recording *rig_pull_rec;

static void rig_setup(void)
{
    ad_material_record recs[8];
    int n = 0;
    if (ad_materials_read("data/materials.txt", recs, 8, &n) != AD_OK)
        return;
    const ad_material_record *g = ad_materials_find(recs, n, "gypsum");
    if (!g || ad_rig_def_init(&rig, AD_SCALE_TEST, g, 0.01) != AD_OK)
        return;
    rig.threads = 1;
    if (ad_rig_prepare(&rig, &rig_bed, &rig_probe, NULL) != AD_OK) {
        rig_bed = NULL;
        return;
    }
    /* one rope pull, shared by the cases below (each runs in its own process) */
    if (ad_rig_pull_run(&rig, rig_bed, rig_probe, NULL, &rig_pull) != AD_OK ||
        ad_rig_pull_recording(&rig, &rig_pull, "test", &rig_pull_rec) != AD_OK)
        rig_pull_rec = NULL;
}

static void rig_teardown(void)
{
    ad_probe_destroy(rig_probe);
    ad_bed_destroy(rig_bed);
    ad_rig_pull_free(&rig_pull);
    ad_recording_destroy(rig_pull_rec);
    rig_probe = NULL;
    rig_bed = NULL;
    rig_pull_rec = NULL;
}

typedef struct pose_check {
    int body;
    ad_body_state end;
} pose_check;

static ad_status read_pose(const ad_bed *bed, const ad_probe *probe, const ad_scenario_result *r,
                           void *user)
{
    (void)bed;
    (void)r;
    pose_check *c = user;
    return ad_probe_body_state(probe, c->body, &c->end);
}

START_TEST(rig_planar_joint_and_rope_spring_law)
{
    ck_assert_msg(rig_bed && rig_probe, "rig preparation failed: %s", ad_last_error());
    ad_probe_parts pt;
    ck_assert_int_eq(ad_probe_parts_get(rig_probe, &pt), AD_OK);
    ad_body_state s0;
    ck_assert_int_eq(ad_probe_body_state(rig_probe, pt.body, &s0), AD_OK);
    ad_scenario_def s = ad_rig_scenario(&rig);
    s.load.profile = AD_LOAD_ROPE;
    s.load.rope_stiffness_N_m = rig.rope_stiffness_N_m;
    s.load.rope_speed_m_s = rig.rope_speed_m_s;
    s.load.rope_slack_m = 0.5e-3; /* half a millimetre of slack in the line */
    s.record_trace = 1;
    pose_check pc;
    memset(&pc, 0, sizeof pc);
    pc.body = pt.body;
    s.on_end = read_pose;
    s.on_end_user = &pc;
    ad_scenario_result r;
    ck_assert_int_eq(ad_scenario_run(&s, rig_bed, rig_probe, &r), AD_OK);
    ck_assert_msg(r.outcome == AD_OUTCOME_FAILED, "the pull ends with the anchors out (%s)",
                  ad_outcome_name(r.outcome));
    /* planar joint (normal y): no out-of-plane translation, no tilt about x or z; the turn
       about y is free. The platform's weight (9.81 m/s² along −y) is all carried by it. */
    const int cy = ad_trace_column(r.trace, "displacement_y_m");
    double ymax = 0;
    for (size_t i = 0; i < ad_trace_rows(r.trace); i++)
        ymax = fmax(ymax, fabs(ad_trace_value(r.trace, i, cy)));
    ck_assert_msg(ymax < 1e-6, "out-of-plane drift %g m (limit 1 µm)", ymax);
    /* relative rotation q_end q0*: its x and z parts are the tilts (half-angle sines) */
    const ad_quat a = pc.end.orientation, b = s0.orientation;
    const double rx = -a.w * b.x + a.x * b.w - a.y * b.z + a.z * b.y;
    const double rz = -a.w * b.z - a.x * b.y + a.y * b.x + a.z * b.w;
    ck_assert_msg(fabs(rx) < 1e-6 && fabs(rz) < 1e-6, "tilts %g, %g (limit 1e-6)", rx, rz);
    /* the rope: T = k max(0, v (t − t0) − Δz − slack) at every sample; the load is computed at the
       start of each step, the sample after it, so they differ by at most k (v + |ż|) Δt */
    const int ct = ad_trace_column(r.trace, "time_s"), cf = ad_trace_column(r.trace, "rope_tension_N");
    const int cz = ad_trace_column(r.trace, "displacement_z_m"), cv = ad_trace_column(r.trace, "velocity_z_m_s");
    const double k = rig.rope_stiffness_N_m, v = rig.rope_speed_m_s, dt = ad_bed_time_step(rig_bed);
    for (size_t i = 0; i < ad_trace_rows(r.trace); i++) {
        const double t = ad_trace_value(r.trace, i, ct), dz = ad_trace_value(r.trace, i, cz);
        const double expect = k * fmax(0.0, v * t - dz - s.load.rope_slack_m);
        const double tol = k * (v + fabs(ad_trace_value(r.trace, i, cv))) * dt * 1.01 + 1e-9;
        const double err = fabs(ad_trace_value(r.trace, i, cf) - expect);
        ck_assert_msg(err <= tol, "row %zu: tension %g N, spring law %g N (tol %g)", i,
                      ad_trace_value(r.trace, i, cf), expect, tol);
    }
    ad_trace_destroy(r.trace);
}
END_TEST

#define TOL_OVERSHOOT_SUDDEN 1.3 /* peak bed reaction / sudden step load: above this */
#define TOL_OVERSHOOT_RISEN 1.3  /* ... / step risen over step_rise_s: below this */
START_TEST(rig_rope_peak_within_the_step_bracket)
{
    ck_assert_msg(rig_bed && rig_probe && rig_pull_rec, "rig preparation or pull failed: %s", ad_last_error());
    const ad_rig_pull pull = rig_pull;
    ad_rig_def d = rig;
    d.critical.initial_N = fmax(d.critical.resolution_N, floor(pull.peak_N / 10) * 10);
    d.critical.ramp_estimate = 0;
    ad_critical_result c;
    ck_assert_int_eq(ad_rig_bracket(&d, rig_bed, rig_probe, &c), AD_OK);
    /* a rope pulled at v through stiffness k adds at most v sqrt(k m) of inertia to the
       anchoring force: the peak lies above the largest held step and no further than that
       swing above the smallest failing one */
    ck_assert_msg(pull.peak_N >= c.bracket.stable_N,
                  "rope peak %g N below the held step %g N", pull.peak_N, c.bracket.stable_N);
    ck_assert_msg(pull.peak_N - pull.inertial_swing_N <= c.bracket.failed_N,
                  "rope peak %g N − swing %g N above the failing step %g N", pull.peak_N,
                  pull.inertial_swing_N, c.bracket.failed_N);
    ck_assert_msg(pull.peak_time_s > 0 && pull.displacement_at_peak_m >= 0, "peak time and displacement");
    /* the failing step (sudden at test scale, step_rise_s 0), risen over 20 ms instead: a
       mass on an elastic support overshoots a sudden load (to twice it without damping) and
       the rods start sliding; risen over a few ring periods the same load hardly overshoots,
       and holds (docs/validation.md §2) */
    ck_assert_msg(d.step_rise_s == 0.0, "test scale: sudden steps");
    ad_rig_def dr = d;
    dr.step_rise_s = 0.02;
    const ad_scenario_def t = ad_rig_step_scenario(&dr, c.bracket.failed_N);
    ad_scenario_result risen;
    ck_assert_int_eq(ad_scenario_run(&t, rig_bed, rig_probe, &risen), AD_OK);
    const double over_sudden = c.failed.peak_anchoring_force_N / c.bracket.failed_N;
    const double over_risen = risen.peak_anchoring_force_N / c.bracket.failed_N;
    ck_assert_msg(over_sudden > TOL_OVERSHOOT_SUDDEN && over_risen < TOL_OVERSHOOT_RISEN,
                  "peak reaction / load %g N: sudden %g (want > %g), risen over %g s %g (want < %g)",
                  c.bracket.failed_N, over_sudden, TOL_OVERSHOOT_SUDDEN, t.load.rise_s, over_risen,
                  TOL_OVERSHOOT_RISEN);
    ck_assert_msg(risen.outcome == AD_OUTCOME_STABLE || risen.outcome == AD_OUTCOME_TIME_LIMIT,
                  "%g N fails suddenly and holds risen over %g s: %s", c.bracket.failed_N, t.load.rise_s,
                  ad_outcome_name(risen.outcome));
}
END_TEST

/* The diagnosis on DEM curves (the small case of make check; the proof is examples/diagnose
 * --prove): the rig's own pull is the model, and the "lab" is that pull read through a
 * sensor (ad_sensor_read, not the diagnosis's transform) that reads 1.5 ms late, with AR(1)
 * noise. The diagnosis must name the delay and recover it within 15 %, with a CI covering
 * it; the same pull read with noise alone must not be explained by any effect. */
static ad_diagnosis *diagnose_lab(const ad_sensor_def *sn, ad_diagnosis_summary *s)
{
    ad_recording *lab;
    ck_assert_int_eq(ad_sensor_read(sn, rig_pull_rec, NULL, &lab), AD_OK);
    ad_diagnosis_def dd = ad_diagnosis_def_default();
    dd.bootstrap_sets = 40;
    ad_diagnosis *g;
    ck_assert_int_eq(ad_diagnosis_create(&dd, &g), AD_OK);
    const ad_recording *seeds[1] = {rig_pull_rec};
    ck_assert_msg(ad_diagnosis_add_condition(g, "depth10", lab, seeds, 1) == AD_OK, "%s", ad_diagnosis_errmsg(g));
    ck_assert_msg(ad_diagnosis_run(g) == AD_OK, "%s", ad_diagnosis_errmsg(g));
    ck_assert_int_eq(ad_diagnosis_summary_get(g, s), AD_OK);
    ad_recording_destroy(lab);
    return g;
}

START_TEST(diagnosis_names_a_sensor_delay_on_dem_curves)
{
    ck_assert_msg(rig_pull_rec, "rig pull failed: %s", ad_last_error());
    ad_sensor_def sn = ad_sensor_def_default();
    sn.noise_sd_N = 0.2, sn.noise_ar1 = 0.3, sn.sample_rate_Hz = 5000, sn.delay_s = 1.5e-3, sn.seed = 7;
    sn.anchor_channels = 1;
    ad_diagnosis_summary s;
    ad_diagnosis *g = diagnose_lab(&sn, &s);
    ck_assert_msg(s.verdict == AD_VERDICT_EXPLAINED && s.effect == AD_EFFECT_DELAY, "verdict %s, effect %s: %s",
                  ad_verdict_name(s.verdict), ad_effect_name(s.effect), s.message);
    ck_assert_rel(s.params[0], 1.5e-3, 0.15, "fitted delay (s)");
    ck_assert_msg(s.ci_lo[0] <= 1.5e-3 && 1.5e-3 <= s.ci_hi[0], "95 %% CI [%g, %g] s covers 1.5 ms", s.ci_lo[0],
                  s.ci_hi[0]);
    ck_assert_msg(s.rms_after_N < 0.5 * s.rms_before_N, "force RMS %g -> %g N", s.rms_before_N, s.rms_after_N);
    ad_diagnosis_destroy(g);
    sn.delay_s = 0;
    g = diagnose_lab(&sn, &s);
    ck_assert_msg(s.verdict != AD_VERDICT_EXPLAINED && s.verdict != AD_VERDICT_AMBIGUOUS,
                  "noise alone: verdict %s (%s)", ad_verdict_name(s.verdict), s.message);
    ad_diagnosis_destroy(g);
}
END_TEST

START_TEST(bearing_friction_law)
{
    const ad_vec3 n = {0, 2, 0}; /* any length */
    const double N = 9.81, mu = 0.01, c = 3.0, v0 = 1e-4;
    /* sliding fast along x: Coulomb μN (tanh → 1) plus c|v|, against the motion */
    ad_vec3 f = ad_bearing_friction((ad_vec3){0.2, 0, 0}, n, N, mu, c, v0);
    ck_assert_close(f.x, -(mu * N * tanh(0.2 / v0) + c * 0.2), 1e-12, "fast: −(μN + c v) (N)");
    ck_assert_close(f.y, 0, 0, "no force along the normal (N)");
    /* the normal velocity component is ignored: same in-plane force */
    ad_vec3 g = ad_bearing_friction((ad_vec3){0.2, 5.0, 0}, n, N, mu, c, v0);
    ck_assert_close(g.x, f.x, 1e-15, "out-of-plane velocity ignored (N)");
    /* oblique in-plane motion: along −v̂ with the same magnitude */
    ad_vec3 h = ad_bearing_friction((ad_vec3){0.12, 0, 0.16}, n, N, mu, c, v0);
    ck_assert_close(sqrt(h.x * h.x + h.z * h.z), -f.x, 1e-12, "magnitude depends on |v| only (N)");
    ck_assert_close(h.x / h.z, 0.12 / 0.16, 1e-12, "direction −v̂");
    /* slow: the regularised Coulomb part is μN tanh(|v|/v₀) ≈ μN |v|/v₀ */
    ad_vec3 s = ad_bearing_friction((ad_vec3){1e-7, 0, 0}, n, N, 0.0 + mu, 0, v0);
    ck_assert_rel(s.x, -mu * N * 1e-3, 1e-6, "creeping: linear in v (N)");
    ad_vec3 z = ad_bearing_friction((ad_vec3){0, 1, 0}, n, N, mu, c, v0);
    ck_assert_close(z.x + z.y + z.z, 0, 0, "at rest in the plane: no force");
}
END_TEST

/* ---- the sensor model on an analytic simulated curve ---- */
static ad_recording *ramp_recording(size_t n, double dt, double slope)
{
    static const char *const cols[] = {"time_s", "force_N", "displacement_m", "anchor1_force_N",
                                       "anchor2_force_N"};
    ad_recording *r;
    ck_assert_int_eq(ad_recording_create(cols, 5, &r), AD_OK);
    ck_assert_int_eq(ad_recording_set_meta_double(r, "depth_m", 0.01), AD_OK);
    for (size_t i = 0; i < n; i++) {
        const double t = i * dt, row[5] = {t, slope * t, 1e-3 * t, 0.5 * slope * t, 0.25 * slope * t};
        ck_assert_int_eq(ad_recording_append(r, row), AD_OK);
    }
    return r;
}

/* The instrument applied at the run's own times (ad_sensor_apply, the diagnosis's final run
 * of a sensor effect): gain · F(t − delay) + offset exactly on an irregular time base whose end
 * is no multiple of any rate (ad_sensor_read at 2 kHz ends up to 0.5 ms early), every row kept;
 * the other columns copied; noise or a disturbance refused by name. */
START_TEST(sensor_applied_at_the_runs_own_times)
{
    static const char *const cols[] = {"time_s", "force_N", "displacement_m", "anchor1_force_N"};
    ad_recording *sim;
    ck_assert_int_eq(ad_recording_create(cols, 4, &sim), AD_OK);
    for (size_t i = 0; i < 36; i++) {
        const double t = i * 0.00049994929470120741, row[4] = {t, 1000.0 * t, 1e-3 * t, 0.5 + t};
        ck_assert_int_eq(ad_recording_append(sim, row), AD_OK);
    }
    ad_sensor_def sn = ad_sensor_def_default();
    sn.gain = 0.9, sn.offset_N = 3.0, sn.delay_s = 0.002, sn.noise_sd_N = 0.0;
    ad_recording *r;
    ck_assert_msg(ad_sensor_apply(&sn, sim, &r) == AD_OK, "%s", ad_last_error());
    ck_assert_uint_eq(ad_recording_row_count(r), 36);
    ck_assert_int_eq(ad_recording_column_count(r), 4);
    const double *t = ad_recording_column_named(r, "time_s"), *f = ad_recording_column_named(r, "force_N");
    const double *x = ad_recording_column_named(r, "displacement_m"), *a1 = ad_recording_column_named(r, "anchor1_force_N");
    const double *ts = ad_recording_column_named(sim, "time_s");
    for (size_t i = 0; i < 36; i++) {
        ck_assert_msg(t[i] == ts[i], "row %zu: time %.17g, the run's %.17g", i, t[i], ts[i]);
        ck_assert_close(f[i], 0.9 * 1000.0 * fmax(0.0, t[i] - 0.002) + 3.0, 1e-9, "gain · F(t − delay) + offset (N)");
        ck_assert_close(x[i], 1e-3 * t[i], 1e-18, "displacement copied (m)");
        ck_assert_close(a1[i], 0.5 + t[i], 1e-15, "anchor copied (N)");
    }
    ad_recording_destroy(r);
    /* ad_sensor_read of the same run at 2 kHz: one row short of its end */
    sn.sample_rate_Hz = 2000;
    ck_assert_int_eq(ad_sensor_read(&sn, sim, NULL, &r), AD_OK);
    ck_assert_uint_eq(ad_recording_row_count(r), 35);
    ad_recording_destroy(r);
    sn.noise_sd_N = 0.2;
    r = NULL;
    ck_assert_int_eq(ad_sensor_apply(&sn, sim, &r), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_last_error(), "noise_sd_N must be 0"));
    ck_assert_ptr_null(r);
    sn.noise_sd_N = 0.0;
    sn.creep_fraction = 0.05, sn.creep_time_s = 1e-3;
    ck_assert_int_eq(ad_sensor_apply(&sn, sim, &r), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_last_error(), "creep_fraction must be 0"));
    sn.creep_fraction = 0.0;
    sn.gain = -1.0;
    ck_assert_int_eq(ad_sensor_apply(&sn, sim, &r), AD_ERR_INVALID);
    ck_assert_int_eq(ad_sensor_apply(NULL, sim, &r), AD_ERR_NULL);
    ad_recording_destroy(sim);
}
END_TEST

START_TEST(sensor_reads_gain_offset_delay_and_correlated_noise)
{
    ad_recording *sim = ramp_recording(1001, 1e-4, 1000.0); /* F = 1000 N/s · t over 0.1 s */
    ad_sensor_def sn = ad_sensor_def_default();
    sn.gain = 1.5, sn.offset_N = 2.0, sn.delay_s = 0.01, sn.noise_sd_N = 0.0, sn.sample_rate_Hz = 2000;
    sn.anchor_channels = 1;
    ad_recording *r;
    ck_assert_int_eq(ad_sensor_read(&sn, sim, "test", &r), AD_OK);
    ck_assert_str_eq(ad_recording_meta(r, "depth_m"), ad_recording_meta(sim, "depth_m"));
    const size_t n = ad_recording_row_count(r);
    ck_assert_uint_eq(n, 201);
    const double *t = ad_recording_column_named(r, "time_s"), *f = ad_recording_column_named(r, "force_N");
    const double *x = ad_recording_column_named(r, "displacement_m");
    const double *a2 = ad_recording_column_named(r, "anchor2_force_N");
    ck_assert_ptr_nonnull(a2);
    for (size_t i = 0; i < n; i++) {
        const double want = 1.5 * 1000.0 * fmax(0.0, t[i] - 0.01) + 2.0;
        ck_assert_close(f[i], want, 1e-9, "gain · F(t − delay) + offset (N)");
        ck_assert_close(x[i], 1e-3 * t[i], 1e-15, "displacement read exactly (m)");
        ck_assert_close(a2[i], 250.0 * t[i], 1e-9, "anchor gauge: on time, no gain or offset (N)");
    }
    ad_recording_destroy(r);
    /* AR(1) noise: sd and lag-1 correlation recovered from 20001 samples (sd of the
       estimates ~ 1 % and 0.01) */
    ad_recording *flat = ramp_recording(20001, 1e-4, 0.0);
    sn = ad_sensor_def_default();
    sn.noise_sd_N = 0.5, sn.noise_ar1 = 0.6, sn.sample_rate_Hz = 1e4;
    ck_assert_int_eq(ad_sensor_read(&sn, flat, NULL, &r), AD_OK);
    f = ad_recording_column_named(r, "force_N");
    const size_t m = ad_recording_row_count(r);
    double s2 = 0, c1 = 0;
    for (size_t i = 0; i < m; i++) {
        s2 += f[i] * f[i];
        if (i)
            c1 += f[i] * f[i - 1];
    }
    ck_assert_rel(sqrt(s2 / m), 0.5, 0.05, "noise sd (N)");
    ck_assert_close(c1 / s2, 0.6, 0.04, "lag-1 correlation");
    ad_recording_destroy(r);
    /* clipping bounds every reading; a bad field is named */
    sn = ad_sensor_def_default();
    sn.clip_N = 30.0;
    ck_assert_int_eq(ad_sensor_read(&sn, sim, NULL, &r), AD_OK);
    f = ad_recording_column_named(r, "force_N");
    double top = 0;
    for (size_t i = 0; i < ad_recording_row_count(r); i++)
        top = fmax(top, f[i]);
    ck_assert_close(top, 30.0, 1e-12, "clipped at clip_N (N)");
    ad_recording_destroy(r);
    sn.noise_ar1 = 1.0;
    ck_assert_int_eq(ad_sensor_read(&sn, sim, NULL, &r), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_last_error(), "noise_ar1"));
    ad_recording_destroy(flat);
    ad_recording_destroy(sim);
}
END_TEST

START_TEST(rig_misuse)
{
    ad_material_record g = ad_material_record_default();
    ad_rig_def d;
    ck_assert_int_eq(ad_rig_def_init(&d, AD_SCALE_TEST, &g, 0.01), AD_ERR_INVALID); /* no bond */
    g.has_bond = 1;
    ck_assert_int_eq(ad_rig_def_init(&d, AD_SCALE_TEST, &g, 0.0), AD_ERR_INVALID);
    ck_assert_int_eq(ad_rig_def_init(&d, AD_SCALE_TEST, &g, 0.2), AD_ERR_INVALID);
    ck_assert_int_eq(ad_rig_def_init(&d, (ad_scale)7, &g, 0.01), AD_ERR_INVALID);
    ck_assert_int_eq(ad_rig_def_init(NULL, AD_SCALE_TEST, &g, 0.01), AD_ERR_NULL);
    ck_assert_int_eq(ad_rig_def_init(&d, AD_SCALE_TEST, &g, 0.01), AD_OK);
    ad_bed *b;
    ad_probe *p;
    ad_rig_def bad = d;
    bad.probe.legs = 3;
    ck_assert_int_eq(ad_rig_prepare(&bad, &b, &p, NULL), AD_ERR_INVALID);
    bad = d;
    bad.rope_stiffness_N_m = -1;
    ck_assert_int_eq(ad_rig_prepare(&bad, &b, &p, NULL), AD_ERR_INVALID);
    ck_assert_msg(strstr(ad_last_error(), "rope_stiffness_N_m") != NULL, "message names the parameter");
    bad = d;
    bad.bearing_coulomb = -0.1;
    ck_assert_int_eq(ad_rig_prepare(&bad, &b, &p, NULL), AD_ERR_INVALID);
    ck_assert_msg(strstr(ad_last_error(), "bearing_coulomb") != NULL, "message names the parameter");
    bad = d;
    bad.step_rise_s = -0.01;
    ck_assert_int_eq(ad_rig_prepare(&bad, &b, &p, NULL), AD_ERR_INVALID);
    ck_assert_msg(strstr(ad_last_error(), "step_rise_s") != NULL, "message names the parameter");
    bad.step_rise_s = d.max_time_s;
    ck_assert_int_eq(ad_rig_prepare(&bad, &b, &p, NULL), AD_ERR_INVALID);
    bad = d;
    bad.tilt_deg = 45;
    ck_assert_int_eq(ad_rig_prepare(&bad, &b, &p, NULL), AD_ERR_INVALID);
    bad = d;
    bad.soil.bond.normal_stiffness_N_m3 = bad.soil.bond.shear_stiffness_N_m3 = 1e12;
    bad.soil.bond.critical_normal_stress_Pa = bad.soil.bond.critical_shear_stress_Pa = 1e7;
    bad.soil.material = (ad_material_def){.shear_modulus_Pa = 1e9, .poisson_ratio = 0.25, .density_kg_m3 = 2300};
    bad.bed.site_strength_factor[1] = -0.5; /* refused before anything is packed */
    ck_assert_int_eq(ad_rig_prepare(&bad, &b, &p, NULL), AD_ERR_INVALID);
    ck_assert_msg(strstr(ad_last_error(), "site_strength_factor[1]") != NULL, "message names the parameter: %s", ad_last_error());
}
END_TEST

Suite *suite_validate(void)
{
    Suite *s = suite_create("validate");
    TCase *t = tcase_create("surface");
    tcase_add_test(t, failure_surface_counts_cells_and_depth);
    tcase_add_test(t, rig_misuse);
    tcase_add_test(t, bearing_friction_law);
    tcase_add_test(t, sensor_reads_gain_offset_delay_and_correlated_noise);
    tcase_add_test(t, sensor_applied_at_the_runs_own_times);
    suite_add_tcase(s, t);
    TCase *r = tcase_create("rig");
    tcase_set_timeout(r, AD_TEST_TIMEOUT_S);
    tcase_add_unchecked_fixture(r, rig_setup, rig_teardown);
    tcase_add_test(r, rig_planar_joint_and_rope_spring_law);
    tcase_add_test(r, rig_rope_peak_within_the_step_bracket);
    tcase_add_test(r, diagnosis_names_a_sensor_delay_on_dem_curves);
    suite_add_tcase(s, r);
    return s;
}
