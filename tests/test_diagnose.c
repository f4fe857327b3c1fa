/* Tests of the diagnosis module: PELT, the noise estimators, each T transform against an
 * analytic case and against an independent time-stepped rig solver, recovery of every planted
 * T effect (and an R effect through its emulator) on a synthetic analytic baseline with AR(1)
 * noise, silence on null data, no false explanation of out-of-catalogue distortions, bad
 * input, the report and the proof's score. No DEM runs: everything is cheap. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>

#include "anchordem/diagnose.h"
#include "anchordem/diagnose_rig.h"
#include "diagnose/diagnose_internal.h" /* the emulator (internal) */
#include "suites.h"

#define PI 3.14159265358979323846

/* Tolerances (units in the names). */
#define TOL_CP_SAMPLES 2         /* planted change point located within ±2 samples */
#define TOL_SIGMA_REL 0.10       /* noise sd from differences, relative */
#define TOL_RHO 0.05             /* AR(1) coefficient from the lag-1 autocorrelation */
#define TOL_RHO_DIFF 0.10        /* AR(1) coefficient from the difference ratio (less efficient) */
#define TOL_EXACT_REL 1e-9       /* an identity of the transform in exact arithmetic, relative */
#define TOL_ROPE_BANK_NULL 2e-3  /* the rope's banked model at f = 1 against the transform, RMS over
                                    the peak: the emulator's resampling of its null node */
#define TOL_ROPE_BANK_RMS 1.5    /* the rope's banked fit between its bank's nodes: force RMS over
                                    the noise sd (the interpolation's error on top of the noise) */
#define TOL_FORCE_N 1e-9         /* a force identity, N */
#define TOL_SOLVER_REL 1e-4      /* transform vs the independent time-stepped solver: RMS / peak */
#define TOL_SOLVER_ONSET_REL 5e-3 /* the same where a force steps up at the onset (tilt, bearing):
                                     resolved only to the baseline's sampling */
#define TOL_PARAM_REL 0.15       /* recovered parameter: |est − true| / |true − null| */
#define TOL_SCORE_PCT 1e-9       /* a percentage counted exactly, % */
#define TOL_AT_REST_Z 4.0        /* a sensor's reading at rest: |z| of its level and trend (a
                                    normal tail of 6e-5 each beyond it) */
#define TOL_CP_CI_PCT 1e-6       /* Clopper–Pearson bound in closed form, % */

/* ---- the synthetic rig: an analytic soil law pulled through a rope, solved by stepping ---- */
typedef struct gen {
    double k_rope, v, slack;  /* rope N/m, far-end speed m/s, slack m */
    double fpk, xpk;          /* soil law L(x) = fpk (x/xpk) exp(1 − x/xpk) */
    double linear_ks;         /* > 0: a linear soil L(x) = ks x instead */
    double strength;          /* s */
    double a2_factor;         /* anchor 2 carries a2_factor · L/2 (site strength) */
    double compliance;        /* anchor joint 1/k_a, m/N */
    double tilt_N;            /* m g sin(tilt) */
    double mu_N, visc;        /* bearing: μN (N), c (N s/m); v0 = 1e-4 m/s */
    double gain, offset, delay; /* sensor */
    double clip_frac;         /* out of catalogue: clip the force at clip_frac·peak */
    double stick_amp, stick_period; /* out of catalogue: sawtooth after the onset */
    double wave_amp, wave_period;   /* out of the transforms: a smooth wave after the onset */
    double rest_drift_N, rest_drift_tau; /* out of catalogue: the reading relaxes from
                                    −rest_drift_N with τ (a load cell recovering from creep) */
    double chatter_rel;       /* the model's force × (1 + chatter_rel z), z a unit AR(1) of ρ
                                 0.95 drawn from chatter_seed: a DEM cast's realisation, nil
                                 where the model carries no load */
    unsigned long chatter_seed;
    double t_end;
    size_t n;
    double noise_F, noise_X, noise_A, rho; /* AR(1) noise sd and coefficient */
    unsigned long seed;
    double mass;              /* metadata probe_mass_kg */
    int no_anchors;           /* 1: only time_s, force_N, displacement_m */
    double depth;             /* metadata depth_m (default 0.02) */
    double path_w;            /* the loading path: for a rope softer than the model's the soil
                                 peaks lower and sooner, r fpk at r xpk with r = 1 − path_w(1 −
                                 k_rope/2e5), its initial stiffness kept (the bed fails lower, as
                                 a bonded bed does in DEM: docs/diagnosis.md §13); no force
                                 scale nor series spring makes that */
} gen;

static gen gen_default(void)
{
    return (gen){.k_rope = 2e5, .v = 0.1, .slack = 2e-4, .fpk = 100, .xpk = 2e-3, .strength = 1,
                 .a2_factor = 1, .gain = 1, .t_end = 0.125, .n = 500, .rho = 0.5, .seed = 1, .mass = 2};
}

static double soil(const gen *g, double x)
{
    if (x <= 0)
        return 0;
    const double r = 1 - g->path_w * fmax(0, 1 - g->k_rope / 2e5), fpk = r * g->fpk, xpk = r * g->xpk;
    return g->linear_ks > 0 ? g->linear_ks * x : fpk * (x / xpk) * exp(1 - x / xpk);
}

/* Total soil reaction (both anchors) at probe displacement x (soil side). */
static double soil_total(const gen *g, double x) { return g->strength * soil(g, x) * (1 + g->a2_factor) / 2; }

/* Residual of the rope equation at soil displacement x: tension − load. */
static double rope_g(const gen *g, double u, double x, double xp, double dt)
{
    const double fs = soil_total(g, x), xm = x + g->compliance * fs, xd = (x - xp) / dt;
    return g->k_rope * (u - g->slack - xm) - fs - g->tilt_N - g->mu_N * tanh(xd / 1e-4) - g->visc * xd;
}

static ad_recording *gen_run(const gen *g)
{
    const size_t sub = 20, nf = g->n * sub;
    const double dtf = g->t_end / (double)(nf - 1);
    double *tf = malloc(nf * sizeof *tf), *ff = malloc(nf * sizeof *ff), *xf = malloc(nf * sizeof *xf);
    double *af = malloc(nf * sizeof *af);
    double x = 0;
    for (size_t k = 0; k < nf; k++) {
        const double t = k * dtf, u = g->v * t;
        const double xp = x;
        if (rope_g(g, u, xp, xp, dtf) > 0) {
            /* scan forward for the first root (a snap jumps to the next branch), then bisect */
            const double h = g->xpk / 400;
            double a = xp, b = xp + h;
            while (rope_g(g, u, b, xp, dtf) > 0) {
                a = b;
                b += h;
            }
            for (int it = 0; it < 80; it++) {
                const double m = 0.5 * (a + b);
                if (rope_g(g, u, m, xp, dtf) > 0)
                    a = m;
                else
                    b = m;
            }
            x = 0.5 * (a + b);
        }
        const double fs = soil_total(g, x), xm = x + g->compliance * fs;
        tf[k] = t;
        ff[k] = fmax(0, g->k_rope * (u - g->slack - xm));
        xf[k] = xm;
        af[k] = g->strength * soil(g, x) / 2;
    }
    static const char *const cols[] = {"time_s", "force_N", "displacement_m", "anchor1_force_N", "anchor2_force_N"};
    ad_recording *r;
    const int ncol = g->no_anchors ? 3 : 5;
    ck_assert_int_eq(ad_recording_create(cols, ncol, &r), AD_OK);
    ck_assert_int_eq(ad_recording_set_meta_double(r, "rope_stiffness_N_m", 2e5), AD_OK);
    ck_assert_int_eq(ad_recording_set_meta_double(r, "rope_speed_m_s", g->v), AD_OK);
    ck_assert_int_eq(ad_recording_set_meta_double(r, "probe_mass_kg", g->mass), AD_OK);
    ck_assert_int_eq(ad_recording_set_meta_double(r, "depth_m", g->depth > 0 ? g->depth : 0.02), AD_OK);
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, g->seed);
    double e[4] = {0, 0, 0, 0};
    const double sd[4] = {g->noise_F, g->noise_X, g->noise_A, g->noise_A};
    double peak = 0;
    for (size_t k = 0; k < nf; k++)
        peak = fmax(peak, ff[k]);
    double onset = -1;
    gsl_rng *cast = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(cast, g->chatter_seed);
    double zc = 0;
    for (size_t i = 0; i < g->n; i++) {
        const double t = g->t_end * (double)i / (double)(g->n - 1);
        size_t j = (size_t)(t / dtf);
        j = j >= nf - 1 ? nf - 2 : j;
        const double w = (t - tf[j]) / dtf;
        double td = t - g->delay;
        double F = 0;
        if (td >= 0) {
            size_t jd = (size_t)(td / dtf);
            jd = jd >= nf - 1 ? nf - 2 : jd;
            const double wd = (td - tf[jd]) / dtf;
            F = ff[jd] + wd * (ff[jd + 1] - ff[jd]);
        }
        if (onset < 0 && F > 0.05 * peak)
            onset = t;
        if (g->chatter_rel > 0) {
            zc = i == 0 ? gsl_ran_gaussian(cast, 1.0) : 0.95 * zc + gsl_ran_gaussian(cast, sqrt(1 - 0.95 * 0.95));
            F *= 1 + g->chatter_rel * zc;
        }
        F = g->gain * F + g->offset;
        if (g->clip_frac > 0)
            F = fmin(F, g->clip_frac * peak);
        if (g->stick_amp > 0 && onset >= 0) {
            const double ph = fmod(t - onset, g->stick_period) / g->stick_period;
            F += g->stick_amp * (ph - 0.5);
        }
        if (g->wave_amp > 0 && onset >= 0)
            F += g->wave_amp * sin(2 * PI * (t - onset) / g->wave_period);
        if (g->rest_drift_N > 0)
            F -= g->rest_drift_N * exp(-t / g->rest_drift_tau);
        const double a1 = af[j] + w * (af[j + 1] - af[j]);
        double row[5] = {t, F, xf[j] + w * (xf[j + 1] - xf[j]), a1, a1 * g->a2_factor};
        for (int c = 0; c < 4; c++) {
            if (sd[c] > 0) {
                e[c] = i == 0 ? gsl_ran_gaussian(rng, sd[c])
                              : g->rho * e[c] + gsl_ran_gaussian(rng, sd[c] * sqrt(1 - g->rho * g->rho));
                row[c + 1] += e[c];
            }
        }
        ck_assert_int_eq(ad_recording_append(r, row), AD_OK); /* the first ncol values */
    }
    gsl_rng_free(rng);
    gsl_rng_free(cast);
    free(tf);
    free(ff);
    free(xf);
    free(af);
    return r;
}

static void destroy_all(ad_recording **r, int n)
{
    for (int i = 0; i < n; i++)
        ad_recording_destroy(r[i]);
}

static gen gen_noisy(void)
{
    gen g = gen_default();
    g.noise_F = 0.3;
    g.noise_X = 1e-6;
    g.noise_A = 0.2;
    g.seed = 7;
    return g;
}

static ad_diagnosis_def test_def(void)
{
    ad_diagnosis_def def = ad_diagnosis_def_default();
    def.bootstrap_sets = 40; /* small: the suite must stay fast */
    def.starts = 3;
    return def;
}

/* Diagnoses rec against the baseline (one seed) with def; returns the summary. */
static ad_diagnosis *diagnose_with(const ad_diagnosis_def *def, const ad_recording *rec, const ad_recording *base,
                                   ad_diagnosis_summary *s)
{
    ad_diagnosis *d;
    ck_assert_int_eq(ad_diagnosis_create(def, &d), AD_OK);
    const ad_recording *seeds[1] = {base};
    ck_assert_msg(ad_diagnosis_add_condition(d, "c0", rec, seeds, 1) == AD_OK, "%s", ad_diagnosis_errmsg(d));
    ck_assert_msg(ad_diagnosis_run(d) == AD_OK, "%s", ad_diagnosis_errmsg(d));
    ck_assert_int_eq(ad_diagnosis_summary_get(d, s), AD_OK);
    return d;
}

/* The same with the suite's def. */
static ad_diagnosis *diagnose(const ad_recording *rec, const ad_recording *base, ad_diagnosis_summary *s)
{
    const ad_diagnosis_def def = test_def();
    return diagnose_with(&def, rec, base, s);
}

/* ---- PELT, noise ---- */
/* Optimal partitioning without pruning (Jackson et al. 2005), O(n²): PELT must agree. */
static size_t op_exhaustive(const double *y, size_t n, double sigma, size_t min_len, size_t *cp)
{
    double *F = malloc((n + 1) * sizeof *F), *S = malloc((n + 1) * sizeof *S), *SS = malloc((n + 1) * sizeof *SS);
    size_t *last = malloc((n + 1) * sizeof *last);
    const double beta = 2 * log((double)n);
    S[0] = SS[0] = 0;
    for (size_t i = 0; i < n; i++) {
        S[i + 1] = S[i] + y[i];
        SS[i + 1] = SS[i] + y[i] * y[i];
    }
    F[0] = -beta;
    for (size_t t = 1; t <= n; t++) {
        F[t] = INFINITY;
        for (size_t tau = 0; tau + min_len <= t; tau++) {
            if (tau > 0 && tau < min_len)
                continue;
            const double m = (double)(t - tau), sy = S[t] - S[tau];
            const double v = F[tau] + (SS[t] - SS[tau] - sy * sy / m) / (sigma * sigma) + beta;
            if (v < F[t]) {
                F[t] = v;
                last[t] = tau;
            }
        }
    }
    size_t k = 0, tmp[64];
    for (size_t t = last[n]; t > 0; t = last[t])
        tmp[k++] = t;
    for (size_t i = 0; i < k; i++)
        cp[i] = tmp[k - 1 - i];
    free(F);
    free(S);
    free(SS);
    free(last);
    return k;
}

START_TEST(test_pelt_planted)
{
    const size_t n = 600, cps[3] = {150, 320, 470};
    const double level[4] = {0.0, 3.0, -1.0, 2.0}, sigma = 1.0;
    double *y = malloc(n * sizeof *y);
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    size_t cp[8], ncp, cp_op[64];
    /* pruning is exact: PELT = exhaustive optimal partitioning, on several noise draws (seed 3
     * has a spurious fourth change that both find) */
    for (unsigned long seed = 1; seed <= 4; seed++) {
        gsl_rng_set(rng, seed);
        for (size_t i = 0; i < n; i++) {
            int s = (i >= cps[0]) + (i >= cps[1]) + (i >= cps[2]);
            y[i] = level[s] + gsl_ran_gaussian(rng, sigma);
        }
        ck_assert_int_eq(ad_pelt(y, n, sigma, AD_PELT_MEAN, 0.0, 5, cp, 8, &ncp), AD_OK);
        const size_t nop = op_exhaustive(y, n, sigma, 5, cp_op);
        ck_assert_uint_eq(ncp, nop);
        for (size_t k = 0; k < ncp; k++)
            ck_assert_uint_eq(cp[k], cp_op[k]);
    }
    gsl_rng_set(rng, 1);
    for (size_t i = 0; i < n; i++) {
        int s = (i >= cps[0]) + (i >= cps[1]) + (i >= cps[2]);
        y[i] = level[s] + gsl_ran_gaussian(rng, sigma);
    }
    ck_assert_int_eq(ad_pelt(y, n, sigma, AD_PELT_MEAN, 0.0, 5, cp, 8, &ncp), AD_OK);
    ck_assert_uint_eq(ncp, 3);
    for (int k = 0; k < 3; k++)
        ck_assert_msg(labs((long)cp[k] - (long)cps[k]) <= TOL_CP_SAMPLES, "change %d at %zu, planted %zu", k,
                      cp[k], cps[k]);
    /* the slope cost finds a kink: two lines meeting at 300 */
    for (size_t i = 0; i < n; i++)
        y[i] = (i < 300 ? 0.02 * i : 6.0 - 0.03 * (i - 300.0)) + gsl_ran_gaussian(rng, 0.5);
    ck_assert_int_eq(ad_pelt(y, n, 0.5, AD_PELT_MEAN_SLOPE, 0.0, 10, cp, 8, &ncp), AD_OK);
    ck_assert_uint_eq(ncp, 1);
    ck_assert_msg(labs((long)cp[0] - 300) <= 10, "kink at %zu, planted 300 (±10)", cp[0]);
    /* too small a buffer */
    ck_assert_int_eq(ad_pelt(y, n, 0.5, AD_PELT_MEAN_SLOPE, 0.0, 10, cp, 0, &ncp), AD_ERR_CAPACITY);
    ck_assert_int_eq(ad_pelt(y, n, -1.0, AD_PELT_MEAN, 0.0, 5, cp, 8, &ncp), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_last_error(), "sigma"));
    gsl_rng_free(rng);
    free(y);
}
END_TEST

START_TEST(test_noise_estimators)
{
    const size_t n = 2000;
    double *y = malloc(n * sizeof *y), *e = malloc(n * sizeof *e);
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, 11);
    /* white noise on a smooth curve */
    for (size_t i = 0; i < 1000; i++)
        y[i] = 50 * sin(2 * PI * i / 700.0) + 10 * exp(-(i - 400.0) * (i - 400.0) / 2e4) + gsl_ran_gaussian(rng, 0.5);
    double sigma, rho;
    ck_assert_int_eq(ad_noise_estimate(y, 1000, &sigma, &rho), AD_OK);
    ck_assert_rel(sigma, 0.5, TOL_SIGMA_REL, "white-noise sd from second differences");
    ck_assert_close(rho, 0.0, TOL_RHO_DIFF, "white noise: AR(1) coefficient from differences");
    /* AR(1) ρ = 0.6, sd 0.8 */
    const double r0 = 0.6, s0 = 0.8;
    e[0] = gsl_ran_gaussian(rng, s0);
    for (size_t i = 1; i < n; i++)
        e[i] = r0 * e[i - 1] + gsl_ran_gaussian(rng, s0 * sqrt(1 - r0 * r0));
    ck_assert_int_eq(ad_ar1_estimate(e, n, &rho), AD_OK);
    ck_assert_close(rho, r0, TOL_RHO, "AR(1) coefficient, lag-1 autocorrelation");
    for (size_t i = 0; i < n; i++)
        y[i] = 30 * sin(2 * PI * i / 1500.0) + e[i];
    ck_assert_int_eq(ad_noise_estimate(y, n, &sigma, &rho), AD_OK);
    ck_assert_close(rho, r0, TOL_RHO_DIFF, "AR(1) coefficient from the difference ratio");
    ck_assert_rel(sigma, s0, TOL_SIGMA_REL, "AR(1) marginal sd from differences");
    /* Ljung–Box: white passes, AR(1) fails */
    double q, p;
    for (size_t i = 0; i < n; i++)
        y[i] = gsl_ran_gaussian(rng, 1.0);
    ck_assert_int_eq(ad_ljung_box(y, n, 20, &q, &p), AD_OK);
    ck_assert_msg(p > 0.01, "white noise: Ljung-Box p = %g", p);
    ck_assert_int_eq(ad_ljung_box(e, n, 20, &q, &p), AD_OK);
    ck_assert_msg(p < 1e-6, "AR(1) 0.6: Ljung-Box p = %g", p);
    ck_assert_int_eq(ad_noise_estimate(y, 5, &sigma, &rho), AD_ERR_INVALID);
    gsl_rng_free(rng);
    free(y);
    free(e);
}
END_TEST

/* ---- transforms ---- */
static double col_at(const ad_recording *r, const char *name, size_t i)
{
    return ad_recording_column_named(r, name)[i];
}

START_TEST(test_transform_rope_linear)
{
    /* a linear soil F = ks x, no slack: F(t) = k v t with 1/k = 1/ks + 1/kr */
    gen g = gen_default();
    g.linear_ks = 1e5;
    g.slack = 0;
    ad_recording *base = gen_run(&g);
    const double kr = 2e5, ks = 1e5, f = 0.5, kn = f * kr;
    const double th[2] = {f, 0.0};
    ad_diag_rig rig = ad_diag_rig_default();
    ad_recording *out;
    ck_assert_msg(ad_effect_apply(AD_EFFECT_ROPE, th, &rig, base, &out) == AD_OK, "%s", ad_last_error());
    const double kser = ks * kn / (ks + kn);
    for (size_t i = 10; i < 400; i += 37) {
        const double t = col_at(out, "time_s", i);
        ck_assert_rel(col_at(out, "force_N", i), kser * 0.1 * t, TOL_EXACT_REL, "series stiffness ks kr/(ks+kr)");
        ck_assert_rel(col_at(out, "displacement_m", i), col_at(out, "force_N", i) / ks, TOL_EXACT_REL,
                      "force against displacement unchanged by the rope");
    }
    ad_recording_destroy(out);
    /* anchor compliance: force against the measured displacement has ks ka/(ks+ka) */
    const double ka = 3e5, c[1] = {1.0 / ka};
    ck_assert_int_eq(ad_effect_apply(AD_EFFECT_ANCHOR_COMPLIANCE, c, &rig, base, &out), AD_OK);
    for (size_t i = 10; i < 400; i += 37)
        ck_assert_rel(col_at(out, "force_N", i) / col_at(out, "displacement_m", i), ks * ka / (ks + ka),
                      TOL_EXACT_REL, "compliance: series stiffness on displacement_m");
    ad_recording_destroy(out);
    /* sensor: F' = g F + F0 exactly */
    const double sn[2] = {1.5, 1.1};
    ck_assert_int_eq(ad_effect_apply(AD_EFFECT_SENSOR, sn, &rig, base, &out), AD_OK);
    for (size_t i = 0; i < 500; i += 41)
        ck_assert_close(col_at(out, "force_N", i), 1.1 * col_at(base, "force_N", i) + 1.5, TOL_FORCE_N,
                        "sensor gain and offset");
    ad_recording_destroy(out);
    ad_recording_destroy(base);
}
END_TEST

START_TEST(test_transform_delay_tilt)
{
    gen g = gen_default();
    ad_recording *base = gen_run(&g);
    ad_diag_rig rig = ad_diag_rig_default();
    const size_t n = ad_recording_row_count(base);
    const double dt = col_at(base, "time_s", 1);
    /* delay by 8 samples: the peak moves by exactly τ */
    const double tau[1] = {8 * dt};
    ad_recording *out;
    ck_assert_int_eq(ad_effect_apply(AD_EFFECT_DELAY, tau, &rig, base, &out), AD_OK);
    size_t ib = 0, io = 0;
    for (size_t i = 1; i < n; i++) {
        ib = col_at(base, "force_N", i) > col_at(base, "force_N", ib) ? i : ib;
        io = col_at(out, "force_N", i) > col_at(out, "force_N", io) ? i : io;
    }
    ck_assert_close(col_at(out, "time_s", io) - col_at(base, "time_s", ib), tau[0], 1e-12, "delay shifts the peak by tau, s");
    ad_recording_destroy(out);
    /* tilt 3°: zero before the rope is taut, + m g sin(tilt) at the same displacement after */
    const double tilt[1] = {3.0}, W = 2.0 * 9.81 * sin(3.0 * PI / 180);
    ck_assert_int_eq(ad_effect_apply(AD_EFFECT_TILT, tilt, &rig, base, &out), AD_OK);
    const double t_taut = g.slack / g.v;
    size_t checked = 0;
    for (size_t i = 0; i < n; i++) {
        const double t = col_at(out, "time_s", i);
        if (t < 0.9 * t_taut)
            ck_assert_close(col_at(out, "force_N", i), 0.0, TOL_FORCE_N, "tilt: no force before the rope is taut");
    }
    /* at the same displacement (interpolated in the baseline), the force is up by W */
    const double *xb = ad_recording_column_named(base, "displacement_m"), *fb = ad_recording_column_named(base, "force_N");
    for (size_t i = 0; i < n; i++) {
        const double x = col_at(out, "displacement_m", i);
        if (x < 0.2 * g.xpk || x > 0.8 * g.xpk)
            continue;
        size_t j = 0;
        while (j + 2 < n && xb[j + 1] < x)
            j++;
        const double fx = fb[j] + (x - xb[j]) / (xb[j + 1] - xb[j]) * (fb[j + 1] - fb[j]);
        ck_assert_close(col_at(out, "force_N", i) - fx, W, 0.02 * W, "tilt adds m g sin(tilt) once taut, N");
        checked++;
    }
    ck_assert_uint_gt(checked, 10);
    ad_recording_destroy(out);
    /* unlike a sensor offset, which shows before contact */
    const double off[2] = {W, 1.0};
    ck_assert_int_eq(ad_effect_apply(AD_EFFECT_SENSOR, off, &rig, base, &out), AD_OK);
    ck_assert_close(col_at(out, "force_N", 0), W, TOL_FORCE_N, "offset before contact, N");
    ad_recording_destroy(out);
    ad_recording_destroy(base);
}
END_TEST

