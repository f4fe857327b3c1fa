/* Angle of repose over seeds, and the calibration of the rolling friction to a target angle:
 * Brent root finding (GSL) on the seed-averaged angle (physics.md §7.1, domain.md §3.2
 * calibration loop 1). With a journal, each finished heap is journaled and a journaled heap
 * is not run again. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include <gsl/gsl_errno.h>
#include <gsl/gsl_roots.h>
#include <gsl/gsl_statistics_double.h>

#include "anchordem/calib.h"
#include "common/error.h"
#include "study/journal.h"

/* What a heap depends on besides (μ_r, μ_s, e) and the seed (the key): every other field of
 * the def but threads. */
static uint64_t def_hash(const ad_repose_def *d)
{
    ad_hash s = ad_hash_start("repose-v1");
    ad_hash_material(&s, &d->particle);
    ad_hash_material(&s, &d->wall);
    ad_contact_def c = d->contact;
    c.rolling_friction = c.sliding_friction = c.restitution = 0;
    ad_hash_contact(&s, &c);
    ad_hash_contact(&s, &d->wall_contact);
    ad_hash_contact(&s, &d->plate_contact);
    ad_hash_radius(&s, &d->radius);
    ad_hash_int(&s, d->count);
    const double x[] = {d->orifice_radius_m, d->top_radius_m, d->funnel_height_m, d->orifice_height_m,
                        d->gravity_m_s2, d->fill_time_s, d->max_flow_time_s, d->min_flow_time_s,
                        d->rest_ke_ratio, d->rest_hold_s, d->check_interval_s, d->time_step_s,
                        d->rayleigh_fraction};
    ad_hash_doubles(&s, x, (int)(sizeof x / sizeof x[0]));
    const ad_repose_measure_def *m = &d->measure;
    ad_hash_double(&s, m->floor_z_m);
    ad_hash_int(&s, m->auto_axis);
    ad_hash_double(&s, m->axis_x_m);
    ad_hash_double(&s, m->axis_y_m);
    ad_hash_int(&s, m->n_azimuths);
    ad_hash_double(&s, m->bin_m);
    ad_hash_double(&s, m->fit_lo);
    ad_hash_double(&s, m->fit_hi);
    return s.h;
}

/* A heap's figures that the statistics read (in the journal's order). */
static void figures_of(const ad_repose_result *r, double *v)
{
    v[0] = r->angle.angle_deg;
    v[1] = r->angle.angle_spread_deg;
    v[2] = r->angle.height_fit_angle_deg;
    v[3] = r->at_rest;
    v[4] = (double)r->heap_particles;
}

/* The heaps of n seeds through the journal (may be NULL); *journaled counts the heaps read
 * back. first (may be NULL, only without a journal) keeps the first seed's result. */
static ad_status run_seeds(const ad_repose_def *def, int n, ad_repose_stats *out, ad_repose_result *first,
                           ad_journal *journal, int *journaled)
{
    static const char *const names[5] = {"angle_deg", "angle_spread_deg", "height_fit_angle_deg", "at_rest",
                                         "heap_particles"};
    double az[AD_REPOSE_MAX_SEEDS], hf[AD_REPOSE_MAX_SEEDS];
    out->all_at_rest = 1;
    for (int k = 0; k < n; k++) {
        ad_repose_def d = *def;
        d.seed = def->seed + (unsigned long)k;
        char key[200], mr[40], ms[40], re[40];
        ad_journal_fmt(mr, sizeof mr, d.contact.rolling_friction);
        ad_journal_fmt(ms, sizeof ms, d.contact.sliding_friction);
        ad_journal_fmt(re, sizeof re, d.contact.restitution);
        snprintf(key, sizeof key, "heap seed=%lu mu_r=%s mu_s=%s e=%s", d.seed, mr, ms, re);
        double v[5];
        if (journal && ad_journal_get(journal, key, names, v, 5)) {
            (*journaled)++;
        } else {
            ad_repose_result r;
            ad_status st = ad_repose_run(&d, &r);
            if (st == AD_OK) {
                figures_of(&r, v);
                if (journal && (st = ad_journal_put(journal, key, names, v, 5)) != AD_OK)
                    ad_repose_result_free(&r);
            }
            if (st != AD_OK) {
                if (first)
                    ad_repose_result_free(first);
                memset(out, 0, sizeof *out);
                return st;
            }
            if (k == 0 && first)
                *first = r;
            else
                ad_repose_result_free(&r);
        }
        out->seed_angle_deg[k] = v[0];
        az[k] = v[1];
        hf[k] = v[2];
        out->all_at_rest &= (int)v[3];
        out->heap_particles += v[4] / n;
    }
    out->seeds = n;
    out->angle_deg = gsl_stats_mean(out->seed_angle_deg, 1, (size_t)n);
    out->angle_spread_deg = n > 1 ? gsl_stats_sd(out->seed_angle_deg, 1, (size_t)n) : 0.0;
    out->azimuth_spread_deg = gsl_stats_mean(az, 1, (size_t)n);
    out->height_fit_angle_deg = gsl_stats_mean(hf, 1, (size_t)n);
    return AD_OK;
}

