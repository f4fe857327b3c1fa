/* Suite calib: uniaxial compression of a small bonded specimen (physics.md §7.2).
 * Specimen: φ20 × 40 mm, radii 1.5–2 mm (≈320 particles), virtual regolith bond
 * (Sn 5e9 N/m³, St 2e9 N/m³, σ_c = τ_c = 1e5 Pa, particle G 1e8 Pa); a few seconds a run. */
#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "anchordem/anchordem.h"
#include "anchordem/calib.h"
#include "suites.h"

/* the default platen speed for the small specimen: ε̇ = 0.5 /s; rate_halving proves it
 * quasi-static */
#define SMALL_SPEED_M_S 0.02
#define RATE_TOL_REL 0.03      /* UCS change on halving the speed (physics.md §7.2) */
#define E50_RATE_TOL_REL 0.05
#define INERTIAL_MAX 1e-3      /* GDR MiDi 2004 quasi-static limit */
#define BALANCE_MAX 0.05       /* |F_top − F_bottom|/mean at the peak */
#define SCALING_TOL_REL 0.10   /* UCS(2σ_c)/UCS(σ_c) = 2 within this */
#define UNLOAD_RESIDUAL_REL 0.02 /* σ after unloading / σ at reversal */

static ad_ucs_def small_def(void)
{
    ad_ucs_def d = ad_ucs_def_default();
    d.diameter_m = 0.020;
    d.height_m = 0.040;
    d.radius = ad_radius_uniform(0.0015, 0.002);
    d.pack_growth_steps = 2000;
    d.pack_relax_steps = 1000;
    d.platen_speed_m_s = SMALL_SPEED_M_S;
    d.bond.normal_stiffness_N_m3 = 5e9;
    d.bond.shear_stiffness_N_m3 = 2e9;
    d.bond.critical_normal_stress_Pa = 1e5;
    d.bond.critical_shear_stress_Pa = 1e5;
    d.particle.shear_modulus_Pa = 1e8;
    d.threads = 1;
    return d;
}

static void run_ok(const ad_ucs_def *d, ad_ucs_result *r)
{
    ad_status st = ad_ucs_run(d, r);
    ck_assert_msg(st == AD_OK, "ad_ucs_run: %s: %s", ad_status_name(st), ad_last_error());
    ck_assert(r->n > 10);
    ck_assert(r->ucs_Pa > 0 && isfinite(r->ucs_Pa));
}

static int has(const char *s, const char *w) { return strstr(s, w) != NULL; }

/* A short run for the bit-identity checks: under an oversubscribed CPU every OpenMP
 * barrier of a two-thread step can cost a time slice, so fewer steps. */
static ad_ucs_def short_def(void)
{
    ad_ucs_def d = small_def();
    d.pack_growth_steps = 1000;
    d.pack_relax_steps = 300;
    d.genesis_rest_steps = 300;
    d.relax_max_time_s = 0.002;
    d.max_strain = 0.003;
    d.ramp_strain = 3e-5;
    return d;
}

START_TEST(reproducible_and_thread_independent)
{
    ad_ucs_def d = short_def();
    ad_ucs_result a, b, c;
    run_ok(&d, &a);
    run_ok(&d, &b);
    d.threads = 2;
    d.parallel_min_particles = 1; /* really run the step on two threads */
    run_ok(&d, &c);
    uint64_t ha, hb, hc;
    ad_bed_state_hash(a.specimen, &ha);
    ad_bed_state_hash(b.specimen, &hb);
    ad_bed_state_hash(c.specimen, &hc);
    ck_assert_msg(a.ucs_Pa == b.ucs_Pa, "same seed: UCS %.17g vs %.17g", a.ucs_Pa, b.ucs_Pa);
    ck_assert_msg(a.ucs_Pa == c.ucs_Pa, "1 vs 2 threads: UCS %.17g vs %.17g", a.ucs_Pa, c.ucs_Pa);
    ck_assert(ha == hb && ha == hc);
    ck_assert_uint_eq(a.n, c.n);
    ck_assert(memcmp(a.stress_Pa, c.stress_Pa, a.n * sizeof(double)) == 0);
    ck_assert_int_eq(a.stop, AD_UCS_STOP_MAX_STRAIN);
    /* another seed, another specimen */
    d.seed = 2;
    d.threads = 1;
    ad_ucs_result e;
    run_ok(&d, &e);
    ck_assert(e.ucs_Pa != a.ucs_Pa);
    ad_ucs_result_free(&a);
    ad_ucs_result_free(&b);
    ad_ucs_result_free(&c);
    ad_ucs_result_free(&c); /* freeing twice is harmless */
    ad_ucs_result_free(&e);
}
END_TEST