/* A pull-out: the rope taut while the probe moves at half its speed (F = k_r v t/2), then the
 * probe flies free at twice the rope's speed on a slack rope (F = 0). A Coulomb bearing (or a
 * tilt) reaches the rope only while it is taut: in the flight the force stays 0 and the
 * friction slows the probe instead, x'(t) = x_b(t − δ) − a (t − δ − t_r)²/2 with
 * a = μ g (m g sin(tilt)/m) and δ = μ m g/(k_r v) the taut states' shift. TOL_FLIGHT_X_M:
 * the states are 10 µs apart, so the Euler sum of the deceleration is within a h t of the
 * parabola (3e-7 m over the 10 ms flight), against a lag of 1.5e-4 m. */
#define TOL_FLIGHT_X_M 1e-6
START_TEST(test_transform_flight)
{
    const double kr = 2e5, v = 0.1, m = 1.0, h = 1e-5, t_r = 0.01;
    static const char *const cols[] = {"time_s", "force_N", "displacement_m"};
    ad_recording *base;
    ck_assert_int_eq(ad_recording_create(cols, 3, &base), AD_OK);
    ck_assert_int_eq(ad_recording_set_meta_double(base, "rope_stiffness_N_m", kr), AD_OK);
    ck_assert_int_eq(ad_recording_set_meta_double(base, "rope_speed_m_s", v), AD_OK);
    ck_assert_int_eq(ad_recording_set_meta_double(base, "probe_mass_kg", m), AD_OK);
    for (int j = 0; j <= 2000; j++) {
        const double t = j * h;
        const double row[3] = {t, t < t_r ? kr * 0.5 * v * t : 0.0,
                               t < t_r ? 0.5 * v * t : 0.5 * v * t_r + 2 * v * (t - t_r)};
        ck_assert_int_eq(ad_recording_append(base, row), AD_OK);
    }
    ad_diag_rig rig = ad_diag_rig_default();
    const double *tb = ad_recording_column_named(base, "time_s"), *xb = ad_recording_column_named(base, "displacement_m");
    for (int e = 0; e < 2; e++) {
        const double bearing[2] = {0.3, 0.0}, tilt[1] = {3.0};
        const double W = m * 9.81 * (e == 0 ? 0.3 : sin(3.0 * PI / 180)), a = W / m, delta = W / (kr * v);
        ad_recording *out;
        ck_assert_int_eq(ad_effect_apply(e == 0 ? AD_EFFECT_BEARING : AD_EFFECT_TILT, e == 0 ? bearing : tilt, &rig,
                                         base, &out), AD_OK);
        size_t checked = 0;
        for (int i = 0; i <= 2000; i++) {
            const double q = tb[i];
            if (q > t_r * 0.2 && q < t_r * 0.9) /* taut and sliding: + W */
                ck_assert_close(col_at(out, "force_N", (size_t)i), kr * 0.5 * v * (q - delta) + W, 1e-6 * W,
                                "taut: the rope carries the friction or the weight, N");
            if (q < t_r + delta + 2 * h)
                continue;
            ck_assert_close(col_at(out, "force_N", (size_t)i), 0.0, TOL_FORCE_N, "flight: a slack rope carries nothing, N");
            const double tq = q - delta, xq = xb[0] + 0.5 * v * t_r + 2 * v * (tq - t_r);
            ck_assert_close(col_at(out, "displacement_m", (size_t)i), xq - 0.5 * a * (tq - t_r) * (tq - t_r),
                            TOL_FLIGHT_X_M, "flight: slowed by the friction or the weight, m");
            checked++;
        }
        ck_assert_uint_gt(checked, 900);
        ad_recording_destroy(out);
    }
    ad_recording_destroy(base);
}
END_TEST

/* The anchor joints deflect under the anchors' reactions, not under the rope's force: a
 * linear pull F = k_s x (k_s = 1e5 N/m) whose anchors carry half of F (the legs the rest) is
 * seen through a compliance C at x' = F/k_s + C (a1 + a2) = F (1/k_s + C/2), exactly; without
 * the anchor channels the whole of F goes through the joints, x' = F (1/k_s + C). The DEM's
 * pull at test scale has its anchors unloaded while the rope rises to 35 N (§3). */
START_TEST(test_transform_compliance_anchor_reactions)
{
    const double kr = 2e5, v = 0.1, ks = 1e5, C = 2e-6, h = 1e-5;
    for (int with_anchors = 1; with_anchors >= 0; with_anchors--) {
        static const char *const cols[] = {"time_s", "force_N", "displacement_m", "anchor1_force_N", "anchor2_force_N"};
        ad_recording *base;
        ck_assert_int_eq(ad_recording_create(cols, with_anchors ? 5 : 3, &base), AD_OK);
        ck_assert_int_eq(ad_recording_set_meta_double(base, "rope_stiffness_N_m", kr), AD_OK);
        ck_assert_int_eq(ad_recording_set_meta_double(base, "rope_speed_m_s", v), AD_OK);
        for (int j = 0; j <= 1000; j++) {
            const double t = j * h, F = v * t * ks * kr / (ks + kr); /* series springs */
            const double row[5] = {t, F, F / ks, 0.25 * F, 0.25 * F};
            ck_assert_int_eq(ad_recording_append(base, row), AD_OK);
        }
        ad_diag_rig rig = ad_diag_rig_default();
        ad_recording *out;
        const double c[1] = {C};
        ck_assert_int_eq(ad_effect_apply(AD_EFFECT_ANCHOR_COMPLIANCE, c, &rig, base, &out), AD_OK);
        const double want = 1.0 / ks + (with_anchors ? 0.5 : 1.0) * C;
        size_t checked = 0;
        for (size_t i = 10; i < 900; i++) {
            const double F = col_at(out, "force_N", i), x = col_at(out, "displacement_m", i);
            ck_assert_close(x, want * F, TOL_EXACT_REL * want * F + 1e-15,
                            with_anchors ? "x' = F/k_s + C (a1 + a2), m" : "x' = F (1/k_s + C) without anchor channels, m");
            checked++;
        }
        ck_assert_uint_gt(checked, 800);
        ad_recording_destroy(out);
        ad_recording_destroy(base);
    }
}
END_TEST

/* RMS of force_N between two recordings on the same rows, relative to a's peak. */
static double rel_rms(const ad_recording *a, const ad_recording *b)
{
    const size_t n = ad_recording_row_count(a);
    const double *fa = ad_recording_column_named(a, "force_N"), *fb = ad_recording_column_named(b, "force_N");
    double ss = 0, pk = 0;
    for (size_t i = 0; i < n; i++) {
        ss += (fa[i] - fb[i]) * (fa[i] - fb[i]);
        pk = fmax(pk, fa[i]);
    }
    return sqrt(ss / n) / pk;
}

START_TEST(test_transform_vs_solver)
{
    /* each transform against the independent stepped solver (a different code path: root
     * finding on the rope equation at a 20× finer step), including a rope soft enough to snap */
    gen g0 = gen_default();
    ad_recording *base = gen_run(&g0);
    ad_diag_rig rig = ad_diag_rig_default();
    struct {
        int effect;
        double th[2];
        gen g;
    } cases[5];
    for (int k = 0; k < 5; k++)
        cases[k].g = g0;
    cases[0].effect = AD_EFFECT_ROPE, cases[0].th[0] = 0.4, cases[0].th[1] = 1e-4;
    cases[0].g.k_rope = 0.4 * 2e5, cases[0].g.slack += 1e-4;
    cases[1].effect = AD_EFFECT_ROPE, cases[1].th[0] = 0.06, cases[1].th[1] = 0; /* 1.2e4 N/m < |softening| */
    cases[1].g.k_rope = 0.06 * 2e5;
    cases[2].effect = AD_EFFECT_ANCHOR_COMPLIANCE, cases[2].th[0] = 4e-6;
    cases[2].g.compliance = 4e-6;
    cases[3].effect = AD_EFFECT_TILT, cases[3].th[0] = 3.0;
    cases[3].g.tilt_N = 2 * 9.81 * sin(3 * PI / 180);
    cases[4].effect = AD_EFFECT_BEARING, cases[4].th[0] = 0.25, cases[4].th[1] = 50;
    cases[4].g.mu_N = 0.25 * 2 * 9.81, cases[4].g.visc = 50;
    for (int k = 0; k < 5; k++) {
        /* the solver's rope stiffness differs; its metadata stays the baseline's */
        ad_recording *truth = gen_run(&cases[k].g), *out;
        ck_assert_msg(ad_effect_apply(cases[k].effect, cases[k].th, &rig, base, &out) == AD_OK, "%s", ad_last_error());
        const double e = rel_rms(truth, out);
        const double tol = cases[k].effect == AD_EFFECT_TILT || cases[k].effect == AD_EFFECT_BEARING
                               ? TOL_SOLVER_ONSET_REL : TOL_SOLVER_REL;
        ck_assert_msg(e < tol, "%s case %d: transform vs solver RMS %.3g of the peak", ad_effect_name(cases[k].effect), k, e);
        if (k == 1) { /* the snap: a drop of > 20 % of the peak between two samples */
            const double *f = ad_recording_column_named(out, "force_N");
            double drop = 0;
            for (size_t i = 1; i < ad_recording_row_count(out); i++)
                drop = fmax(drop, f[i - 1] - f[i]);
            ck_assert_msg(drop > 20.0, "soft rope: largest drop between samples %g N; expected a snap", drop);
        }
        ad_recording_destroy(truth);
        ad_recording_destroy(out);
    }
    ad_recording_destroy(base);
}
END_TEST

/* ---- recovery of planted effects ---- */
static void check_recovered(int effect, const gen *g_rec, int k_check, double truth)
{
    gen gb = gen_default();
    gb.n = 1500; /* the simulation sampled finer than the recording, as a DEM trace is */
    ad_recording *base = gen_run(&gb), *rec = gen_run(g_rec);
    ad_diagnosis_summary s;
    ad_diagnosis *d = diagnose(rec, base, &s);
    ck_assert_msg(s.verdict == AD_VERDICT_EXPLAINED && s.effect == effect,
                  "planted %s: verdict %s, effect %s (%s) [%s]", ad_effect_name(effect), ad_verdict_name(s.verdict),
                  ad_effect_name(s.effect), s.message, s.advice);
    ad_effect_param p;
    ck_assert_int_eq(ad_effect_param_info(effect, k_check, &p), AD_OK);
    const double w = fabs(truth - p.null_value);
    ck_assert_msg(fabs(s.params[k_check] - truth) <= TOL_PARAM_REL * w, "%s.%s = %g, planted %g (±%g)",
                  ad_effect_name(effect), p.name, s.params[k_check], truth, TOL_PARAM_REL * w);
    ck_assert_msg(s.ci_lo[k_check] <= truth && truth <= s.ci_hi[k_check], "%s.%s CI [%g, %g] misses %g",
                  ad_effect_name(effect), p.name, s.ci_lo[k_check], s.ci_hi[k_check], truth);
    ck_assert_msg(s.rms_after_N < 0.5 * s.rms_before_N, "RMS after %g N, before %g N", s.rms_after_N, s.rms_before_N);
    ad_diagnosis_destroy(d);
    ad_recording_destroy(rec);
    ad_recording_destroy(base);
}

/* Each T effect planted at a clear strength: the generator's field, its value, and the
 * parameter checked (with its true value). */
static const struct plant {
    int effect, k;
    double truth;
} plants[] = {
    {AD_EFFECT_SENSOR, 0, 3.0},              /* offset 3 N (with gain 1.1) */
    {AD_EFFECT_SENSOR, 1, 1.1},              /* gain 1.1 (with offset 3 N) */
    {AD_EFFECT_DELAY, 0, 2e-3},              /* 2 ms: a tenth of the rise */
    {AD_EFFECT_ROPE, 0, 0.4},                /* rope 0.4 × 2e5 N/m */
    {AD_EFFECT_ANCHOR_COMPLIANCE, 0, 4e-6},  /* k_a = 2.5e5 N/m */
    {AD_EFFECT_BEARING, 0, 0.25},            /* μ 0.25 (4.9 N) with c = 50 N s/m */
    {AD_EFFECT_TILT, 0, -3.0},               /* away from the wall: a Coulomb bearing cannot
                                                lower the force (toward it the two are
                                                confounded at one speed: see below) */
};

START_TEST(test_recover_planted)
{
    const struct plant *pl = &plants[_i];
    gen g = gen_noisy();
    switch (pl->effect) {
    case AD_EFFECT_SENSOR:
        g.offset = 3.0, g.gain = 1.1;
        break;
    case AD_EFFECT_DELAY:
        g.delay = pl->truth;
        break;
    case AD_EFFECT_ROPE:
        g.k_rope = pl->truth * 2e5;
        break;
    case AD_EFFECT_ANCHOR_COMPLIANCE:
        g.compliance = pl->truth;
        break;
    case AD_EFFECT_BEARING:
        g.mu_N = pl->truth * 2 * 9.81, g.visc = 50;
        break;
    default:
        g.tilt_N = 2 * 9.81 * sin(pl->truth * PI / 180);
        break;
    }
    check_recovered(pl->effect, &g, pl->k, pl->truth);
}
END_TEST

/* Two effects at once: the forward step adds the second on top of the first. */
START_TEST(test_two_effects)
{
    gen gb = gen_default();
    gb.n = 1500;
    ad_recording *base = gen_run(&gb);
    gen g = gen_noisy();
    g.k_rope = 0.4 * 2e5;
    g.offset = 2.0;
    ad_recording *rec = gen_run(&g);
    ad_diagnosis_summary s;
    ad_diagnosis *d = diagnose(rec, base, &s);
    ck_assert_msg(s.verdict == AD_VERDICT_EXPLAINED && s.effect == AD_EFFECT_ROPE && s.effect2 == AD_EFFECT_SENSOR,
                  "rope + offset: verdict %s, effects %s + %s (%s)", ad_verdict_name(s.verdict),
                  ad_effect_name(s.effect), ad_effect_name(s.effect2), s.message);
    ck_assert_msg(fabs(s.params[0] - 0.4) <= TOL_PARAM_REL * 0.6, "rope factor %g, planted 0.4", s.params[0]);
    ck_assert_msg(fabs(s.params2[0] - 2.0) <= TOL_PARAM_REL * 2.0, "offset %g N, planted 2", s.params2[0]);
    ck_assert_msg(s.ci_lo2[0] <= 2.0 && 2.0 <= s.ci_hi2[0], "offset CI [%g, %g] misses 2", s.ci_lo2[0], s.ci_hi2[0]);
    ad_diagnosis_destroy(d);
    ad_recording_destroy(rec);
    ad_recording_destroy(base);
}
END_TEST

/* Confounded pairs come out ambiguous, not confidently wrong (mismatch.md C6). */
START_TEST(test_confounded_ambiguous)
{
    /* a Coulomb-only bearing at one rope speed adds a constant force once the probe moves: the
     * same signature as a tilt */
    gen gb = gen_default();
    gb.n = 1500;
    ad_recording *base = gen_run(&gb);
    gen g = gen_noisy();
    g.mu_N = 0.06 * 2 * 9.81; /* 1.18 N, the force of a 3.4° tilt */
    ad_recording *rec = gen_run(&g);
    ad_diagnosis_summary s;
    ad_diagnosis *d = diagnose(rec, base, &s);
    ck_assert_msg(s.verdict == AD_VERDICT_AMBIGUOUS, "Coulomb bearing vs tilt: verdict %s, effect %s (%s)",
                  ad_verdict_name(s.verdict), ad_effect_name(s.effect), s.message);
    int has_b = 0, has_t = 0;
    for (int k = 0; k < s.n_tied; k++) {
        has_b |= s.tied[k] == AD_EFFECT_BEARING;
        has_t |= s.tied[k] == AD_EFFECT_TILT;
    }
    ck_assert_msg(has_b && has_t, "tied: %d candidates, bearing %d, tilt %d (%s)", s.n_tied, has_b, has_t, s.advice);
    ck_assert_ptr_nonnull(strstr(s.advice, "second rope speed"));
    ad_diagnosis_destroy(d);
    ad_recording_destroy(rec);
    ad_recording_destroy(base);
    /* a sensor gain without the anchor channels: confounded with the strength scale */
    gb.no_anchors = 1;
    base = gen_run(&gb);
    g = gen_noisy();
    g.no_anchors = 1;
    g.gain = 1.15;
    rec = gen_run(&g);
    d = diagnose(rec, base, &s);
    ck_assert_msg(s.verdict == AD_VERDICT_AMBIGUOUS, "gain without anchors: verdict %s, effect %s (%s)",
                  ad_verdict_name(s.verdict), ad_effect_name(s.effect), s.message);
    ck_assert_ptr_nonnull(strstr(s.advice, "anchor1_force_N"));
    ad_diagnosis_destroy(d);
    ad_recording_destroy(rec);
    ad_recording_destroy(base);
}
END_TEST

START_TEST(test_null_data)
{
    gen gb = gen_default(), g = gen_noisy();
    ad_recording *base = gen_run(&gb), *rec = gen_run(&g);
    ad_diagnosis_summary s;
    ad_diagnosis *d = diagnose(rec, base, &s);
    ck_assert_msg(s.verdict == AD_VERDICT_NO_MISMATCH, "null data: verdict %s (%s)", ad_verdict_name(s.verdict), s.message);
    /* no banks: the four R effects are skipped, every T effect fitted */
    ck_assert_uint_eq(s.skipped, (1u << AD_EFFECT_RATE) | (1u << AD_EFFECT_CLEARANCE) |
                                     (1u << AD_EFFECT_SITE_STRENGTH) | (1u << AD_EFFECT_ANCHOR_BENDING));
    ck_assert_int_eq(ad_diagnosis_candidate_count(d), 7);
    double sigma, rho, ss;
    ck_assert_int_eq(ad_diagnosis_noise(d, 0, "force_N", &sigma, &rho, &ss), AD_OK);
    ck_assert_rel(sigma, 0.3, 0.15, "force noise sd of the residual, N");
    ck_assert_close(rho, 0.5, TOL_RHO_DIFF + 0.05, "force noise AR(1) coefficient");
    /* deterministic: the same def gives bit-identical results */
    ad_diagnosis_summary s2;
    ad_diagnosis *d2 = diagnose(rec, base, &s2);
    ck_assert_msg(s2.threshold == s.threshold && s2.bootstrap_q95 == s.bootstrap_q95,
                  "threshold %.17g vs %.17g on a second run", s2.threshold, s.threshold);
    for (int k = 0; k < ad_diagnosis_candidate_count(d); k++) {
        ad_candidate c1, c2;
        ck_assert_int_eq(ad_diagnosis_candidate_get(d, k, &c1), AD_OK);
        ck_assert_int_eq(ad_diagnosis_candidate_get(d2, k, &c2), AD_OK);
        ck_assert_msg(c1.chi2 == c2.chi2 && c1.params[0] == c2.params[0], "candidate %d differs on a second run", k);
    }
    ad_diagnosis_destroy(d2);
    ad_diagnosis_destroy(d);
    ad_recording_destroy(rec);
    ad_recording_destroy(base);
}
END_TEST

START_TEST(test_out_of_catalogue)
{
    gen gb = gen_default();
    ad_recording *base = gen_run(&gb);
    for (int k = 0; k < 2; k++) {
        gen g = gen_noisy();
        if (k == 0)
            g.clip_frac = 0.8; /* sensor saturation */
        else
            g.stick_amp = 4.0, g.stick_period = 4e-3; /* stick-slip not tied to m and k_rope */
        ad_recording *rec = gen_run(&g);
        ad_diagnosis_summary s;
        ad_diagnosis *d = diagnose(rec, base, &s);
        ck_assert_msg(s.verdict == AD_VERDICT_UNEXPLAINED || s.verdict == AD_VERDICT_AMBIGUOUS,
                      "%s: verdict %s, effect %s (%s)", k ? "stick-slip" : "clipping", ad_verdict_name(s.verdict),
                      ad_effect_name(s.effect), s.message);
        size_t segs = 0;
        for (size_t i = 0; i < ad_diagnosis_map_count(d); i++) {
            ad_mismatch m;
            ck_assert_int_eq(ad_diagnosis_map_get(d, i, &m), AD_OK);
            segs += !strcmp(m.kind, "residual_segment") || (!strcmp(m.kind, "peak_N") && fabs(m.size_sigma) > 3);
        }
        ck_assert_msg(segs > 0 || k == 1, "clipping: the map locates no mismatch");
        ad_diagnosis_destroy(d);
        ad_recording_destroy(rec);
    }
    ad_recording_destroy(base);
}
END_TEST

/* ---- the DEM re-run as the judge of the structure a transform leaves ---- */
/* The recording: a 100 µm larger slack and a smooth wave after the onset (what a transform
 * of one run cannot make: the DEM's break sequence changing with the rope). The rope
 * transform takes the slack (accepted) and leaves the wave: UNEXPLAINED, rope partial. A
 * "re-run" at the fitted values without the wave (the simulator lacks that physics too)
 * must leave it so; a re-run that holds it (the simulator has what the transform lacks)
 * leaves the sensor's AR(1) noise alone, its RMS the noise's sd: EXPLAINED, confirmed by the
 * re-run, the slack kept from the fit. */
START_TEST(test_confirm_by_rerun)
{
    gen gb = gen_default();
    ad_recording *base = gen_run(&gb);
    gen g = gen_noisy();
    g.slack = 3e-4;
    g.wave_amp = 3.0;
    g.wave_period = 0.02;
    ad_recording *rec = gen_run(&g);
    ad_diagnosis_summary s;
    ad_diagnosis *d = diagnose(rec, base, &s);
    ck_assert_msg(s.verdict == AD_VERDICT_UNEXPLAINED && s.partial_effect == AD_EFFECT_ROPE,
                  "verdict %s, partial %s (%s)", ad_verdict_name(s.verdict), ad_effect_name(s.partial_effect),
                  s.message);
    ad_candidate c;
    for (int k = 0; k < ad_diagnosis_candidate_count(d); k++)
        if (ad_diagnosis_candidate_get(d, k, &c) == AD_OK && c.effect == AD_EFFECT_ROPE)
            break;
    ck_assert_int_eq(c.effect, AD_EFFECT_ROPE);
    ck_assert_msg(fabs(c.params[1] - 1e-4) < TOL_PARAM_REL * 1e-4, "slack %g, planted 1e-4 more", c.params[1]);
    /* a re-run without the physics the transform missed: no confirmation */
    gen r1 = gen_default();
    r1.slack = gb.slack + c.params[1];
    r1.k_rope = gb.k_rope * c.params[0];
    ad_recording *run = gen_run(&r1);
    ad_rescore rs;
    ck_assert_msg(ad_diagnosis_confirm(d, (const ad_recording *const *)&run, 1, 1.0, &rs) == AD_OK, "%s",
                  ad_diagnosis_errmsg(d));
    ck_assert_int_eq(rs.residual_structured, 1);
    ck_assert_int_eq(ad_diagnosis_summary_get(d, &s), AD_OK);
    ck_assert_int_eq(s.verdict, AD_VERDICT_UNEXPLAINED);
    ck_assert_int_eq(s.confirmed_by_rerun, 0);
    ad_recording_destroy(run);
    /* a re-run that has it: confirmed */
    r1.wave_amp = g.wave_amp;
    r1.wave_period = g.wave_period;
    run = gen_run(&r1);
    ck_assert_msg(ad_diagnosis_confirm(d, (const ad_recording *const *)&run, 1, 1.0, &rs) == AD_OK, "%s",
                  ad_diagnosis_errmsg(d));
    ck_assert_int_eq(ad_diagnosis_summary_get(d, &s), AD_OK);
    ck_assert_msg(s.verdict == AD_VERDICT_EXPLAINED && s.effect == AD_EFFECT_ROPE && s.confirmed_by_rerun,
                  "verdict %s, effect %s (%s)", ad_verdict_name(s.verdict), ad_effect_name(s.effect), s.message);
    ck_assert_msg(fabs(s.params[1] - 1e-4) < TOL_PARAM_REL * 1e-4, "slack %g after the confirmation", s.params[1]);
    ck_assert_msg(fabs(s.rms_after_N / g.noise_F - 1) < TOL_SIGMA_REL * 2, "RMS after %g N, noise %g N",
                  s.rms_after_N, g.noise_F);
    /* confirmed: nothing left to confirm */
    ck_assert_int_eq(ad_diagnosis_confirm(d, (const ad_recording *const *)&run, 1, 1.0, &rs), AD_ERR_STATE);
    ad_recording_destroy(run);
    ad_diagnosis_destroy(d);
    ad_recording_destroy(rec);
    ad_recording_destroy(base);
}
END_TEST

/* An explained verdict is judged by its DEM re-run too: a fit that does not improve on the
 * calibrated simulation in DEM is refuted (the issue: "show the fit improve"). A gain of 0.9
 * is explained through its exact transform; a "re-run" that is the model's run read through
 * the fitted sensor keeps it, one of another soil (its peak at twice the displacement, which
 * no re-tuning reaches) fits worse than the baseline did and refutes it. */
/* The model's run and a noisy recording of it through a gain of 0.9: *g is the recording's
 * generator. */
