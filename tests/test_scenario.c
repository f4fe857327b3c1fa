/* The probe in a bed and the loading scenario at test scale: the bed's reaction on a probe
 * resting under gravity balances its weight, trials
 * stop by the rules (a huge pull fails with the anchors out, no load stays stable, a rope's
 * tension follows k·v·t while the probe holds), and a copy runs bit-identically. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include <anchordem/anchordem.h>

#include "suites.h"

static ad_bed *g_bed;
static ad_probe *g_probe;
static ad_anchoring_study_def g_def;
static ad_insert_report g_ins;

static ad_material_record test_soil(void)
{
    ad_material_record r = ad_material_record_default();
    snprintf(r.name, sizeof r.name, "soil");
    r.material = (ad_material_def){.shear_modulus_Pa = 1e8, .poisson_ratio = 0.3, .density_kg_m3 = 2600};
    r.contact = ad_contact_def_default();
    r.contact.restitution = 0.4;
    r.contact.sliding_friction = 0.6;
    r.contact_wall = r.contact;
    r.contact_wall.sliding_friction = 0.5;
    r.has_bond = 1;
    r.bond = ad_bond_model_def_default();
    r.bond.normal_stiffness_N_m3 = 5e9;
    r.bond.shear_stiffness_N_m3 = 2e9;
    r.bond.critical_normal_stress_Pa = r.bond.critical_shear_stress_Pa = 3e5;
    r.bond.damping_ratio = 0.1;
    return r;
}

/* One prepared test-scale bed with a three-leg probe, shared by the cases: prepared once in
 * Check's parent process (an unchecked fixture), before the cases fork. */
static ad_status g_prep = AD_ERR_STATE;
static char g_prep_msg[400];

static void setup(void)
{
    ad_material_record soil = test_soil();
    g_prep = ad_anchoring_study_def_init(&g_def, AD_SCALE_TEST, &soil);
    g_def.bed.prep_gravity_m_s2 = (ad_vec3){0, 0, -9.81};
    g_def.bed.settle_time_s = 0.15; /* the suite's budget; the mechanics do not need more */
    if (g_prep == AD_OK)
        g_prep = ad_anchoring_prepare(&g_def, &g_bed, &g_probe, &g_ins);
    snprintf(g_prep_msg, sizeof g_prep_msg, "%s", ad_last_error());
}

static void prepare(void)
{
    ck_assert_msg(g_prep == AD_OK, "prepare: %s", g_prep_msg);
}

