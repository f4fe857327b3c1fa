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

/* ---- the emulator's realisation error (docs/diagnosis.md §2) ----
 *
 * A DEM lab at bond strength θ ≠ 1 is another trajectory (bonds break in another order),
 * which the strength emulator, interpolating the bank's runs at other θ, does not reproduce.
 * The error is measured on the bank itself by leave-one-out, the cross-validation estimate of
 * an interpolator's error (Stone, JRSS B 36, 1974; for kriging Dubrule, Math. Geol. 15,
 * 1983): each interior node j (with the rig's bank of one run on each side of 1, the
 * baseline) is predicted from the other nodes through the same interpolation the fit uses
 * (dg_emulator_loo), e_j(t) = run_j(t) − prediction_j(t) on the grid. Interpolating a
 * function smooth in θ between nodes a < b errs by ½ f_θθ (θ − a)(b − θ) (the remainder of
 * linear interpolation), so one leave-one-out, whose neighbours lie h− below and h+ above,
 * scales to any θ: |e(θ, t)| = |e_j(t)| β(θ)/β_j, β(θ) = |(θ − a)(θ − b)| with [a, b] the nodes
 * bracketing θ (the end segment outside the bank), β_j = h− h+. Pooled over the interior
 * nodes and smoothed in time, the term's variance at grid time t_i and strength s is
 *     a_i²(s) = β(s)² · box_W[ mean_j e_j(t_i)² / β_j² ],
 * a box of half-width W = max(n/20, 2L) points (L = −1/ln ρ_e, the error's correlation
 * length; a lab breaks a little earlier or later than the node), and the term is a unit AR(1)
 * scaled by a_i, of coefficient ρ_e = the mean over j of the lag-1 autocorrelation of e_j
 * (in [0, 0.99]): smooth and correlated, not white. At a node (s = 1: the lab is the model's
 * twin) it vanishes. The amplitude may be scaled (def.emulator_noise_scale) by its ratio to
 * the error a held-out run shows (ad_diagnosis_null_excess), and the two anchor channels may
 * share one term (def.emulator_noise_pool_anchors). Why this law and not a Brownian one
 * (variance ∝ distance from the node): in the DEM proof a null lab at θ = 0.990 left 0.16 N
 * beyond the sensor's noise and one at θ = 1.067 several newtons, a growth much faster than
 * the square root of the distance. */
#define EMU_RHO_MAX 0.99

/* In-place box mean of y[0..n) over i ± w (clamped at the ends); cum has n + 1 places. */
static void box_mean(double *y, size_t n, size_t w, double *cum)
{
    cum[0] = 0;
    for (size_t i = 0; i < n; i++)
        cum[i + 1] = cum[i] + y[i];
    for (size_t i = 0; i < n; i++) {
        const size_t a = i > w ? i - w : 0, b = i + w + 1 < n ? i + w + 1 : n;
        y[i] = (cum[b] - cum[a]) / (double)(b - a);
    }
}

ad_status dg_emu_noise_setup(dg_cond *c, double scale, int pool_anchors)
{
    c->emu_on = 0;
    c->emu_scale = scale;
    if (!c->emu_s)
        return AD_OK;
    const double *p;
    const int k = dg_emulator_nodes(c->emu_s, &p);
    if (k < 3)
        return AD_OK; /* no node with a neighbour on each side */
    const size_t n = c->n;
    int has[DG_NCH];
    for (int ch = 0; ch < DG_NCH; ch++)
        has[ch] = c->has[ch];
    dg_trace err;
    ad_status st = dg_trace_alloc(&err, DG_EMU_MAX_POINTS, has);
    if (st != AD_OK)
        return st;
    double *eg = malloc(n * sizeof *eg), *cum = malloc((n + 1) * sizeof *cum);
    int bad = !eg || !cum;
    for (int ch = 0; ch < DG_NCH && !bad; ch++) {
        if (!c->has[ch])
            continue;
        double **arrs[5] = {&c->emu_c[ch], &c->emu_a[ch], &c->kf_ku[ch], &c->kf_kz[ch], &c->kf_is[ch]};
        for (int q = 0; q < 5 && !bad; q++)
            bad = !*arrs[q] && !(*arrs[q] = malloc(n * sizeof(double)));
        if (!bad)
            for (size_t i = 0; i < n; i++)
                c->emu_c[ch][i] = 0.0;
    }
    if (bad)
        st = ad_fail(NULL, AD_ERR_NOMEM, "diagnosis: out of memory for the emulator's error of %s", c->name);
    double ms[DG_NCH] = {0}, rho[DG_NCH] = {0};
    const double share = 1.0 / (double)(k - 2);
    for (int j = 1; st == AD_OK && j <= k - 2; j++) {
        st = dg_emulator_loo(c->emu_s, j, &err);
        const double bj = (p[j] - p[j - 1]) * (p[j + 1] - p[j]);
        for (int ch = 0; st == AD_OK && ch < DG_NCH; ch++) {
            if (!c->has[ch])
                continue;
            size_t hint = 0;
            for (size_t i = 0; i < n; i++) {
                eg[i] = dg_interp_at(err.t, err.ch[ch], err.n, c->tg[i], &hint);
                c->emu_c[ch][i] += share * eg[i] * eg[i] / (bj * bj);
                ms[ch] += share * eg[i] * eg[i] / (double)n;
            }
            const double r = gsl_stats_lag1_autocorrelation(eg, 1, n);
            rho[ch] += share * (isfinite(r) ? r : 0.0);
        }
    }
    /* the anchors exchangeable: which of the two lets go first, and when, is itself a
       realisation, so one leave-one-out seeing the event on anchor 1 and not on anchor 2
       says as much about anchor 2 (the proof's null at θ = 0.941: −26 N on anchor 2, whose
       own leave-one-out was 2.2 N against anchor 1's 32 N) */
    if (st == AD_OK && pool_anchors && c->has[DG_A1] && c->has[DG_A2]) {
        for (size_t i = 0; i < n; i++)
            c->emu_c[DG_A1][i] = c->emu_c[DG_A2][i] = 0.5 * (c->emu_c[DG_A1][i] + c->emu_c[DG_A2][i]);
        ms[DG_A1] = ms[DG_A2] = 0.5 * (ms[DG_A1] + ms[DG_A2]);
        rho[DG_A1] = rho[DG_A2] = 0.5 * (rho[DG_A1] + rho[DG_A2]);
    }
    for (int ch = 0; st == AD_OK && ch < DG_NCH; ch++) {
        if (!c->has[ch])
            continue;
        const double r = fmin(EMU_RHO_MAX, fmax(0.0, rho[ch]));
        c->emu_rho[ch] = r;
        c->emu_loo_rms[ch] = sqrt(ms[ch]);
        const double len = r > 0 ? -1.0 / log(r) : 0.0;
        size_t w = n / 20 > (size_t)(2.0 * len) ? n / 20 : (size_t)(2.0 * len);
        w = w > n / 4 ? n / 4 : w;
        box_mean(c->emu_c[ch], n, w, cum);
    }
    dg_trace_free(&err);
    free(eg);
    free(cum);
    if (st != AD_OK)
        return st;
    c->emu_on = 1;
    dg_emu_noise_at(c, 1.0);
    return AD_OK;
}