static void gain_lab(ad_recording **base, ad_recording **rec, gen *g)
{
    gen gb = gen_default();
    *base = gen_run(&gb);
    *g = gen_noisy();
    g->gain = 0.9;
    *rec = gen_run(g);
}

START_TEST(test_refute_by_rerun)
{
    ad_recording *base, *rec;
    gen g;
    gain_lab(&base, &rec, &g);
    ad_diagnosis_summary s;
    ad_diagnosis *d = diagnose(rec, base, &s);
    ck_assert_msg(s.verdict == AD_VERDICT_EXPLAINED && s.effect == AD_EFFECT_SENSOR, "verdict %s, effect %s (%s)",
                  ad_verdict_name(s.verdict), ad_effect_name(s.effect), s.message);
    gen same = gen_default();
    same.offset = s.params[0];
    same.gain = s.params[1];
    ad_recording *run = gen_run(&same);
    ad_rescore rs;
    ck_assert_msg(ad_diagnosis_confirm(d, (const ad_recording *const *)&run, 1, 1.0, &rs) == AD_OK, "%s",
                  ad_diagnosis_errmsg(d));
    ad_recording_destroy(run);
    ck_assert_int_eq(ad_diagnosis_summary_get(d, &s), AD_OK);
    ck_assert_msg(s.verdict == AD_VERDICT_EXPLAINED && s.effect == AD_EFFECT_SENSOR && !s.refuted_by_rerun,
                  "the model's run with the fitted sensor: verdict %s (%s)", ad_verdict_name(s.verdict), s.message);
    ck_assert_msg(fabs(rs.rms_rerun_N / g.noise_F - 1) < 2 * TOL_SIGMA_REL, "re-run RMS %g N, noise %g N",
                  rs.rms_rerun_N, g.noise_F);
    gen other = gen_default();
    other.xpk *= 2;
    other.gain = s.params[1];
    run = gen_run(&other);
    ck_assert_msg(ad_diagnosis_confirm(d, (const ad_recording *const *)&run, 1, 1.0, &rs) == AD_OK, "%s",
                  ad_diagnosis_errmsg(d));
    ck_assert_msg(rs.rms_rerun_N > s.rms_before_N, "the other soil: re-run RMS %g N, before %g N", rs.rms_rerun_N,
                  s.rms_before_N);
    ck_assert_int_eq(ad_diagnosis_summary_get(d, &s), AD_OK);
    ck_assert_msg(s.verdict == AD_VERDICT_UNEXPLAINED && s.refuted_by_rerun && s.partial_effect == AD_EFFECT_SENSOR &&
                  s.effect == AD_EFFECT_NONE && s.n_params == 0, "the other soil: verdict %s, partial %s (%s)",
                  ad_verdict_name(s.verdict), ad_effect_name(s.partial_effect), s.message);
    ck_assert_ptr_nonnull(strstr(s.message, "does not improve"));
    /* judged: nothing left to judge */
    ck_assert_int_eq(ad_diagnosis_confirm(d, (const ad_recording *const *)&run, 1, 1.0, &rs), AD_ERR_STATE);
    ad_recording_destroy(run);
    ad_diagnosis_destroy(d);
    ad_recording_destroy(rec);
    ad_recording_destroy(base);
}
END_TEST

/* The sensor at rest (ad_diagnosis_check_at_rest). With 1 mm of slack the first 40 samples
 * are at rest. A gain of 0.9 and an offset of 0.5 N: the reading there is the offset and the
 * noise, |z| of level and trend within TOL_AT_REST_Z, the verdict stays explained. The same
 * reading relaxing at rest from −3 N with τ 5 ms (out of catalogue: a load cell recovering
 * from creep) is named the sensor where the residual's structure is not seen over the whole
 * curve (a def whose Ljung–Box and PELT limits are loose, as the emulator's term makes them on
 * a DEM lab: the session-20 proof's creep); at rest it is no offset: refuted beyond a limit
 * of 6, UNEXPLAINED with the sensor partial. A null recording is not checked. */
static ad_diagnosis *at_rest_case(double drift_N, double gain, double offset, ad_diagnosis_summary *s)
{
    ad_diagnosis_def def = test_def();
    if (drift_N > 0) {
        def.ljung_box_p = 1e-300;
        def.segment_sigma = 1e3;
    }
    gen gb = gen_default();
    gb.slack = 1e-3;
    ad_recording *base = gen_run(&gb);
    gen g = gen_noisy();
    g.slack = gb.slack;
    g.gain = gain;
    g.offset = offset;
    g.rest_drift_N = drift_N;
    g.rest_drift_tau = 5e-3;
    ad_recording *rec = gen_run(&g);
    ad_diagnosis *d = diagnose_with(&def, rec, base, s);
    ad_recording_destroy(rec);
    ad_recording_destroy(base);
    return d;
}

START_TEST(test_sensor_at_rest)
{
    ad_diagnosis_summary s;
    ad_at_rest ar;
    ad_diagnosis *d = at_rest_case(0, 0.9, 0.5, &s);
    ck_assert_msg(s.verdict == AD_VERDICT_EXPLAINED && s.effect == AD_EFFECT_SENSOR, "verdict %s, effect %s (%s)",
                  ad_verdict_name(s.verdict), ad_effect_name(s.effect), s.message);
    ck_assert_msg(ad_diagnosis_check_at_rest(d, 4.0, &ar) == AD_OK, "%s", ad_diagnosis_errmsg(d));
    ck_assert_msg(ar.checked && ar.condition == 0 && ar.n_at_rest >= 30 && ar.n_at_rest <= 40,
                  "checked %d, %zu points at rest", ar.checked, ar.n_at_rest);
    ck_assert_msg(fabs(ar.z_level) < TOL_AT_REST_Z && fabs(ar.z_trend) < TOL_AT_REST_Z,
                  "a true sensor at rest: level %g N, z %g, trend z %g", ar.level_N, ar.z_level, ar.z_trend);
    /* the level is the reading at rest less the fitted offset: its standard error holds the
       fitted offset's sd (its interval's half width / 1.96) */
    const double off_sd = (s.ci_hi[0] - s.ci_lo[0]) / (2 * 1.959963984540054);
    ck_assert_msg(off_sd > 0 && fabs(ar.level_N / ar.z_level) >= off_sd * (1 - TOL_EXACT_REL),
                  "the level's se %g N, the fitted offset's sd %g N", fabs(ar.level_N / ar.z_level), off_sd);
    ck_assert_int_eq(ad_diagnosis_summary_get(d, &s), AD_OK);
    ck_assert_msg(s.verdict == AD_VERDICT_EXPLAINED && !s.refuted_at_rest && s.at_rest_z == ar.z,
                  "after the check: verdict %s, z %g", ad_verdict_name(s.verdict), s.at_rest_z);
    ck_assert_int_eq(ad_diagnosis_check_at_rest(d, 0.0, &ar), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_diagnosis_errmsg(d), "z_limit = 0; must be > 0"));
    ck_assert_int_eq(ad_diagnosis_check_at_rest(d, NAN, &ar), AD_ERR_INVALID);
    ck_assert_int_eq(ad_diagnosis_check_at_rest(d, 6.0, NULL), AD_ERR_NULL);
    ad_diagnosis_destroy(d);

    d = at_rest_case(3.0, 0.9, 0.0, &s);
    ck_assert_msg(s.verdict == AD_VERDICT_EXPLAINED && s.effect == AD_EFFECT_SENSOR, "drift: verdict %s, effect %s (%s)",
                  ad_verdict_name(s.verdict), ad_effect_name(s.effect), s.message);
    ck_assert_msg(ad_diagnosis_check_at_rest(d, 4.0, &ar) == AD_OK, "%s", ad_diagnosis_errmsg(d));
    ck_assert_msg(ar.checked && ar.z > 4.0, "drift at rest: level %g N, z %g, trend z %g", ar.level_N, ar.z_level,
                  ar.z_trend);
    ck_assert_int_eq(ad_diagnosis_summary_get(d, &s), AD_OK);
    ck_assert_msg(s.verdict == AD_VERDICT_UNEXPLAINED && s.refuted_at_rest && s.partial_effect == AD_EFFECT_SENSOR &&
                  s.effect == AD_EFFECT_NONE && s.n_params == 0, "drift: verdict %s, partial %s (%s)",
                  ad_verdict_name(s.verdict), ad_effect_name(s.partial_effect), s.message);
    ck_assert_ptr_nonnull(strstr(s.message, "carries no load"));
    /* refuted: nothing named is left to check */
    ck_assert_int_eq(ad_diagnosis_check_at_rest(d, 4.0, &ar), AD_OK);
    ck_assert_int_eq(ar.checked, 0);
    ad_diagnosis_destroy(d);

    d = at_rest_case(0, 1.0, 0.0, &s);
    ck_assert_msg(s.verdict == AD_VERDICT_NO_MISMATCH, "null: verdict %s (%s)", ad_verdict_name(s.verdict), s.message);
    ck_assert_int_eq(ad_diagnosis_check_at_rest(d, 4.0, &ar), AD_OK);
    ck_assert_msg(!ar.checked && isnan(ar.z), "null: checked %d", ar.checked);
    ck_assert_int_eq(ad_diagnosis_summary_get(d, &s), AD_OK);
    ck_assert_msg(isnan(s.at_rest_z) && !s.refuted_at_rest, "null: z %g", s.at_rest_z);
    ad_diagnosis_destroy(d);
    /* the default slack (0.2 mm): 8 samples before contact, 6 of them clear of the onset by two
       points, too few to read a level and a trend: not checked, the verdict left alone */
    ad_recording *base, *rec;
    gen g;
    gain_lab(&base, &rec, &g);
    d = diagnose(rec, base, &s);
    ck_assert_msg(s.verdict == AD_VERDICT_EXPLAINED && s.effect == AD_EFFECT_SENSOR, "verdict %s (%s)",
                  ad_verdict_name(s.verdict), s.message);
    ck_assert_int_eq(ad_diagnosis_check_at_rest(d, 4.0, &ar), AD_OK);
    ck_assert_msg(!ar.checked && ar.condition == -1, "a short rest: checked %d", ar.checked);
    ck_assert_int_eq(ad_diagnosis_summary_get(d, &s), AD_OK);
    ck_assert_msg(s.verdict == AD_VERDICT_EXPLAINED && isnan(s.at_rest_z), "a short rest: verdict %s",
                  ad_verdict_name(s.verdict));
    ad_diagnosis_destroy(d);
    ad_recording_destroy(rec);
    ad_recording_destroy(base);
}
END_TEST

/* The null's DEM run as the judge (ad_diagnosis_judge_by_null_run): a gain of 0.9 explained
 * and borne out by its re-run (the model's run through the fitted sensor) must also beat the
 * model's run without it, at the same strength, by the threshold.
 * (a) the model's own run as the null's: it misses the gain by 10 % of the peak, far beyond
 *     the threshold; the gain stands, the null run's RMS that of the calibrated simulation.
 * (b) a null run that reproduces the recording (what a DEM run at a re-tuned strength does
 *     where the emulator could not: the break sequence between two bank nodes): the gain's
 *     run fits no better, its two parameters cost 2 ln n, so it is refuted and, the null
 *     run's residual being the sensor's noise, the verdict is no mismatch.
 * (c) the same with a wave both runs lack: refuted, the residual structured, unexplained. */
static ad_diagnosis *gain_explained_and_confirmed(const ad_recording *rec, const ad_recording *base,
                                                  double wave_amp, ad_diagnosis_summary *s)
{
    ad_diagnosis *d = diagnose(rec, base, s);
    ck_assert_msg(s->verdict == AD_VERDICT_EXPLAINED && s->effect == AD_EFFECT_SENSOR, "verdict %s, effect %s (%s)",
                  ad_verdict_name(s->verdict), ad_effect_name(s->effect), s->message);
    ck_assert_msg(!isfinite(s->null_run_margin_bic) && !isfinite(s->rms_null_run_N) && !s->refuted_by_null_run,
                  "not judged yet: margin %g", s->null_run_margin_bic);
    ad_rescore rs;
    /* before the effect's re-runs are scored: nothing to judge against */
    ck_assert_int_eq(ad_diagnosis_judge_by_null_run(d, &rec, 1, 1.0, 0.0, &rs), AD_ERR_STATE);
    gen same = gen_default();
    same.offset = s->params[0];
    same.gain = s->params[1];
    same.wave_amp = wave_amp;
    same.wave_period = 0.02;
    ad_recording *run = gen_run(&same);
    ck_assert_msg(ad_diagnosis_confirm(d, (const ad_recording *const *)&run, 1, 1.0, &rs) == AD_OK, "%s",
                  ad_diagnosis_errmsg(d));
    ad_recording_destroy(run);
    ck_assert_int_eq(ad_diagnosis_summary_get(d, s), AD_OK);
    ck_assert_msg(s->verdict == AD_VERDICT_EXPLAINED && !s->refuted_by_rerun, "re-run: verdict %s (%s)",
                  ad_verdict_name(s->verdict), s->message);
    return d;
}

START_TEST(test_judge_by_null_run)
{
    ad_recording *base, *rec;
    gen g;
    gain_lab(&base, &rec, &g);
    ad_diagnosis_summary s;
    ad_rescore nr;
    /* (a) */
    ad_diagnosis *d = gain_explained_and_confirmed(rec, base, 0.0, &s);
    /* the null's re-score alone (ad_diagnosis_rescore_null) is the judge's, and leaves the
       effect's re-score for it: the judge after it reads the same numbers */
    ad_rescore alone;
    ck_assert_msg(ad_diagnosis_rescore_null(d, (const ad_recording *const *)&base, 1, 1.0, &alone) == AD_OK, "%s",
                  ad_diagnosis_errmsg(d));
    ck_assert_int_eq(alone.effect, AD_EFFECT_NONE);
    ad_diagnosis_summary same;
    ck_assert_int_eq(ad_diagnosis_summary_get(d, &same), AD_OK);
    ck_assert_msg(same.verdict == s.verdict && same.effect == s.effect && !isfinite(same.null_run_margin_bic),
                  "the null's re-score changed the verdict: %s", same.message);
    ck_assert_msg(ad_diagnosis_judge_by_null_run(d, (const ad_recording *const *)&base, 1, 1.0, 0.0, &nr) == AD_OK, "%s", ad_diagnosis_errmsg(d));
    ck_assert_msg(nr.delta_bic == alone.delta_bic && nr.rms_rerun_N == alone.rms_rerun_N &&
                  nr.strength_scale == alone.strength_scale, "judge %g, alone %g", nr.delta_bic, alone.delta_bic);
    ck_assert_int_eq(ad_diagnosis_summary_get(d, &s), AD_OK);
    ck_assert_msg(s.verdict == AD_VERDICT_EXPLAINED && s.effect == AD_EFFECT_SENSOR && !s.refuted_by_null_run,
                  "the model's run as the null's: verdict %s (%s)", ad_verdict_name(s.verdict), s.message);
    ck_assert_msg(s.null_run_margin_bic > s.threshold, "margin %g, threshold %g", s.null_run_margin_bic, s.threshold);
    ck_assert_msg(fabs(s.rms_null_run_N - nr.rms_rerun_N) < 1e-12, "summary %g, re-score %g N", s.rms_null_run_N,
                  nr.rms_rerun_N);
    /* the null's run is the baseline itself: re-scored as the null, its RMS is the re-tuned
       baseline's (the same fit on the same curve, to the fit's tolerance) */
    ck_assert_msg(fabs(s.rms_null_run_N / s.rms_null_N - 1) < 1e-3, "null run RMS %g N, re-tuned null %g N",
                  s.rms_null_run_N, s.rms_null_N);
    ck_assert_int_eq(nr.effect, AD_EFFECT_NONE);
    /* the diagnosis keeps the effect's re-score */
    ck_assert_int_eq(ad_diagnosis_judge_by_null_run(d, (const ad_recording *const *)&base, 1, 1.0, 0.0, &nr), AD_ERR_STATE); /* judged */
    ad_diagnosis_destroy(d);
    /* (b) */
    gen repro = gen_default();
    repro.gain = g.gain;
    ad_recording *null_run = gen_run(&repro);
    d = gain_explained_and_confirmed(rec, base, 0.0, &s);
    ck_assert_msg(ad_diagnosis_judge_by_null_run(d, (const ad_recording *const *)&null_run, 1, 1.0, 0.0, &nr) == AD_OK, "%s", ad_diagnosis_errmsg(d));
    ck_assert_int_eq(ad_diagnosis_summary_get(d, &s), AD_OK);
    ck_assert_msg(s.verdict == AD_VERDICT_NO_MISMATCH && s.refuted_by_null_run && s.effect == AD_EFFECT_NONE &&
                  s.partial_effect == AD_EFFECT_NONE && s.n_params == 0, "a null run as good: verdict %s (%s)",
                  ad_verdict_name(s.verdict), s.message);
    /* both runs fit to the noise: the margin is the gain's two parameters' penalty, within
       the noise's chi-square scatter of a few units */
    ck_assert_msg(s.null_run_margin_bic <= s.threshold && s.null_run_margin_bic < 0, "margin %g, threshold %g",
                  s.null_run_margin_bic, s.threshold);
    ck_assert_msg(fabs(nr.rms_rerun_N / g.noise_F - 1) < 2 * TOL_SIGMA_REL, "null run RMS %g N, noise %g N",
                  nr.rms_rerun_N, g.noise_F);
    ck_assert_ptr_nonnull(strstr(s.message, "re-tuning explains the recording"));
    ad_diagnosis_destroy(d);
    ad_recording_destroy(null_run);
    /* (c) */
    repro.wave_amp = 3.0;
    repro.wave_period = 0.02;
    null_run = gen_run(&repro);
    d = gain_explained_and_confirmed(rec, base, repro.wave_amp, &s);
    ck_assert_msg(ad_diagnosis_judge_by_null_run(d, (const ad_recording *const *)&null_run, 1, 1.0, 0.0, &nr) == AD_OK, "%s", ad_diagnosis_errmsg(d));
    ck_assert_int_eq(ad_diagnosis_summary_get(d, &s), AD_OK);
    ck_assert_msg(s.verdict == AD_VERDICT_UNEXPLAINED && s.refuted_by_null_run && s.partial_effect == AD_EFFECT_SENSOR,
                  "a null run as poor: verdict %s, partial %s (%s)", ad_verdict_name(s.verdict),
                  ad_effect_name(s.partial_effect), s.message);
    ck_assert_int_eq(nr.residual_structured, 1);
    /* bad input */
    ck_assert_int_eq(ad_diagnosis_judge_by_null_run(NULL, (const ad_recording *const *)&null_run, 1, 1.0, 0.0, &nr), AD_ERR_NULL);
    ck_assert_int_eq(ad_diagnosis_rescore_null(d, (const ad_recording *const *)&null_run, 1, 1.0, NULL), AD_ERR_NULL);
    ck_assert_int_eq(ad_diagnosis_rescore_null(d, (const ad_recording *const *)&null_run, 2, 1.0, &nr), AD_ERR_INVALID);
    ck_assert_int_eq(ad_diagnosis_judge_by_null_run(d, (const ad_recording *const *)&null_run, 1, 1.0, 0.0, &nr), AD_ERR_STATE); /* not named now */
    ad_diagnosis_destroy(d);
    ad_recording_destroy(null_run);
    ad_recording_destroy(rec);
    ad_recording_destroy(base);
}
END_TEST

/* The reading at rest judges the null's judge (ad_diagnosis_judge_by_null_run, at_rest_z).
 * The model's three casts differ by a load-proportional chatter (5 %, ρ 0.95), nil at rest;
 * the lab is cast 1 read by a sensor of gain 0.9 and offset 1.5 N (noise 0.3 N, ρ 0.5), with
 * 1 mm of slack (40 samples before contact). The stationary noise model carries the casts'
 * scatter everywhere, so the likelihood hardly tells the offset from none, while before
 * contact the reading is the sensor alone: the session-21 proof's seed 4, case 48.
 * (a) the null's judge alone (at_rest_z 0): cast 1's run through the gain without the
 *     offset fits as well by the likelihood: refuted, no mismatch;
 * (b) with at_rest_z 4: that run reads nil before contact where the recording reads the
 *     offset at many standard errors (level 1.5 N, se ≈ 0.3 √3 / √40 ≈ 0.08 N): it refutes
 *     nothing, the sensor (whose own reading at rest stands) stays explained. The sensor's
 *     own level stands through the fitted offset's error: the fit puts it at 2.2 N (its
 *     interval −1.4 to 5.3 N), 0.8 N from the reading at rest, about 10 se of the rest's noise
 *     alone but z 2.2 with the offset's sd in the level's variance;
 * (c) a reading that relaxes at rest (−3 N, τ 5 ms; the at-rest check of the sensor not made):
 *     neither the null's run nor the sensor stands at rest: refuted, UNEXPLAINED, never no
 *     mismatch. */
typedef struct cast_lab {
    ad_recording *seeds[3], *rec;
    ad_diagnosis_def def;
} cast_lab;

static gen cast_gen(unsigned long cast)
{
    gen g = gen_default();
    g.slack = 1e-3;
    g.chatter_rel = 0.05;
    g.chatter_seed = cast;
    return g;
}

/* a cast as a lab records it: the model's cast read with gen_noisy's sensor noise */
static gen cast_recorded(unsigned long cast)
{
    gen g = cast_gen(cast);
    const gen noisy = gen_noisy();
    g.noise_F = noisy.noise_F;
    g.noise_X = noisy.noise_X;
    g.noise_A = noisy.noise_A;
    g.seed = noisy.seed;
    return g;
}

static void cast_lab_make(double offset, double drift_N, cast_lab *L)
{
    for (int k = 0; k < 3; k++) {
        gen gk = cast_gen((unsigned long)k + 1);
        L->seeds[k] = gen_run(&gk);
    }
    gen g = cast_recorded(1);
    g.gain = 0.9;
    g.offset = offset;
    g.rest_drift_N = drift_N;
    g.rest_drift_tau = 5e-3;
    L->rec = gen_run(&g);
    L->def = test_def();
    if (drift_N > 0) {
        L->def.ljung_box_p = 1e-300;
        L->def.segment_sigma = 1e3;
    }
}

static void cast_lab_free(cast_lab *L)
{
    destroy_all(L->seeds, 3);
    ad_recording_destroy(L->rec);
}

/* the lab diagnosed on its three casts, the sensor explained and borne out by cast 1's run
   through the fitted sensor, then judged by cast 1's run through the gain alone */
static ad_diagnosis *cast_lab_judged(const cast_lab *L, double at_rest_z, ad_rescore *nr, ad_diagnosis_summary *s)
{
    ad_diagnosis *d;
    ck_assert_int_eq(ad_diagnosis_create(&L->def, &d), AD_OK);
    ck_assert_msg(ad_diagnosis_add_condition(d, "c0", L->rec, (const ad_recording *const *)L->seeds, 3) == AD_OK,
                  "%s", ad_diagnosis_errmsg(d));
    ck_assert_msg(ad_diagnosis_run(d) == AD_OK, "%s", ad_diagnosis_errmsg(d));
    ck_assert_int_eq(ad_diagnosis_summary_get(d, s), AD_OK);
    ck_assert_msg(s->verdict == AD_VERDICT_EXPLAINED && s->effect == AD_EFFECT_SENSOR, "verdict %s, effect %s (%s)",
                  ad_verdict_name(s->verdict), ad_effect_name(s->effect), s->message);
    gen fitted = cast_gen(1);
    fitted.offset = s->params[0];
    fitted.gain = s->params[1];
    ad_recording *run = gen_run(&fitted);
    ad_rescore rs;
    ck_assert_msg(ad_diagnosis_confirm(d, (const ad_recording *const *)&run, 1, 1.0, &rs) == AD_OK, "%s",
                  ad_diagnosis_errmsg(d));
    ad_recording_destroy(run);
    gen gain_alone = cast_gen(1);
    gain_alone.gain = 0.9;
    ad_recording *null_run = gen_run(&gain_alone);
    ck_assert_msg(ad_diagnosis_judge_by_null_run(d, (const ad_recording *const *)&null_run, 1, 1.0, at_rest_z, nr) ==
                  AD_OK, "%s", ad_diagnosis_errmsg(d));
    ad_recording_destroy(null_run);
    ck_assert_int_eq(ad_diagnosis_summary_get(d, s), AD_OK);
    return d;
}

/* An instrument's transform is exact, but on a baseline of another cast the structure it
 * leaves is the casts' difference: a delay of 0.5 ms read on cast 1 (chatter 5 %, ρ 0.95),
 * diagnosed against cast 2 alone, is accepted and leaves structure (UNEXPLAINED, the delay
 * partial). Cast 1's run read through the fitted delay (the null's DEM run at the fitted
 * strength, on the rig side) has no such structure: ad_diagnosis_confirm explains it, the
 * delay within the issue's 15 %. A sensor refuted at rest is not confirmed (AD_ERR_STATE). */
