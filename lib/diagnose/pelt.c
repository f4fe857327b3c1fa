/* PELT: optimal penalised segmentation (Killick, Fearnhead & Eckley, JASA 107, 2012).
 * F(t) = min over τ of F(τ) + C(y[τ..t)) + β, with the candidates τ pruned when
 * F(τ) + C(y[τ..t)) > F(t) (valid with K = 0 for these Gaussian costs, which are additive
 * under splitting: C(a,c) >= C(a,b) + C(b,c)). */
#include <math.h>
#include <stdlib.h>

#include "diagnose/diagnose_internal.h"

typedef struct sums {
    const double *s, *ss, *sx, *sxy; /* cumulative Σy, Σy², Σi·y (x = i) */
    int slope;
    double inv_var;
} sums;

/* Cost of y[a..b): SSE about the segment's mean (or its least-squares line) / σ². */
static double cost(const sums *c, size_t a, size_t b)
{
    const double m = (double)(b - a);
    const double sy = c->s[b] - c->s[a], syy = c->ss[b] - c->ss[a];
    double sse = syy - sy * sy / m;
    if (c->slope) {
        /* Σx and Σx² of x = a..b−1 in closed form */
        const double sx = 0.5 * ((double)b * (b - 1.0) - (double)a * (a - 1.0));
        const double sxx = ((double)b * (b - 1.0) * (2.0 * b - 1.0) - (double)a * (a - 1.0) * (2.0 * a - 1.0)) / 6.0;
        const double sxy = c->sxy[b] - c->sxy[a];
        const double cxx = sxx - sx * sx / m, cxy = sxy - sx * sy / m;
        if (cxx > 0)
            sse -= cxy * cxy / cxx;
    }
    return (sse > 0 ? sse : 0.0) * c->inv_var;
}

ad_status ad_pelt(const double *y, size_t n, double sigma, ad_pelt_cost cost_kind, double penalty,
                  size_t min_len, size_t *cp, size_t cap, size_t *n_cp)
{
    if (!y || !n_cp || (!cp && cap > 0))
        return ad_fail(NULL, AD_ERR_NULL, "ad_pelt: %s is NULL", !y ? "y" : !n_cp ? "n_cp" : "cp");
    *n_cp = 0;
    if (!(sigma > 0) || !isfinite(sigma))
        return ad_fail(NULL, AD_ERR_INVALID, "ad_pelt: sigma = %g; must be > 0 and finite", sigma);
    if (cost_kind != AD_PELT_MEAN && cost_kind != AD_PELT_MEAN_SLOPE)
        return ad_fail(NULL, AD_ERR_INVALID, "ad_pelt: cost = %d; must be AD_PELT_MEAN (0) or "
                       "AD_PELT_MEAN_SLOPE (1)", (int)cost_kind);
    const size_t min_seg = cost_kind == AD_PELT_MEAN_SLOPE ? 2 : 1;
    if (min_len < min_seg || 2 * min_len > n)
        return ad_fail(NULL, AD_ERR_INVALID, "ad_pelt: min_len = %zu; must be in %zu..n/2 = %zu",
                       min_len, min_seg, n / 2);
    const double q = cost_kind == AD_PELT_MEAN_SLOPE ? 2.0 : 1.0;
    const double beta = penalty > 0 ? penalty : (q + 1.0) * log((double)n); /* BIC */
    double *buf = malloc((4 * (n + 1)) * sizeof *buf);
    double *F = malloc((n + 1) * sizeof *F);
    size_t *last = malloc((n + 1) * sizeof *last), *R = malloc((n + 1) * sizeof *R);
    if (!buf || !F || !last || !R) {
        free(buf);
        free(F);
        free(last);
        free(R);
        return ad_fail(NULL, AD_ERR_NOMEM, "ad_pelt: out of memory for n = %zu", n);
    }
    double *s = buf, *ss = buf + (n + 1), *sxy = buf + 2 * (n + 1);
    s[0] = ss[0] = sxy[0] = 0;
    for (size_t i = 0; i < n; i++) {
        s[i + 1] = s[i] + y[i];
        ss[i + 1] = ss[i] + y[i] * y[i];
        sxy[i + 1] = sxy[i] + (double)i * y[i];
    }
    const sums c = {s, ss, NULL, sxy, cost_kind == AD_PELT_MEAN_SLOPE, 1.0 / (sigma * sigma)};
    F[0] = -beta;
    for (size_t t = 1; t <= n; t++)
        F[t] = INFINITY;
    size_t nr = 1;
    R[0] = 0;
    for (size_t t = min_len; t <= n; t++) {
        if (t >= 2 * min_len)
            R[nr++] = t - min_len; /* becomes a candidate once a segment after it fits */
        double best = INFINITY;
        size_t arg = 0;
        for (size_t k = 0; k < nr; k++) {
            const double v = F[R[k]] + cost(&c, R[k], t) + beta;
            if (v < best) {
                best = v;
                arg = R[k];
            }
        }
        F[t] = best;
        last[t] = arg;
        size_t keep = 0;
        for (size_t k = 0; k < nr; k++)
            if (F[R[k]] + cost(&c, R[k], t) <= F[t])
                R[keep++] = R[k];
        nr = keep;
    }
    /* back-track the change points, then reverse into ascending order */
    size_t count = 0;
    for (size_t t = last[n]; t > 0; t = last[t])
        count++;
    *n_cp = count;
    ad_status st = AD_OK;
    if (count > cap)
        st = ad_fail(NULL, AD_ERR_CAPACITY, "ad_pelt: %zu change points; cap = %zu", count, cap);
    else {
        size_t k = count;
        for (size_t t = last[n]; t > 0; t = last[t])
            cp[--k] = t;
    }
    free(buf);
    free(F);
    free(last);
    free(R);
    return st;
}
