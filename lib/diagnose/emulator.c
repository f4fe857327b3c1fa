/* Emulator of an R effect (mismatch.md B5): a bank of DEM runs at parameter values p_k is
 * resampled on a grid of normalised time, τ = t/t_peak before each run's force peak and
 * τ = 1 + (t − t_peak)/(t_end − t_peak) after it (so that peaks line up and every run covers
 * [0, 2]); the curve at p is interpolated in p at each τ (gsl_interp_steffen, monotone and
 * without overshoot, with >= 3 values; linear with 2), and so are t_peak and t_end. Beyond
 * the bank's values the end segment is extended linearly. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_interp.h>

#include "diagnose/diagnose_internal.h"



struct dg_emulator {
    int effect, k;
    int plain;          /* 1: interpolated at each time itself (tau = t), no peak alignment */
    double plain_dt;    /* its time step */
    int has[DG_NCH];
    size_t m;
    double *p;          /* k node values, ascending */
    double *tau;        /* m normalised times */
    double *tpk;        /* k peak times (from each run's start) */
    double *tend;       /* k durations */
    double *col[DG_NCH]; /* m × k: column i holds the k node values at tau[i] */
    gsl_interp **interp; /* DG_NCH × m + 2, NULL where a channel is absent; then tpk, tend */
};

static const char *emu_name(int effect)
{
    return effect == DG_EMU_STRENGTH ? "strength" : ad_effect_name(effect);
}

/* The coordinate the nodes are interpolated in: the parameter itself, but for the rope its
 * compliance relative to the model's, 1/f (the rope's stretch F/(f k_r) enters the time to
 * every state linearly in it: the transform's t' = t + (F/k'_r − F/k_r)/v). Its own inverse. */
static double emu_coord(int effect, double p)
{
    return effect == AD_EFFECT_ROPE ? 1.0 / p : p;
}

void dg_emulator_span(const dg_emulator *e, double *lo, double *hi)
{
    const double a = emu_coord(e->effect, e->p[0]), b = emu_coord(e->effect, e->p[e->k - 1]);
    *lo = fmin(a, b);
    *hi = fmax(a, b);
}

void dg_emulator_destroy(dg_emulator *e)
{
    if (!e)
        return;
    if (e->interp)
        for (size_t i = 0; i < DG_NCH * e->m + 2; i++)
            if (e->interp[i])
                gsl_interp_free(e->interp[i]);
    free(e->interp);
    free(e->p);
    free(e->tau);
    free(e->tpk);
    free(e->tend);
    for (int c = 0; c < DG_NCH; c++)
        free(e->col[c]);
    free(e);
}

/* Time of normalised time tau for a run with peak time tpk and duration tend. */
static double tau_time(double tau, double tpk, double tend)
{
    return tau < 1.0 ? tau * tpk : tpk + (tau - 1.0) * (tend - tpk);
}

/* Value of node data y[0..k) at p: the interpolant inside, the end segment's line outside. */
static double node_eval(const dg_emulator *e, const gsl_interp *it, const double *y, double p)
{
    const int k = e->k;
    if (p < e->p[0])
        return y[0] + (p - e->p[0]) * (y[1] - y[0]) / (e->p[1] - e->p[0]);
    if (p > e->p[k - 1])
        return y[k - 1] + (p - e->p[k - 1]) * (y[k - 1] - y[k - 2]) / (e->p[k - 1] - e->p[k - 2]);
    double v;
    if (gsl_interp_eval_e(it, e->p, y, p, NULL, &v) != 0)
        return NAN;
    return v;
}