START_TEST(test_instrument_partial_confirmed)
{
    gen gb = cast_gen(2);
    gb.chatter_rel = 0.01;
    ad_recording *base = gen_run(&gb);
    gen g = cast_recorded(1);
    g.chatter_rel = gb.chatter_rel;
    g.delay = 1e-3;
    ad_recording *rec = gen_run(&g);
    ad_diagnosis_summary s;
    ad_diagnosis *d = diagnose(rec, base, &s);
    ck_assert_msg(s.verdict == AD_VERDICT_UNEXPLAINED && s.partial_effect == AD_EFFECT_DELAY && s.residual_structured,
                  "on cast 2: verdict %s, partial %s (%s)", ad_verdict_name(s.verdict), ad_effect_name(s.partial_effect),
                  s.message);
    ad_candidate c;
    int k = 0;
    while (ad_diagnosis_candidate_get(d, k, &c) == AD_OK && c.effect != AD_EFFECT_DELAY)
        k++;
    ck_assert_int_eq(c.effect, AD_EFFECT_DELAY);
    gen rerun = cast_gen(1);
    rerun.chatter_rel = gb.chatter_rel;
    rerun.delay = c.params[0];
    ad_recording *run = gen_run(&rerun);
    ad_rescore rs;
    ck_assert_msg(ad_diagnosis_confirm(d, (const ad_recording *const *)&run, 1, 1.0, &rs) == AD_OK, "%s",
                  ad_diagnosis_errmsg(d));
    ck_assert_int_eq(ad_diagnosis_summary_get(d, &s), AD_OK);
    ck_assert_msg(s.verdict == AD_VERDICT_EXPLAINED && s.effect == AD_EFFECT_DELAY && s.confirmed_by_rerun &&
                  !rs.residual_structured, "on cast 1's run: verdict %s (%s)", ad_verdict_name(s.verdict), s.message);
    /* the delay is the one fitted on cast 2 (0.90 ms: the casts' difference shifts it, and its
       interval, ±0.03 ms, does not hold the truth): within the issue's 15 % all the same */
    ck_assert_msg(fabs(s.params[0] / g.delay - 1) < TOL_PARAM_REL, "delay %g s [%g, %g], true %g s",
                  s.params[0], s.ci_lo[0], s.ci_hi[0], g.delay);
    ad_recording_destroy(run);
    ad_diagnosis_destroy(d);
    ad_recording_destroy(rec);
    ad_recording_destroy(base);
    /* refuted at rest: nothing for a re-run to confirm */
    d = at_rest_case(3.0, 0.9, 0.0, &s);
    ad_at_rest ar;
    ck_assert_int_eq(ad_diagnosis_check_at_rest(d, 4.0, &ar), AD_OK);
    ck_assert_int_eq(ad_diagnosis_summary_get(d, &s), AD_OK);
    ck_assert_msg(s.refuted_at_rest && s.partial_effect == AD_EFFECT_SENSOR, "drift: %s", s.message);
    gen plain = gen_default();
    run = gen_run(&plain);
    ck_assert_int_eq(ad_diagnosis_confirm(d, (const ad_recording *const *)&run, 1, 1.0, &rs), AD_ERR_STATE);
    ck_assert_ptr_nonnull(strstr(ad_diagnosis_errmsg(d), "refuted at rest"));
    ad_recording_destroy(run);
    ad_diagnosis_destroy(d);
}
END_TEST

START_TEST(test_null_run_judged_at_rest)
{
    cast_lab L;
    cast_lab_make(1.5, 0.0, &L);
    ad_rescore nr;
    ad_diagnosis_summary s;
    /* (a) */
    ad_diagnosis *d = cast_lab_judged(&L, 0.0, &nr, &s);
    ck_assert_msg(s.verdict == AD_VERDICT_NO_MISMATCH && s.refuted_by_null_run && !s.null_refuted_at_rest,
                  "(a) the likelihood alone: verdict %s, margin %g (threshold %g; %s)", ad_verdict_name(s.verdict),
                  s.null_run_margin_bic, s.threshold, s.message);
    /* the null's run read at rest all the same: the level is the offset (to its 3 se) */
    const double se = fabs(nr.at_rest_level_N) / nr.at_rest_z;
    ck_assert_msg(nr.at_rest_z > 4.0 && fabs(nr.at_rest_level_N - 1.5) < 3 * se && s.null_at_rest_z == nr.at_rest_z,
                  "(a) at rest: level %g N, z %g", nr.at_rest_level_N, nr.at_rest_z);
    ad_diagnosis_destroy(d);
    /* (b) */
    d = cast_lab_judged(&L, 4.0, &nr, &s);
    ck_assert_msg(s.verdict == AD_VERDICT_EXPLAINED && s.effect == AD_EFFECT_SENSOR && !s.refuted_by_null_run &&
                  s.null_refuted_at_rest, "(b) judged at rest: verdict %s, null refuted at rest %d (%s)",
                  ad_verdict_name(s.verdict), s.null_refuted_at_rest, s.message);
    ck_assert_msg(s.null_run_margin_bic <= s.threshold && s.null_at_rest_z > 4.0 && s.at_rest_z <= 4.0,
                  "(b) margin %g (threshold %g), the null at rest z %g, the sensor's %g", s.null_run_margin_bic,
                  s.threshold, s.null_at_rest_z, s.at_rest_z);
    ad_diagnosis_destroy(d);
    cast_lab_free(&L);
    /* (c) */
    cast_lab_make(0.0, 3.0, &L);
    d = cast_lab_judged(&L, 4.0, &nr, &s);
    ck_assert_msg(s.verdict == AD_VERDICT_UNEXPLAINED && s.refuted_by_null_run && !s.null_refuted_at_rest &&
                  s.partial_effect == AD_EFFECT_SENSOR, "(c) neither at rest: verdict %s, partial %s (%s)",
                  ad_verdict_name(s.verdict), ad_effect_name(s.partial_effect), s.message);
    ck_assert_msg(s.null_at_rest_z > 4.0 && s.at_rest_z > 4.0, "(c) the null at rest z %g, the sensor's %g",
                  s.null_at_rest_z, s.at_rest_z);
    ck_assert_ptr_nonnull(strstr(s.message, "neither's"));
    /* bad input: a limit below 1 is named (before the state: this one is judged already) */
    ck_assert_int_eq(ad_diagnosis_judge_by_null_run(d, (const ad_recording *const *)&L.seeds[0], 1, 1.0, 0.5, &nr),
                     AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_diagnosis_errmsg(d), "at_rest_z = 0.5; must be 0 or in [1, 1000]"));
    ad_diagnosis_destroy(d);
    cast_lab_free(&L);
}
END_TEST

/* ---- the mismatch map ---- */
static const ad_mismatch *map_find(const ad_diagnosis *d, int cond, const char *kind, ad_mismatch *m)
{
    for (size_t i = 0; i < ad_diagnosis_map_count(d); i++) {
        ck_assert_int_eq(ad_diagnosis_map_get(d, i, m), AD_OK);
        if (m->condition == cond && !strcmp(m->kind, kind))
            return m;
    }
    return NULL;
}

START_TEST(test_mismatch_map)
{
    /* three depths; the recordings carry a 2 ms delay and a strength that grows with depth
     * (peak error +20 N per cm), no offset: no candidate fitted, the map alone */
    ad_diagnosis_def def = test_def();
    def.effects = 0;
    ad_diagnosis *d;
    ck_assert_int_eq(ad_diagnosis_create(&def, &d), AD_OK);
    ad_recording *base[3], *rec[3];
    for (int i = 0; i < 3; i++) {
        gen g = gen_default();
        g.depth = 0.01 * (i + 1);
        base[i] = gen_run(&g);
        g = gen_noisy();
        g.depth = 0.01 * (i + 1);
        g.seed = 40 + i;
        g.delay = 2e-3;
        g.strength = 1.0 + 0.2 * (i + 1); /* the soil law peaks at fpk = 100 N */
        rec[i] = gen_run(&g);
        const ad_recording *seeds[1] = {base[i]};
        ck_assert_int_eq(ad_diagnosis_add_condition(d, "depth", rec[i], seeds, 1), AD_OK);
    }
    /* the size of an effect in feature sigma (the detection floor is where it reaches 2) */
    const double rope_null[2] = {1.0, 0.0}, rope_soft[2] = {0.4, 0.0}, rope_slight[2] = {0.999, 0.0};
    double z0, z1, z2;
    char feat[64];
    ck_assert_int_eq(ad_diagnosis_effect_shift(d, AD_EFFECT_ROPE, rope_null, &z0, feat, sizeof feat), AD_OK);
    ck_assert_close(z0, 0.0, 1e-9, "rope at its null value: no shift, sigma");
    ck_assert_int_eq(ad_diagnosis_effect_shift(d, AD_EFFECT_ROPE, rope_soft, &z1, feat, sizeof feat), AD_OK);
    ck_assert_msg(z1 > 5 && strstr(feat, "peak_time_s"), "rope 0.4: %g sigma (%s): the peak comes later", z1, feat);
    ck_assert_int_eq(ad_diagnosis_effect_shift(d, AD_EFFECT_ROPE, rope_slight, &z2, NULL, 0), AD_OK);
    ck_assert_msg(z2 < 2 && z2 < z1, "rope 0.999: %g sigma, below the floor", z2);
    ck_assert_int_eq(ad_diagnosis_effect_shift(d, AD_EFFECT_CLEARANCE, rope_null, &z2, NULL, 0), AD_ERR_STATE);
    ck_assert_int_eq(ad_diagnosis_run(d), AD_OK);
    ck_assert_int_eq(ad_diagnosis_candidate_count(d), 1);
    ad_mismatch m;
    for (int i = 0; i < 3; i++) {
        ck_assert_ptr_nonnull(map_find(d, i, "offset_before_contact", &m));
        ck_assert_close(m.delta, 0.0, 4 * m.sigma, "no offset before contact, N (4 sigma)");
        ck_assert_ptr_nonnull(map_find(d, i, "onset_delay_s", &m));
        ck_assert_close(m.delta, 2e-3, 2.5e-4, "onset delay, s (one sample)");
        ck_assert_int_eq(m.phase, AD_PHASE_TOE);
    }
    ck_assert_ptr_nonnull(map_find(d, -1, "depth_trend_peak", &m));
    ck_assert_rel(m.delta, 20.0 / 0.01, 0.05, "peak error against depth, N/m");
    ad_diagnosis_destroy(d);
    destroy_all(base, 3);
    destroy_all(rec, 3);
}
END_TEST

/* The onset's σ (docs/diagnosis.md §4): the crossing of 5 % of the peak is interpolated
 * between rows, so its σ is the noise over the loading rate with the sampling's share dt/√12,
 * not a row (until 2026-12-23 at least dt). Over NSEEDS_ONSET noise realisations of a null
 * recording the onset's scatter is within that σ (TOL_ONSET_SCATTER: the SD of 24 draws
 * has a relative sd of some 15 %), the σ is below a row and at least dt/√12, and a delay of
 * 1.5 rows moves the onset by more than 2 σ (it moved 1.5 σ before). */
#define NSEEDS_ONSET 24
#define TOL_ONSET_SCATTER 1.3
START_TEST(test_onset_sigma)
{
    gen gb = gen_default();
    ad_recording *base = gen_run(&gb);
    const double dt = gb.t_end / (double)(gb.n - 1);
    double sum = 0, sum2 = 0, sig = 0;
    for (int k = 0; k <= NSEEDS_ONSET; k++) {
        ad_diagnosis_def def = test_def();
        def.effects = 0; /* the map alone */
        ad_diagnosis *d;
        ck_assert_int_eq(ad_diagnosis_create(&def, &d), AD_OK);
        gen g = gen_noisy();
        g.seed = 100 + (unsigned long)k;
        if (k == NSEEDS_ONSET)
            g.delay = 1.5 * dt;
        ad_recording *rec = gen_run(&g);
        const ad_recording *seeds[1] = {base};
        ck_assert_int_eq(ad_diagnosis_add_condition(d, "c0", rec, seeds, 1), AD_OK);
        ck_assert_int_eq(ad_diagnosis_run(d), AD_OK);
        ad_mismatch m;
        ck_assert_ptr_nonnull(map_find(d, 0, "onset_delay_s", &m));
        if (k < NSEEDS_ONSET) {
            sum += m.delta;
            sum2 += m.delta * m.delta;
            sig += m.sigma / NSEEDS_ONSET;
        } else
            ck_assert_msg(m.delta / m.sigma > 2, "a delay of 1.5 rows (%.4g s): onset moved %.4g s, %.3g sigma",
                          g.delay, m.delta, m.delta / m.sigma);
        ad_diagnosis_destroy(d);
        ad_recording_destroy(rec);
    }
    const double mean = sum / NSEEDS_ONSET, sd = sqrt(fmax(0.0, sum2 / NSEEDS_ONSET - mean * mean));
    ck_assert_msg(sd <= TOL_ONSET_SCATTER * sig, "onset scatter %.4g s over %d seeds, its sigma %.4g s", sd,
                  NSEEDS_ONSET, sig);
    ck_assert_msg(sig < dt && sig >= dt / sqrt(12.0) * (1 - 1e-12), "onset sigma %.4g s, a row %.4g s", sig, dt);
    ad_recording_destroy(base);
}
END_TEST

/* The feature test counts a feature only where the recording bears the move out
 * (dg_feature_shift_toward, docs/diagnosis.md §6): a candidate that moves the stiffness by
 * 10 σ and the peak by 3 σ, on a recording whose stiffness is the baseline's and whose peak
 * is the candidate's, is credited with the peak's 3 σ; with the recording nearer the
 * candidate on both, with the 10 σ; without a recording (the floors' effect shift), with 10. */
START_TEST(test_feature_shift_toward_recording)
{
    dg_features a, b, rec, sig;
    memset(&a, 0, sizeof a);
    memset(&b, 0, sizeof b);
    memset(&sig, 0, sizeof sig);
    sig.peak_N = sig.peak_time_s = sig.k0 = sig.onset_s = sig.residual_N = 1.0;
    a.k0 = 10.0;     /* the candidate's stiffness, 10 σ from the baseline's 0 */
    a.peak_N = 53.0; /* its peak, 3 σ above the baseline's 50 */
    b.peak_N = 50.0;
    rec = b;
    rec.k0 = 0.4;      /* the recording: the baseline's stiffness */
    rec.peak_N = 52.6; /* and nearly the candidate's peak */
    const char *name;
    ck_assert_double_eq_tol(dg_feature_shift_toward(&a, &b, &rec, &sig, &name), 3.0, 1e-12);
    ck_assert_str_eq(name, "peak_N");
    rec.k0 = 9.0;
    ck_assert_double_eq_tol(dg_feature_shift_toward(&a, &b, &rec, &sig, &name), 10.0, 1e-12);
    ck_assert_str_eq(name, "stiffness");
    rec.k0 = 5.0; /* halfway: not nearer the candidate, not counted */
    ck_assert_double_eq_tol(dg_feature_shift_toward(&a, &b, &rec, &sig, &name), 3.0, 1e-12);
    ck_assert_double_eq_tol(dg_feature_shift(&a, &b, &sig, &name), 10.0, 1e-12);
}
END_TEST

/* The loading rate (force against time over 10–50 % of the peak) beside the stiffness
 * (against displacement): a line F = 2000 t with x = 0.01 t has the rate 2000 N/s and the
 * stiffness 2e5 N/m, exactly. In the mismatch map a rope 0.6 as stiff on a linear soil
 * k_s = 1e5 N/m lowers the rate to v k_s k_r/(k_s + k_r) (series springs) and leaves the force
 * against the probe's displacement as it was (the rope is outside the probe). */
START_TEST(test_loading_rate)
{
    enum { N = 101 };
    double t[N], f[N], x[N];
    for (int i = 0; i < N; i++) {
        t[i] = 1e-3 * i;
        f[i] = i <= 50 ? 2000 * t[i] : 2000 * (0.1 - t[i]); /* peak 100 N at 50 ms */
        x[i] = 0.01 * t[i];
    }
    const double *ch[DG_NCH] = {f, x, NULL, NULL};
    dg_features fx;
    dg_features_of(t, ch, N, 0.05, &fx);
    ck_assert_double_eq_tol(fx.load_rate, 2000.0, TOL_EXACT_REL * 2000);
    ck_assert_double_eq_tol(fx.k0, 2e5, TOL_EXACT_REL * 2e5);
    const double *ch_f[DG_NCH] = {f, NULL, NULL, NULL};
    dg_features_of(t, ch_f, N, 0.05, &fx); /* no displacement: the stiffness is the rate */
    ck_assert_double_eq_tol(fx.k0, 2000.0, TOL_EXACT_REL * 2000);
    ck_assert(isnan(fx.load_rate));

    ad_diagnosis_def def = test_def();
    def.effects = 0;
    ad_diagnosis *d;
    ck_assert_int_eq(ad_diagnosis_create(&def, &d), AD_OK);
    gen gb = gen_default();
    gb.linear_ks = 1e5;
    ad_recording *base = gen_run(&gb);
    gen gr = gen_noisy();
    gr.linear_ks = 1e5;
    gr.k_rope = 0.6 * 2e5;
    ad_recording *rec = gen_run(&gr);
    const ad_recording *seeds[1] = {base};
    ck_assert_int_eq(ad_diagnosis_add_condition(d, "c0", rec, seeds, 1), AD_OK);
    ck_assert_msg(ad_diagnosis_run(d) == AD_OK, "%s", ad_diagnosis_errmsg(d));
    ad_mismatch m;
    const double ks = 1e5, kr = 2e5, kr2 = 0.6 * 2e5;
    const double drate = gb.v * (ks * kr2 / (ks + kr2) - ks * kr / (ks + kr)); /* −1212 N/s */
    ck_assert_ptr_nonnull(map_find(d, 0, "loading_rate_N_s", &m));
    ck_assert_close(m.delta, drate, 3 * m.sigma, "a soft rope lowers the loading rate, N/s (3 sigma)");
    ck_assert_msg(m.size_sigma < -10, "the rate's change is %g sigma", m.size_sigma);
    ck_assert_ptr_nonnull(map_find(d, 0, "stiffness_N_m", &m));
    ck_assert_close(m.delta, 0.0, 3 * m.sigma, "and not the force against displacement, N/m (3 sigma)");
    ad_diagnosis_destroy(d);
    ad_recording_destroy(rec);
    ad_recording_destroy(base);
}
END_TEST

/* ---- an R effect through its emulator ---- */
START_TEST(test_emulator_site_strength)
{
    gen gb = gen_default();
    ad_recording *base = gen_run(&gb);
    const double values[2] = {0.5, 0.75}, truth = 0.62;
    ad_recording *bank[2];
    for (int k = 0; k < 2; k++) {
        gen g = gen_default();
        g.a2_factor = values[k];
        bank[k] = gen_run(&g);
    }
    gen gr = gen_noisy();
    gr.a2_factor = truth;
    ad_recording *rec = gen_run(&gr);
    ad_diagnosis_def def = test_def();
    ad_diagnosis *d;
    ck_assert_int_eq(ad_diagnosis_create(&def, &d), AD_OK);
    const ad_recording *seeds[1] = {base};
    ck_assert_int_eq(ad_diagnosis_add_condition(d, "c0", rec, seeds, 1), AD_OK);
    ck_assert_msg(ad_diagnosis_add_bank(d, 0, AD_EFFECT_SITE_STRENGTH, (const ad_recording *const *)bank, values, 2) == AD_OK,
                  "%s", ad_diagnosis_errmsg(d));
    ck_assert_msg(ad_diagnosis_run(d) == AD_OK, "%s", ad_diagnosis_errmsg(d));
    ad_diagnosis_summary s;
    ck_assert_int_eq(ad_diagnosis_summary_get(d, &s), AD_OK);
    ck_assert_msg(s.verdict == AD_VERDICT_EXPLAINED && s.effect == AD_EFFECT_SITE_STRENGTH, "verdict %s, effect %s (%s)",
                  ad_verdict_name(s.verdict), ad_effect_name(s.effect), s.message);
    ck_assert_msg(fabs(s.params[0] - truth) <= TOL_PARAM_REL * (1 - truth), "anchor2_factor %g, planted %g", s.params[0], truth);
    ck_assert_msg(s.ci_lo[0] <= truth && truth <= s.ci_hi[0], "CI [%g, %g] misses %g", s.ci_lo[0], s.ci_hi[0], truth);
    /* the "DEM re-run" at the fitted value: the improvement on the real run */
    gen g2 = gen_default();
    g2.a2_factor = s.params[0];
    ad_recording *rerun = gen_run(&g2);
    const ad_recording *runs[1] = {rerun};
    ad_rescore rs;
    ck_assert_msg(ad_diagnosis_rescore(d, AD_EFFECT_SITE_STRENGTH, runs, 1, &rs) == AD_OK, "%s", ad_diagnosis_errmsg(d));
    ck_assert_msg(rs.rms_rerun_N < 0.5 * rs.rms_null_N && rs.delta_bic > s.threshold,
                  "re-run RMS %g N vs null %g N, ΔBIC %g", rs.rms_rerun_N, rs.rms_null_N, rs.delta_bic);
    ck_assert_int_eq(ad_diagnosis_rescore(d, AD_EFFECT_COUNT, runs, 1, &rs), AD_ERR_INVALID); /* not a candidate */
    ad_recording_destroy(rerun);
    ad_diagnosis_destroy(d);
    ad_recording_destroy(rec);
    destroy_all(bank, 2);
    ad_recording_destroy(base);
}
END_TEST

/* ---- the rope's bank ----
 * A soil whose peak comes lower and sooner with the rope's softness, r fpk at r xpk with
 * r = 1 − 0.3 (1 − f) for a rope f as stiff as the model's, its initial stiffness kept (the
 * loading path changes the failure, as a bonded bed's does in DEM, docs/diagnosis.md §13): the
 * transform, an exact series spring over a fixed soil law, and the force scale cannot follow
 * it. A bank of six runs, f = 0.05 to 0.61 evenly in ln f (ad_rig_bank_values), a lab at
 * f = 0.5 (measured: 0.505 on its own cast, 0.454 on another; the transform alone 0.54 at
 * 4.8-5.1 N RMS):
 * - on the condition's own cast, the rope's fit leaves the noise (RMS within TOL_ROPE_BANK_RMS
 *   of its sd: 0.35 N for 0.3 N), its stiffness within TOL_PARAM_REL;
 * - made on another cast (fpk 100 N, xpk 2 mm; the condition's 104 N, 2.1 mm) and given with
 *   that cast's baseline (ad_diagnosis_add_bank_on), the stiffness within TOL_PARAM_REL and
 *   the RMS under half the transform's alone (0.95 N: the carry-over is first order, the
 *   casts' difference taken through the rope but not through the loading path);
 * - at f = 1 the banked model is the transform's (T'(E(1)) = T(B), up to the emulator's
 *   resampling: TOL_ROPE_BANK_NULL of the peak). */
static gen gen_path(double fpk, double xpk, double f, int bank_run)
{
    gen g = gen_default();
    g.fpk = fpk;
    g.xpk = xpk;
    g.path_w = 0.3;
    g.k_rope = 2e5 * f;
    if (bank_run) {
        g.t_end = 0.3; /* a rope 0.05 as stiff peaks at ~0.13 s */
        g.n = 1200;
    }
    return g;
}

static ad_diagnosis *rope_diagnosis(const ad_recording *rec, const ad_recording *base, const ad_recording *bank_base,
                                    ad_recording *const *bank, const double *values)
{
    ad_diagnosis_def def = test_def();
    def.effects = (1u << AD_EFFECT_ROPE) | (1u << AD_EFFECT_SENSOR) | (1u << AD_EFFECT_DELAY);
    ad_diagnosis *d;
    ck_assert_int_eq(ad_diagnosis_create(&def, &d), AD_OK);
    const ad_recording *seeds[1] = {base};
    ck_assert_msg(ad_diagnosis_add_condition(d, "c0", rec, seeds, 1) == AD_OK, "%s", ad_diagnosis_errmsg(d));
    if (bank)
        ck_assert_msg(ad_diagnosis_add_bank_on(d, 0, AD_EFFECT_ROPE, bank_base, (const ad_recording *const *)bank,
                                               values, 6) == AD_OK, "%s", ad_diagnosis_errmsg(d));
    ck_assert_msg(ad_diagnosis_run(d) == AD_OK, "%s", ad_diagnosis_errmsg(d));
    return d;
}

static ad_candidate rope_candidate(const ad_diagnosis *d)
{
    ad_candidate c;
    for (int k = 0; k < ad_diagnosis_candidate_count(d); k++)
        if (ad_diagnosis_candidate_get(d, k, &c) == AD_OK && c.effect == AD_EFFECT_ROPE)
            return c;
    ck_abort_msg("no rope candidate");
    return c;
}