START_TEST(ucs_scales_with_bond_strength)
{
    ad_ucs_def d = small_def();
    d.genesis_pressure_Pa = 500; /* the same specimen for both strengths */
    ad_ucs_result a, b;
    run_ok(&d, &a);
    d.bond.critical_normal_stress_Pa *= 2;
    d.bond.critical_shear_stress_Pa *= 2;
    run_ok(&d, &b);
    ck_assert_rel(b.ucs_Pa / a.ucs_Pa, 2.0, SCALING_TOL_REL, "UCS(2 sigma_c) / UCS(sigma_c)");
    fprintf(stderr, "calib: UCS %.4g Pa -> %.4g Pa for doubled bond strengths (x %.3f)\n", a.ucs_Pa,
            b.ucs_Pa, b.ucs_Pa / a.ucs_Pa);
    ad_ucs_result_free(&a);
    ad_ucs_result_free(&b);
}
END_TEST

START_TEST(small_strain_unloads_elastically)
{
    ad_ucs_def d = small_def();
    ad_ucs_result full, un;
    run_ok(&d, &full);
    d.unload_at_strain = 0.3 * full.strain_at_peak;
    run_ok(&d, &un);
    ck_assert_int_eq(un.stop, AD_UCS_STOP_UNLOADED);
    ck_assert_uint_eq(un.broken_tension + un.broken_shear, 0);
    ck_assert(un.ucs_Pa < 0.6 * full.ucs_Pa); /* stayed well below the peak */
    ck_assert_msg(fabs(un.final_stress_Pa) < UNLOAD_RESIDUAL_REL * un.ucs_Pa,
                  "stress after unloading %.4g Pa; at reversal %.4g Pa", un.final_stress_Pa, un.ucs_Pa);
    fprintf(stderr, "calib: unloading from %.4g Pa (strain %.4g) leaves %.4g Pa, no bond broken\n",
            un.ucs_Pa, d.unload_at_strain, un.final_stress_Pa);
    ad_ucs_result_free(&full);
    ad_ucs_result_free(&un);
}
END_TEST

