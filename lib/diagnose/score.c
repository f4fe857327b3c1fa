/* Scoring a proof run (mismatch.md C5): confusion matrix of truth against verdict, the
 * null false-positive rate with its Clopper–Pearson interval, attribution, parameter error
 * and CI coverage. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_cdf.h>
#include <gsl/gsl_sort.h>
#include <gsl/gsl_statistics_double.h>

#include "diagnose/diagnose_internal.h"

struct ad_score {
    ad_score_result r;
    size_t attr_ok, null_fp, misattr, in_cat, ooc_flag, covered;
    double *err;
    size_t n_err, cap_err;
};

ad_status ad_score_create(ad_score **out)
{
    if (!out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_score_create: out is NULL");
    *out = calloc(1, sizeof **out);
    return *out ? AD_OK : ad_fail(NULL, AD_ERR_NOMEM, "ad_score_create: out of memory");
}

void ad_score_destroy(ad_score *s)
{
    if (!s)
        return;
    free(s->err);
    free(s);
}

static int truth_row(int truth)
{
    return truth == AD_EFFECT_NONE ? 0 : truth == AD_EFFECT_OUT_OF_CATALOGUE ? AD_EFFECT_COUNT + 1 : truth + 1;
}

static int verdict_col(ad_verdict v, int effect)
{
    switch (v) {
    case AD_VERDICT_NO_MISMATCH:
        return 0;
    case AD_VERDICT_EXPLAINED:
        return effect >= 0 && effect < AD_EFFECT_COUNT ? effect + 1 : AD_EFFECT_COUNT + 3;
    case AD_VERDICT_AMBIGUOUS:
        return AD_EFFECT_COUNT + 1;
    default:
        return AD_EFFECT_COUNT + 2;
    }
}

ad_status ad_score_add(ad_score *s, int truth, double strength, ad_verdict verdict, int effect,
                       int n_params, const double *true_params, const double *null_params,
                       const double *est, const double *ci_lo, const double *ci_hi)
{
    if (!s)
        return ad_fail(NULL, AD_ERR_NULL, "ad_score_add: s is NULL");
    if (!(truth == AD_EFFECT_NONE || truth == AD_EFFECT_OUT_OF_CATALOGUE || (truth >= 0 && truth < AD_EFFECT_COUNT)))
        return ad_fail(NULL, AD_ERR_INVALID, "ad_score_add: truth = %d; must be an ad_effect, AD_EFFECT_NONE "
                       "or AD_EFFECT_OUT_OF_CATALOGUE", truth);
    if ((int)verdict < 0 || verdict > AD_VERDICT_UNEXPLAINED)
        return ad_fail(NULL, AD_ERR_INVALID, "ad_score_add: verdict = %d; must be in 0..3", (int)verdict);
    if (n_params < 0 || n_params > AD_EFFECT_MAX_PARAMS ||
        (n_params > 0 && (!true_params || !null_params || !est || !ci_lo || !ci_hi)))
        return ad_fail(NULL, AD_ERR_INVALID, "ad_score_add: n_params = %d (0..%d) with its five arrays",
                       n_params, AD_EFFECT_MAX_PARAMS);
    s->r.cases++;
    s->r.confusion[truth_row(truth)][verdict_col(verdict, effect)]++;
    const int named = verdict == AD_VERDICT_EXPLAINED || verdict == AD_VERDICT_AMBIGUOUS;
    if (truth == AD_EFFECT_NONE) {
        s->r.null_cases++;
        s->null_fp += named;
    } else if (truth == AD_EFFECT_OUT_OF_CATALOGUE) {
        s->r.out_of_catalogue_cases++;
        s->ooc_flag += verdict == AD_VERDICT_UNEXPLAINED || verdict == AD_VERDICT_AMBIGUOUS;
    } else {
        s->in_cat++;
        const int right = verdict == AD_VERDICT_EXPLAINED && effect == truth;
        s->misattr += verdict == AD_VERDICT_EXPLAINED && effect != truth;
        if (strength >= 2.0) {
            s->r.attribution_cases++;
            s->attr_ok += right;
        }
        for (int k = 0; right && k < n_params; k++) {
            const double w = fabs(true_params[k] - null_params[k]);
            if (!(w > 0))
                continue;
            if (s->n_err == s->cap_err) {
                size_t cap = s->cap_err ? 2 * s->cap_err : 64;
                double *p = realloc(s->err, cap * sizeof *p);
                if (!p)
                    return ad_fail(NULL, AD_ERR_NOMEM, "ad_score_add: out of memory");
                s->err = p;
                s->cap_err = cap;
            }
            s->err[s->n_err++] = 100.0 * fabs(est[k] - true_params[k]) / w;
            s->covered += ci_lo[k] <= true_params[k] && true_params[k] <= ci_hi[k];
        }
    }
    return AD_OK;
}

static double pct(size_t a, size_t n) { return n ? 100.0 * (double)a / (double)n : NAN; }

ad_status ad_score_result_get(const ad_score *s, ad_score_result *out)
{
    if (!s || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_score_result_get: NULL argument");
    *out = s->r;
    out->attribution_at_2x_floor_pct = pct(s->attr_ok, s->r.attribution_cases);
    out->misattribution_pct = pct(s->misattr, s->in_cat);
    out->out_of_catalogue_flagged_pct = pct(s->ooc_flag, s->r.out_of_catalogue_cases);
    const size_t n = s->r.null_cases, x = s->null_fp;
    out->null_false_positive_pct = pct(x, n);
    /* Clopper–Pearson: the exact binomial interval from Beta quantiles */
    out->null_fp_ci_lo_pct = !n ? NAN : x == 0 ? 0.0 : 100.0 * gsl_cdf_beta_Pinv(0.025, (double)x, (double)(n - x + 1));
    out->null_fp_ci_hi_pct = !n ? NAN : x == n ? 100.0 : 100.0 * gsl_cdf_beta_Pinv(0.975, (double)(x + 1), (double)(n - x));
    out->param_cases = s->n_err;
    out->ci_coverage_pct = pct(s->covered, s->n_err);
    out->median_param_error_pct = NAN;
    if (s->n_err) {
        double *tmp = malloc(s->n_err * sizeof *tmp);
        if (!tmp)
            return ad_fail(NULL, AD_ERR_NOMEM, "ad_score_result_get: out of memory");
        memcpy(tmp, s->err, s->n_err * sizeof *tmp);
        gsl_sort(tmp, 1, s->n_err);
        out->median_param_error_pct = gsl_stats_median_from_sorted_data(tmp, 1, s->n_err);
        free(tmp);
    }
    return AD_OK;
}