START_TEST(test_rope_bank)
{
    const double truth = 0.5;
    double values[6]; /* ad_rig_rope_bank_runs at the default bank_runs 3 */
    ck_assert_int_eq(ad_rig_bank_values(AD_EFFECT_ROPE, 6, values), AD_OK);
    gen g = gen_path(100, 2e-3, 1, 1);
    ad_recording *bank_base = gen_run(&g), *bank[6];
    for (int k = 0; k < 6; k++) {
        g = gen_path(100, 2e-3, values[k], 1);
        bank[k] = gen_run(&g);
    }
    for (int other = 0; other < 2; other++) {
        const double fpk = other ? 104 : 100, xpk = other ? 2.1e-3 : 2e-3;
        g = gen_path(fpk, xpk, 1, 1); /* as long as the bank's runs (the emulator's null node) */
        ad_recording *base = gen_run(&g);
        gen gr = gen_noisy();
        gr.fpk = fpk;
        gr.xpk = xpk;
        gr.path_w = 0.3;
        gr.k_rope = 2e5 * truth;
        ad_recording *rec = gen_run(&gr);
        ad_diagnosis *d = rope_diagnosis(rec, base, other ? bank_base : NULL, bank, values);
        const ad_candidate cb = rope_candidate(d);
        ck_assert_msg(fabs(cb.params[0] - truth) <= TOL_PARAM_REL * (1 - truth), "%s cast: stiffness factor %g, "
                      "planted %g", other ? "another" : "its own", cb.params[0], truth);
        if (!other)
            ck_assert_msg(cb.rms_after_N <= TOL_ROPE_BANK_RMS * gr.noise_F, "its own cast: RMS after %g N, noise %g N",
                          cb.rms_after_N, gr.noise_F);
        if (other) {
            /* at f = 1 the banked model is the transform's: T'(E(1)) + T(S) − T(B) = T(S) */
            dg_cond *c = &d->cond[0];
            dg_fit m = {.effect = AD_EFFECT_ROPE, .fixed_effect = AD_EFFECT_NONE, .s = 1.02, .theta = {1.0, 1e-4}};
            double *banked_g = malloc(c->n * sizeof *banked_g), *plain_g = malloc(c->n * sizeof *plain_g);
            double *out[DG_NCH] = {banked_g}, *out2[DG_NCH] = {plain_g};
            ck_assert_int_eq(dg_model_eval(d, c, &m, out), AD_OK);
            dg_tparams p;
            dg_tparams_null(&p);
            p.strength = 1.02;
            ck_assert_int_eq(dg_tparams_set(AD_EFFECT_ROPE, m.theta, &c->rig, &p), AD_OK);
            ck_assert_int_eq(dg_transform(&c->base, &p, &c->rig, c->tg, c->n, out2, &c->work), AD_OK);
            double ss = 0, pk = 0;
            for (size_t i = 0; i < c->n; i++) {
                ss += (banked_g[i] - plain_g[i]) * (banked_g[i] - plain_g[i]);
                pk = fmax(pk, plain_g[i]);
            }
            ck_assert_msg(sqrt(ss / (double)c->n) < TOL_ROPE_BANK_NULL * pk, "banked model at f = 1: RMS %g N off "
                          "the transform's (peak %g N)", sqrt(ss / (double)c->n), pk);
            free(banked_g);
            free(plain_g);
            /* the transform alone: its rope leaves the loading path's change */
            ad_diagnosis *dt = rope_diagnosis(rec, base, NULL, NULL, values);
            const ad_candidate ct = rope_candidate(dt);
            ck_assert_msg(cb.rms_after_N < 0.5 * ct.rms_after_N, "rope RMS after %g N with the bank, %g N through "
                          "the transform alone (at %g)", cb.rms_after_N, ct.rms_after_N, ct.params[0]);
            ad_diagnosis_destroy(dt);
        }
        ad_diagnosis_destroy(d);
        ad_recording_destroy(rec);
        ad_recording_destroy(base);
    }
    destroy_all(bank, 6);
    ad_recording_destroy(bank_base);
}
END_TEST

/* ---- the emulator beyond its bank ----
 * Runs that rise linearly to a peak F_p at t_p and fall to F_p/2 at their end t_e: at p = 0.5
 * (t_p 20 ms, t_e 25 ms, 80 N) and at the null 1 (t_p 20 ms, t_e 40 ms, 100 N). At p = 0.25 the
 * end segment's lines give t_e = 17.5 ms < t_p = 20 ms, a time warp that does not exist: the
 * warp is held at the end node's (t_e 25 ms) and the values follow their line (the peak
 * 80 − 0.25 × 40 = 70 N). Inside the bank nothing changes (p = 0.75: t_e 32.5 ms). */
static void ramp_trace(dg_trace *tr, double fp, double tp, double te)
{
    const int has[DG_NCH] = {1, 0, 0, 0};
    const size_t n = (size_t)lround(te / 1e-4) + 1;
    ck_assert_int_eq(dg_trace_alloc(tr, n, has), AD_OK);
    tr->n = n;
    for (size_t i = 0; i < n; i++) {
        const double t = 1e-4 * (double)i;
        tr->t[i] = t;
        tr->ch[DG_F][i] = t <= tp ? fp * t / tp : fp * (1.0 - 0.5 * (t - tp) / (te - tp));
    }
}

#define TOL_EMU_N 1e-6 /* N: the emulated peak against the line through the nodes */
START_TEST(test_emulator_beyond_its_bank)
{
    dg_trace base, run, out;
    ramp_trace(&base, 100.0, 0.020, 0.040);
    ramp_trace(&run, 80.0, 0.020, 0.025);
    const double v[1] = {0.5};
    dg_emulator *e = NULL;
    ck_assert_msg(dg_emulator_create(AD_EFFECT_SITE_STRENGTH, &base, 1.0, &run, v, 1, 0.05, 0, &e) == AD_OK, "%s",
                  ad_last_error());
    const int has[DG_NCH] = {1, 0, 0, 0};
    ck_assert_int_eq(dg_trace_alloc(&out, DG_EMU_MAX_POINTS, has), AD_OK);
    const double p[2] = {0.25, 0.75}, te[2] = {0.025, 0.0325}, fpk[2] = {70.0, 90.0};
    for (int q = 0; q < 2; q++) {
        ck_assert_msg(dg_emulator_eval(e, p[q], &out) == AD_OK, "p %g: %s", p[q], ad_last_error());
        ck_assert_msg(fabs(out.t[out.n - 1] - out.t[0] - te[q]) < 1e-9, "p %g: end %.9g s, want %g s", p[q],
                      out.t[out.n - 1] - out.t[0], te[q]);
        double mx = 0;
        for (size_t i = 0; i < out.n; i++)
            mx = fmax(mx, out.ch[DG_F][i]);
        ck_assert_msg(fabs(mx - fpk[q]) < TOL_EMU_N, "p %g: peak %.9g N, want %g N", p[q], mx, fpk[q]);
    }
    dg_emulator_destroy(e);
    dg_trace_free(&out);
    dg_trace_free(&run);
    dg_trace_free(&base);
}
END_TEST

/* ---- the null re-tuned through a strength bank ----
 * A bonded bed answers a weaker bond by breaking earlier: here the soil law at bond strength
 * θ peaks at θ·fpk after θ·xpk (the same initial stiffness), which no force scale F' = sF
 * reproduces. A recording of a lab at θ = 0.93 (1.4 prior sd), noise only, must come out
 * "no mismatch" with the strength re-tuned through the bank, and s must recover θ. */
#define TOL_STRENGTH 0.01 /* re-tuned bond-strength factor against the lab's, absolute */
static gen gen_theta(double theta)
{
    gen g = gen_default();
    g.fpk *= theta;
    g.xpk *= theta;
    return g;
}

#define STRENGTH_LAB_NOISE_F 0.3 /* N */
/* A lab of the synthetic rig at bonds × theta (noise 0.3 N, 1 µm, 0.2 N; seed), the model's
 * run at 1 and its two-node strength bank at exp(±0.125) (ad_rig_strength_values(0.05, 2)). */
static void strength_lab(double theta, unsigned long seed, double factors[2], ad_recording **base,
                         ad_recording **rec, ad_recording *bank[2])
{
    ck_assert_int_eq(ad_rig_strength_values(0.05, 2, factors), AD_OK);
    gen gb = gen_theta(1.0), gr = gen_theta(theta);
    gr.noise_F = STRENGTH_LAB_NOISE_F;
    gr.noise_X = 1e-6;
    gr.noise_A = 0.2;
    gr.seed = seed;
    *base = gen_run(&gb);
    *rec = gen_run(&gr);
    for (int k = 0; k < 2; k++) {
        gen g = gen_theta(factors[k]);
        bank[k] = gen_run(&g);
    }
}

START_TEST(test_strength_bank_null)
{
    const double theta = 0.93;
    double factors[2];
    ad_recording *base, *rec, *bank[2];
    strength_lab(theta, 7, factors, &base, &rec, bank);
    ck_assert_rel(factors[0], exp(-0.125), 1e-12, "strength bank factor below 1");
    ck_assert_rel(factors[1], exp(0.125), 1e-12, "strength bank factor above 1");
    for (int with = 0; with < 2; with++) {
        ad_diagnosis_def def = test_def();
        ad_diagnosis *d;
        ck_assert_int_eq(ad_diagnosis_create(&def, &d), AD_OK);
        const ad_recording *seeds[1] = {base};
        ck_assert_int_eq(ad_diagnosis_add_condition(d, "c0", rec, seeds, 1), AD_OK);
        if (with)
            ck_assert_msg(ad_diagnosis_add_strength_bank(d, 0, (const ad_recording *const *)bank, factors, 2) == AD_OK,
                          "%s", ad_diagnosis_errmsg(d));
        ck_assert_msg(ad_diagnosis_run(d) == AD_OK, "%s", ad_diagnosis_errmsg(d));
        ad_diagnosis_summary s;
        ck_assert_int_eq(ad_diagnosis_summary_get(d, &s), AD_OK);
        if (with) {
            ck_assert_msg(s.verdict == AD_VERDICT_NO_MISMATCH, "strength bank: verdict %s (%s)",
                          ad_verdict_name(s.verdict), s.message);
            ck_assert_msg(fabs(s.strength_scale - theta) <= TOL_STRENGTH, "re-tuned strength %g, lab %g",
                          s.strength_scale, theta);
            ck_assert_int_eq(s.strength_banked, 1);
            /* a re-run made at the lab's strength (a DEM run at every fitted value): scored at
               that strength, the strength stays there and the residual is the noise; scored
               as if made at 1, the bank's change would count the strength twice, so the fit
               undoes it (s back at 1) */
            gen gt = gen_theta(theta);
            ad_recording *rerun = gen_run(&gt);
            ad_rescore rs;
            ck_assert_msg(ad_diagnosis_rescore_at(d, AD_EFFECT_ROPE, (const ad_recording *const *)&rerun, 1, theta,
                                                  &rs) == AD_OK, "%s", ad_diagnosis_errmsg(d));
            ck_assert_msg(fabs(rs.strength_scale - theta) <= TOL_STRENGTH, "re-run at %g: strength %g", theta,
                          rs.strength_scale);
            ck_assert_msg(fabs(rs.rms_rerun_N / STRENGTH_LAB_NOISE_F - 1) < 2 * TOL_SIGMA_REL, "re-run at %g: RMS %g N, noise %g N",
                          theta, rs.rms_rerun_N, STRENGTH_LAB_NOISE_F);
            ck_assert_msg(ad_diagnosis_rescore(d, AD_EFFECT_ROPE, (const ad_recording *const *)&rerun, 1, &rs) == AD_OK,
                          "%s", ad_diagnosis_errmsg(d));
            ck_assert_msg(fabs(rs.strength_scale - 1.0) <= TOL_STRENGTH, "re-run at %g scored at 1: strength %g",
                          theta, rs.strength_scale);
            /* a strength outside the bank's span */
            ck_assert_int_eq(ad_diagnosis_rescore_at(d, AD_EFFECT_ROPE, (const ad_recording *const *)&rerun, 1, 0.3, &rs),
                             AD_ERR_INVALID);
            ck_assert_ptr_nonnull(strstr(ad_diagnosis_errmsg(d), "strength = 0.3; must be within"));
            ad_recording_destroy(rerun);
        } else { /* the force scale cannot re-tune it: something is (wrongly) found */
            ck_assert_msg(s.verdict != AD_VERDICT_NO_MISMATCH, "force scale: verdict %s (%s)",
                          ad_verdict_name(s.verdict), s.message);
            ck_assert_int_eq(s.strength_banked, 0);
            ad_rescore rs;
            ck_assert_int_eq(ad_diagnosis_rescore_at(d, AD_EFFECT_ROPE, (const ad_recording *const *)&rec, 1, theta, &rs),
                             AD_ERR_INVALID); /* a force scale has no strength to run at */
            ck_assert_ptr_nonnull(strstr(ad_diagnosis_errmsg(d), "must be 1 (a condition has no strength bank)"));
        }
        ad_diagnosis_destroy(d);
    }
    /* bad input */
    ad_diagnosis_def def = test_def();
    ad_diagnosis *d;
    ck_assert_int_eq(ad_diagnosis_create(&def, &d), AD_OK);
    const ad_recording *seeds[1] = {base};
    ck_assert_int_eq(ad_diagnosis_add_condition(d, "c0", rec, seeds, 1), AD_OK);
    const double one[2] = {1.0, 1.1};
    ck_assert_int_eq(ad_diagnosis_add_strength_bank(d, 0, (const ad_recording *const *)bank, one, 2), AD_ERR_INVALID);
    ck_assert_int_eq(ad_diagnosis_add_strength_bank(d, 1, (const ad_recording *const *)bank, factors, 2), AD_ERR_INVALID);
    ck_assert_int_eq(ad_diagnosis_add_strength_bank(d, 0, (const ad_recording *const *)bank, factors, 2), AD_OK);
    ck_assert_int_eq(ad_diagnosis_add_strength_bank(d, 0, (const ad_recording *const *)bank, factors, 2), AD_ERR_STATE);
    ad_diagnosis_destroy(d);
    destroy_all(bank, 2);
    ad_recording_destroy(rec);
    ad_recording_destroy(base);
}
END_TEST

/* The null's strength searched along the secant between two runs (ad_diagnosis_strength_secant):
 * the synthetic rig's curve at θ is smooth in θ (its soil law's peak and peak displacement
 * both × θ), so a secant step from 1 and 1.06 toward a lab at 1.035 lands within the secant's
 * second-order error (a fraction of the step), and a second step from the two nearest within
 * the noise's resolution of the strength (TOL_STRENGTH / 5 = 0.002) */
START_TEST(test_strength_secant)
{
    const double theta = 1.035;
    double factors[2];
    ad_recording *base, *rec, *bank[2];
    strength_lab(theta, 11, factors, &base, &rec, bank);
    ad_diagnosis_def def = test_def();
    ad_diagnosis *d;
    ck_assert_int_eq(ad_diagnosis_create(&def, &d), AD_OK);
    const ad_recording *seeds[1] = {base};
    ck_assert_int_eq(ad_diagnosis_add_condition(d, "c0", rec, seeds, 1), AD_OK);
    ad_strength_step st;
    ck_assert_int_eq(ad_diagnosis_strength_secant(d, seeds, 1.0, seeds, 1.06, 1, &st), AD_ERR_STATE); /* not run */
    ad_rescore rs0;
    ck_assert_int_eq(ad_diagnosis_rescore_null(d, seeds, 1, 1.0, &rs0), AD_ERR_STATE); /* not run */
    ck_assert_int_eq(ad_diagnosis_add_strength_bank(d, 0, (const ad_recording *const *)bank, factors, 2), AD_OK);
    ck_assert_msg(ad_diagnosis_run(d) == AD_OK, "%s", ad_diagnosis_errmsg(d));
    gen ga = gen_theta(1.06);
    ad_recording *a = gen_run(&ga);
    const ad_recording *ra[1] = {base}, *rb[1] = {a};
    ck_assert_msg(ad_diagnosis_strength_secant(d, ra, 1.0, rb, 1.06, 1, &st) == AD_OK, "%s", ad_diagnosis_errmsg(d));
    ck_assert_int_eq(st.clamped, 0);
    ck_assert_msg(fabs(st.strength - theta) < 0.2 * 0.06, "first step: %g, lab %g", st.strength, theta);
    /* the lab lies between them, nearer 1.06: its χ² there is the smaller */
    ck_assert_msg(st.chi2_b < st.chi2_a, "chi2 %g at 1, %g at 1.06", st.chi2_a, st.chi2_b);
    gen gc = gen_theta(st.strength);
    ad_recording *c = gen_run(&gc);
    const double s1 = st.strength;
    const ad_recording *rc[1] = {c};
    ad_strength_step st2;
    ck_assert_msg(ad_diagnosis_strength_secant(d, rb, 1.06, rc, s1, 1, &st2) == AD_OK, "%s", ad_diagnosis_errmsg(d));
    ck_assert_msg(fabs(st2.strength - theta) < TOL_STRENGTH / 5, "second step: %g (first %g), lab %g", st2.strength,
                  s1, theta);
    /* the same pair swapped: the same line, the same minimum */
    ad_strength_step sw;
    ck_assert_int_eq(ad_diagnosis_strength_secant(d, rc, s1, rb, 1.06, 1, &sw), AD_OK);
    ck_assert_msg(fabs(sw.strength - st2.strength) < 1e-9 && sw.chi2_a == st2.chi2_b && sw.chi2_b == st2.chi2_a,
                  "swapped: %g against %g", sw.strength, st2.strength);
    /* a step past the span's end is clamped there */
    const ad_recording *rlo[1] = {bank[0]};
    ck_assert_int_eq(ad_diagnosis_strength_secant(d, rlo, factors[0], ra, 1.0, 1, &st), AD_OK);
    ck_assert_msg(st.strength >= factors[0] - 1e-12 && st.strength <= factors[1] * 1.1, "step from below: %g",
                  st.strength);
    /* bad input, each named */
    ck_assert_int_eq(ad_diagnosis_strength_secant(NULL, ra, 1.0, rb, 1.06, 1, &st), AD_ERR_NULL);
    ck_assert_int_eq(ad_diagnosis_strength_secant(d, ra, 1.0, rb, 1.06, 2, &st), AD_ERR_INVALID);
    ck_assert_int_eq(ad_diagnosis_strength_secant(d, ra, 1.0, rb, 1.0, 1, &st), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_diagnosis_errmsg(d), "must differ and lie within the strength banks' span"));
    ck_assert_int_eq(ad_diagnosis_strength_secant(d, ra, 1.0, rb, 0.3, 1, &st), AD_ERR_INVALID);
    ck_assert_int_eq(ad_diagnosis_strength_secant(d, ra, 1.0, ra, 1.06, 1, &st), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_diagnosis_errmsg(d), "the same force curve"));
    const ad_recording *rnull[1] = {NULL};
    ck_assert_int_eq(ad_diagnosis_strength_secant(d, ra, 1.0, rnull, 1.06, 1, &st), AD_ERR_NULL);
    ad_diagnosis_destroy(d);
    ad_recording_destroy(a);
    ad_recording_destroy(c);
    destroy_all(bank, 2);
    ad_recording_destroy(rec);
    ad_recording_destroy(base);
}
END_TEST

/* ---- the emulator's realisation error (docs/diagnosis.md §2) ----
 * A strength bank whose members differ by a known smooth random perturbation: the response is
 * linear in θ, B(t) + (θ − 1) D(t) (B the analytic rig at θ = 1, D the slope between the rig at
 * the bank's two factors), plus on the force channel the field
 *     δ(θ, t) = κ w(t) [ξ1(t) cos(ω(θ − 1)) + ξ2(t) sin(ω(θ − 1))],
 * at every θ a perturbation of sd κ w(t), smooth in θ on the scale 1/ω (ξ1, ξ2 independent
 * unit AR(1) of coefficient ρ_ξ; w a ramp from 0 to 1 over 25 samples after the force passes 5 %
 * of its peak, none before: DEM runs at any θ agree until the first bond breaks). The linear
 * part is exactly interpolated, so the emulator's error is δ's alone, with a known sd: for the
 * leave-one-out of the node at 1 from its neighbours at θ1 = 1 − h− and θ2 = 1 + h+ (weights
 * w1 = h+/(h− + h+), w2 = h−/(h− + h+)), δ(1) − w1 δ(θ1) − w2 δ(θ2) = κ w (c1 ξ1 + c2 ξ2) with
 * c1 = 1 − w1 cos ωh− − w2 cos ωh+, c2 = w1 sin ωh− − w2 sin ωh+: mean square κ² (c1² + c2²)
 * mean(w²); at a lab at θ in [1, θ2], linear interpolation errs by κ w (d1 ξ1 + d2 ξ2) with
 * d1 = cos ωu − (1 − u/h+) − (u/h+) cos ωh+, d2 = sin ωu − (u/h+) sin ωh+, u = θ − 1. */
#define EMU_OMEGA 8.0          /* ω: a wavelength of 0.79 in θ, six node spacings */
#define EMU_RHO_XI 0.9         /* ρ_ξ per sample, for the estimator's check */
#define EMU_RHO_SMOOTH 0.99    /* ρ_ξ of the null lab's field: a correlation length of 100
                                  samples, a fifth of the pull */
#define EMU_NULL_SEEDS 3       /* its realisations (seeds 1, 2, 3) */
#define TOL_EMU_OFFSET_REL 0.25 /* the offset planted on those labs, relative: the realisation
                                  error's mean over the pull, 1 N × a few correlation lengths,
                                  is 0.1–0.2 of the 5 N offset */
#define EMU_LAB_ERR_N 1.0      /* the null lab's realisation error, RMS N (3.3 sensor σ) */
#define EMU_SEEDS 16           /* realisations of the field for the estimator's check */
#define TOL_EMU_MS_REL 0.15    /* mean over the seeds of the leave-one-out mean square, relative
                                  (the per-seed sampling sd is 0.2, so 0.05 for the mean) */
#define TOL_EMU_RHO 0.05       /* the term's lag-1 coefficient against ρ_ξ */
#define TOL_EMU_LAW_REL 0.25   /* the term at the re-tuned strength against the lab's known
                                  error, mean over the realisations (the law's leading order
                                  is 0.94 of it at ω = 8) */
typedef struct emu_field {
    double kappa, omega;
    double kappa_a1; /* the field on anchor 1 as well, × this (0: the force only) */
    size_t n;
    double *xi1, *xi2, *w;
} emu_field;

static void emu_field_make(emu_field *f, const ad_recording *b, double kappa, double rho, unsigned long seed)
{
    f->kappa = kappa;
    f->kappa_a1 = 0.0;
    f->omega = EMU_OMEGA;
    f->n = ad_recording_row_count(b);
    f->xi1 = malloc(f->n * sizeof(double));
    f->xi2 = malloc(f->n * sizeof(double));
    f->w = malloc(f->n * sizeof(double));
    ck_assert(f->xi1 && f->xi2 && f->w);
    const double *force = ad_recording_column_named(b, "force_N");
    double peak = 0;
    for (size_t i = 0; i < f->n; i++)
        peak = fmax(peak, force[i]);
    size_t on = 0;
    while (on < f->n && force[on] < 0.05 * peak)
        on++;
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, seed);
    const double si = sqrt(1 - rho * rho);
    for (size_t i = 0; i < f->n; i++) {
        f->xi1[i] = i ? rho * f->xi1[i - 1] + gsl_ran_gaussian(rng, si) : gsl_ran_gaussian(rng, 1.0);
        f->xi2[i] = i ? rho * f->xi2[i - 1] + gsl_ran_gaussian(rng, si) : gsl_ran_gaussian(rng, 1.0);
        f->w[i] = i < on ? 0.0 : fmin(1.0, (double)(i - on) / 25.0);
    }
    gsl_rng_free(rng);
}

static void emu_field_free(emu_field *f)
{
    free(f->xi1);
    free(f->xi2);
    free(f->w);
}

/* A member of the bank (or the lab) at θ: B + (θ − 1) (R2 − R1)/(θ2 − θ1) + δ(θ) on the force,
 * with, when noise is given, its AR(1) sensor noise on every channel and an offset on the force. */
static ad_recording *emu_member(const ad_recording *b, const ad_recording *r1, const ad_recording *r2,
                                double th1, double th2, double theta, const emu_field *f, const gen *noise,
                                double offset_N)
{
    static const char *const cols[] = {"time_s", "force_N", "displacement_m", "anchor1_force_N", "anchor2_force_N"};
    ad_recording *r;
    ck_assert_int_eq(ad_recording_create(cols, 5, &r), AD_OK);
    for (int k = 0; k < ad_recording_meta_count(b); k++)
        ck_assert_int_eq(ad_recording_set_meta(r, ad_recording_meta_key(b, k), ad_recording_meta_value(b, k)), AD_OK);
    const double *yb[5], *y1[5], *y2[5];
    for (int c = 0; c < 5; c++) {
        yb[c] = ad_recording_column_named(b, cols[c]);
        y1[c] = ad_recording_column_named(r1, cols[c]);
        y2[c] = ad_recording_column_named(r2, cols[c]);
    }
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, noise ? noise->seed : 1);
    double e[4] = {0, 0, 0, 0};
    const double sd[4] = {noise ? noise->noise_F : 0, noise ? noise->noise_X : 0, noise ? noise->noise_A : 0,
                          noise ? noise->noise_A : 0};
    const double u = theta - 1.0;
    for (size_t i = 0; i < f->n; i++) {
        double row[5] = {yb[0][i]};
        for (int c = 1; c < 5; c++)
            row[c] = yb[c][i] + u * (y2[c][i] - y1[c][i]) / (th2 - th1);
        const double field = f->w[i] * (f->xi1[i] * cos(f->omega * u) + f->xi2[i] * sin(f->omega * u));
        row[1] += f->kappa * field + offset_N;
        row[3] += f->kappa_a1 * field;
        for (int c = 0; noise && c < 4; c++) {
            e[c] = i == 0 ? gsl_ran_gaussian(rng, sd[c])
                          : noise->rho * e[c] + gsl_ran_gaussian(rng, sd[c] * sqrt(1 - noise->rho * noise->rho));
            row[c + 1] += e[c];
        }
        ck_assert_int_eq(ad_recording_append(r, row), AD_OK);
    }
    gsl_rng_free(rng);
    return r;
}