START_TEST(rate_halving_is_quasi_static)
{
    ad_ucs_def d = small_def();
    ad_ucs_result a, b;
    run_ok(&d, &a);
    d.platen_speed_m_s *= 0.5;
    run_ok(&d, &b);
    const double du = fabs(b.ucs_Pa / a.ucs_Pa - 1), de = fabs(b.e50_Pa / a.e50_Pa - 1);
    fprintf(stderr, "calib: v_p %.3g m/s: UCS %.5g Pa, E50 %.4g Pa, I %.3g; halved: UCS %.5g Pa "
                    "(%.2f %%), E50 %.2f %%\n",
            SMALL_SPEED_M_S, a.ucs_Pa, a.e50_Pa, a.inertial_number, b.ucs_Pa, 100 * du, 100 * de);
    ck_assert_msg(du < RATE_TOL_REL, "UCS changed by %.3g on halving the speed", du);
    ck_assert_msg(de < E50_RATE_TOL_REL, "E50 changed by %.3g on halving the speed", de);
    ck_assert(a.inertial_number <= INERTIAL_MAX && b.inertial_number <= 0.5 * a.inertial_number * 1.0001);
    ck_assert(a.platen_imbalance < BALANCE_MAX && b.platen_imbalance < BALANCE_MAX);
    ck_assert_close(a.strain_rate_per_s, SMALL_SPEED_M_S / a.initial_height_m, 1e-12, "strain rate 1/s");
    /* a real specimen: a peak, bonds broken in both modes */
    ck_assert_int_eq(a.stop, AD_UCS_STOP_POST_PEAK);
    ck_assert(a.broken_tension > 0 && a.broken_shear > 0);
    ck_assert(a.e50_Pa > 0 && a.strain_at_peak > 0);
    fprintf(stderr, "calib: small specimen: %zu particles, %zu bonds, UCS %.4g Pa, E50 %.4g Pa, "
                    "peak strain %.4g, I %.3g, balance %.3g, broken %zu tension + %zu shear\n",
            a.particles, a.bonds_formed, a.ucs_Pa, a.e50_Pa, a.strain_at_peak, a.inertial_number,
            a.platen_imbalance, a.broken_tension, a.broken_shear);

    /* outputs: CSV with metadata, plot script, failure-pattern VTK */
    char dir[] = "/tmp/ad_calib_XXXXXX";
    ck_assert(mkdtemp(dir) != NULL);
    char csv[256], png[256], gp[300], pvd[256];
    snprintf(csv, sizeof csv, "%s/ucs.csv", dir);
    snprintf(png, sizeof png, "%s/ucs.png", dir);
    snprintf(gp, sizeof gp, "%s.gp", png);
    snprintf(pvd, sizeof pvd, "%s/failure.pvd", dir);
    ck_assert_int_eq(ad_ucs_write_csv(&a, csv), AD_OK);
    ck_assert_int_eq(ad_ucs_plot(csv, png, NULL), AD_OK);
    ck_assert_int_eq(ad_ucs_write_vtk(&a, dir, "failure"), AD_OK);
    FILE *f = fopen(csv, "r");
    ck_assert(f != NULL);
    char line[512];
    int seen_rate = 0, seen_seed = 0, rows = 0;
    while (fgets(line, sizeof line, f)) {
        seen_rate |= has(line, "# platen_speed_m_s: 0.02");
        seen_seed |= has(line, "# seed: 1");
        rows += line[0] != '#';
    }
    fclose(f);
    ck_assert(seen_rate && seen_seed);
    ck_assert_int_eq(rows, (int)a.n + 1); /* + the column header */
    struct stat sb;
    ck_assert(stat(gp, &sb) == 0 && stat(pvd, &sb) == 0);
    /* leave nothing behind: the outputs, then the directory */
    DIR *dd = opendir(dir);
    ck_assert(dd != NULL);
    for (struct dirent *e; (e = readdir(dd));)
        if (strcmp(e->d_name, ".") && strcmp(e->d_name, "..")) {
            char path[512];
            snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
            ck_assert_msg(remove(path) == 0, "remove %s", path);
        }
    closedir(dd);
    ck_assert_msg(rmdir(dir) == 0, "rmdir %s", dir);
    ad_ucs_result_free(&a);
    ad_ucs_result_free(&b);
}
END_TEST

static int cancel_now(double f, const char *what, void *user)
{
    (void)f;
    (void)what;
    ++*(int *)user;
    return 1;
}