START_TEST(probe_carries_its_weight)
{
    /* its own bed: prepared and rested at 1 g, the probe released to come to rest. It lands
       on its footpads with its anchors out of the bed, and the anchors are then put back in
       their holes (docs/probe.md §11), wished in place (no pre-strain: the def's own default;
       a pre-strained anchor is pressed sideways by its hole, §11) */
    ad_material_record soil = test_soil();
    ad_anchoring_study_def d;
    ck_assert_int_eq(ad_anchoring_study_def_init(&d, AD_SCALE_TEST, &soil), AD_OK);
    d.bed.prep_gravity_m_s2 = (ad_vec3){0, 0, -9.81};
    d.bed.rest_gravity_m_s2 = (ad_vec3){0, 0, -9.81};
    d.bed.rest_released = 1;
    d.bed.anchor_prestrain = 0.0;
    /* the loose bed at 1 g is still subsiding after 0.2 s (the net anchor load then 1.3 % of
       the weight; 0.49 % after 0.3 s, 0.40 % after 0.4 s, measured) */
    d.bed.settle_time_s = 0.3;
    ad_bed *b;
    ad_probe *p;
    ad_insert_report ir;
    ck_assert_msg(ad_anchoring_prepare(&d, &b, &p, &ir) == AD_OK, "%s", ad_last_error());
    ad_probe_parts pt;
    ck_assert_int_eq(ad_probe_parts_get(p, &pt), AD_OK);
    const double W = pt.total_mass_kg * 9.81;
    /* the bed's reaction on all shapes, averaged over 0.05 s, balances the weight */
    const long n = (long)(0.05 / ad_bed_time_step(b));
    ad_vec3 sum = {0, 0, 0}, pads = {0, 0, 0}, anchor[AD_MAX_LEGS];
    memset(anchor, 0, sizeof anchor);
    for (long s = 0; s < n; s++) {
        ck_assert_int_eq(ad_bed_step(b, 1), AD_OK);
        for (int k = 0; k < pt.legs; k++) {
            ad_vec3 f, a;
            ad_probe_shape_load(p, pt.footpad_shape[k], &f, NULL);
            ad_probe_shape_load(p, pt.anchor_shape[k], &a, NULL);
            sum.x += f.x + a.x, sum.y += f.y + a.y, sum.z += f.z + a.z;
            pads.z += f.z;
            anchor[k].x += a.x, anchor[k].y += a.y, anchor[k].z += a.z;
        }
        ad_vec3 f;
        ad_probe_shape_load(p, pt.body_shape, &f, NULL);
        sum.x += f.x, sum.y += f.y, sum.z += f.z;
    }
    ck_assert_rel(sum.z / (double)n, W, 0.01, "total bed reaction = probe weight");
    ck_assert_msg(fabs(sum.x) / (double)n < 0.01 * W && fabs(sum.y) / (double)n < 0.01 * W,
                  "no net horizontal reaction at rest");
    /* the weight is on the footpads, not on the anchors: the anchors' vertical load (their
       sum) below 1 % of the weight (measured 0.03 %; 99.9 % before the landing step) */
    double anchor_z = 0.0, anchor_norms = 0.0;
    ad_vec3 net = {0, 0, 0};
    for (int k = 0; k < pt.legs; k++) {
        net.x += anchor[k].x / (double)n, net.y += anchor[k].y / (double)n, net.z += anchor[k].z / (double)n;
        anchor_z += anchor[k].z / (double)n;
        anchor_norms += sqrt(anchor[k].x * anchor[k].x + anchor[k].y * anchor[k].y + anchor[k].z * anchor[k].z) /
                        (double)n;
    }
    const double share_tol = 0.01;
    ck_assert_msg(fabs(anchor_z) < share_tol * W, "anchors carry %g N of the %g N weight; must be < %g %%", anchor_z,
                  W, 100 * share_tol);
    ck_assert_msg(pads.z / (double)n > (1 - share_tol) * W, "footpads carry %g N of the %g N weight; must be > %g %%",
                  pads.z / (double)n, W, 100 * (1 - share_tol));
    /* the net force the anchors carry, |Σ_k F_k|, below 1 % of the weight (measured 0.49 %) */
    const double net_norm = sqrt(net.x * net.x + net.y * net.y + net.z * net.z);
    ck_assert_msg(net_norm < share_tol * W, "net anchor force %g N; must be < %g %% of %g N", net_norm,
                  100 * share_tol, W);
    /* each anchor's own load, Σ_k |F_k| (not only its vertical part): the grains that touch
       the rods press each of them sideways a little (0.1–0.3 N), in directions that largely
       cancel. Bound 3 % of the weight; measured 1.6–2.3 % (docs/probe.md §11) */
    const double norm_tol = 0.03;
    ck_assert_msg(anchor_norms < norm_tol * W, "sum over anchors of |F| = %g N; must be < %g %% of %g N",
                  anchor_norms, 100 * norm_tol, W);
    ck_assert_msg(ir.landed_m > 0 && ir.anchor_shift_m < 2 * d.bed.fine.radius_m,
                  "landed %g m, anchors shifted %g m against their legs", ir.landed_m, ir.anchor_shift_m);
    ad_probe_destroy(p);
    ad_bed_destroy(b);
}
END_TEST

START_TEST(huge_pull_fails_with_anchors_out)
{
    prepare();
    ad_scenario_def sd = g_def.critical.trial;
    sd.load.magnitude_N = 5000;
    sd.load.vertical_deg = 0;
    sd.record_trace = 1;
    ad_scenario_result r;
    ck_assert_msg(ad_scenario_run(&sd, g_bed, g_probe, &r) == AD_OK, "%s", ad_last_error());
    ck_assert_int_eq(r.outcome, AD_OUTCOME_FAILED);
    ck_assert_msg(r.failure_time_s < 0.1, "a 5 kN pull fails early, at %g s", r.failure_time_s);
    ck_assert_msg(r.bonds_broken > 0, "pulling out breaks bonds");
    ck_assert_msg(ad_trace_rows(r.trace) > 3, "trace has rows");
    const int c = ad_trace_column(r.trace, "load_z_N");
    ck_assert_int_ge(c, 0);
    ck_assert_close(ad_trace_value(r.trace, 0, c), 5000, 1e-9, "load z of a vertical step");
    ad_trace_destroy(r.trace);
}
END_TEST