void dg_emu_noise_at(dg_cond *c, double s)
{
    if (!c->emu_on)
        return;
    if (!isfinite(s))
        s = 1.0; /* a failed fit: the node */
    const double *p;
    const int k = dg_emulator_nodes(c->emu_s, &p);
    int q = 0;
    while (q < k - 2 && s > p[q + 1])
        q++;
    const double beta = c->emu_scale * fabs((s - p[q]) * (s - p[q + 1]));
    for (int ch = 0; ch < DG_NCH; ch++)
        if (c->has[ch])
            for (size_t i = 0; i < c->n; i++)
                c->emu_a[ch][i] = beta * sqrt(c->emu_c[ch][i]);
    c->emu_s_at = s;
    dg_noise_prepare(c);
}

void dg_noise_prepare(dg_cond *c)
{
    if (!c->emu_on)
        return;
    /* state (u, z): u the AR(1) noise (σ, ρ), z the unit AR(1) (ρ_e) of the emulator's error;
       the residual r_i = u_i + a_i z_i is observed exactly. The gains do not depend on the
       data, so they are computed once (Kalman 1960; the innovations ν_i/√S_i are the
       whitened residual and Σ ν²/S is −2 ln L up to a constant) */
    for (int ch = 0; ch < DG_NCH; ch++) {
        if (!c->has[ch])
            continue;
        const double sg = c->sigma[ch], r = c->rho[ch], re = c->emu_rho[ch];
        double puu = sg * sg, puz = 0.0, pzz = 1.0;
        for (size_t i = 0; i < c->n; i++) {
            const double a = c->emu_a[ch][i];
            const double S = fmax(puu + 2.0 * a * puz + a * a * pzz, 1e-300);
            const double ku = (puu + a * puz) / S, kz = (puz + a * pzz) / S;
            c->kf_ku[ch][i] = ku;
            c->kf_kz[ch][i] = kz;
            c->kf_is[ch][i] = 1.0 / sqrt(S);
            double uu = fmax(puu - ku * ku * S, 0.0), zz = fmax(pzz - kz * kz * S, 0.0), uz = puz - ku * kz * S;
            const double lim = sqrt(uu * zz);
            uz = uz > lim ? lim : uz < -lim ? -lim : uz;
            puu = r * r * uu + sg * sg * (1.0 - r * r);
            puz = r * re * uz;
            pzz = re * re * zz + (1.0 - re * re);
        }
    }
}

double dg_noise_var(const dg_cond *c, int ch, size_t i)
{
    const double a = c->emu_on ? c->emu_a[ch][i] : 0.0;
    return c->sigma[ch] * c->sigma[ch] + a * a;
}

double dg_noise_lrv(const dg_cond *c, int ch, size_t i)
{
    const double r = c->rho[ch], a = c->emu_on ? c->emu_a[ch][i] : 0.0, re = c->emu_on ? c->emu_rho[ch] : 0.0;
    return c->sigma[ch] * c->sigma[ch] * (1 + r) / (1 - r) + a * a * (1 + re) / (1 - re);
}
