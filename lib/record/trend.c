/* The trend of a comparison error across test conditions: a least-squares line and a t test
 * of its slope. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_cdf.h>
#include <gsl/gsl_fit.h>

#include "record/recording_internal.h"

double ad_compare_metric_value(const ad_compare_result *r, ad_compare_metric metric)
{
    if (!r)
        return NAN;
    switch (metric) {
    case AD_METRIC_PEAK_ERROR: return r->peak_error;
    case AD_METRIC_PEAK_ERROR_PCT: return r->peak_error_pct;
    case AD_METRIC_RMS_RESIDUAL: return r->rms_residual;
    case AD_METRIC_RMS_RESIDUAL_PCT: return r->rms_residual_pct;
    case AD_METRIC_STIFFNESS_ERROR: return r->stiffness_error;
    case AD_METRIC_STIFFNESS_ERROR_PCT: return r->stiffness_error_pct;
    case AD_METRIC_AT_PEAK_ERROR: return r->at_peak_error;
    case AD_METRIC_AT_PEAK_ERROR_PCT: return r->at_peak_error_pct;
    case AD_METRIC_DELAY: return r->delay_s;
    }
    return NAN;
}

ad_status ad_trend_fit(const double *x, const double *y, size_t n, double alpha, ad_trend *out)
{
    if (out)
        memset(out, 0, sizeof *out);
    if (!x || !y || !out)
        return ad_fail(NULL, AD_ERR_NULL, "trend: %s is NULL",
                       !x ? "condition" : !y ? "error" : "out");
    if (n < 3)
        return ad_fail(NULL, AD_ERR_INVALID,
                       "trend: n = %zu tests; must be >= 3 (a slope and its standard error)", n);
    if (!(alpha > 0.0 && alpha < 1.0))
        return ad_fail(NULL, AD_ERR_INVALID, "trend: alpha = %g; must be in (0, 1)", alpha);
    for (size_t i = 0; i < n; i++)
        if (!isfinite(x[i]) || !isfinite(y[i]))
            return ad_fail(NULL, AD_ERR_INVALID,
                           "trend: test %zu: condition = %g, error = %g; both must be finite", i,
                           x[i], y[i]);
    int distinct = 0;
    for (size_t i = 1; i < n && !distinct; i++)
        distinct = x[i] != x[0];
    if (!distinct)
        return ad_fail(NULL, AD_ERR_INVALID,
                       "trend: every condition equals %g; a trend needs >= 2 distinct values",
                       x[0]);
    double c0, c1, cov00, cov01, cov11, sumsq;
    int gs = gsl_fit_linear(x, 1, y, 1, n, &c0, &c1, &cov00, &cov01, &cov11, &sumsq);
    if (gs != 0 || !isfinite(c0) || !isfinite(c1) || !(cov11 >= 0.0))
        return ad_fail(NULL, AD_ERR_NUMERIC, "trend: the line fit failed (gsl %d)", gs);
    ad_trend t;
    t.n = n;
    t.slope = c1;
    t.intercept = c0;
    t.slope_stderr = sqrt(cov11);
    if (t.slope_stderr > 0.0) {
        t.t_statistic = c1 / t.slope_stderr;
        /* two-sided p of Student's t with n − 2 degrees of freedom */
        t.p_value = 2.0 * gsl_cdf_tdist_Q(fabs(t.t_statistic), (double)(n - 2));
    } else if (c1 != 0.0) { /* the points lie exactly on a sloped line */
        t.t_statistic = copysign(INFINITY, c1);
        t.p_value = 0.0;
    } else {
        t.t_statistic = 0.0;
        t.p_value = 1.0;
    }
    t.significant = t.p_value < alpha;
    *out = t;
    return AD_OK;
}

ad_status ad_compare_trend(const ad_compare_result *results, const double *condition,
                           size_t n, ad_compare_metric metric, double alpha, ad_trend *out)
{
    if (out)
        memset(out, 0, sizeof *out);
    if (!results || !condition || !out)
        return ad_fail(NULL, AD_ERR_NULL, "trend: %s is NULL",
                       !results ? "results" : !condition ? "condition" : "out");
    if (metric < AD_METRIC_PEAK_ERROR || metric > AD_METRIC_DELAY)
        return ad_fail(NULL, AD_ERR_INVALID, "trend: metric = %d; not an ad_compare_metric",
                       (int)metric);
    if (n < 3)
        return ad_fail(NULL, AD_ERR_INVALID,
                       "trend: n = %zu tests; must be >= 3 (a slope and its standard error)", n);
    double *y = malloc(n * sizeof *y);
    if (!y)
        return ad_fail(NULL, AD_ERR_NOMEM, "trend: out of memory");
    for (size_t i = 0; i < n; i++)
        y[i] = ad_compare_metric_value(&results[i], metric);
    ad_status st = ad_trend_fit(condition, y, n, alpha, out);
    free(y);
    return st;
}