START_TEST(no_load_is_stable_and_copies_agree)
{
    prepare();
    ad_scenario_def sd = g_def.critical.trial;
    sd.load.magnitude_N = 0;
    sd.stop.stable_after_s = 0.02; /* short holds: the rule, not the physics, is tested */
    sd.stop.stable_hold_s = 0.05;
    /* the rigidly mounted probe rings on its pre-strained anchors at ~1 mm/s after its short
       preparation here (suite budget: settle_time_s 0.15) */
    sd.stop.stable_speed_m_s = 5e-3;
    ad_scenario_result r1, r2;
    ck_assert_int_eq(ad_scenario_run(&sd, g_bed, g_probe, &r1), AD_OK);
    ck_assert_int_eq(r1.outcome, AD_OUTCOME_STABLE);
    ck_assert_close(r1.end_time_s, sd.stop.stable_after_s + sd.stop.stable_hold_s, 2 * sd.sample_interval_s,
                    "stable as soon as the hold time has passed");
    /* each trial runs on its own copy: the same trial twice is bit-identical */
    ck_assert_int_eq(ad_scenario_run(&sd, g_bed, g_probe, &r2), AD_OK);
    ck_assert_msg(r1.peak_anchoring_force_N == r2.peak_anchoring_force_N &&
                      r1.max_displacement_m == r2.max_displacement_m,
                  "trials on copies are identical");
}
END_TEST

/* The time limit judged by the motion: a probe still moving when time runs out is MOVING (it
 * has not shown it holds), one at rest is TIME_LIMIT; the drift speed is the centre of mass's
 * displacement over the last stable_hold_s divided by that time, read back from the trace. */
START_TEST(time_limit_tells_moving_from_at_rest)
{
    prepare();
    ad_scenario_def sd = g_def.critical.trial;
    sd.load.magnitude_N = 300; /* tears the anchors out: the probe accelerates away */
    sd.load.vertical_deg = 0;
    sd.stop.max_time_s = 0.02;
    sd.stop.fail_displacement_m = 10.0;  /* no failure rule ends it: the time limit does */
    sd.stop.anchor_out_fraction = 2.0;
    sd.stop.stable_hold_s = 0.005;
    sd.record_trace = 1;
    ad_scenario_result r;
    ck_assert_msg(ad_scenario_run(&sd, g_bed, g_probe, &r) == AD_OK, "%s", ad_last_error());
    ck_assert_int_eq(r.outcome, AD_OUTCOME_MOVING);
    ck_assert_str_eq(ad_outcome_name(r.outcome), "moving");
    const size_t n = ad_trace_rows(r.trace);
    const long w = (long)ceil(sd.stop.stable_hold_s / sd.sample_interval_s - 1e-9);
    ck_assert_int_gt((long)n, w);
    const int cx = ad_trace_column(r.trace, "displacement_x_m"), cy = ad_trace_column(r.trace, "displacement_y_m"),
              cz = ad_trace_column(r.trace, "displacement_z_m");
    const size_t a = n - 1, b = n - 1 - (size_t)w;
    const double dx = ad_trace_value(r.trace, a, cx) - ad_trace_value(r.trace, b, cx),
                 dy = ad_trace_value(r.trace, a, cy) - ad_trace_value(r.trace, b, cy),
                 dz = ad_trace_value(r.trace, a, cz) - ad_trace_value(r.trace, b, cz);
    const double dt = ad_trace_value(r.trace, a, 0) - ad_trace_value(r.trace, b, 0);
    ck_assert_rel(r.end_drift_speed_m_s, sqrt(dx * dx + dy * dy + dz * dz) / dt, 1e-9,
                  "drift speed = displacement over the last hold / its duration");
    ck_assert_msg(r.end_drift_speed_m_s > 100 * sd.stop.stable_speed_m_s, "torn out: %g m/s",
                  r.end_drift_speed_m_s);
    ad_trace_destroy(r.trace);
    /* the search counts it failing by default, held if asked */
    ad_critical_def c = g_def.critical;
    ck_assert_int_eq(c.moving_fails, 1);
    ck_assert_int_eq(ad_critical_trial_held(&c, &r), 0);
    c.moving_fails = 0;
    ck_assert_int_eq(ad_critical_trial_held(&c, &r), 1);

    /* no load, the stability rule out of reach (it starts after the limit): at rest */
    ad_scenario_def s0 = g_def.critical.trial;
    s0.load.magnitude_N = 0;
    s0.stop.max_time_s = 0.06;
    s0.stop.stable_after_s = 1.0;
    s0.stop.stable_hold_s = 0.02;
    s0.stop.stable_speed_m_s = 5e-3; /* the ringing of no_load_is_stable_and_copies_agree */
    ck_assert_int_eq(ad_scenario_run(&s0, g_bed, g_probe, &r), AD_OK);
    ck_assert_int_eq(r.outcome, AD_OUTCOME_TIME_LIMIT);
    ck_assert_msg(r.end_drift_speed_m_s <= s0.stop.stable_speed_m_s, "at rest: %g m/s", r.end_drift_speed_m_s);
    ck_assert_int_eq(ad_critical_trial_held(&g_def.critical, &r), 1);
}
END_TEST

