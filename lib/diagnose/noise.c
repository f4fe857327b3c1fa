/* Noise and correlation of a series: difference-based σ and AR(1) ρ, the lag-1
 * autocorrelation, the Ljung–Box test and AR(1) whitening (docs/diagnosis.md §2). */
#include <math.h>
#include <stdlib.h>

#include <gsl/gsl_cdf.h>
#include <gsl/gsl_sort.h>
#include <gsl/gsl_statistics_double.h>

#include "diagnose/diagnose_internal.h"

/* Mean square of the lag-h second differences y[t−h] − 2y[t] + y[t+h], leaving out those
 * beyond 5 robust sd (1.4826·MAD), which a snap or a kink of the signal makes. */
static ad_status second_diff_ms(const double *y, size_t n, size_t h, double *ms)
{
    const size_t m = n - 2 * h;
    double *s = malloc(m * sizeof *s), *a = malloc(m * sizeof *a);
    if (!s || !a) {
        free(s);
        free(a);
        return ad_fail(NULL, AD_ERR_NOMEM, "noise: out of memory for %zu differences", m);
    }
    for (size_t i = 0; i < m; i++) {
        s[i] = y[i] - 2.0 * y[i + h] + y[i + 2 * h];
        a[i] = fabs(s[i]);
    }
    gsl_sort(a, 1, m);
    const double mad = 1.4826 * gsl_stats_median_from_sorted_data(a, 1, m);
    double sum = 0;
    size_t k = 0;
    for (size_t i = 0; i < m; i++)
        if (mad == 0.0 || fabs(s[i]) <= 5.0 * mad) {
            sum += s[i] * s[i];
            k++;
        }
    free(s);
    free(a);
    *ms = k ? sum / k : 0.0;
    return AD_OK;
}

/* E s_h² / σ² for AR(1) noise: 6 − 8ρ^h + 2ρ^{2h}. */
static double diff_factor(double rho, int h)
{
    const double r = h == 1 ? rho : rho * rho;
    return 6.0 - 8.0 * r + 2.0 * r * r;
}

ad_status ad_noise_estimate(const double *y, size_t n, double *sigma, double *rho)
{
    if (!y || !sigma)
        return ad_fail(NULL, AD_ERR_NULL, "ad_noise_estimate: %s is NULL", !y ? "y" : "sigma");
    if (n < 8)
        return ad_fail(NULL, AD_ERR_INVALID, "ad_noise_estimate: n = %zu; must be >= 8", n);
    for (size_t i = 0; i < n; i++)
        if (!isfinite(y[i]))
            return ad_fail(NULL, AD_ERR_INVALID, "ad_noise_estimate: y[%zu] = %g; must be finite", i, y[i]);
    double v1, v2;
    AD_TRY(second_diff_ms(y, n, 1, &v1));
    AD_TRY(second_diff_ms(y, n, 2, &v2));
    /* the ratio v2/v1 = (1+ρ)(3−ρ²)/(3−ρ) rises from 1 at ρ = 0; solve by bisection */
    double r = 0.0;
    const double ratio = v1 > 0 ? v2 / v1 : 1.0;
    if (ratio > 1.0) {
        double lo = 0.0, hi = 0.95;
        if (ratio >= diff_factor(hi, 2) / diff_factor(hi, 1))
            lo = hi;
        else
            for (int it = 0; it < 60; it++) {
                const double mid = 0.5 * (lo + hi);
                if (diff_factor(mid, 2) / diff_factor(mid, 1) < ratio)
                    lo = mid;
                else
                    hi = mid;
            }
        r = lo;
    }
    *sigma = sqrt(v1 / diff_factor(r, 1));
    if (rho)
        *rho = r;
    return AD_OK;
}

ad_status ad_ar1_estimate(const double *r, size_t n, double *rho)
{
    if (!r || !rho)
        return ad_fail(NULL, AD_ERR_NULL, "ad_ar1_estimate: %s is NULL", !r ? "r" : "rho");
    if (n < 3)
        return ad_fail(NULL, AD_ERR_INVALID, "ad_ar1_estimate: n = %zu; must be >= 3", n);
    *rho = gsl_stats_lag1_autocorrelation(r, 1, n);
    if (!isfinite(*rho))
        *rho = 0.0;
    return AD_OK;
}

ad_status ad_ljung_box(const double *r, size_t n, int h, double *q, double *p)
{
    if (!r || !q || !p)
        return ad_fail(NULL, AD_ERR_NULL, "ad_ljung_box: NULL argument");
    if (h < 1 || (size_t)h >= n / 2)
        return ad_fail(NULL, AD_ERR_INVALID, "ad_ljung_box: h = %d; must be in 1..%zu (n = %zu)", h,
                       n / 2 > 0 ? n / 2 - 1 : 0, n);
    const double mean = gsl_stats_mean(r, 1, n);
    double c0 = 0;
    for (size_t i = 0; i < n; i++)
        c0 += (r[i] - mean) * (r[i] - mean);
    double sum = 0;
    for (int k = 1; k <= h && c0 > 0; k++) {
        double ck = 0;
        for (size_t i = (size_t)k; i < n; i++)
            ck += (r[i] - mean) * (r[i - k] - mean);
        const double rk = ck / c0;
        sum += rk * rk / (double)(n - (size_t)k);
    }
    *q = (double)n * (n + 2.0) * sum;
    *p = gsl_cdf_chisq_Q(*q, h);
    return AD_OK;
}

void dg_whiten(const double *r, size_t n, double sigma, double rho, double *e)
{
    /* the AR(1) innovations r_i − ρ r_{i−1} have variance σ²(1 − ρ²); the first point σ² */
    const double si = sigma * sqrt(1.0 - rho * rho);
    e[0] = r[0] / sigma;
    for (size_t i = 1; i < n; i++)
        e[i] = (r[i] - rho * r[i - 1]) / si;
}