ad_status dg_emulator_create(int effect, const dg_trace *base, double null_value, const dg_trace *runs,
                             const double *values, int k, double onset_frac, int plain, dg_emulator **out)
{
    (void)onset_frac;
    *out = NULL;
    /* the nodes: the runs, plus the baseline at the null value unless a run has it */
    int with_base = 1;
    for (int i = 0; i < k; i++)
        if (fabs(values[i] - null_value) <= 1e-12 * (fabs(null_value) + 1.0))
            with_base = 0;
    const int K = k + with_base;
    const dg_trace **tr = malloc(K * sizeof *tr);
    int *order = malloc(K * sizeof *order);
    dg_emulator *e = calloc(1, sizeof *e);
    if (!tr || !order || !e) {
        free(tr);
        free(order);
        free(e);
        return ad_fail(NULL, AD_ERR_NOMEM, "emulator: out of memory");
    }
    double *pv = malloc(K * sizeof *pv);
    e->p = pv;
    e->effect = effect;
    e->plain = plain;
    e->k = K;
    for (int i = 0; i < k; i++) {
        tr[i] = &runs[i];
        pv[i] = emu_coord(effect, values[i]);
    }
    if (with_base) {
        tr[k] = base;
        pv[k] = emu_coord(effect, null_value);
    }
    /* ascending order of the values (insertion sort: K is small) */
    for (int i = 0; i < K; i++)
        order[i] = i;
    for (int i = 1; i < K; i++)
        for (int j = i; j > 0 && pv[order[j]] < pv[order[j - 1]]; j--) {
            int t = order[j];
            order[j] = order[j - 1];
            order[j - 1] = t;
        }
    ad_status st = AD_OK;
    e->tpk = malloc(K * sizeof *e->tpk);
    e->tend = malloc(K * sizeof *e->tend);
    double *psorted = malloc(K * sizeof *psorted);
    if (!e->tpk || !e->tend || !psorted)
        st = ad_fail(NULL, AD_ERR_NOMEM, "emulator: out of memory");
    double frac_pre = 0;
    size_t rows = 0;
    for (int c = 0; c < DG_NCH; c++)
        e->has[c] = 1;
    for (int i = 0; st == AD_OK && i < K; i++) {
        const dg_trace *t = tr[order[i]];
        psorted[i] = pv[order[i]];
        dg_ref ref;
        dg_reference(t, 0.05, &ref);
        if (!(ref.peak_time_s > 0) || !(ref.peak_N > 0))
            st = ad_fail(NULL, AD_ERR_INVALID,
                         "bank of %s: the run at %g has its force peak (%g N) at its start; needs a "
                         "rising curve", emu_name(effect), emu_coord(effect, psorted[i]), ref.peak_N);
        e->tpk[i] = ref.peak_time_s;
        e->tend[i] = t->t[t->n - 1] - t->t[0];
        if (!plain && !(e->tend[i] > e->tpk[i]))
            st = ad_fail(NULL, AD_ERR_INVALID, "bank of %s: the run at %g ends at its force peak; needs "
                         "the curve after the peak", emu_name(effect), emu_coord(effect, psorted[i]));
        frac_pre += e->tpk[i] / e->tend[i] / K;
        rows = t->n > rows ? t->n : rows;
        for (int c = 0; c < DG_NCH; c++)
            e->has[c] &= t->ch[c] != NULL;
    }
    if (st == AD_OK)
        for (int i = 1; i < K; i++)
            if (!(psorted[i] > psorted[i - 1]))
                st = ad_fail(NULL, AD_ERR_INVALID, "bank of %s: value %g given twice; values must "
                             "be distinct", emu_name(effect), emu_coord(effect, psorted[i]));
    if (st == AD_OK) {
        memcpy(pv, psorted, K * sizeof *pv);
        e->m = 2 * rows < 100 ? 100 : 2 * rows < DG_EMU_MAX_POINTS ? 2 * rows : DG_EMU_MAX_POINTS;
        if (plain) {
            /* the baseline's own sampling step (the runs share it), so that the emulator is
               exact at the nodes' sample times: a resampled DEM curve is off by newtons at
               its kinks */
            double t_max = 0;
            for (int i = 0; i < K; i++)
                t_max = fmax(t_max, e->tend[i]);
            const double dt = base->n >= 2 ? base->t[1] - base->t[0] : 0;
            const double want = dt > 0 ? floor(t_max / dt + 1e-9) + 1 : 0;
            if (want >= 2 && want <= DG_EMU_MAX_POINTS)
                e->m = (size_t)want;
            e->plain_dt = want >= 2 && want <= DG_EMU_MAX_POINTS ? dt : t_max / (double)(e->m - 1);
        }
        e->tau = malloc(e->m * sizeof *e->tau);
        e->interp = calloc(DG_NCH * e->m + 2, sizeof *e->interp);
        if (!e->tau || !e->interp)
            st = ad_fail(NULL, AD_ERR_NOMEM, "emulator: out of memory");
    }
    for (int c = 0; st == AD_OK && c < DG_NCH; c++)
        if (e->has[c] && !(e->col[c] = malloc(e->m * K * sizeof(double))))
            st = ad_fail(NULL, AD_ERR_NOMEM, "emulator: out of memory");
    if (st == AD_OK) {
        const gsl_interp_type *type = K >= 3 ? gsl_interp_steffen : gsl_interp_linear;
        /* points before the peak in proportion to its share of the duration (at least 20) */
        size_t m_pre = (size_t)(frac_pre * e->m);
        m_pre = m_pre < 20 ? 20 : m_pre > e->m - 20 ? e->m - 20 : m_pre;
        for (size_t i = 0; i < e->m; i++)
            e->tau[i] = plain ? e->plain_dt * (double)i
                        : i < m_pre ? (double)i / (double)m_pre
                                    : 1.0 + (double)(i - m_pre) / (double)(e->m - m_pre - 1);
        for (int c = 0; c < DG_NCH; c++) {
            if (!e->has[c])
                continue;
            for (int kk = 0; kk < K; kk++) {
                const dg_trace *t = tr[order[kk]];
                size_t hint = 0;
                for (size_t i = 0; i < e->m; i++)
                    e->col[c][i * K + kk] = dg_interp_at(t->t, t->ch[c], t->n,
                                                         t->t[0] + (plain ? e->tau[i]
                                                                          : tau_time(e->tau[i], e->tpk[kk], e->tend[kk])),
                                                         &hint);
            }
            for (size_t i = 0; st == AD_OK && i < e->m; i++) {
                gsl_interp *it = gsl_interp_alloc(type, K);
                if (!it || gsl_interp_init(it, e->p, e->col[c] + i * K, K) != 0) {
                    if (it)
                        gsl_interp_free(it);
                    st = ad_fail(NULL, AD_ERR_NUMERIC, "emulator: gsl_interp_init failed");
                } else
                    e->interp[c * e->m + i] = it;
            }
        }
        for (int q = 0; q < 2 && st == AD_OK; q++) {
            gsl_interp *it = gsl_interp_alloc(type, K);
            if (!it || gsl_interp_init(it, e->p, q ? e->tend : e->tpk, K) != 0) {
                if (it)
                    gsl_interp_free(it);
                st = ad_fail(NULL, AD_ERR_NUMERIC, "emulator: gsl_interp_init failed (peak times)");
            } else
                e->interp[DG_NCH * e->m + q] = it;
        }
    }
    free(tr);
    free(order);
    free(psorted);
    if (st != AD_OK) {
        dg_emulator_destroy(e);
        return st;
    }
    *out = e;
    return AD_OK;
}