ad_status ad_score_format(const ad_score *s, char *buf, size_t cap)
{
    if (!s || !buf)
        return ad_fail(NULL, AD_ERR_NULL, "ad_score_format: NULL argument");
    ad_score_result r;
    AD_TRY(ad_score_result_get(s, &r));
    const int w = snprintf(buf, cap,
                           "cases: %zu\n"
                           "attribution_at_2x_floor_pct: %.4g\n"
                           "null_false_positive_pct: %.4g\n"
                           "null_false_positive_ci95_pct: %.4g %.4g\n"
                           "out_of_catalogue_flagged_pct: %.4g\n"
                           "misattribution_pct: %.4g\n"
                           "median_param_error_pct: %.4g\n"
                           "ci_coverage_pct: %.4g\n",
                           r.cases, r.attribution_at_2x_floor_pct, r.null_false_positive_pct,
                           r.null_fp_ci_lo_pct, r.null_fp_ci_hi_pct, r.out_of_catalogue_flagged_pct,
                           r.misattribution_pct, r.median_param_error_pct, r.ci_coverage_pct);
    if (w < 0 || (size_t)w >= cap)
        return ad_fail(NULL, AD_ERR_CAPACITY, "ad_score_format: needs %d bytes; cap = %zu", w + 1, cap);
    return AD_OK;
}