ad_status ad_repose_run_seeds(const ad_repose_def *def, int n, ad_repose_stats *out, ad_repose_result *first)
{
    if (first)
        memset(first, 0, sizeof *first);
    if (!def || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_repose_run_seeds: %s is NULL", def ? "out" : "def");
    memset(out, 0, sizeof *out);
    if (n < 1 || n > AD_REPOSE_MAX_SEEDS)
        return ad_fail(NULL, AD_ERR_INVALID, "repose: n_seeds = %d; must be in 1..%d", n, AD_REPOSE_MAX_SEEDS);
    int unused = 0;
    return run_seeds(def, n, out, first, NULL, &unused);
}

ad_repose_calibration_def ad_repose_calibration_def_default(void)
{
    ad_repose_calibration_def c;
    memset(&c, 0, sizeof c);
    c.target_deg = 40.02;
    c.tolerance_deg = 0.5;
    c.seeds = 3;
    c.rolling_lo = 0.05;
    c.rolling_hi = 1.2;
    c.sliding_hi = 1.0;
    c.restitution_lo = 0.1;
    c.restitution_hi = 0.9;
    c.max_evaluations = 12;
    return c;
}

typedef struct evaluator {
    ad_repose_def def;          /* the current contact (the parameter searched is set per call) */
    int sliding;                /* 0: the search varies μ_r, 1: μ_s, 2: e */
    const ad_repose_calibration_def *cal;
    ad_repose_calibration *out;
    ad_repose_stats best;
    double best_mur, best_mus, best_e;
    ad_journal *journal;        /* may be NULL */
    ad_status st;
} evaluator;

/* Seed-averaged angle − target at the parameter x (μ_r or μ_s); runs are deterministic, so
 * GSL's re-evaluations are looked up in the history. A failure is kept in st (the value
 * returned is finite: a non-finite one would reach GSL's error handler). */
static double angle_minus_target(double x, void *p)
{
    evaluator *e = p;
    ad_repose_calibration *o = e->out;
    if (e->st != AD_OK)
        return 0;
    ad_repose_def d = e->def;
    if (e->sliding == 2)
        d.contact.restitution = x;
    else if (e->sliding)
        d.contact.sliding_friction = x;
    else
        d.contact.rolling_friction = x;
    const double mur = d.contact.rolling_friction, mus = d.contact.sliding_friction;
    const double res = d.contact.restitution;
    for (int k = 0; k < o->evaluations; k++)
        if (o->eval_rolling[k] == mur && o->eval_sliding[k] == mus && o->eval_restitution[k] == res)
            return o->eval_angle_deg[k] - e->cal->target_deg;
    if (o->evaluations >= e->cal->max_evaluations) {
        e->st = ad_fail(NULL, AD_ERR_NOT_CONVERGED,
                        "repose calibration: no angle within %g deg of %g deg in max_evaluations = %d (closest %.3f deg "
                        "at rolling friction %.4g, sliding friction %.4g)",
                        e->cal->tolerance_deg, e->cal->target_deg, e->cal->max_evaluations, e->best.angle_deg,
                        e->best_mur, e->best_mus);
        return 0;
    }
    ad_repose_stats s;
    memset(&s, 0, sizeof s);
    e->st = run_seeds(&d, e->cal->seeds, &s, NULL, e->journal, &o->journaled_runs);
    if (e->st != AD_OK)
        return 0;
    o->eval_rolling[o->evaluations] = mur;
    o->eval_sliding[o->evaluations] = mus;
    o->eval_restitution[o->evaluations] = res;
    o->eval_angle_deg[o->evaluations] = s.angle_deg;
    o->evaluations++;
    if (o->evaluations == 1 || fabs(s.angle_deg - e->cal->target_deg) < fabs(e->best.angle_deg - e->cal->target_deg)) {
        e->best = s;
        e->best_mur = mur;
        e->best_mus = mus;
        e->best_e = res;
    }
    if (e->cal->progress &&
        e->cal->progress((double)o->evaluations / e->cal->max_evaluations, "repose calibration", e->cal->user)) {
        e->st = ad_fail(NULL, AD_ERR_CANCELLED, "repose calibration: cancelled after %d evaluations", o->evaluations);
        return 0;
    }
    return s.angle_deg - e->cal->target_deg;
}

static int close_enough(const evaluator *e)
{
    return e->out->evaluations > 0 && fabs(e->best.angle_deg - e->cal->target_deg) <= e->cal->tolerance_deg;
}

/* Brent's method on angle − target over [lo, hi] (both ends already evaluated, of opposite
 * sign), until the best angle is within the tolerance or the interval is below 1e-4. */
static void brent(evaluator *e, double lo, double hi)
{
    gsl_root_fsolver *s = gsl_root_fsolver_alloc(gsl_root_fsolver_brent);
    if (!s) {
        e->st = ad_fail(NULL, AD_ERR_NOMEM, "repose calibration: no memory for the GSL solver");
        return;
    }
    gsl_function F = {angle_minus_target, e};
    int gs = gsl_root_fsolver_set(s, &F, lo, hi); /* the ends come from the history */
    while (gs == GSL_SUCCESS && e->st == AD_OK && !close_enough(e)) {
        gs = gsl_root_fsolver_iterate(s);
        if (gs == GSL_SUCCESS && e->st == AD_OK &&
            gsl_root_test_interval(gsl_root_fsolver_x_lower(s), gsl_root_fsolver_x_upper(s), 1e-4, 0) == GSL_SUCCESS)
            break;
    }
    if (gs != GSL_SUCCESS && e->st == AD_OK)
        e->st = ad_fail(NULL, AD_ERR_NUMERIC, "repose calibration: GSL Brent solver: %s", gsl_strerror(gs));
    gsl_root_fsolver_free(s);
}

ad_status ad_repose_calibrate(const ad_repose_def *def, const ad_repose_calibration_def *cal,
                              ad_repose_calibration *out)
{
    if (!def || !cal || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_repose_calibrate: %s is NULL", !def ? "def" : !cal ? "cal" : "out");
    memset(out, 0, sizeof *out);
    if (!(cal->target_deg > 5 && cal->target_deg < 60))
        return ad_fail(NULL, AD_ERR_INVALID, "repose calibration: target_deg = %g; must be in (5, 60)", cal->target_deg);
    if (!(cal->tolerance_deg > 0 && cal->tolerance_deg < 5))
        return ad_fail(NULL, AD_ERR_INVALID, "repose calibration: tolerance_deg = %g; must be in (0, 5)",
                       cal->tolerance_deg);
    if (cal->seeds < 1 || cal->seeds > AD_REPOSE_MAX_SEEDS)
        return ad_fail(NULL, AD_ERR_INVALID, "repose calibration: seeds = %d; must be in 1..%d", cal->seeds,
                       AD_REPOSE_MAX_SEEDS);
    if (!(cal->rolling_lo >= 0 && cal->rolling_lo < cal->rolling_hi && cal->rolling_hi <= 2))
        return ad_fail(NULL, AD_ERR_INVALID,
                       "repose calibration: rolling friction interval [%g, %g]; must satisfy 0 <= lo < hi <= 2",
                       cal->rolling_lo, cal->rolling_hi);
    if (!(cal->sliding_hi == 0 || (cal->sliding_hi > def->contact.sliding_friction && cal->sliding_hi <= 2)))
        return ad_fail(NULL, AD_ERR_INVALID,
                       "repose calibration: sliding_hi = %g; must be 0 (no sliding search) or in (%g, 2] (above the "
                       "def's sliding friction)",
                       cal->sliding_hi, def->contact.sliding_friction);
    if (cal->max_evaluations < 3 || cal->max_evaluations > 40)
        return ad_fail(NULL, AD_ERR_INVALID, "repose calibration: max_evaluations = %d; must be in 3..40",
                       cal->max_evaluations);
    if (def->contact.rolling_model == AD_ROLLING_NONE)
        return ad_fail(NULL, AD_ERR_INVALID,
                       "repose calibration: contact.rolling_model is NONE; the rolling friction fitted needs model A or C");
    if (cal->fit_restitution &&
        !(cal->restitution_lo > 0 && cal->restitution_lo < cal->restitution_hi && cal->restitution_hi <= 1))
        return ad_fail(NULL, AD_ERR_INVALID,
                       "repose calibration: restitution interval [%g, %g]; must satisfy 0 < lo < hi <= 1",
                       cal->restitution_lo, cal->restitution_hi);
    evaluator e;
    memset(&e, 0, sizeof e);
    e.def = *def;
    e.cal = cal;
    e.out = out;
    if (cal->journal_path)
        AD_TRY(ad_journal_open(cal->journal_path, "repose-calibration", def_hash(def), &e.journal));
    if (cal->fit_restitution) {
        /* e at the def's μ_r and μ_s */
        e.sliding = 2;
        const double g_lo = angle_minus_target(cal->restitution_lo, &e);
        double g_hi = 0;
        if (e.st == AD_OK && !close_enough(&e))
            g_hi = angle_minus_target(cal->restitution_hi, &e);
        if (e.st == AD_OK && !close_enough(&e)) {
            if (g_lo * g_hi <= 0)
                brent(&e, cal->restitution_lo, cal->restitution_hi);
            else
                e.st = ad_fail(NULL, AD_ERR_INVALID,
                               "repose calibration: target %g deg is outside the range [%.2f, %.2f] deg reached by "
                               "restitution %g .. %g",
                               cal->target_deg, cal->target_deg + fmin(g_lo, g_hi), cal->target_deg + fmax(g_lo, g_hi),
                               cal->restitution_lo, cal->restitution_hi);
        }
        goto finish;
    }
    /* stage 1: μ_r at the def's μ_s */
    const double f_lo = angle_minus_target(cal->rolling_lo, &e);
    double f_hi = 0;
    if (e.st == AD_OK && !close_enough(&e))
        f_hi = angle_minus_target(cal->rolling_hi, &e);
    if (e.st == AD_OK && !close_enough(&e)) {
        if (f_lo * f_hi <= 0) {
            brent(&e, cal->rolling_lo, cal->rolling_hi);
        } else if (f_lo < 0 && cal->sliding_hi > 0) {
            /* stage 2: too flat even at rolling_hi: μ_s at μ_r = rolling_hi */
            e.def.contact.rolling_friction = cal->rolling_hi;
            e.sliding = 1;
            const double f_s = angle_minus_target(cal->sliding_hi, &e);
            if (e.st == AD_OK && !close_enough(&e)) {
                if (f_s >= 0)
                    brent(&e, def->contact.sliding_friction, cal->sliding_hi);
                else
                    e.st = ad_fail(NULL, AD_ERR_INVALID,
                                   "repose calibration: target %g deg is above the reachable range: %.2f deg at rolling "
                                   "friction %g and sliding friction %g; raise rolling_hi or sliding_hi",
                                   cal->target_deg, cal->target_deg + f_s, cal->rolling_hi, cal->sliding_hi);
            }
        } else {
            e.st = ad_fail(NULL, AD_ERR_INVALID,
                           "repose calibration: target %g deg is outside the reachable range [%.2f, %.2f] deg (rolling "
                           "friction %g .. %g at sliding friction %g); %s",
                           cal->target_deg, cal->target_deg + f_lo, cal->target_deg + f_hi, cal->rolling_lo,
                           cal->rolling_hi, def->contact.sliding_friction,
                           f_lo > 0 ? "lower sliding_friction or rolling_lo" : "raise rolling_hi or set sliding_hi");
        }
    }
finish:
    ad_journal_close(e.journal);
    out->rolling_friction = e.best_mur;
    out->sliding_friction = e.best_mus;
    out->restitution = e.best_e;
    out->stats = e.best;
    out->def = *def;
    out->def.contact.rolling_friction = e.best_mur;
    out->def.contact.sliding_friction = e.best_mus;
    out->def.contact.restitution = e.best_e;
    if (e.st == AD_OK && !close_enough(&e))
        e.st = ad_fail(NULL, AD_ERR_NOT_CONVERGED,
                       "repose calibration: closest angle %.3f deg (target %g +- %g) at rolling friction %.4g, sliding "
                       "friction %.4g after %d evaluations",
                       e.best.angle_deg, cal->target_deg, cal->tolerance_deg, e.best_mur, e.best_mus, out->evaluations);
    return e.st;
}