/* RMS over the rows of the field's error against linear interpolation between θ = 1 and
 * 1 + hp, at θ = 1 + u (κ w (d1 ξ1 + d2 ξ2), the comment above). */
static double emu_lin_error(const emu_field *f, double u, double hp)
{
    const double om = f->omega;
    const double d1 = cos(om * u) - (1 - u / hp) - (u / hp) * cos(om * hp), d2 = sin(om * u) - (u / hp) * sin(om * hp);
    double ss = 0;
    for (size_t i = 0; i < f->n; i++) {
        const double e = f->kappa * f->w[i] * (d1 * f->xi1[i] + d2 * f->xi2[i]);
        ss += e * e / (double)f->n;
    }
    return sqrt(ss);
}

/* The analytic rig at θ = 1 and at the strength bank's two factors. */
static void emu_rig(double factors[2], ad_recording *rig[3])
{
    ck_assert_int_eq(ad_rig_strength_values(0.05, 2, factors), AD_OK);
    gen g0 = gen_theta(1.0), g1 = gen_theta(factors[0]), g2 = gen_theta(factors[1]);
    rig[0] = gen_run(&g0);
    rig[1] = gen_run(&g1);
    rig[2] = gen_run(&g2);
}

START_TEST(test_emulator_noise_estimate)
{
    double th[2];
    ad_recording *rig[3];
    emu_rig(th, rig);
    const double hm = 1 - th[0], hp = th[1] - 1, w1 = hp / (hm + hp), w2 = hm / (hm + hp);
    const double c1 = 1 - w1 * cos(EMU_OMEGA * hm) - w2 * cos(EMU_OMEGA * hp);
    const double c2 = w1 * sin(EMU_OMEGA * hm) - w2 * sin(EMU_OMEGA * hp);
    const double kappa = 5.0;
    double ms_ratio = 0, rho_mean = 0;
    for (int seed = 0; seed < EMU_SEEDS; seed++) {
        emu_field f;
        emu_field_make(&f, rig[0], kappa, EMU_RHO_XI, 100 + (unsigned long)seed);
        double w2m = 0;
        for (size_t i = 0; i < f.n; i++)
            w2m += f.w[i] * f.w[i] / (double)f.n;
        ad_recording *base = emu_member(rig[0], rig[1], rig[2], th[0], th[1], 1.0, &f, NULL, 0);
        ad_recording *bank[2] = {emu_member(rig[0], rig[1], rig[2], th[0], th[1], th[0], &f, NULL, 0),
                                 emu_member(rig[0], rig[1], rig[2], th[0], th[1], th[1], &f, NULL, 0)};
        for (int on = 0; on < 2; on++) {
            ad_diagnosis_def def = test_def();
            def.emulator_noise = on;
            ad_diagnosis *d;
            ck_assert_int_eq(ad_diagnosis_create(&def, &d), AD_OK);
            const ad_recording *seeds[1] = {base};
            ck_assert_int_eq(ad_diagnosis_add_condition(d, "c0", base, seeds, 1), AD_OK);
            ck_assert_msg(ad_diagnosis_add_strength_bank(d, 0, (const ad_recording *const *)bank, th, 2) == AD_OK, "%s",
                          ad_diagnosis_errmsg(d));
            double loo, sd, rho;
            ck_assert_int_eq(ad_diagnosis_emulator_noise(d, 0, "force_N", &loo, &sd, &rho), AD_OK);
            if (!on) {
                ck_assert_msg(loo == 0 && sd == 0 && rho == 0, "emulator_noise 0: no term (%g, %g, %g)", loo, sd, rho);
                ad_diagnosis_destroy(d);
                continue;
            }
            ck_assert_msg(sd == 0, "before the run the term is at s = 1, a node: %g", sd);
            ms_ratio += loo * loo / (kappa * kappa * (c1 * c1 + c2 * c2) * w2m) / EMU_SEEDS;
            rho_mean += rho / EMU_SEEDS;
            /* the linear response is interpolated exactly: no term where there is no field */
            double lx, sx, rx;
            ck_assert_int_eq(ad_diagnosis_emulator_noise(d, 0, "displacement_m", &lx, &sx, &rx), AD_OK);
            ck_assert_msg(lx <= 1e-12, "displacement: leave-one-out RMS %g m, exactly linear in θ", lx);
            ck_assert_int_eq(ad_diagnosis_emulator_noise(d, 0, "nonesuch", &lx, &sx, &rx), AD_ERR_INVALID);
            ad_diagnosis_destroy(d);
        }
        /* one run on a side of 1 only: no interior node, no term */
        if (seed == 0) {
            ad_diagnosis_def def = test_def();
            ad_diagnosis *d;
            ck_assert_int_eq(ad_diagnosis_create(&def, &d), AD_OK);
            const ad_recording *seeds[1] = {base};
            ck_assert_int_eq(ad_diagnosis_add_condition(d, "c0", base, seeds, 1), AD_OK);
            ck_assert_int_eq(ad_diagnosis_add_strength_bank(d, 0, (const ad_recording *const *)bank, th, 1), AD_OK);
            double loo, sd, rho;
            ck_assert_int_eq(ad_diagnosis_emulator_noise(d, 0, "force_N", &loo, &sd, &rho), AD_OK);
            ck_assert_msg(loo == 0 && sd == 0, "one-sided bank: no leave-one-out (%g)", loo);
            ad_diagnosis_destroy(d);
        }
        destroy_all(bank, 2);
        ad_recording_destroy(base);
        emu_field_free(&f);
    }
    ck_assert_msg(fabs(ms_ratio - 1) <= TOL_EMU_MS_REL,
                  "leave-one-out mean square / its known value %.4f over %d realisations", ms_ratio, EMU_SEEDS);
    ck_assert_close(rho_mean, EMU_RHO_XI, TOL_EMU_RHO, "the term's lag-1 coefficient");
    destroy_all(rig, 3);
}
END_TEST

/* A null lab at θ = 1.06 whose only misfit is that realisation error (1 N RMS, 3.3 sensor σ), on
 * EMU_NULL_SEEDS realisations of the field: no mismatch with the term on every one; not so
 * without it on most (the error read as structure); the same labs with a sensor offset of 5
 * times their total noise sd explained as the sensor on every one, the offset's interval
 * covering it. The term at the re-tuned strength against the lab's known error (linear
 * interpolation of the field): within a factor 2 on each, within TOL_EMU_LAW_REL on average
 * (the leave-one-out and the lab are different mixtures of the field's two time processes,
 * so one realisation scatters). */
START_TEST(test_emulator_noise_null_and_offset)
{
    double th[2];
    ad_recording *rig[3];
    emu_rig(th, rig);
    const double theta = 1.06, hp = th[1] - 1;
    int flagged_without = 0;
    double law_mean = 0;
    for (int seed = 1; seed <= EMU_NULL_SEEDS; seed++) {
        emu_field f;
        emu_field_make(&f, rig[0], 1.0, EMU_RHO_SMOOTH, (unsigned long)seed);
        /* κ for an error of EMU_LAB_ERR_N RMS at the lab's θ */
        f.kappa = EMU_LAB_ERR_N / emu_lin_error(&f, theta - 1, hp);
        gen noise = gen_noisy();
        ad_recording *base = emu_member(rig[0], rig[1], rig[2], th[0], th[1], 1.0, &f, NULL, 0);
        ad_recording *bank[2] = {emu_member(rig[0], rig[1], rig[2], th[0], th[1], th[0], &f, NULL, 0),
                                 emu_member(rig[0], rig[1], rig[2], th[0], th[1], th[1], &f, NULL, 0)};
        double known = 0, threshold = NAN; /* the lab's error against linear interpolation at s, RMS */
        for (int k = 0; k < 3; k++) {
            ad_diagnosis_def def = test_def();
            def.emulator_noise = k != 1;
            if (k > 0)
                def.threshold = threshold; /* the null's bootstrap, as a proof calibrates it once */
            ad_diagnosis *d;
            ck_assert_int_eq(ad_diagnosis_create(&def, &d), AD_OK);
            const ad_recording *seeds[1] = {base};
            const double offset = k == 2 ? 5 * hypot(noise.noise_F, known) : 0;
            ad_recording *rec = emu_member(rig[0], rig[1], rig[2], th[0], th[1], theta, &f, &noise, offset);
            ck_assert_int_eq(ad_diagnosis_add_condition(d, "c0", rec, seeds, 1), AD_OK);
            ck_assert_int_eq(ad_diagnosis_add_strength_bank(d, 0, (const ad_recording *const *)bank, th, 2), AD_OK);
            ck_assert_msg(ad_diagnosis_run(d) == AD_OK, "%s", ad_diagnosis_errmsg(d));
            ad_diagnosis_summary s;
            ck_assert_int_eq(ad_diagnosis_summary_get(d, &s), AD_OK);
            double loo, sd, rho;
            ck_assert_int_eq(ad_diagnosis_emulator_noise(d, 0, "force_N", &loo, &sd, &rho), AD_OK);
            if (k == 0) {
                known = emu_lin_error(&f, s.strength_scale - 1, hp);
                threshold = s.threshold;
                ck_assert_msg(known > 2.5 * noise.noise_F, "seed %d: the realisation error, %g N, is to dominate the noise",
                              seed, known);
                ck_assert_msg(sd > 0.5 * known && sd < 2 * known,
                              "seed %d: term at s = %.4f: %.4g N, the lab's known error %.4g N (leave-one-out %.4g N)",
                              seed, s.strength_scale, sd, known, loo);
                law_mean += sd / known / EMU_NULL_SEEDS;
                ck_assert_msg(s.verdict == AD_VERDICT_NO_MISMATCH, "seed %d: null with the term: verdict %s (%s)", seed,
                              ad_verdict_name(s.verdict), s.message);
            } else if (k == 1) {
                ck_assert_msg(sd == 0, "emulator_noise 0: no term");
                flagged_without += s.verdict != AD_VERDICT_NO_MISMATCH;
            } else {
                ck_assert_msg(s.verdict == AD_VERDICT_EXPLAINED && s.effect == AD_EFFECT_SENSOR,
                              "seed %d: offset %.3g N: verdict %s, effect %s (%s)", seed, offset,
                              ad_verdict_name(s.verdict), ad_effect_name(s.effect), s.message);
                ck_assert_msg(s.ci_lo[0] <= offset && offset <= s.ci_hi[0], "seed %d: offset %.4g N, CI [%.4g, %.4g], truth %.4g",
                              seed, s.params[0], s.ci_lo[0], s.ci_hi[0], offset);
                ck_assert_msg(fabs(s.params[0] - offset) <= TOL_EMU_OFFSET_REL * offset, "seed %d: offset %.4g N for %.4g N",
                              seed, s.params[0], offset);
            }
            ad_recording_destroy(rec);
            ad_diagnosis_destroy(d);
        }
        destroy_all(bank, 2);
        ad_recording_destroy(base);
        emu_field_free(&f);
    }
    ck_assert_msg(flagged_without >= EMU_NULL_SEEDS - 1, "without the term %d of %d nulls flagged", flagged_without,
                  EMU_NULL_SEEDS);
    ck_assert_msg(fabs(law_mean - 1) <= TOL_EMU_LAW_REL, "term / the lab's known error: %.3f on average", law_mean);
    destroy_all(rig, 3);
}
END_TEST

/* The baseline at 1 and the strength bank at th[0], th[1] of field f (no sensor noise). */
static void emu_bank(ad_recording *const rig[3], const double th[2], const emu_field *f, ad_recording **base,
                     ad_recording *bank[2])
{
    *base = emu_member(rig[0], rig[1], rig[2], th[0], th[1], 1.0, f, NULL, 0);
    bank[0] = emu_member(rig[0], rig[1], rig[2], th[0], th[1], th[0], f, NULL, 0);
    bank[1] = emu_member(rig[0], rig[1], rig[2], th[0], th[1], th[1], f, NULL, 0);
}

/* A diagnosis of rec against base with that strength bank (not run). */
static ad_diagnosis *emu_diagnosis(const ad_diagnosis_def *def, const ad_recording *rec, const ad_recording *base,
                                   ad_recording *const bank[2], const double th[2])
{
    ad_diagnosis *d;
    ck_assert_int_eq(ad_diagnosis_create(def, &d), AD_OK);
    const ad_recording *seeds[1] = {base};
    ck_assert_int_eq(ad_diagnosis_add_condition(d, "c0", rec, seeds, 1), AD_OK);
    ck_assert_int_eq(ad_diagnosis_add_strength_bank(d, 0, (const ad_recording *const *)bank, th, 2), AD_OK);
    return d;
}

/* The null lab of the tests below: the analytic rig and its strength bank carrying field f
 * (seed 1) of EMU_LAB_ERR_N at θ = EMU_NULL_THETA, and the lab there with the sensor noise of
 * gen_noisy. */
#define EMU_NULL_THETA 1.06
static ad_recording *emu_null_lab(double th[2], ad_recording *rig[3], emu_field *f, ad_recording **base,
                                  ad_recording *bank[2])
{
    emu_rig(th, rig);
    emu_field_make(f, rig[0], 1.0, EMU_RHO_SMOOTH, 1);
    f->kappa = EMU_LAB_ERR_N / emu_lin_error(f, EMU_NULL_THETA - 1, th[1] - 1);
    const gen noise = gen_noisy();
    emu_bank(rig, th, f, base, bank);
    return emu_member(rig[0], rig[1], rig[2], th[0], th[1], EMU_NULL_THETA, f, &noise, 0);
}

/* The term's calibration on a held-out run and the anchors' pooling. (a) A null lab at
 * θ = 1.06 with a realisation error of EMU_LAB_ERR_N (as above): what its null leaves beyond
 * the sensor (ad_diagnosis_null_excess) is most of that error (TOL_EMU_EXCESS_LO..HI), and
 * without the field next to nothing (TOL_EMU_EXCESS_NOISE); with
 * emulator_noise_scale = 2 the term at the re-tuned strength is twice as large (the strength
 * moves little: TOL_EMU_SCALE_REL) and the null stays no mismatch. (b) The field on anchor 1
 * alone: each anchor its own term gives anchor 2 none (it is exactly linear in θ); pooled,
 * both carry the mean of the two squared leave-one-outs (to rounding) and one ρ_e. */
#define TOL_EMU_EXCESS_LO 0.5  /* the excess against the lab's known error: below it, as the
                                  re-tuned strength soaks up part of the error and the emulator
                                  is Steffen's interpolant, not the straight line the known
                                  error is measured against (0.46–0.77 over seeds 1–4) */
#define TOL_EMU_EXCESS_HI 1.1
#define TOL_EMU_EXCESS_NOISE 0.35 /* without a field: excess / the sensor's σ (the residual is
                                  the noise alone; without σ subtracted it would be 1) */
#define TOL_EMU_SCALE_REL 0.1
START_TEST(test_emulator_noise_scale_and_pooling)
{
    double th[2];
    ad_recording *rig[3], *base, *bank[2];
    emu_field f;
    ad_recording *rec = emu_null_lab(th, rig, &f, &base, bank);
    const double theta = EMU_NULL_THETA, hp = th[1] - 1;
    gen noise = gen_noisy();
    double term[2] = {0, 0}, threshold = NAN;
    for (int k = 0; k < 2; k++) {
        ad_diagnosis_def def = test_def();
        def.emulator_noise_scale = k ? 2.0 : 1.0;
        def.threshold = threshold;
        ad_diagnosis *d = emu_diagnosis(&def, rec, base, bank, th);
        double x, t;
        ck_assert_int_eq(ad_diagnosis_null_excess(d, 0, "force_N", &x, &t), AD_ERR_STATE); /* before the run */
        ck_assert_msg(ad_diagnosis_run(d) == AD_OK, "%s", ad_diagnosis_errmsg(d));
        ad_diagnosis_summary s;
        ck_assert_int_eq(ad_diagnosis_summary_get(d, &s), AD_OK);
        threshold = s.threshold;
        ck_assert_int_eq(ad_diagnosis_null_excess(d, 0, "force_N", &x, &t), AD_OK);
        ck_assert_int_eq(ad_diagnosis_null_excess(d, 0, "nonesuch", &x, &t), AD_ERR_INVALID);
        ck_assert_int_eq(ad_diagnosis_null_excess(d, 0, "force_N", NULL, &t), AD_ERR_NULL);
        ck_assert_int_eq(ad_diagnosis_null_excess(d, 0, "force_N", &x, &t), AD_OK);
        double loo, sd, rho;
        ck_assert_int_eq(ad_diagnosis_emulator_noise(d, 0, "force_N", &loo, &sd, &rho), AD_OK);
        ck_assert_msg(fabs(t - sd) <= 1e-12 * sd, "term %.6g N, the emulator noise's sd %.6g N", t, sd);
        term[k] = t;
        if (k == 0) {
            const double known = emu_lin_error(&f, s.strength_scale - 1, hp);
            ck_assert_msg(x >= TOL_EMU_EXCESS_LO * known && x <= TOL_EMU_EXCESS_HI * known,
                          "null excess %.4g N, the lab's known error at s = %.4f %.4g N", x, s.strength_scale, known);
        }
        ck_assert_msg(s.verdict == AD_VERDICT_NO_MISMATCH, "scale %g: null verdict %s (%s)", def.emulator_noise_scale,
                      ad_verdict_name(s.verdict), s.message);
        ad_diagnosis_destroy(d);
    }
    ck_assert_msg(fabs(term[1] / term[0] / 2 - 1) <= TOL_EMU_SCALE_REL, "scale 2: term %.4g N against %.4g N", term[1],
                  term[0]);
    destroy_all(bank, 2);
    ad_recording_destroy(base);
    ad_recording_destroy(rec);
    /* no field: the null leaves the sensor's noise alone, and the excess is (nearly) nothing */
    {
        const double kappa = f.kappa;
        f.kappa = 0.0;
        emu_bank(rig, th, &f, &base, bank);
        rec = emu_member(rig[0], rig[1], rig[2], th[0], th[1], theta, &f, &noise, 0);
        ad_diagnosis_def def = test_def();
        def.threshold = threshold;
        ad_diagnosis *d = emu_diagnosis(&def, rec, base, bank, th);
        ck_assert_msg(ad_diagnosis_run(d) == AD_OK, "%s", ad_diagnosis_errmsg(d));
        double x, t;
        ck_assert_int_eq(ad_diagnosis_null_excess(d, 0, "force_N", &x, &t), AD_OK);
        ck_assert_msg(x <= TOL_EMU_EXCESS_NOISE * noise.noise_F, "no field: excess %.4g N for a sensor σ of %.3g N", x,
                      noise.noise_F);
        ad_diagnosis_destroy(d);
        destroy_all(bank, 2);
        ad_recording_destroy(base);
        ad_recording_destroy(rec);
        f.kappa = kappa;
    }
    /* (b) the field on anchor 1 too */
    f.kappa_a1 = 2.0 * f.kappa;
    emu_bank(rig, th, &f, &base, bank);
    double l[2][2], r[2][2];
    for (int pool = 0; pool < 2; pool++) {
        ad_diagnosis_def def = test_def();
        def.emulator_noise_pool_anchors = pool;
        ad_diagnosis *d = emu_diagnosis(&def, base, base, bank, th);
        double sd;
        ck_assert_int_eq(ad_diagnosis_emulator_noise(d, 0, "anchor1_force_N", &l[pool][0], &sd, &r[pool][0]), AD_OK);
        ck_assert_int_eq(ad_diagnosis_emulator_noise(d, 0, "anchor2_force_N", &l[pool][1], &sd, &r[pool][1]), AD_OK);
        ad_diagnosis_destroy(d);
    }
    ck_assert_msg(l[0][0] > 0.1 && l[0][1] <= 1e-9, "own terms: anchor 1 %.4g N, anchor 2 %.4g N", l[0][0], l[0][1]);
    const double pooled = sqrt(0.5 * (l[0][0] * l[0][0] + l[0][1] * l[0][1]));
    ck_assert_msg(fabs(l[1][0] - pooled) <= 1e-12 * pooled && l[1][0] == l[1][1] && r[1][0] == r[1][1],
                  "pooled: %.17g and %.17g N (want %.17g), ρ %g and %g", l[1][0], l[1][1], pooled, r[1][0], r[1][1]);
    destroy_all(bank, 2);
    ad_recording_destroy(base);
    emu_field_free(&f);
    destroy_all(rig, 3);
}
END_TEST

/* The structure test's second reading (docs/diagnosis.md §6). The null lab at θ = 1.06 of the
 * test above, diagnosed with the emulator's term ten times too large (emulator_noise_scale =
 * 10): whitening its residual (a realisation error of EMU_LAB_ERR_N) with that term
 * over-differences it, and Ljung–Box on the innovations reads the filter's own correlation as
 * structure. The second reading, the term's amplitude the residual supports (maximum
 * likelihood in [0, 1]), clears it: the verdict is no mismatch, and the amplitude, scale ×
 * κ, is that of the term at scale 1 within TOL_KAPPA_FACTOR (the term is 0.58–1.35 of the
 * lab's known error, above). */
#define TOL_KAPPA_FACTOR 3.0
START_TEST(test_structure_second_reading)
{
    double th[2];
    ad_recording *rig[3], *base, *bank[2];
    emu_field f;
    ad_recording *rec = emu_null_lab(th, rig, &f, &base, bank);
    const double scale = 10.0;
    ad_diagnosis_def def = test_def();
    def.emulator_noise_scale = scale;
    ad_diagnosis *d = emu_diagnosis(&def, rec, base, bank, th);
    ck_assert_msg(ad_diagnosis_run(d) == AD_OK, "%s", ad_diagnosis_errmsg(d));
    ad_diagnosis_summary s;
    ck_assert_int_eq(ad_diagnosis_summary_get(d, &s), AD_OK);
    ck_assert_msg(isfinite(s.residual_term_kappa), "the term as estimated (x %g) found no structure: the second "
                  "reading was not needed (verdict %s: %s)", scale, ad_verdict_name(s.verdict), s.message);
    ck_assert_msg(s.verdict == AD_VERDICT_NO_MISMATCH, "term x %g: verdict %s (%s)", scale, ad_verdict_name(s.verdict),
                  s.message);
    const double k1 = s.residual_term_kappa * scale;
    ck_assert_msg(k1 >= 1.0 / TOL_KAPPA_FACTOR && k1 <= TOL_KAPPA_FACTOR,
                  "the residual supports %.3g of the term at scale %g, %.3g of the term at scale 1",
                  s.residual_term_kappa, scale, k1);
    ad_diagnosis_destroy(d);
    destroy_all(bank, 2);
    ad_recording_destroy(base);
    ad_recording_destroy(rec);
    emu_field_free(&f);
    destroy_all(rig, 3);
}
END_TEST

