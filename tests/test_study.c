/* Study mechanics without DEM: load directions and profiles, the bracket search against a
 * known threshold, pull-out sequence classification, and the force-closure LP against
 * hand-solvable statics. */
#include <math.h>

#include <anchordem/anchordem.h>

#include "suites.h"

#define AD_PI 3.14159265358979323846

START_TEST(direction_vectors)
{
    ad_vec3 d = ad_load_direction(0, 0, 0);
    ck_assert_close(d.z, 1.0, 1e-15, "vertical 0: +z");
    d = ad_load_direction(0, 90, 0);
    ck_assert_close(d.x, 1.0, 1e-15, "h 0, v 90: along leg 1 (+x)");
    ck_assert_close(d.z, 0.0, 1e-15, "h 0, v 90: horizontal");
    d = ad_load_direction(60, 90, 0);
    ck_assert_close(d.x, 0.5, 1e-15, "h 60: cos 60");
    ck_assert_close(d.y, sqrt(3) / 2, 1e-15, "h 60: sin 60");
    d = ad_load_direction(30, 60, 90);
    ck_assert_close(d.x, sin(AD_PI / 3) * cos(AD_PI * 2 / 3), 1e-15, "leg 1 at 90°: x");
    ck_assert_close(d.z, 0.5, 1e-15, "v 60: cos 60");
    for (int h = 0; h < 360; h += 17)
        for (int v = 0; v <= 180; v += 13) {
            d = ad_load_direction(h, v, 12);
            ck_assert_close(d.x * d.x + d.y * d.y + d.z * d.z, 1.0, 1e-14, "unit length");
        }
}
END_TEST

START_TEST(load_profiles)
{
    ad_load_def l = ad_load_def_default();
    l.magnitude_N = 80;
    l.start_s = 0.01;
    ck_assert_close(ad_load_magnitude_at(&l, 0.0), 0.0, 0, "before onset");
    ck_assert_close(ad_load_magnitude_at(&l, 0.01), 80.0, 0, "sudden step");
    l.rise_s = 0.02;
    ck_assert_close(ad_load_magnitude_at(&l, 0.02), 40.0, 1e-12, "half way up the rise");
    ck_assert_close(ad_load_magnitude_at(&l, 0.5), 80.0, 0, "held");
    l.profile = AD_LOAD_RAMP;
    l.rate_N_s = 100;
    l.magnitude_N = 0;
    ck_assert_close(ad_load_magnitude_at(&l, 1.01), 100.0, 1e-12, "ramp, no cap");
    l.magnitude_N = 50;
    ck_assert_close(ad_load_magnitude_at(&l, 1.01), 50.0, 0, "ramp capped");
}
END_TEST

typedef struct oracle {
    double threshold;
    int calls;
} oracle;

static int holds_below(double f, void *user)
{
    oracle *o = user;
    o->calls++;
    return f < o->threshold;
}

