/* Calib suite, repose case: the heap measurement on synthetic cones of known angle. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <anchordem/anchordem.h>

#include "suites.h"

#define PI 3.14159265358979323846

/* A solid cone of spheres (radius R on a jittered cubic lattice of pitch 2R) standing on
 * z = 0, apex angle given by its slope angle θ: every particle's top lies under the surface
 * z = H − r tan θ. */
static size_t cone(double theta_deg, double base_r, double R, double *x, double *y, double *z, double *rad,
                   size_t cap)
{
    const double t = tan(theta_deg * PI / 180), H = base_r * t;
    size_t n = 0;
    unsigned long s = 99;
    const int m = (int)(base_r / (2 * R)) + 1;
    for (int k = 0; (2 * k + 1) * R < H; k++)
        for (int a = -m; a <= m; a++)
            for (int b = -m; b <= m; b++) {
                double u[3];
                for (int q = 0; q < 3; q++) {
                    s = s * 6364136223846793005UL + 1442695040888963407UL;
                    u[q] = ((double)(s >> 11) / 9007199254740992.0 - 0.5) * 0.3 * R;
                }
                double px = a * 2 * R + u[0], py = b * 2 * R + u[1], pz = R + k * 2 * R + fabs(u[2]);
                if (pz + R > H - hypot(px, py) * t || n >= cap)
                    continue;
                x[n] = px + 0.1; /* off the origin: the axis is found from the centroid */
                y[n] = py - 0.2;
                z[n] = pz;
                rad[n] = R;
                n++;
            }
    return n;
}

START_TEST(heap_angle_of_synthetic_cones)
{
    const size_t cap = 400000;
    double *x = malloc(cap * sizeof *x), *y = malloc(cap * sizeof *y), *z = malloc(cap * sizeof *z),
           *r = malloc(cap * sizeof *r);
    const double angles[2] = {30.0, 40.0};
    for (int k = 0; k < 2; k++) {
        size_t n = cone(angles[k], 0.08, 0.001, x, y, z, r, cap);
        ck_assert_uint_gt(n, 10000);
        ad_particle_view v;
        memset(&v, 0, sizeof v);
        v.n = n;
        v.x = x;
        v.y = y;
        v.z = z;
        v.radius = r;
        ad_repose_measure_def d = ad_repose_measure_def_default();
        ad_repose_measure m;
        ck_assert_int_eq(ad_repose_measure_heap(&v, &d, &m), AD_OK);
        ck_assert_close(m.angle_deg, angles[k], 0.5, "outline (image) method, deg");
        ck_assert_close(m.height_fit_angle_deg, angles[k], 0.5, "height-vs-radius fit, deg");
        ck_assert_close(m.axis_x_m, 0.1, 0.002, "axis found from the centroid (m)");
        ck_assert(m.angle_spread_deg < 1.0);
        ck_assert_int_eq(m.fits, 2 * d.n_azimuths);
    }
    /* misuse */
    ad_particle_view v;
    memset(&v, 0, sizeof v);
    ad_repose_measure_def d = ad_repose_measure_def_default();
    ad_repose_measure m;
    ck_assert_int_eq(ad_repose_measure_heap(&v, &d, &m), AD_ERR_STATE);
    d.n_azimuths = 2;
    ck_assert_int_eq(ad_repose_measure_heap(&v, &d, &m), AD_ERR_INVALID);
    ck_assert_int_eq(ad_repose_measure_heap(NULL, &d, &m), AD_ERR_NULL);
    free(x), free(y), free(z), free(r);
}
END_TEST

/* The test scale of examples/calibrate: 1300 grains of 1.8–2.2 mm at a reduced G (1e6 Pa),
 * outlet of 15 mm radius 30 mm above the rough plate. */
static ad_repose_def test_scale(void)
{
    ad_repose_def d = ad_repose_def_default();
    d.particle.shear_modulus_Pa = 1e6;
    d.rayleigh_fraction = 0.3;
    d.count = 1300;
    d.orifice_radius_m = 0.015;
    d.orifice_height_m = 0.03;
    d.top_radius_m = 0.05;
    d.funnel_height_m = 0.05;
    d.max_flow_time_s = 4.0;
    return d;
}

/* A tiny, short funnel for the API cases (not a meaningful angle). */
static ad_repose_def tiny(void)
{
    ad_repose_def d = test_scale();
    d.count = 300;
    d.orifice_radius_m = 0.012;
    d.orifice_height_m = 0.02;
    d.top_radius_m = 0.03;
    d.funnel_height_m = 0.03;
    d.fill_time_s = 0.05;
    d.max_flow_time_s = 0.4;
    d.min_flow_time_s = 0.1;
    return d;
}

START_TEST(angle_rises_with_rolling_friction)
{
    /* strictly increasing beyond the spread over azimuths at the test scale */
    const double mur[3] = {0.05, 0.3, 0.9};
    double a[3], sd[3];
    for (int k = 0; k < 3; k++) {
        ad_repose_def d = test_scale();
        d.contact.rolling_friction = mur[k];
        ad_repose_result r;
        ck_assert_int_eq(ad_repose_run(&d, &r), AD_OK);
        a[k] = r.angle.angle_deg;
        sd[k] = r.angle.angle_spread_deg;
        ck_assert_msg(r.ke_ratio < 1e-5, "mu_r %g: heap still moving (KE/PE %g)", mur[k], r.ke_ratio);
        ck_assert_msg(fabs(r.angle.height_fit_angle_deg - a[k]) < 4, "mu_r %g: image %.2f vs height fit %.2f deg",
                      mur[k], a[k], r.angle.height_fit_angle_deg);
        ad_repose_result_free(&r);
    }
    for (int k = 0; k < 2; k++)
        ck_assert_msg(a[k + 1] - a[k] > fmax(sd[k], sd[k + 1]),
                      "angle %.2f +- %.2f deg at mu_r %g, %.2f +- %.2f deg at mu_r %g", a[k], sd[k], mur[k], a[k + 1],
                      sd[k + 1], mur[k + 1]);
    ck_assert_msg(a[2] > 35, "strong rolling resistance: %.2f deg", a[2]);
}
END_TEST