/* ---- two conditions: a joint fit and the leave-one-condition-out check; the report ---- */
START_TEST(test_two_conditions_report)
{
    ad_recording *base[2], *rec[2];
    for (int i = 0; i < 2; i++) {
        gen g = gen_default();
        g.fpk = 100 + 60 * i;
        base[i] = gen_run(&g);
        g.noise_F = 0.3, g.noise_X = 1e-6, g.noise_A = 0.2, g.seed = 20 + i;
        g.k_rope = 0.5 * 2e5;
        rec[i] = gen_run(&g);
    }
    ad_diagnosis_def def = test_def();
    def.effects = (1u << AD_EFFECT_ROPE) | (1u << AD_EFFECT_DELAY) | (1u << AD_EFFECT_ANCHOR_COMPLIANCE);
    def.threshold = 10.0; /* given: no bootstrap */
    ad_diagnosis *d;
    ck_assert_int_eq(ad_diagnosis_create(&def, &d), AD_OK);
    /* condition 1 has two packing seeds (strength ±1 %): their scatter enters its noise */
    gen gs = gen_default();
    gs.fpk = 160 * 1.01;
    ad_recording *seed2 = gen_run(&gs);
    for (int i = 0; i < 2; i++) {
        const ad_recording *seeds[2] = {base[i], seed2};
        ck_assert_int_eq(ad_diagnosis_add_condition(d, i ? "depth 2" : "depth 1", rec[i], seeds, i + 1), AD_OK);
    }
    double sg0, sg1, rho, ss0, ss1;
    ck_assert_int_eq(ad_diagnosis_noise(d, 0, "force_N", &sg0, &rho, &ss0), AD_OK);
    ck_assert_int_eq(ad_diagnosis_noise(d, 1, "force_N", &sg1, &rho, &ss1), AD_OK);
    ck_assert_close(ss0, 0.0, 0.0, "one seed: no seed scatter, N");
    ck_assert_msg(ss1 > 0.1 && ss1 < 1.6 && sg1 > ss1, "two seeds 1 %% apart: seed scatter %g N, total sigma %g N", ss1, sg1);
    ad_recording_destroy(seed2);
    ck_assert_int_eq(ad_diagnosis_run(d), AD_OK);
    ad_diagnosis_summary s;
    ck_assert_int_eq(ad_diagnosis_summary_get(d, &s), AD_OK);
    ck_assert_msg(s.verdict == AD_VERDICT_EXPLAINED && s.effect == AD_EFFECT_ROPE, "%s", s.message);
    ck_assert_close(s.threshold, 10.0, 0.0, "the given threshold");
    ck_assert_int_eq(s.bootstrap_sets, 0);
    ck_assert_int_eq(s.loco_conditions, 2);
    ck_assert_msg(s.loco_rms_effect_N < 0.5 * s.loco_rms_null_N, "held-out RMS %g N with the rope, %g N without",
                  s.loco_rms_effect_N, s.loco_rms_null_N);
    double before, after;
    ck_assert_int_eq(ad_diagnosis_phase_rms(d, 1, AD_PHASE_LOADING, &before, &after), AD_OK);
    ck_assert_msg(after < 0.5 * before, "loading phase RMS %g -> %g N", before, after);
    ck_assert_int_eq(ad_diagnosis_candidate_count(d), 4);
    char dir[] = "/tmp/ad_test_diagnose_XXXXXX";
    ck_assert_ptr_nonnull(mkdtemp(dir));
    ck_assert_int_eq(ad_diagnosis_write(d, dir), AD_OK);
    char path[256];
    snprintf(path, sizeof path, "%s/diagnosis.md", dir);
    FILE *f = fopen(path, "r");
    ck_assert_ptr_nonnull(f);
    char buf[65536];
    size_t len = fread(buf, 1, sizeof buf - 1, f);
    buf[len] = '\0';
    fclose(f);
    ck_assert_ptr_nonnull(strstr(buf, "Verdict: **explained** — rope"));
    ck_assert_ptr_nonnull(strstr(buf, "| rope | stiffness_factor = "));
    ck_assert_ptr_nonnull(strstr(buf, "## Mismatch map"));
    snprintf(path, sizeof path, "%s/depth_2_curves.csv", dir);
    ad_recording *curves;
    ck_assert_int_eq(ad_recording_read(path, &curves, NULL), AD_OK);
    ck_assert_int_eq(ad_recording_column_count(curves), 7);
    ad_recording_destroy(curves);
    /* clean up the folder */
    const char *names[] = {"diagnosis.md", "depth_1_curves.csv", "depth_2_curves.csv", "depth_1_overlay.png",
                           "depth_2_overlay.png", "depth_1_residual.png", "depth_2_residual.png",
                           "depth_1_overlay.png.gp", "depth_2_overlay.png.gp", "depth_1_residual.png.gp",
                           "depth_2_residual.png.gp"};
    for (size_t k = 0; k < sizeof names / sizeof names[0]; k++) {
        snprintf(path, sizeof path, "%s/%s", dir, names[k]);
        unlink(path);
    }
    ck_assert_int_eq(rmdir(dir), 0);
    ad_diagnosis_destroy(d);
    destroy_all(base, 2);
    destroy_all(rec, 2);
}
END_TEST

/* ---- bad input ---- */
START_TEST(test_bad_input)
{
    ad_diagnosis_def def = test_def();
    ad_diagnosis *d;
    ck_assert_int_eq(ad_diagnosis_create(NULL, &d), AD_ERR_NULL);
    def.threshold = -1;
    ck_assert_int_eq(ad_diagnosis_create(&def, &d), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_last_error(), "threshold = -1; must be >= 0"));
    def = test_def();
    def.strength_prior_sd = 0.7;
    ck_assert_int_eq(ad_diagnosis_create(&def, &d), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_last_error(), "strength_prior_sd = 0.7; must be in (0, 0.5]"));
    def = test_def();
    def.emulator_noise_scale = 0;
    ck_assert_int_eq(ad_diagnosis_create(&def, &d), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_last_error(), "emulator_noise_scale = 0; must be in (0, 100]"));
    def.emulator_noise_scale = NAN;
    ck_assert_int_eq(ad_diagnosis_create(&def, &d), AD_ERR_INVALID);
    def = test_def();
    def.emulator_noise_pool_anchors = 2;
    ck_assert_int_eq(ad_diagnosis_create(&def, &d), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_last_error(), "emulator_noise_pool_anchors = 2; must be 0 or 1"));
    def = test_def();
    def.bound_lo[AD_EFFECT_ROPE][0] = 2.0;
    def.bound_hi[AD_EFFECT_ROPE][0] = 3.0; /* excludes the null value 1 */
    ck_assert_int_eq(ad_diagnosis_create(&def, &d), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_last_error(), "rope.stiffness_factor = [2, 3]"));
    def = test_def();
    ck_assert_int_eq(ad_diagnosis_create(&def, &d), AD_OK);
    gen g = gen_default();
    ad_recording *base = gen_run(&g), *rec = gen_run(&g);
    ck_assert_int_eq(ad_diagnosis_run(d), AD_ERR_STATE);
    ck_assert_int_eq(ad_diagnosis_add_condition(d, "x", NULL, NULL, 1), AD_ERR_NULL);
    const ad_recording *seeds[2] = {base, NULL};
    ck_assert_int_eq(ad_diagnosis_add_condition(d, "x", rec, seeds, 0), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_diagnosis_errmsg(d), "n_seeds = 0"));
    /* seeds with different columns */
    static const char *const cols[] = {"time_s", "force_N"};
    ad_recording *thin;
    ck_assert_int_eq(ad_recording_create(cols, 2, &thin), AD_OK);
    for (int i = 0; i < 100; i++) {
        const double row[2] = {i * 1e-3, i < 50 ? i : 100 - i};
        ck_assert_int_eq(ad_recording_append(thin, row), AD_OK);
    }
    ck_assert_int_eq(ad_recording_set_meta_double(thin, "rope_stiffness_N_m", 2e5), AD_OK);
    ck_assert_int_eq(ad_recording_set_meta_double(thin, "rope_speed_m_s", 0.1), AD_OK);
    seeds[1] = thin;
    ck_assert_int_eq(ad_diagnosis_add_condition(d, "x", rec, seeds, 2), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_diagnosis_errmsg(d), "lacks column displacement_m"));
    /* a bank with K < 2, a T effect, a value out of bounds */
    ck_assert_int_eq(ad_diagnosis_add_condition(d, "x", rec, seeds, 1), AD_OK);
    const ad_recording *bank[2] = {base, rec};
    const double v1[2] = {0.5, 0.8}, vbad[2] = {0.5, 2.0};
    ck_assert_int_eq(ad_diagnosis_add_bank(d, 0, AD_EFFECT_SITE_STRENGTH, bank, v1, 1), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_diagnosis_errmsg(d), "k = 1 runs; must be in 2..64"));
    ck_assert_int_eq(ad_diagnosis_add_bank(d, 0, AD_EFFECT_DELAY, bank, v1, 2), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_diagnosis_errmsg(d), "must be an R effect (rate, clearance, site_strength, anchor_bending) or the rope"));
    ck_assert_int_eq(ad_diagnosis_add_bank_on(d, 0, AD_EFFECT_SITE_STRENGTH, base, bank, v1, 2), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_diagnosis_errmsg(d), "a bank on another cast is the rope's only"));
    ck_assert_int_eq(ad_diagnosis_add_bank(d, 0, AD_EFFECT_SITE_STRENGTH, bank, vbad, 2), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_diagnosis_errmsg(d), "site_strength.anchor2_factor must be in [0.3, 1.5]"));
    ck_assert_int_eq(ad_diagnosis_add_bank(d, 3, AD_EFFECT_SITE_STRENGTH, bank, v1, 2), AD_ERR_INVALID);
    /* a recording without force_N */
    static const char *const cols2[] = {"time_s", "displacement_m"};
    ad_recording *nof;
    ck_assert_int_eq(ad_recording_create(cols2, 2, &nof), AD_OK);
    const double row[2] = {0, 0}, row2[2] = {1, 1};
    ad_recording_append(nof, row);
    ad_recording_append(nof, row2);
    ck_assert_int_eq(ad_diagnosis_add_condition(d, "y", nof, seeds, 1), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_diagnosis_errmsg(d), "force_N"));
    /* effect_apply: an R effect, a parameter out of range, NULL */
    ad_diag_rig rig = ad_diag_rig_default();
    ad_recording *out;
    const double p1[2] = {1.0, 0.0}, p_bad[2] = {50.0, 0.0};
    ck_assert_int_eq(ad_effect_apply(AD_EFFECT_RATE, p1, &rig, base, &out), AD_ERR_INVALID);
    ck_assert_int_eq(ad_effect_apply(AD_EFFECT_ROPE, p_bad, &rig, base, &out), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_last_error(), "rope.stiffness_factor = 50"));
    ck_assert_int_eq(ad_effect_apply(AD_EFFECT_ROPE, NULL, &rig, base, &out), AD_ERR_NULL);
    ad_effect_param ep;
    ck_assert_int_eq(ad_effect_param_info(AD_EFFECT_COUNT, 0, &ep), AD_ERR_INVALID);
    ck_assert_int_eq(ad_effect_param_info(AD_EFFECT_TILT, 1, &ep), AD_ERR_INVALID);
    ad_candidate cnd;
    ck_assert_int_eq(ad_diagnosis_candidate_get(d, 0, &cnd), AD_ERR_STATE);
    ck_assert_int_eq(ad_diagnosis_candidate_get(d, 0, NULL), AD_ERR_NULL);
    ad_diagnosis_destroy(d);
    ad_diagnosis_destroy(NULL);
    ad_recording_destroy(nof);
    ad_recording_destroy(thin);
    ad_recording_destroy(base);
    ad_recording_destroy(rec);
}
END_TEST

/* ---- the proof's score ---- */
START_TEST(test_score)
{
    ad_score *s;
    ck_assert_int_eq(ad_score_create(&s), AD_OK);
    const double tp[1] = {2.0}, np[1] = {0.0}, est[1] = {2.2}, lo[1] = {1.9}, hi[1] = {2.5};
    const double est2[1] = {1.6}, lo2[1] = {1.5}, hi2[1] = {1.8};
    /* 20 null cases, one false alarm */
    for (int i = 0; i < 20; i++)
        ck_assert_int_eq(ad_score_add(s, AD_EFFECT_NONE, 0, i ? AD_VERDICT_NO_MISMATCH : AD_VERDICT_EXPLAINED,
                                      i ? AD_EFFECT_NONE : AD_EFFECT_TILT, 0, NULL, NULL, NULL, NULL, NULL), AD_OK);
    /* 4 delay cases at >= 2x floor: 3 right (errors 10 %, 20 %, 10 %), one misattributed */
    ck_assert_int_eq(ad_score_add(s, AD_EFFECT_DELAY, 2.5, AD_VERDICT_EXPLAINED, AD_EFFECT_DELAY, 1, tp, np, est, lo, hi), AD_OK);
    ck_assert_int_eq(ad_score_add(s, AD_EFFECT_DELAY, 3.0, AD_VERDICT_EXPLAINED, AD_EFFECT_DELAY, 1, tp, np, est2, lo2, hi2), AD_OK);
    ck_assert_int_eq(ad_score_add(s, AD_EFFECT_DELAY, 2.0, AD_VERDICT_EXPLAINED, AD_EFFECT_DELAY, 1, tp, np, est, lo, hi), AD_OK);
    ck_assert_int_eq(ad_score_add(s, AD_EFFECT_DELAY, 2.0, AD_VERDICT_EXPLAINED, AD_EFFECT_ROPE, 1, tp, np, est, lo, hi), AD_OK);
    /* a weak case (below 2x) not counted in the attribution rate */
    ck_assert_int_eq(ad_score_add(s, AD_EFFECT_DELAY, 0.5, AD_VERDICT_NO_MISMATCH, AD_EFFECT_NONE, 1, tp, np, est, lo, hi), AD_OK);
    /* out of catalogue: 2 flagged of 3 */
    ck_assert_int_eq(ad_score_add(s, AD_EFFECT_OUT_OF_CATALOGUE, 0, AD_VERDICT_UNEXPLAINED, AD_EFFECT_NONE, 0, NULL, NULL, NULL, NULL, NULL), AD_OK);
    ck_assert_int_eq(ad_score_add(s, AD_EFFECT_OUT_OF_CATALOGUE, 0, AD_VERDICT_AMBIGUOUS, AD_EFFECT_ROPE, 0, NULL, NULL, NULL, NULL, NULL), AD_OK);
    ck_assert_int_eq(ad_score_add(s, AD_EFFECT_OUT_OF_CATALOGUE, 0, AD_VERDICT_EXPLAINED, AD_EFFECT_ROPE, 0, NULL, NULL, NULL, NULL, NULL), AD_OK);
    ck_assert_int_eq(ad_score_add(s, 99, 0, AD_VERDICT_EXPLAINED, 0, 0, NULL, NULL, NULL, NULL, NULL), AD_ERR_INVALID);
    ad_score_result r;
    ck_assert_int_eq(ad_score_result_get(s, &r), AD_OK);
    ck_assert_uint_eq(r.cases, 28);
    ck_assert_close(r.null_false_positive_pct, 5.0, TOL_SCORE_PCT, "null FP %");
    /* Clopper–Pearson for 1/20: lower = 1 − 0.975^(1/20), upper from the Beta quantile */
    ck_assert_close(r.null_fp_ci_lo_pct, 100 * (1 - pow(0.975, 1.0 / 20)), TOL_CP_CI_PCT, "CP lower %");
    ck_assert_msg(r.null_fp_ci_hi_pct > 24.8 && r.null_fp_ci_hi_pct < 24.9, "CP upper %g %% (24.87 expected)", r.null_fp_ci_hi_pct);
    ck_assert_close(r.attribution_at_2x_floor_pct, 75.0, TOL_SCORE_PCT, "attribution %");
    ck_assert_close(r.misattribution_pct, 20.0, TOL_SCORE_PCT, "misattribution %");
    ck_assert_close(r.out_of_catalogue_flagged_pct, 100.0 * 2 / 3, TOL_SCORE_PCT, "out of catalogue %");
    ck_assert_close(r.median_param_error_pct, 10.0, TOL_SCORE_PCT, "median parameter error %");
    ck_assert_close(r.ci_coverage_pct, 100.0 * 2 / 3, TOL_SCORE_PCT, "CI coverage %");
    ck_assert_uint_eq(r.confusion[0][AD_EFFECT_TILT + 1], 1);
    char buf[1024];
    ck_assert_int_eq(ad_score_format(s, buf, sizeof buf), AD_OK);
    ck_assert_ptr_nonnull(strstr(buf, "null_false_positive_pct: 5\n"));
    ck_assert_ptr_nonnull(strstr(buf, "attribution_at_2x_floor_pct: 75\n"));
    ck_assert_int_eq(ad_score_format(s, buf, 10), AD_ERR_CAPACITY);
    ad_score_destroy(s);
}
END_TEST

/* ---- the rig side: the catalogue as simulator options, the bank's values ---- */
START_TEST(test_rig_effects_set_simulator_options)
{
    ad_material_record g = ad_material_record_default();
    g.has_bond = 1;
    g.bond.damping_ratio = 0.1;
    ad_rig_def r0;
    ck_assert_int_eq(ad_rig_def_init(&r0, AD_SCALE_TEST, &g, 0.01), AD_OK);
    ad_rig_def r = r0;
    ad_sensor_def sn = ad_sensor_def_default();
    const double sensor[2] = {1.5, 1.1}, delay[1] = {2e-3}, rope[2] = {0.5, 1e-4};
    ck_assert_int_eq(ad_rig_set_effect(&r, &sn, AD_EFFECT_SENSOR, sensor), AD_OK);
    ck_assert_int_eq(ad_rig_set_effect(&r, &sn, AD_EFFECT_DELAY, delay), AD_OK);
    ck_assert_msg(sn.offset_N == 1.5 && sn.gain == 1.1 && sn.delay_s == 2e-3, "sensor fields");
    ck_assert_int_eq(ad_rig_set_effect(&r, NULL, AD_EFFECT_ROPE, rope), AD_OK);
    ck_assert_close(r.rope_stiffness_N_m, 0.5 * r0.rope_stiffness_N_m, 0, "rope stiffness × factor (N/m)");
    ck_assert_close(r.rope_slack_m, 1e-4, 0, "slack (m)");
    /* two anchors in parallel: probe compliance c = 1/(2k) */
    const double c[1] = {2.5e-6};
    ck_assert_int_eq(ad_rig_set_effect(&r, NULL, AD_EFFECT_ANCHOR_COMPLIANCE, c), AD_OK);
    ck_assert_rel(r.probe.anchor_joint_stiffness_N_m, 2e5, 1e-12, "mount stiffness 1/(2c) (N/m)");
    ck_assert_msg(r.probe.anchor_joint_damping_N_s_m > 0 && r.probe.anchor_joint_rot_stiffness_Nm_rad == 0,
                  "damped, rotations left as they were (rigid)");
    /* the bending: k_r = 1/c on each anchor, damped at 0.3 of critical for the rod about its
       root, I = m (L²/3 + r²/4) with m = ρ π r² L: a 4 mm steel rod, L = 12 mm stickout +
       10 mm depth, 2.17 g, I = 3.52e-7 kg m² */
    const double bend[1] = {0.02}, rigid[1] = {0};
    ck_assert_int_eq(ad_rig_set_effect(&r, NULL, AD_EFFECT_ANCHOR_BENDING, bend), AD_OK);
    ck_assert_rel(r.probe.anchor_joint_rot_stiffness_Nm_rad, 50.0, 1e-12, "rotational stiffness 1/c (N m/rad)");
    const double rr = 0.5 * r.probe.anchor_diameter_m, len = r.probe.anchor_stickout_m + r.probe.anchor_depth_m;
    const double mrod = r.probe.anchor_density_kg_m3 * 3.14159265358979323846 * rr * rr * len;
    const double irod = mrod * (len * len / 3 + rr * rr / 4);
    ck_assert_rel(irod, 3.523e-7, 1e-3, "rod inertia about its root (kg m²)");
    ck_assert_rel(r.probe.anchor_joint_rot_damping_Nm_s_rad, 0.6 * sqrt(50.0 * irod), 1e-12,
                  "rotational damping 0.3 of critical (N m s/rad)");
    ck_assert_rel(r.probe.anchor_joint_stiffness_N_m, 2e5, 1e-12, "the translational mount left as it was");
    /* the joints add c L²/2 = 0.02 x 0.017² / 2 m/N in series with the rope (1e5 N/m since
       the rope above; the lever L = 12 + 10/2 mm): the rope's pull 1.289 times as long */
    const double rope_pull = r0.max_time_s / 0.5 + 1e-4 / r0.rope_speed_m_s;
    ck_assert_rel(r.max_time_s, rope_pull * (1 + 1e5 * 0.02 * 0.017 * 0.017 / 2), 1e-12, "the pull's length (s)");
    /* the two compose either way round: the compliance leaves the rotation alone */
    ck_assert_int_eq(ad_rig_set_effect(&r, NULL, AD_EFFECT_ANCHOR_COMPLIANCE, c), AD_OK);
    ck_assert_rel(r.probe.anchor_joint_rot_stiffness_Nm_rad, 50.0, 1e-12, "rotation kept by the compliance");
    ck_assert_int_eq(ad_rig_set_effect(&r, NULL, AD_EFFECT_ANCHOR_BENDING, rigid), AD_OK);
    ck_assert_msg(r.probe.anchor_joint_rot_stiffness_Nm_rad == 0 && r.probe.anchor_joint_rot_damping_Nm_s_rad == 0 &&
                      r.probe.anchor_joint_stiffness_N_m > 0,
                  "0: rigid in rotation, the translation kept");
    const double neg_bend[1] = {-0.01}, tiny[1] = {4e-320}; /* 1/c overflows */
    ck_assert_int_eq(ad_rig_set_effect(&r, NULL, AD_EFFECT_ANCHOR_BENDING, neg_bend), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_last_error(), "rot_compliance_rad_N_m"));
    ck_assert_int_eq(ad_rig_set_effect(&r, NULL, AD_EFFECT_ANCHOR_BENDING, tiny), AD_ERR_INVALID);
    ck_assert_int_eq(ad_rig_set_effect(&r, NULL, AD_EFFECT_ANCHOR_COMPLIANCE, tiny), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_last_error(), "compliance_m_N"));
    const double bear[2] = {0.01, 3.0}, tilt[1] = {0.5}, rate[1] = {2.0}, clr[1] = {5e-4}, site[1] = {0.7};
    ck_assert_int_eq(ad_rig_set_effect(&r, NULL, AD_EFFECT_BEARING, bear), AD_OK);
    ck_assert_int_eq(ad_rig_set_effect(&r, NULL, AD_EFFECT_TILT, tilt), AD_OK);
    ck_assert_int_eq(ad_rig_set_effect(&r, NULL, AD_EFFECT_RATE, rate), AD_OK);
    ck_assert_int_eq(ad_rig_set_effect(&r, NULL, AD_EFFECT_CLEARANCE, clr), AD_OK);
    ck_assert_int_eq(ad_rig_set_effect(&r, NULL, AD_EFFECT_SITE_STRENGTH, site), AD_OK);
    ck_assert_msg(r.bearing_coulomb == 0.01 && r.bearing_viscous_N_s_m == 3.0 && r.tilt_deg == 0.5, "bearing, tilt");
    ck_assert_close(r.soil.bond.damping_ratio, 0.2, 1e-15, "bond damping × factor");
    ck_assert_msg(r.bed.clearance_m == 5e-4 && r.bed.site_strength_factor[1] == 0.7 &&
                  r.bed.site_strength_factor[0] == 0, "clearance, anchor 2's site only");
    /* refused, naming the parameter and its range */
    const double bad_gain[2] = {0, -1}, big_clr[1] = {3e-3};
    ck_assert_int_eq(ad_rig_set_effect(&r, &sn, AD_EFFECT_SENSOR, bad_gain), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_last_error(), "gain"));
    ck_assert_int_eq(ad_rig_set_effect(&r, NULL, AD_EFFECT_CLEARANCE, big_clr), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_last_error(), "anchor radius"));
    ck_assert_int_eq(ad_rig_set_effect(&r, NULL, AD_EFFECT_DELAY, delay), AD_ERR_NULL);
    ck_assert_int_eq(ad_rig_set_effect(&r, NULL, AD_EFFECT_COUNT, delay), AD_ERR_INVALID);
}
END_TEST