START_TEST(bracket_finds_threshold)
{
    const double starts[] = {50, 500, 83.7, 10, 2000};
    for (int i = 0; i < 5; i++) {
        oracle o = {83.7, 0};
        ad_bracket b;
        ck_assert_int_eq(ad_bracket_search(holds_below, &o, starts[i], 10, 1e4, &b), AD_OK);
        ck_assert_close(b.stable_N, 80, 0, "largest stable on the 10 N grid");
        ck_assert_close(b.failed_N, 90, 0, "smallest failing on the 10 N grid");
        ck_assert_int_eq(b.trials, o.calls);
        /* doubling steps out from the start, then bisection: 2 log2(|start − 84|/10) + 3 */
        ck_assert_msg(b.trials <= 16, "start %g: %d trials (bracket + bisection should be ~log)",
                      starts[i], b.trials);
    }
    /* a first guess on either side of the threshold, one grid step away: two trials */
    const double near[] = {80, 90, 77};
    for (int i = 0; i < 3; i++) {
        oracle o = {83.7, 0};
        ad_bracket b;
        ck_assert_int_eq(ad_bracket_search(holds_below, &o, near[i], 10, 1e4, &b), AD_OK);
        ck_assert_close(b.stable_N, 80, 0, "largest stable from a near guess");
        ck_assert_close(b.failed_N, 90, 0, "smallest failing from a near guess");
        ck_assert_int_eq(b.trials, 2);
    }
    oracle weak = {4, 0};
    ad_bracket b;
    ck_assert_int_eq(ad_bracket_search(holds_below, &weak, 50, 10, 1e4, &b), AD_OK);
    ck_assert_close(b.stable_N, 0, 0, "nothing holds: 0 N is the stable end");
    ck_assert_close(b.failed_N, 10, 0, "first grid load fails");
    oracle strong = {1e9, 0};
    ck_assert_int_eq(ad_bracket_search(holds_below, &strong, 50, 10, 1000, &b), AD_ERR_NOT_CONVERGED);
    ck_assert_int_eq(ad_bracket_search(holds_below, &strong, 50, 0, 1000, &b), AD_ERR_INVALID);
    ck_assert_int_eq(ad_bracket_search(holds_below, &strong, 50, 10, 5, &b), AD_ERR_INVALID);
}
END_TEST

static int fails_with_error(double f, void *user)
{
    (void)f;
    (void)user;
    return AD_ERR_DIVERGED;
}

START_TEST(bracket_passes_errors)
{
    ad_bracket b;
    ck_assert_int_eq(ad_bracket_search(fails_with_error, NULL, 50, 10, 1e4, &b), AD_ERR_DIVERGED);
}
END_TEST

START_TEST(pullout_sequences)
{
    ad_scenario_result r = {0};
    r.anchors_out = 3;
    r.pullout_order[0] = 0, r.pullout_order[1] = 2, r.pullout_order[2] = 1;
    r.anchor_out_time_s[0] = 0.56, r.anchor_out_time_s[2] = 0.565, r.anchor_out_time_s[1] = 0.86;
    ck_assert_str_eq(ad_pullout_sequence(&r, 3, 0.02), "two-then-one");
    r.anchor_out_time_s[2] = 0.7;
    ck_assert_str_eq(ad_pullout_sequence(&r, 3, 0.02), "one-by-one");
    r.anchor_out_time_s[1] = 0.71;
    ck_assert_str_eq(ad_pullout_sequence(&r, 3, 0.02), "one-then-two");
    r.anchor_out_time_s[2] = 0.561, r.anchor_out_time_s[1] = 0.562;
    ck_assert_str_eq(ad_pullout_sequence(&r, 3, 0.02), "all-together");
    r.anchors_out = 0;
    ck_assert_str_eq(ad_pullout_sequence(&r, 3, 0.02), "none");
}
END_TEST

/* Three vertical anchors (axes −z) at 120°, footpads at the same points. */
static ad_closure_def vertical_probe(void)
{
    ad_closure_def c = ad_closure_def_default();
    c.legs = 3;
    c.com_m = (ad_vec3){0, 0, 0.15};
    for (int k = 0; k < 3; k++) {
        const double a = 2 * AD_PI * k / 3;
        c.anchor_point_m[k] = (ad_vec3){0.2 * cos(a), 0.2 * sin(a), -0.05};
        c.anchor_axis[k] = (ad_vec3){0, 0, -1};
        c.footpad_point_m[k] = (ad_vec3){0.2 * cos(a), 0.2 * sin(a), 0};
        c.pullout_N[k] = 40;
        c.push_N[k] = 400;
        c.lateral_N[k] = 25;
    }
    c.footpad_friction = 0.5;
    return c;
}