START_TEST(frictionless_heap_is_nearly_flat)
{
    ad_repose_def d = test_scale();
    d.count = 600;
    d.orifice_height_m = 0.02;
    d.contact.sliding_friction = 0;
    d.contact.rolling_friction = 0;
    d.contact.rolling_model = AD_ROLLING_NONE;
    d.plate_contact = d.contact; /* frictionless grains on a frictionless plate */
    ad_repose_result r;
    ck_assert_int_eq(ad_repose_run(&d, &r), AD_OK);
    ck_assert_msg(r.angle.angle_deg < 10, "frictionless grains stand at %.2f deg", r.angle.angle_deg);
    ad_repose_result_free(&r);
}
END_TEST

START_TEST(funnel_is_reproducible_and_thread_independent)
{
    uint64_t h[3];
    double a[3];
    for (int k = 0; k < 3; k++) {
        ad_repose_def d = tiny();
        d.threads = k == 2 ? 2 : 1;
        d.parallel_min_particles = 0; /* the parallel path even for 300 grains */
        ad_repose_result r;
        ck_assert_int_eq(ad_repose_run(&d, &r), AD_OK);
        ck_assert_int_eq(ad_bed_state_hash(r.heap, &h[k]), AD_OK);
        a[k] = r.angle.angle_deg;
        ad_repose_result_free(&r);
    }
    ck_assert_msg(h[0] == h[1], "same seed, same thread count: different states");
    ck_assert_msg(h[0] == h[2], "1 and 2 threads: different states");
    ck_assert(a[0] == a[1] && a[0] == a[2]);
}
END_TEST

START_TEST(funnel_and_calibration_misuse)
{
    ad_repose_def d = tiny();
    ad_repose_result r;
    d.orifice_radius_m = 0.003; /* narrower than 2.5 grain radii */
    ck_assert_int_eq(ad_repose_run(&d, &r), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_last_error(), "orifice_radius_m"));
    ck_assert_ptr_null(r.heap);
    d = tiny();
    d.rayleigh_fraction = 0.5;
    ck_assert_int_eq(ad_repose_run(&d, &r), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_last_error(), "rayleigh_fraction"));
    ck_assert_int_eq(ad_repose_run(NULL, &r), AD_ERR_NULL);
    /* gravity scaling: times stretch by sqrt(10) at g/10 */
    d = tiny();
    const double t0 = d.max_flow_time_s;
    ck_assert_int_eq(ad_repose_def_set_gravity(&d, 0.981), AD_OK);
    ck_assert_close(d.max_flow_time_s, t0 * sqrt(10.0), 1e-12, "flow time at g/10 (s)");
    ck_assert_int_eq(ad_repose_def_set_gravity(&d, -1), AD_ERR_INVALID);
    ad_repose_stats st;
    d = tiny();
    ck_assert_int_eq(ad_repose_run_seeds(&d, 0, &st, NULL), AD_ERR_INVALID);
    ck_assert_int_eq(ad_repose_plot(NULL, "x.png", NULL), AD_ERR_NULL);

    ad_repose_calibration_def c = ad_repose_calibration_def_default();
    ad_repose_calibration cal;
    c.target_deg = 75;
    ck_assert_int_eq(ad_repose_calibrate(&d, &c, &cal), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_last_error(), "target_deg"));
    c = ad_repose_calibration_def_default();
    c.rolling_lo = 0.5;
    c.rolling_hi = 0.1;
    ck_assert_int_eq(ad_repose_calibrate(&d, &c, &cal), AD_ERR_INVALID);
    c = ad_repose_calibration_def_default();
    c.sliding_hi = 0.3; /* below the def's 0.6 */
    ck_assert_int_eq(ad_repose_calibrate(&d, &c, &cal), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_last_error(), "sliding_hi"));
    c = ad_repose_calibration_def_default();
    c.fit_restitution = 1;
    c.restitution_hi = 1.5;
    ck_assert_int_eq(ad_repose_calibrate(&d, &c, &cal), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_last_error(), "restitution interval"));
    d.contact.rolling_model = AD_ROLLING_NONE;
    c = ad_repose_calibration_def_default();
    ck_assert_int_eq(ad_repose_calibrate(&d, &c, &cal), AD_ERR_INVALID);
    ck_assert_int_eq(ad_repose_calibrate(NULL, &c, &cal), AD_ERR_NULL);
    /* a target no rolling friction reaches: both ends run, then a clear error */
    d = tiny();
    c = ad_repose_calibration_def_default();
    c.seeds = 1;
    c.target_deg = 59;
    c.sliding_hi = 0;
    ck_assert_int_eq(ad_repose_calibrate(&d, &c, &cal), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_last_error(), "outside the reachable range"));
    ck_assert_int_eq(cal.evaluations, 2);
}
END_TEST

TCase *tcase_repose(void)
{
    TCase *tc = tcase_create("repose");
    tcase_set_timeout(tc, AD_TEST_TIMEOUT_S);
    tcase_add_test(tc, heap_angle_of_synthetic_cones);
    tcase_add_test(tc, funnel_and_calibration_misuse);
    tcase_add_test(tc, funnel_is_reproducible_and_thread_independent);
    tcase_add_test(tc, frictionless_heap_is_nearly_flat);
    tcase_add_test(tc, angle_rises_with_rolling_friction);
    return tc;
}
