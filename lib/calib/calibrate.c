/* Strength calibration: Brent root finding (GSL) on the bond strengths σ_c = τ_c so that
 * the uniaxial compression test gives a target UCS (domain.md §3.2, calibration loop 3).
 * With a journal, each finished run's UCS is journaled and a journaled σ_c is not run again
 * (the specimen is packed only when a run is needed). */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include <gsl/gsl_errno.h>
#include <gsl/gsl_roots.h>

#include "anchordem/calib.h"
#include "calib/calib_internal.h"
#include "common/error.h"
#include "study/journal.h"

typedef struct evaluator {
    ad_bed *packed;           /* packed on the first run (NULL until then) */
    ad_journal *journal;      /* may be NULL */
    int journaled;
    ad_ucs_def def;
    double target;
    int runs, max_runs;
    ad_status st;
    double best_sc, best_ucs; /* the run closest to the target */
    int n_cache;              /* runs are deterministic: GSL's re-evaluations are looked up */
    double cache_sc[64], cache_f[64];
} evaluator;

/* UCS(σ_c) − target; a failed run is recorded in st and returns a finite value (a
 * non-finite one would reach GSL's error handler). */
static double ucs_minus_target(double sc, void *p)
{
    evaluator *e = p;
    if (e->st != AD_OK)
        return 0;
    for (int k = 0; k < e->n_cache; k++)
        if (e->cache_sc[k] == sc)
            return e->cache_f[k];
    if (e->runs >= e->max_runs) {
        e->st = ad_fail(NULL, AD_ERR_NOT_CONVERGED, "ucs calibration: no convergence in max_runs = %d runs",
                        e->max_runs);
        return 0;
    }
    static const char *const names[1] = {"ucs_Pa"};
    char key[96], num[40];
    ad_journal_fmt(num, sizeof num, sc);
    snprintf(key, sizeof key, "ucs sigma_c=%s", num);
    double u;
    if (e->journal && ad_journal_get(e->journal, key, names, &u, 1)) {
        e->journaled++;
    } else {
        ad_ucs_def d = e->def;
        d.bond.critical_normal_stress_Pa = d.bond.critical_shear_stress_Pa = sc;
        if (!e->packed && (e->st = ad_ucs_pack(&e->def, &e->packed, NULL)) != AD_OK)
            return 0;
        ad_bed *b = NULL;
        ad_ucs_result r;
        e->st = ad_bed_clone(e->packed, &b);
        if (e->st == AD_OK)
            e->st = ad_ucs_load(b, &d, &r);
        if (e->st != AD_OK)
            return 0;
        u = r.ucs_Pa;
        ad_ucs_result_free(&r);
        if (e->journal && isfinite(u) && (e->st = ad_journal_put(e->journal, key, names, &u, 1)) != AD_OK)
            return 0;
    }
    e->runs++;
    if (!isfinite(u)) {
        e->st = ad_fail(NULL, AD_ERR_DIVERGED, "ucs calibration: UCS not finite at sigma_c = %g Pa", sc);
        return 0;
    }
    if (!(e->best_ucs > 0) || fabs(u - e->target) < fabs(e->best_ucs - e->target)) {
        e->best_sc = sc;
        e->best_ucs = u;
    }
    if (e->n_cache < 64) {
        e->cache_sc[e->n_cache] = sc;
        e->cache_f[e->n_cache++] = u - e->target;
    }
    return u - e->target;
}

/* What a run's UCS depends on besides σ_c = τ_c (the key): every field of the def but the
 * bond strengths, threads, progress and the journal. */
static uint64_t def_hash(const ad_ucs_def *d)
{
    ad_hash s = ad_hash_start("ucs-v1");
    ad_hash_double(&s, d->diameter_m);
    ad_hash_double(&s, d->height_m);
    ad_hash_radius(&s, &d->radius);
    ad_hash_double(&s, d->solid_fraction);
    ad_hash_int(&s, (long long)d->seed);
    ad_hash_int(&s, d->pack_growth_steps);
    ad_hash_int(&s, d->pack_relax_steps);
    ad_hash_double(&s, d->genesis_pressure_Pa);
    ad_hash_double(&s, d->genesis_lid_speed_m_s);
    ad_hash_int(&s, d->genesis_rest_steps);
    ad_hash_material(&s, &d->particle);
    ad_hash_material(&s, &d->platen);
    ad_hash_contact(&s, &d->contact);
    ad_hash_contact(&s, &d->platen_contact);
    ad_hash_int(&s, d->frictionless_platens);
    ad_bond_model_def b = d->bond;
    b.critical_normal_stress_Pa = b.critical_shear_stress_Pa = 0;
    ad_hash_bond(&s, &b);
    ad_hash_double(&s, d->platen_speed_m_s);
    ad_hash_double(&s, d->ramp_strain);
    ad_hash_double(&s, d->max_strain);
    ad_hash_double(&s, d->post_peak_fraction);
    ad_hash_double(&s, d->unload_at_strain);
    ad_hash_double(&s, d->gravity_m_s2);
    ad_hash_double(&s, d->sample_interval_s);
    ad_hash_double(&s, d->relax_max_time_s);
    ad_hash_double(&s, d->time_step_s);
    return s.h;
}