START_TEST(closure_statics)
{
    ad_closure_def c = vertical_probe();
    double F;
    /* straight pull: the three anchors at capacity, footpads cannot pull */
    ck_assert_int_eq(ad_closure_critical(&c, (ad_vec3){0, 0, 1}, &F), AD_OK);
    ck_assert_close(F, 120.0, 1e-6, "vertical pull = 3 × pull-out");
    /* with a weight of 30 N the pull must also lift it */
    c.weight_N = (ad_vec3){0, 0, -30};
    ck_assert_int_eq(ad_closure_critical(&c, (ad_vec3){0, 0, 1}, &F), AD_OK);
    ck_assert_close(F, 150.0, 1e-6, "vertical pull = 3 × pull-out + weight");
    c.weight_N = (ad_vec3){0, 0, 0};
    /* pushing down: footpads take any compression → unbounded */
    ck_assert_int_eq(ad_closure_critical(&c, (ad_vec3){0, 0, -1}, &F), AD_OK);
    ck_assert_msg(isinf(F), "pushing into the ground is unbounded, got %g", F);
    /* three-fold symmetry of the LP: a direction and its 120° turn */
    for (int v = 10; v <= 90; v += 40) {
        double F0, F1;
        ck_assert_int_eq(ad_closure_critical(&c, ad_load_direction(20, v, 0), &F0), AD_OK);
        ck_assert_int_eq(ad_closure_critical(&c, ad_load_direction(140, v, 0), &F1), AD_OK);
        ck_assert_rel(F1, F0, 1e-9, "120° turn gives the same closure force");
        /* the vertical part of the load needs the anchors: λ cos v ≤ 3 × pull-out */
        ck_assert_msg(F0 > 0 && F0 * cos(v * AD_PI / 180) <= 120.0 + 1e-6,
                      "vertical equilibrium bounds the load (v %d: %g N)", v, F0);
    }
    /* horizontal: lateral capacity and friction from the anchors' pull, finite */
    ck_assert_int_eq(ad_closure_critical(&c, ad_load_direction(20, 90, 0), &F), AD_OK);
    ck_assert_msg(F > 75 && isfinite(F), "horizontal load beyond the lateral capacity 3 × 25 N: %g", F);
    /* misuse */
    c.sides = 2;
    ck_assert_int_eq(ad_closure_critical(&c, (ad_vec3){0, 0, 1}, &F), AD_ERR_INVALID);
    c = vertical_probe();
    ck_assert_int_eq(ad_closure_critical(&c, (ad_vec3){0, 0, 0}, &F), AD_ERR_INVALID);
    c.pullout_N[1] = -1;
    ck_assert_int_eq(ad_closure_critical(&c, (ad_vec3){0, 0, 1}, &F), AD_ERR_INVALID);
}
END_TEST

START_TEST(closure_horizontal_friction)
{
    /* no anchor capacity at all, weight 100 N: a horizontal load is held by friction only,
     * μ W within the inscribed-pyramid factor cos(π/m) */
    ad_closure_def c = vertical_probe();
    for (int k = 0; k < 3; k++)
        c.pullout_N[k] = c.push_N[k] = c.lateral_N[k] = 0;
    c.com_m.z = 0.0; /* no overturning moment */
    c.weight_N = (ad_vec3){0, 0, -100};
    c.sides = 64;
    double F;
    ck_assert_int_eq(ad_closure_critical(&c, (ad_vec3){1, 0, 0}, &F), AD_OK);
    /* between the inscribed and the circumscribed pyramid */
    ck_assert_msg(F >= 0.5 * 100 * cos(AD_PI / 64) - 1e-9 && F <= 0.5 * 100 + 1e-9,
                  "sliding: μ W cos(π/64) ≤ F ≤ μ W, got %.9g", F);
}
END_TEST

Suite *suite_study(void)
{
    Suite *s = suite_create("study");
    TCase *t = tcase_create("mechanics");
    tcase_add_test(t, direction_vectors);
    tcase_add_test(t, load_profiles);
    tcase_add_test(t, bracket_finds_threshold);
    tcase_add_test(t, bracket_passes_errors);
    tcase_add_test(t, pullout_sequences);
    tcase_add_test(t, closure_statics);
    tcase_add_test(t, closure_horizontal_friction);
    suite_add_tcase(s, t);
    return s;
}