ad_status dg_emulator_eval(const dg_emulator *e, double p_value, dg_trace *out)
{
    const double p = emu_coord(e->effect, p_value);
    double tpk = node_eval(e, e->interp[DG_NCH * e->m], e->tpk, p);
    double tend = node_eval(e, e->interp[DG_NCH * e->m + 1], e->tend, p);
    if (!e->plain && (p < e->p[0] || p > e->p[e->k - 1]) && (!(tpk > 0) || !(tend > tpk) || !isfinite(tend))) {
        /* beyond the bank the lines of the peak time and the duration can cross (a run that
           fails fast, whose end nears its peak): the time warp is then held at the end node's,
           and only the values go on along their end segments (a fit may try such a p; the
           proof of session 8 stopped on one at 0.25, half the bank's lowest site strength) */
        const int j = p < e->p[0] ? 0 : e->k - 1;
        tpk = e->tpk[j];
        tend = e->tend[j];
    }
    if (!e->plain && (!(tpk > 0) || !(tend > tpk) || !isfinite(tend)))
        return ad_fail(NULL, AD_ERR_NUMERIC, "emulator of %s: peak time %g s, end %g s at %g; the bank "
                       "does not extend that far", emu_name(e->effect), tpk, tend, p_value);
    out->n = e->m;
    for (size_t i = 0; i < e->m; i++)
        out->t[i] = e->plain ? e->tau[i] : tau_time(e->tau[i], tpk, tend);
    for (int c = 0; c < DG_NCH; c++)
        if (e->has[c] && out->ch[c])
            for (size_t i = 0; i < e->m; i++)
                out->ch[c][i] = node_eval(e, e->interp[c * e->m + i], e->col[c] + i * e->k, p);
    return AD_OK;
}