START_TEST(misuse_gives_documented_codes)
{
    ad_ucs_result r;
    ad_ucs_def d = small_def();
    ck_assert_int_eq(ad_ucs_run(NULL, &r), AD_ERR_NULL);
    ck_assert_int_eq(ad_ucs_run(&d, NULL), AD_ERR_NULL);
    ck_assert_int_eq(ad_ucs_write_csv(NULL, "x.csv"), AD_ERR_NULL);
    static const char *const cases[] = {
        "platen_speed_m_s", "diameter_m", "unload_at_strain", "normal_stiffness_N_m3",
        "post_peak_fraction", "particle.poisson_ratio", "solid_fraction", "threads",
        "gravity_m_s2", "platen_contact.restitution",
    };
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        ad_ucs_def e = small_def();
        switch (k) {
        case 0: e.platen_speed_m_s = 0; break;
        case 1: e.diameter_m = 0.005; break; /* < 4 × 2 mm */
        case 2: e.unload_at_strain = e.max_strain; break;
        case 3: e.bond.normal_stiffness_N_m3 = -1; break;
        case 4: e.post_peak_fraction = 1; break;
        case 5: e.particle.poisson_ratio = 0.5; break;
        case 6: e.solid_fraction = 0.7; break;
        case 7: e.threads = -1; break;
        case 8: e.gravity_m_s2 = NAN; break;
        case 9: e.platen_contact.restitution = 0; break;
        }
        ck_assert_int_eq(ad_ucs_run(&e, &r), AD_ERR_INVALID);
        ck_assert_msg(has(ad_last_error(), cases[k]), "message for %s: %s", cases[k],
                      ad_last_error());
        ck_assert(r.n == 0 && r.specimen == NULL);
    }
    /* an empty result: nothing to write, freeing is harmless */
    ad_ucs_result_free(&r);
    ad_ucs_result_free(NULL);
    ck_assert_int_eq(ad_ucs_write_csv(&r, "/tmp/never.csv"), AD_ERR_STATE);
    ck_assert_int_eq(ad_ucs_write_vtk(&r, "/tmp", "never"), AD_ERR_STATE);
    /* a progress callback cancels cleanly */
    int calls = 0;
    d.progress = cancel_now;
    d.user = &calls;
    ck_assert_int_eq(ad_ucs_run(&d, &r), AD_ERR_CANCELLED);
    ck_assert_int_eq(calls, 1);
    ck_assert(r.n == 0 && r.specimen == NULL);
}
END_TEST

#define CALIB_TOL_REL 0.05 /* the brief's acceptance: calibrated UCS within 5% of the target */

START_TEST(strength_calibration_hits_the_target)
{
    ad_ucs_def d = small_def();
    const double target = 1.5e5;
    ad_ucs_calibration cal;
    ad_status st = ad_ucs_calibrate_strength(&d, target, 0.02, 12, &cal);
    ck_assert_msg(st == AD_OK, "%s: %s", ad_status_name(st), ad_last_error());
    ck_assert_rel(cal.ucs_Pa, target, CALIB_TOL_REL, "calibrated UCS, Pa");
    /* the returned def reproduces it with a plain run */
    ad_ucs_result r;
    run_ok(&cal.def, &r);
    ck_assert_rel(r.ucs_Pa, target, CALIB_TOL_REL, "UCS of a run with the calibrated def, Pa");
    fprintf(stderr, "calib: target %.4g Pa: sigma_c = tau_c = %.4g Pa gives %.4g Pa (%d runs; check run %.4g Pa)\n",
            target, cal.critical_stress_Pa, cal.ucs_Pa, cal.runs, r.ucs_Pa);
    ad_ucs_result_free(&r);
    ck_assert_int_eq(ad_ucs_calibrate_strength(&d, -1, 0.02, 12, &cal), AD_ERR_INVALID);
    ck_assert(has(ad_last_error(), "target_ucs_Pa"));
    ck_assert_int_eq(ad_ucs_calibrate_strength(&d, target, 0.02, 2, &cal), AD_ERR_INVALID);
    ck_assert_int_eq(ad_ucs_calibrate_strength(NULL, target, 0.02, 12, &cal), AD_ERR_NULL);
}
END_TEST

Suite *suite_calib(void)
{
    Suite *s = suite_create("calib");
    TCase *tc = tcase_create("ucs");
    tcase_set_timeout(tc, AD_TEST_TIMEOUT_S);
    tcase_add_test(tc, reproducible_and_thread_independent);
    tcase_add_test(tc, ucs_scales_with_bond_strength);
    tcase_add_test(tc, small_strain_unloads_elastically);
    tcase_add_test(tc, rate_halving_is_quasi_static);
    tcase_add_test(tc, misuse_gives_documented_codes);
    tcase_add_test(tc, strength_calibration_hits_the_target);
    suite_add_tcase(s, tc);
    suite_add_tcase(s, tcase_repose());
    return s;
}