START_TEST(rope_tension_follows_the_pull)
{
    prepare();
    ad_scenario_def sd = g_def.critical.trial;
    sd.load.profile = AD_LOAD_ROPE;
    sd.load.rope_stiffness_N_m = 2e3;
    sd.load.rope_speed_m_s = 0.05;
    sd.load.vertical_deg = 0;
    sd.stop.max_time_s = 0.04;
    sd.record_trace = 1;
    ad_scenario_result r;
    ck_assert_int_eq(ad_scenario_run(&sd, g_bed, g_probe, &r), AD_OK);
    /* while the anchors hold, the probe barely moves: T ≈ k v t (k v t = 4 N at 0.04 s) */
    const int ct = ad_trace_column(r.trace, "rope_tension_N"), cz = ad_trace_column(r.trace, "displacement_z_m");
    const size_t last = ad_trace_rows(r.trace) - 1;
    const double t = ad_trace_value(r.trace, last, 0);
    const double expect = 2e3 * (0.05 * t - ad_trace_value(r.trace, last, cz));
    ck_assert_rel(ad_trace_value(r.trace, last, ct), expect, 1e-3, "rope tension = k (v t − Δz)");
    /* the probe moves (through the holes' clearance and the bed's give) less than the rope end */
    ck_assert_msg(ad_trace_value(r.trace, last, cz) < 0.5 * 0.05 * t, "the anchored probe holds: "
                  "moved %g m of the rope's %g m", ad_trace_value(r.trace, last, cz), 0.05 * t);
    ad_trace_destroy(r.trace);
}
END_TEST

START_TEST(misuse)
{
    prepare();
    ad_scenario_def sd = g_def.critical.trial;
    ad_scenario_result r;
    sd.load.vertical_deg = 200;
    ck_assert_int_eq(ad_scenario_run(&sd, g_bed, g_probe, &r), AD_ERR_INVALID);
    sd = g_def.critical.trial;
    sd.load.profile = AD_LOAD_RAMP;
    sd.load.rate_N_s = 0;
    ck_assert_int_eq(ad_scenario_run(&sd, g_bed, g_probe, &r), AD_ERR_INVALID);
    ck_assert_msg(strstr(ad_last_error(), "rate_N_s") != NULL, "message names the field");
    sd = g_def.critical.trial;
    sd.stop.max_time_s = -1;
    ck_assert_int_eq(ad_scenario_run(&sd, g_bed, g_probe, &r), AD_ERR_INVALID);
    /* an anchor deeper than the bed */
    ad_anchoring_study_def d = g_def;
    d.probe.anchor_depth_m = 1.0;
    ad_bed *b;
    ad_probe *p;
    ck_assert_int_eq(ad_anchoring_prepare(&d, &b, &p, NULL), AD_ERR_INVALID);
    ck_assert_msg(strstr(ad_last_error(), "depth_m") != NULL, "message names the depth: %s", ad_last_error());
    d = g_def;
    d.probe.legs = 4;
    ck_assert_int_eq(ad_anchoring_prepare(&d, &b, &p, NULL), AD_ERR_INVALID);
    /* a step amplification below 1 (the step would be milder than the ramp) */
    ad_critical_def cd = g_def.critical;
    cd.step_amplification = 0.5;
    ad_critical_result cr;
    ck_assert_int_eq(ad_critical_force(&cd, g_bed, g_probe, 0, 0, &cr), AD_ERR_INVALID);
    ck_assert_msg(strstr(ad_last_error(), "step_amplification") != NULL, "%s", ad_last_error());
}
END_TEST