START_TEST(test_rig_bank_values)
{
    for (int e = 0; e < AD_EFFECT_COUNT; e++) {
        double v[8];
        if (!ad_effect_banked(e)) {
            ck_assert_int_eq(ad_rig_bank_values(e, 3, v), AD_ERR_INVALID);
            continue;
        }
        if (e == AD_EFFECT_ROPE)
            continue; /* the soft side only: below */
        ck_assert_int_eq(ad_rig_bank_values(e, 3, v), AD_OK);
        ad_effect_param p;
        ck_assert_int_eq(ad_effect_param_info(e, 0, &p), AD_OK);
        for (int k = 0; k < 3; k++) {
            ck_assert_msg(v[k] >= p.lo * (1 - 1e-12) && v[k] <= p.hi * (1 + 1e-12), "%s: %g within [%g, %g]",
                          ad_effect_name(e), v[k], p.lo, p.hi);
            ck_assert_msg(fabs(v[k] - p.null_value) > 1e-3 * (p.hi - p.lo), "%s: the null value is left out",
                          ad_effect_name(e));
            if (k)
                ck_assert_msg(v[k] > v[k - 1], "%s: ascending", ad_effect_name(e));
        }
        /* the top value is the bound itself, which the bank's own check accepts */
        ck_assert_msg(v[2] == p.hi, "%s: %.17g is the upper bound %.17g exactly", ad_effect_name(e), v[2], p.hi);
    }
    /* site strength, a factor on [0.3, 1.5]: 4 points evenly in ln, the one nearest 1 left out */
    double v[3];
    ck_assert_int_eq(ad_rig_bank_values(AD_EFFECT_SITE_STRENGTH, 3, v), AD_OK);
    const double a = log(0.3), b = log(1.5);
    ck_assert_rel(v[0], 0.3, 1e-12, "lower bound");
    ck_assert_rel(v[1], exp(a + (b - a) / 3), 1e-12, "one third");
    ck_assert_rel(v[2], 1.5, 1e-12, "upper bound (the point at 2/3, nearest the null, left out)");
    ck_assert_int_eq(ad_rig_bank_values(AD_EFFECT_CLEARANCE, 1, v), AD_ERR_INVALID);
    /* the bending's compliance, absent at its lower bound 0: geometric from 1/16 of the bound
       (0.03/16, 0.03/4, 0.03), the first node below its floor 0.0022 (docs §13) */
    ck_assert_int_eq(ad_rig_bank_values(AD_EFFECT_ANCHOR_BENDING, 3, v), AD_OK);
    ck_assert_rel(v[0], 0.03 / 16, 1e-12, "bending: a sixteenth of the bound");
    ck_assert_rel(v[1], 0.03 / 4, 1e-12, "bending: a quarter of the bound");
    ck_assert_msg(v[2] == 0.03, "bending: the bound exactly: %.17g", v[2]);
    double w[5];
    ck_assert_int_eq(ad_rig_bank_values(AD_EFFECT_CLEARANCE, 5, w), AD_OK);
    for (int k = 0; k < 5; k++)
        ck_assert_rel(w[k], 1e-3 * pow(1.0 / 16.0, (4 - k) / 4.0), 1e-12, "clearance: a factor 2 apart");
    /* the rope, a T effect with a bank: its stiffness from the bound 0.05 up to the null 1 in
       ln, the null left out (0.05, 0.05^(2/3), 0.05^(1/3)) */
    ck_assert_int_eq(ad_effect_banked(AD_EFFECT_ROPE), 1);
    ck_assert_int_eq(ad_effect_kind_of(AD_EFFECT_ROPE), AD_EFFECT_TRANSFORM);
    ck_assert_int_eq(ad_effect_banked(AD_EFFECT_DELAY), 0);
    ck_assert_int_eq(ad_rig_bank_values(AD_EFFECT_ROPE, 3, v), AD_OK);
    ck_assert_msg(v[0] == 0.05, "the soft bound exactly: %.17g", v[0]);
    ck_assert_rel(v[1], pow(0.05, 2.0 / 3.0), 1e-12, "a rope 0.136 as stiff");
    ck_assert_rel(v[2], pow(0.05, 1.0 / 3.0), 1e-12, "a rope 0.368 as stiff");
    ad_rig_diagnosis_def rd = ad_rig_diagnosis_def_default();
    ck_assert_int_eq(ad_rig_rope_bank_runs(&rd), 0); /* off by default */
    rd.rope_bank = 1;
    ck_assert_int_eq(ad_rig_rope_bank_runs(&rd), 6); /* twice bank_runs */
    rd.bank_runs = 5;
    ck_assert_int_eq(ad_rig_rope_bank_runs(&rd), 8); /* at most 8 */
    rd.diagnosis.effects &= ~(1u << AD_EFFECT_ROPE);
    ck_assert_int_eq(ad_rig_rope_bank_runs(&rd), 0); /* the rope not a candidate */
    /* a switch that is neither 0 nor 1: refused before any run */
    ad_rig_def rig;
    memset(&rig, 0, sizeof rig);
    ad_rig_bank bank;
    rd = ad_rig_diagnosis_def_default();
    rd.rope_bank = 2;
    ck_assert_int_eq(ad_rig_bank_make(&rd, &rig, &bank), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_last_error(), "rope_bank = 2; must be 0 or 1"));
    ck_assert_int_eq(ad_rig_rope_bank_make(&rd, &rig, &bank), AD_ERR_INVALID);
}
END_TEST

/* The R effects' bank on every seed (ad_rig_bank_make), and a lab of a model's cast compared
 * with its own cast's runs (ad_rig_diagnose).
 * - In DEM: a tiny, short rig (coarse 12 mm grains, 5 ms of settling, a pull of at most 30 ms;
 *   the regolith of data/materials.txt, about 2 s of CPU a run), two seeds, the bending alone
 *   at its two values 0.03/16 and 0.03: six runs. Each seed's runs are that seed's:
 *   run[e][1][0] is bit for bit a run of the second packing seed made alone.
 * - The diagnosis, on a synthetic bank whose two casts answer the effect in opposite ways (the
 *   analytic rig: anchor 2 carries 1 − 10c of its share on cast 1, 1 + 10c on cast 2, at the
 *   bank's values c = 0.03/16, 0.03/4, 0.03): a lab of each cast at c = 0.005, naming its cast,
 *   is fitted at 0.005 within TOL_PARAM_REL. Carried over from the first cast's runs (the bank
 *   before 2026-12-24, session 17), the second cast's lab could not be fitted: its effect has
 *   the other sign. */
START_TEST(test_rig_bank_per_seed)
{
    ad_rig_def rig;
    test_tiny_rig(&rig);
    ad_rig_diagnosis_def rd = ad_rig_diagnosis_def_default();
    rd.seeds = 2;
    rd.bank_runs = 2;
    rd.strength_runs = 0;
    rd.final_run = 0;
    rd.threads = 2;
    rd.diagnosis = test_def();
    rd.diagnosis.effects = 1u << AD_EFFECT_ANCHOR_BENDING;
    ad_rig_bank bank;
    ck_assert_msg(ad_rig_bank_make(&rd, &rig, &bank) == AD_OK, "%s", ad_last_error());
    const int e = AD_EFFECT_ANCHOR_BENDING;
    ck_assert_int_eq(bank.seeds, 2);
    ck_assert_int_eq(bank.runs[e], 2);
    ck_assert_int_eq(bank.runs[AD_EFFECT_SITE_STRENGTH], 0);
    for (int s = 0; s < 2; s++)
        for (int k = 0; k < 2; k++) {
            ck_assert_ptr_nonnull(bank.run[e][s][k]);
            long seed = 0;
            ck_assert_int_eq(ad_recording_meta_int(bank.run[e][s][k], "packing_seed", &seed), AD_OK);
            ck_assert_int_eq(seed, (long)rd.first_seed + s);
        }
    ck_assert_ptr_null(bank.run[e][2][0]);
    ad_rig_def alone = rig;
    alone.bed.seed = rd.first_seed + 1;
    alone.threads = 1;
    const double p0[AD_EFFECT_MAX_PARAMS] = {0.03 / 16, 0};
    ck_assert_int_eq(ad_rig_set_effect(&alone, NULL, e, p0), AD_OK);
    ad_recording *ref;
    ck_assert_msg(ad_rig_simulate(&alone, "alone", &ref, NULL) == AD_OK, "%s", ad_last_error());
    const size_t rows = ad_recording_row_count(ref);
    ck_assert_uint_eq(ad_recording_row_count(bank.run[e][1][0]), rows);
    const double *fa = ad_recording_column_named(ref, "force_N");
    const double *fb = ad_recording_column_named(bank.run[e][1][0], "force_N");
    for (size_t i = 0; i < rows; i++)
        ck_assert_msg(fa[i] == fb[i], "row %zu: %.17g against %.17g", i, fa[i], fb[i]);
    ad_recording_destroy(ref);
    ad_rig_bank_free(&bank);

    /* the synthetic bank: the casts answer in opposite ways */
    ad_rig_bank syn;
    memset(&syn, 0, sizeof syn);
    syn.seeds = 2;
    syn.runs[e] = 3;
    ck_assert_int_eq(ad_rig_bank_values(e, 3, syn.value[e]), AD_OK);
    char seed_txt[2][24];
    for (int s = 0; s < 2; s++) {
        snprintf(seed_txt[s], sizeof seed_txt[s], "%lu", rd.first_seed + (unsigned long)s);
        gen g = gen_default();
        syn.baseline[s] = gen_run(&g);
        ck_assert_int_eq(ad_recording_set_meta(syn.baseline[s], "packing_seed", seed_txt[s]), AD_OK);
        for (int k = 0; k < 3; k++) {
            g.a2_factor = 1 + (s ? 10 : -10) * syn.value[e][k];
            syn.run[e][s][k] = gen_run(&g);
            ck_assert_int_eq(ad_recording_set_meta(syn.run[e][s][k], "packing_seed", seed_txt[s]), AD_OK);
        }
    }
    rd.seeds = 2;
    rd.threads = 1;
    const double truth = 0.005;
    for (int s = 0; s < 2; s++) {
        gen gr = gen_noisy();
        gr.a2_factor = 1 + (s ? 10 : -10) * truth;
        ad_recording *lab = gen_run(&gr);
        ck_assert_int_eq(ad_recording_set_meta(lab, "packing_seed", seed_txt[s]), AD_OK);
        const ad_recording *labs[1] = {lab};
        ad_diagnosis *g = NULL;
        ck_assert_msg(ad_rig_diagnose(&rd, &rig, &syn, labs, NULL, 1, NULL, &g, NULL) == AD_OK, "%s", ad_last_error());
        ad_diagnosis_summary sm;
        ck_assert_int_eq(ad_diagnosis_summary_get(g, &sm), AD_OK);
        ck_assert_msg(sm.verdict == AD_VERDICT_EXPLAINED && sm.effect == e, "cast %d: verdict %s, effect %s (%s)", s,
                      ad_verdict_name(sm.verdict), ad_effect_name(sm.effect), sm.message);
        ck_assert_msg(fabs(sm.params[0] - truth) <= TOL_PARAM_REL * truth, "cast %d: %g rad/(N m), planted %g", s,
                      sm.params[0], truth);
        ad_diagnosis_destroy(g);
        ad_recording_destroy(lab);
    }
    ad_rig_bank_free(&syn);
}
END_TEST

/* The null's judge on the rig (ad_rig_diagnose with null_run): the tiny rig, one cast, its
 * strength bank at exp(±1.25 sd), exp(±2.5 sd).
 * - A lab that is the model's run through a sensor 3 N off (noise 0.3 N): the offset is named,
 *   its "run" is the null's DEM run at the fitted strength with the fitted sensor applied, so
 *   that run reproduces the lab to the noise (RMS within 2 σ); the null's run misses by the
 *   offset (RMS above 2/3 of it) and the margin is beyond the threshold.
 * (The refutation itself is test_judge_by_null_run's: on the tiny rig a null lab at bonds
 * × 1.04 is the run at 1 to 0.3 N, no mismatch already on the emulator.) */
/* A lab of the model's cast first_seed: run read through a sensor with an offset and noise
 * (AR(1) as by default, seed), naming its cast (packing_seed) so that the diagnosis compares
 * it with that cast's runs alone. */
static ad_recording *offset_lab_of_cast(const ad_recording *run, const ad_rig_def *rig, unsigned long first_seed,
                                        double noise, double offset, unsigned long seed)
{
    ad_sensor_def sn = ad_sensor_def_default();
    sn.sample_rate_Hz = rig->sample_rate_Hz;
    sn.noise_sd_N = noise;
    sn.seed = seed;
    sn.offset_N = offset;
    ad_recording *lab = NULL;
    ck_assert_msg(ad_sensor_read(&sn, run, "lab", &lab) == AD_OK, "%s", ad_last_error());
    char seed_txt[24];
    snprintf(seed_txt, sizeof seed_txt, "%lu", first_seed);
    ck_assert_int_eq(ad_recording_set_meta(lab, "packing_seed", seed_txt), AD_OK);
    return lab;
}

START_TEST(test_rig_null_run_judge)
{
    ad_rig_def rig;
    test_tiny_rig(&rig);
    ad_rig_diagnosis_def rd = ad_rig_diagnosis_def_default();
    rd.seeds = 1;
    rd.strength_runs = 4;
    rd.threads = 2;
    rd.diagnosis = test_def();
    rd.diagnosis.effects = 1u << AD_EFFECT_SENSOR;
    ck_assert_int_eq(rd.final_run, 1);
    ck_assert_int_eq(rd.null_run, 1);
    ad_rig_bank bank;
    ck_assert_msg(ad_rig_bank_make(&rd, &rig, &bank) == AD_OK, "%s", ad_last_error());
    const double noise = 0.3, offset = 3.0;
    ad_recording *lab = offset_lab_of_cast(bank.baseline[0], &rig, rd.first_seed, noise, offset, 11);
    const ad_recording *labs[1] = {lab};
    ad_diagnosis *g = NULL;
    ad_rescore fin;
    ck_assert_msg(ad_rig_diagnose(&rd, &rig, &bank, labs, NULL, 1, NULL, &g, &fin) == AD_OK, "%s", ad_last_error());
    ad_diagnosis_summary sm;
    ck_assert_int_eq(ad_diagnosis_summary_get(g, &sm), AD_OK);
    ck_assert_msg(sm.verdict == AD_VERDICT_EXPLAINED && sm.effect == AD_EFFECT_SENSOR && !sm.refuted_by_null_run,
                  "offset: verdict %s, effect %s (%s)", ad_verdict_name(sm.verdict), ad_effect_name(sm.effect),
                  sm.message);
    ck_assert_msg(sm.null_run_margin_bic > sm.threshold, "offset: margin %g, threshold %g", sm.null_run_margin_bic,
                  sm.threshold);
    ck_assert_msg(sm.rms_null_run_N > offset * 2.0 / 3.0, "offset: the null's run RMS %g N", sm.rms_null_run_N);
    ck_assert_int_eq(fin.effect, AD_EFFECT_SENSOR);
    ck_assert_msg(fin.rms_rerun_N < 2.0 * noise, "offset: its run off the null's, RMS %g N (noise %g N)",
                  fin.rms_rerun_N, noise);
    /* without the judge: no null run */
    ad_diagnosis_destroy(g);
    rd.null_run = 0;
    ck_assert_msg(ad_rig_diagnose(&rd, &rig, &bank, labs, NULL, 1, NULL, &g, &fin) == AD_OK, "%s", ad_last_error());
    ck_assert_int_eq(ad_diagnosis_summary_get(g, &sm), AD_OK);
    ck_assert_msg(sm.verdict == AD_VERDICT_EXPLAINED && !isfinite(sm.null_run_margin_bic), "null_run 0: margin %g",
                  sm.null_run_margin_bic);
    ad_diagnosis_destroy(g);
    /* bad input */
    rd.null_run = 2;
    g = NULL;
    ck_assert_int_eq(ad_rig_diagnose(&rd, &rig, &bank, labs, NULL, 1, NULL, &g, &fin), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_last_error(), "null_run = 2; must be 0 or 1"));
    ck_assert_ptr_null(g);
    ad_recording_destroy(lab);
    ad_rig_bank_free(&bank);
}
END_TEST

/* The tiny rig (test_tiny_rig) in gypsum: its bonds (9.6 MPa) break in the pull, so its curve
 * moves with their strength, smoothly at a fixed packing (0.18 N RMS at x 0.94 against a run
 * at 1.03, 0.061 N at 1, 0.011 N at 1.025 and 1.035; the regolith's tiny rig moves < 0.002 N) */
/* counts the null's search steps in the rig diagnosis's log */
static void search_logged(const char *line, void *user)
{
    *(int *)user += strstr(line, "the null's strength searched in DEM") != NULL;
}

static void tiny_gypsum_rig(ad_rig_def *rig)
{
    ad_material_record recs[8];
    int n = 0;
    ck_assert_int_eq(ad_materials_read("data/materials.txt", recs, 8, &n), AD_OK);
    const ad_material_record *gyp = ad_materials_find(recs, n, "gypsum");
    ck_assert_ptr_nonnull(gyp);
    ad_rig_def t;
    test_tiny_rig(&t);
    ck_assert_int_eq(ad_rig_def_init(rig, AD_SCALE_TEST, gyp, 0.01), AD_OK);
    rig->bed.coarse = t.bed.coarse;
    rig->bed.half_width_m = t.bed.half_width_m;
    rig->bed.settle_time_s = t.bed.settle_time_s;
    rig->max_time_s = t.max_time_s;
    rig->rope_speed_m_s = t.rope_speed_m_s;
    rig->sample_rate_Hz = t.sample_rate_Hz;
}

/* The null's strength searched in DEM: a lab of the model's cast made at bonds × 1.03, read
 * with a 0.1 N offset and 5 mN of noise (the strength bank's nodes 0.94, 1, 1.06). The offset,
 * read off the null's run at its fitted strength, fits to the noise (2σ) and stands against the
 * null's runs at its own strength searched in DEM, which miss by most of the offset; its
 * margin there is no larger than against the null at the effect's strength. With no search,
 * the null runs at the effect's fitted strength, within 0.004 of the lab's. */
START_TEST(test_rig_null_strength_search)
{
    ad_rig_def rig;
    tiny_gypsum_rig(&rig);
    ad_rig_diagnosis_def rd = ad_rig_diagnosis_def_default();
    int steps = 0;
    rd.log = search_logged;
    rd.user = &steps;
    ck_assert_int_eq(rd.null_strength_runs, 2);
    ck_assert(rd.at_rest_z == 4.0);
    rd.seeds = 1;
    rd.strength_runs = 2; /* nodes at exp(±0.0625): 0.94, 1.06 */
    rd.threads = 2;
    rd.diagnosis = test_def();
    rd.diagnosis.effects = 1u << AD_EFFECT_SENSOR;
    ad_rig_bank bank;
    ck_assert_msg(ad_rig_bank_make(&rd, &rig, &bank) == AD_OK, "%s", ad_last_error());
    const double noise = 0.005, offset = 0.1, theta = 1.03;
    ad_rig_def lr = rig;
    lr.bed.seed = rd.first_seed;
    lr.threads = 2;
    lr.soil.bond.critical_normal_stress_Pa *= theta;
    lr.soil.bond.critical_shear_stress_Pa *= theta;
    ad_recording *run = NULL, *lab = NULL;
    ck_assert_msg(ad_rig_simulate(&lr, "lab", &run, NULL) == AD_OK, "%s", ad_last_error());
    lab = offset_lab_of_cast(run, &rig, rd.first_seed, noise, offset, 12);
    const ad_recording *labs[1] = {lab};
    ad_diagnosis *g = NULL;
    ad_rescore fin;
    ck_assert_msg(ad_rig_diagnose(&rd, &rig, &bank, labs, NULL, 1, NULL, &g, &fin) == AD_OK, "%s", ad_last_error());
    ad_diagnosis_summary sm;
    ck_assert_int_eq(ad_diagnosis_summary_get(g, &sm), AD_OK);
    ck_assert_msg(sm.verdict == AD_VERDICT_EXPLAINED && sm.effect == AD_EFFECT_SENSOR && !sm.refuted_by_null_run,
                  "offset at x %g: verdict %s, effect %s (%s)", theta, ad_verdict_name(sm.verdict),
                  ad_effect_name(sm.effect), sm.message);
    ck_assert_msg(fin.rms_rerun_N < 2.0 * noise, "the offset on the null's run at its strength: RMS %g N (noise %g N)",
                  fin.rms_rerun_N, noise);
    /* the offset at rest (before contact, after the anchors are out): checked and standing */
    ck_assert_msg(sm.at_rest_z < TOL_AT_REST_Z && !sm.refuted_at_rest, "the offset at rest: z %g", sm.at_rest_z);
    /* the search made its runs (one or two: it ends where the noise cannot tell two sets
       apart); the null's best run still misses by most of the offset */
    ck_assert_msg(steps >= 1 && steps <= rd.null_strength_runs, "%d search steps", steps);
    const double margin_searched = sm.null_run_margin_bic;
    ck_assert_msg(sm.rms_null_run_N > offset / 2.0, "the searched null run alone: RMS %g N", sm.rms_null_run_N);
    ck_assert_msg(isfinite(sm.null_run_strength) && fabs(sm.null_run_strength - theta) < 0.06,
                  "the null's searched strength %g", sm.null_run_strength);
    ad_diagnosis_destroy(g);
    /* no search: the effect's strength */
    rd.null_strength_runs = 0;
    steps = 0;
    ck_assert_msg(ad_rig_diagnose(&rd, &rig, &bank, labs, NULL, 1, NULL, &g, &fin) == AD_OK, "%s", ad_last_error());
    ck_assert_int_eq(steps, 0);
    ck_assert_int_eq(ad_diagnosis_summary_get(g, &sm), AD_OK);
    ad_candidate c;
    int found = 0;
    for (int k = 0; k < ad_diagnosis_candidate_count(g); k++)
        if (ad_diagnosis_candidate_get(g, k, &c) == AD_OK && c.effect == AD_EFFECT_SENSOR) {
            found = 1;
            break;
        }
    ck_assert_int_eq(found, 1);
    ck_assert_msg(sm.null_run_strength == c.strength_scale, "no search: the null at x %g, the effect's x %g",
                  sm.null_run_strength, c.strength_scale);
    ck_assert_msg(sm.null_run_margin_bic >= margin_searched, "the effect's margin over the null's run at its "
                  "strength %g, over the searched %g", sm.null_run_margin_bic, margin_searched);
    ck_assert_msg(fabs(c.strength_scale - theta) < 0.004, "the effect's fitted strength %g, the lab's %g",
                  c.strength_scale, theta);
    ad_diagnosis_destroy(g);
    /* bad input */
    rd.null_strength_runs = 9;
    g = NULL;
    ck_assert_int_eq(ad_rig_diagnose(&rd, &rig, &bank, labs, NULL, 1, NULL, &g, &fin), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_last_error(), "null_strength_runs = 9; must be in 0..8"));
    ck_assert_ptr_null(g);
    rd.null_strength_runs = 2;
    rd.at_rest_z = 0.5;
    ck_assert_int_eq(ad_rig_diagnose(&rd, &rig, &bank, labs, NULL, 1, NULL, &g, &fin), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_last_error(), "at_rest_z = 0.5; must be 0 or in [1, 1000]"));
    ck_assert_ptr_null(g);
    ad_recording_destroy(run);
    ad_recording_destroy(lab);
    ad_rig_bank_free(&bank);
}
END_TEST

Suite *suite_diagnose(void)
{
    Suite *s = suite_create("diagnose");
    TCase *st = tcase_create("statistics");
    tcase_set_timeout(st, AD_TEST_TIMEOUT_S);
    tcase_add_test(st, test_pelt_planted);
    tcase_add_test(st, test_noise_estimators);
    tcase_add_test(st, test_score);
    suite_add_tcase(s, st);
    TCase *tr = tcase_create("transforms");
    tcase_set_timeout(tr, AD_TEST_TIMEOUT_S);
    tcase_add_test(tr, test_transform_rope_linear);
    tcase_add_test(tr, test_transform_delay_tilt);
    tcase_add_test(tr, test_transform_flight);
    tcase_add_test(tr, test_transform_compliance_anchor_reactions);
    tcase_add_test(tr, test_transform_vs_solver);
    suite_add_tcase(s, tr);
    TCase *fit = tcase_create("recovery");
    tcase_set_timeout(fit, AD_TEST_TIMEOUT_S);
    tcase_add_loop_test(fit, test_recover_planted, 0, (int)(sizeof plants / sizeof plants[0]));
    tcase_add_test(fit, test_two_effects);
    tcase_add_test(fit, test_confounded_ambiguous);
    tcase_add_test(fit, test_null_data);
    tcase_add_test(fit, test_out_of_catalogue);
    tcase_add_test(fit, test_confirm_by_rerun);
    tcase_add_test(fit, test_refute_by_rerun);
    tcase_add_test(fit, test_sensor_at_rest);
    tcase_add_test(fit, test_judge_by_null_run);
    tcase_add_test(fit, test_null_run_judged_at_rest);
    tcase_add_test(fit, test_instrument_partial_confirmed);
    tcase_add_test(fit, test_mismatch_map);
    tcase_add_test(fit, test_emulator_site_strength);
    tcase_add_test(fit, test_rope_bank);
    tcase_add_test(fit, test_emulator_beyond_its_bank);
    tcase_add_test(fit, test_strength_bank_null);
    tcase_add_test(fit, test_strength_secant);
    tcase_add_test(fit, test_emulator_noise_estimate);
    tcase_add_test(fit, test_emulator_noise_null_and_offset);
    tcase_add_test(fit, test_emulator_noise_scale_and_pooling);
    tcase_add_test(fit, test_structure_second_reading);
    tcase_add_test(fit, test_onset_sigma);
    tcase_add_test(fit, test_feature_shift_toward_recording);
    tcase_add_test(fit, test_loading_rate);
    tcase_add_test(fit, test_two_conditions_report);
    suite_add_tcase(s, fit);
    TCase *bad = tcase_create("bad_input");
    tcase_set_timeout(bad, AD_TEST_TIMEOUT_S);
    tcase_add_test(bad, test_bad_input);
    suite_add_tcase(s, bad);
    TCase *rig = tcase_create("rig side");
    tcase_add_test(rig, test_rig_effects_set_simulator_options);
    tcase_add_test(rig, test_rig_bank_values);
    suite_add_tcase(s, rig);
    TCase *rb = tcase_create("rig bank");
    tcase_set_timeout(rb, AD_TEST_TIMEOUT_S);
    tcase_add_test(rb, test_rig_bank_per_seed);
    tcase_add_test(rb, test_rig_null_run_judge);
    tcase_add_test(rb, test_rig_null_strength_search);
    suite_add_tcase(s, rb);
    return s;
}