ad_status dg_emulator_combine(const dg_trace *a, const dg_trace *s, const dg_trace *b, dg_trace *out)
{
    size_t hs[DG_NCH] = {0}, hb[DG_NCH] = {0};
    out->n = a->n;
    for (size_t i = 0; i < a->n; i++) {
        const double t = a->t[i] - a->t[0];
        out->t[i] = a->t[i];
        for (int c = 0; c < DG_NCH; c++)
            if (out->ch[c] && a->ch[c] && s->ch[c] && b->ch[c])
                out->ch[c][i] = a->ch[c][i] + dg_interp_at(s->t, s->ch[c], s->n, s->t[0] + t, &hs[c]) -
                                dg_interp_at(b->t, b->ch[c], b->n, b->t[0] + t, &hb[c]);
    }
    return AD_OK;
}

int dg_emulator_nodes(const dg_emulator *e, const double **p)
{
    if (p)
        *p = e->p;
    return e->k;
}

ad_status dg_emulator_loo(const dg_emulator *e, int j, dg_trace *err)
{
    if (!e->plain || j < 1 || j > e->k - 2)
        return ad_fail(NULL, AD_ERR_INVALID, "emulator of %s: leave-one-out of node %d; needs the plain "
                       "emulator and an interior node (1..%d)", emu_name(e->effect), j, e->k - 2);
    const int k = e->k - 1;
    double *p = malloc((size_t)k * sizeof *p), *y = malloc((size_t)k * sizeof *y);
    gsl_interp *it = gsl_interp_alloc(k >= 3 ? gsl_interp_steffen : gsl_interp_linear, (size_t)k); /* as the fit's */
    ad_status st = p && y && it ? AD_OK : ad_fail(NULL, AD_ERR_NOMEM, "emulator: out of memory");
    for (int q = 0, m = 0; st == AD_OK && q < e->k; q++)
        if (q != j)
            p[m++] = e->p[q];
    err->n = e->m;
    for (size_t i = 0; st == AD_OK && i < e->m; i++)
        err->t[i] = e->tau[i];
    for (int c = 0; st == AD_OK && c < DG_NCH; c++) {
        if (!e->has[c] || !err->ch[c])
            continue;
        for (size_t i = 0; st == AD_OK && i < e->m; i++) {
            const double *col = e->col[c] + i * e->k;
            for (int q = 0, m = 0; q < e->k; q++)
                if (q != j)
                    y[m++] = col[q];
            double v;
            if (gsl_interp_init(it, p, y, (size_t)k) != 0 || gsl_interp_eval_e(it, p, y, e->p[j], NULL, &v) != 0)
                st = ad_fail(NULL, AD_ERR_NUMERIC, "emulator: gsl_interp failed in the leave-one-out");
            else
                err->ch[c][i] = col[j] - v;
        }
    }
    if (it)
        gsl_interp_free(it);
    free(p);
    free(y);
    return st;
}