/* Axial pull-out capacity of anchor 1 on a copy of the prepared bed whose grain–steel
 * sliding friction is scaled by f (short pulls: the peak comes within a millimetre). */
static double pullout_with_wall_friction(double f)
{
    ad_bed *b;
    ad_probe *p;
    ck_assert_int_eq(ad_probe_clone_attached(g_probe, &b, &p), AD_OK);
    ad_contact_def c = g_def.soil.contact_wall;
    c.sliding_friction *= f;
    ck_assert_int_eq(ad_bed_set_contact(b, 0, 1, &c), AD_OK); /* materials: 0 soil, 1 steel */
    ad_anchor_capacity cap;
    ck_assert_msg(ad_anchor_capacity_measure(b, p, 0, 0.1, 0.0015, &cap) == AD_OK, "%s", ad_last_error());
    ad_probe_destroy(p);
    ad_bed_destroy(b);
    return cap.pullout_N;
}

START_TEST(prestrained_anchor_grips_by_friction)
{
    prepare();
    ck_assert_msg(g_def.bed.anchor_prestrain > 0, "the test scale pre-strains its anchors");
    /* The pre-strained rod's grip is Coulomb friction on a locked-in radial pressure:
     * P = μ_w Σ N. In microgravity (1e-4 g, a 2 kg probe) the overburden alone gives
     * Σ N ≲ ρ g z π d L ~ 1e-4 N, so without pre-stress P is ~0 (0.4 N measured, from the
     * grains merely touching); here it must be far above that, and proportional to μ_w:
     * halving μ_w halves P, and a frictionless rod has no grip (the cone tip gives no end
     * bearing when pulled out, and the pressure on it pushes the rod out). */
    const double p1 = pullout_with_wall_friction(1.0);
    const double p_half = pullout_with_wall_friction(0.5);
    const double p0 = pullout_with_wall_friction(0.0);
    const double min_grip_N = 2.0; /* ≥ 5 × the 0.4 N of wished-in-place anchors */
    ck_assert_msg(p1 > min_grip_N, "pre-strained anchor: pull-out capacity %g N > %g N", p1, min_grip_N);
    const double ratio_tol = 0.15; /* grains re-seat during the pull: not exactly Coulomb */
    ck_assert_msg(fabs(p_half / p1 - 0.5) < ratio_tol, "P(μ/2)/P(μ) = %g/%g = %g; Coulomb: 0.5 ± %g", p_half,
                  p1, p_half / p1, ratio_tol);
    ck_assert_msg(p0 < 0.1 * p1, "frictionless rod: P = %g N; must be < 10 %% of %g N", p0, p1);
}
END_TEST

static void teardown(void)
{
    ad_probe_destroy(g_probe);
    ad_bed_destroy(g_bed);
    g_probe = NULL;
    g_bed = NULL;
}

Suite *suite_scenario(void)
{
    Suite *s = suite_create("scenario");
    TCase *t = tcase_create("test-scale probe");
    tcase_set_timeout(t, AD_TEST_TIMEOUT_S);
    tcase_add_unchecked_fixture(t, setup, teardown);
    tcase_add_test(t, probe_carries_its_weight);
    tcase_add_test(t, huge_pull_fails_with_anchors_out);
    tcase_add_test(t, no_load_is_stable_and_copies_agree);
    tcase_add_test(t, time_limit_tells_moving_from_at_rest);
    tcase_add_test(t, rope_tension_follows_the_pull);
    tcase_add_test(t, misuse);
    tcase_add_test(t, prestrained_anchor_grips_by_friction);
    suite_add_tcase(s, t);
    return s;
}