static void fill_out(const evaluator *e, ad_ucs_calibration *out)
{
    out->critical_stress_Pa = e->best_sc;
    out->ucs_Pa = e->best_ucs;
    out->runs = e->runs;
    out->journaled = e->journaled;
    out->def = e->def;
    out->def.bond.critical_normal_stress_Pa = out->def.bond.critical_shear_stress_Pa = e->best_sc;
}

static int close_enough(const evaluator *e, double tol) { return fabs(e->best_ucs - e->target) <= tol * e->target; }

ad_status ad_ucs_calibrate_strength(const ad_ucs_def *def, double target, double rel_tol, int max_runs,
                                    ad_ucs_calibration *out)
{
    if (!def || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_ucs_calibrate_strength: %s is NULL", def ? "out" : "def");
    memset(out, 0, sizeof *out);
    if (!(target > 0) || !isfinite(target))
        return ad_fail(NULL, AD_ERR_INVALID, "ucs calibration: target_ucs_Pa = %g Pa; must be > 0", target);
    if (!(rel_tol > 0 && rel_tol < 0.5))
        return ad_fail(NULL, AD_ERR_INVALID, "ucs calibration: rel_tol = %g; must be in (0, 0.5)", rel_tol);
    if (max_runs < 3 || max_runs > 64)
        return ad_fail(NULL, AD_ERR_INVALID, "ucs calibration: max_runs = %d; must be in 3..64", max_runs);
    AD_TRY(ad_ucs_check_def(def));
    evaluator e;
    memset(&e, 0, sizeof e);
    e.def = *def;
    e.def.progress = NULL;
    e.def.unload_at_strain = 0;
    if (e.def.genesis_pressure_Pa == 0)
        e.def.genesis_pressure_Pa = 0.005 * target;
    e.def.journal_path = NULL;
    e.target = target;
    e.max_runs = max_runs;
    if (def->journal_path)
        AD_TRY(ad_journal_open(def->journal_path, "ucs-calibration", def_hash(&e.def), &e.journal));

    /* bracket around the linear estimate σ_1 = σ_0 · target / UCS(σ_0) */
    const double s0 = def->bond.critical_normal_stress_Pa;
    double f0 = ucs_minus_target(s0, &e);
    double lo = NAN, hi = NAN;
    if (e.st == AD_OK && !close_enough(&e, rel_tol)) {
        const double s1 = s0 * target / (f0 + target);
        double a = s1 / 1.2, b = s1 * 1.2;
        /* the first run brackets one side when it lies beyond the estimate's window */
        double fa = ucs_minus_target(a, &e), fb = NAN;
        if (e.st == AD_OK && !close_enough(&e, rel_tol))
            fb = ucs_minus_target(b, &e);
        for (int k = 0; k < 4 && e.st == AD_OK && !close_enough(&e, rel_tol) && fa * fb > 0; k++) {
            if (fa > 0) { /* both too strong: move down */
                b = a;
                fb = fa;
                a /= 2;
                fa = ucs_minus_target(a, &e);
            } else {
                a = b;
                fa = fb;
                b *= 2;
                fb = ucs_minus_target(b, &e);
            }
        }
        if (e.st == AD_OK && !close_enough(&e, rel_tol)) {
            if (!(fa * fb <= 0))
                e.st = ad_fail(NULL, AD_ERR_NOT_CONVERGED,
                               "ucs calibration: no bracket for target %g Pa in sigma_c [%g, %g] Pa", target, a, b);
            lo = a;
            hi = b;
        }
    }
    if (e.st == AD_OK && !close_enough(&e, rel_tol)) {
        gsl_root_fsolver *s = gsl_root_fsolver_alloc(gsl_root_fsolver_brent);
        if (!s) {
            e.st = ad_fail(NULL, AD_ERR_NOMEM, "ucs calibration: no memory for the GSL solver");
        } else {
            gsl_function F = {ucs_minus_target, &e};
            /* set evaluates both ends again (cached; the bracket was checked above) */
            int gs = gsl_root_fsolver_set(s, &F, lo, hi);
            while (gs == GSL_SUCCESS && e.st == AD_OK && !close_enough(&e, rel_tol)) {
                gs = gsl_root_fsolver_iterate(s);
                if (gs == GSL_SUCCESS && e.st == AD_OK &&
                    gsl_root_test_interval(gsl_root_fsolver_x_lower(s), gsl_root_fsolver_x_upper(s), 0,
                                           1e-4) == GSL_SUCCESS)
                    break;
            }
            if (gs != GSL_SUCCESS && e.st == AD_OK)
                e.st = ad_fail(NULL, AD_ERR_NUMERIC, "ucs calibration: GSL Brent solver: %s", gsl_strerror(gs));
            gsl_root_fsolver_free(s);
        }
    }
    ad_bed_destroy(e.packed);
    ad_journal_close(e.journal);
    fill_out(&e, out);
    out->def.journal_path = def->journal_path;
    if (e.st == AD_OK && !close_enough(&e, rel_tol))
        e.st = ad_fail(NULL, AD_ERR_NOT_CONVERGED,
                       "ucs calibration: closest UCS %g Pa for target %g Pa (rel_tol %g) after %d runs", e.best_ucs,
                       target, rel_tol, e.runs);
    return e.st;
}
