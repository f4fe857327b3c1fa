/* The mismatch map (mismatch.md B3): feature deltas of the recorded against the simulated
 * curve standardised by their σ, change points of the residual (PELT) with their level, the
 * trend of the peak error with depth; and the structure test of a residual. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_errno.h>
#include <gsl/gsl_min.h>

#include "diagnose/diagnose_internal.h"

#define MAP_MAX_CP 256

static ad_status map_push(ad_diagnosis *d, const ad_mismatch *m)
{
    if (d->map_n == d->map_cap) {
        size_t cap = d->map_cap ? 2 * d->map_cap : 32;
        ad_mismatch *p = realloc(d->map, cap * sizeof *p);
        if (!p)
            return ad_fail(&d->err, AD_ERR_NOMEM, "diagnosis: out of memory for the map");
        d->map = p;
        d->map_cap = cap;
    }
    d->map[d->map_n++] = *m;
    return AD_OK;
}

static int phase_of(const dg_cond *c, size_t i)
{
    for (int p = AD_PHASE_COUNT - 1; p >= 0; p--)
        if (i >= c->phases.start[p] && c->phases.end[p] > c->phases.start[p])
            return p;
    return AD_PHASE_TOE;
}

static ad_status push(ad_diagnosis *d, int cond, int ch, int phase, const char *kind, double delta,
                      double sigma, double t0, double t1)
{
    ad_mismatch m;
    memset(&m, 0, sizeof m);
    m.condition = cond;
    snprintf(m.channel, sizeof m.channel, "%s", dg_channel_names[ch]);
    m.phase = (ad_phase)phase;
    snprintf(m.kind, sizeof m.kind, "%s", kind);
    m.delta = delta;
    m.sigma = sigma;
    m.size_sigma = sigma > 0 ? delta / sigma : NAN;
    m.t_start_s = t0;
    m.t_end_s = t1;
    return map_push(d, &m);
}

/* PELT segments (mean cost) of the residual r of channel ch of condition c; the σ of a segment
 * mean of AR(1) noise is σ√((1+ρ)/(1−ρ)/len), so PELT sees that inflated σ. With the emulator's
 * realisation error in the noise model (its sd varies along the curve) the residual is
 * standardised first, y_i = r_i/√(σ² + a_i²), and PELT sees the mean over the grid of the
 * standardised long-run variance. Calls back per segment with the raw mean, the size z (mean
 * over the noise sd: of r/σ, or the mean of y) and the segment's noise sd. buf: n doubles. */
typedef ad_status (*segment_fn)(void *u, size_t a, size_t b, double mean, double z, double sd);
static ad_status segments(const dg_cond *c, int ch, const double *r, double *buf, segment_fn fn, void *u)
{
    size_t cp[MAP_MAX_CP], ncp;
    const size_t n = c->n;
    const size_t min_len = n / 100 > 5 ? n / 100 : 5;
    const double sigma = c->sigma[ch], rho = c->rho[ch];
    const double *y = r;
    double s_eff = sigma * sqrt((1 + rho) / (1 - rho));
    if (c->emu_on) {
        double q = 0;
        for (size_t i = 0; i < n; i++) {
            const double v = dg_noise_var(c, ch, i);
            buf[i] = r[i] / sqrt(v);
            q += dg_noise_lrv(c, ch, i) / v;
        }
        y = buf;
        s_eff = sqrt(q / (double)n);
    }
    ad_status st = ad_pelt(y, n, s_eff, AD_PELT_MEAN, 0.0, min_len, cp, MAP_MAX_CP, &ncp);
    if (st == AD_ERR_CAPACITY)
        ncp = 0; /* more than MAP_MAX_CP changes (none written): one segment stands for them */
    else if (st != AD_OK)
        return st;
    size_t a = 0;
    for (size_t k = 0; k <= ncp; k++) {
        const size_t b = k < ncp ? cp[k] : n;
        double sr = 0, sy = 0, sv = 0;
        for (size_t i = a; i < b; i++) {
            sr += r[i];
            sy += y[i];
            if (c->emu_on)
                sv += dg_noise_var(c, ch, i);
        }
        const double len = (double)(b - a), mean = sr / len;
        if (c->emu_on)
            AD_TRY(fn(u, a, b, mean, sy / len, sqrt(sv / len)));
        else
            AD_TRY(fn(u, a, b, mean, mean / sigma, sigma));
        a = b;
    }
    return AD_OK;
}

typedef struct seg_map {
    ad_diagnosis *d;
    int cond, ch;
} seg_map;

static ad_status seg_to_map(void *u, size_t a, size_t b, double mean, double z, double sd)
{
    seg_map *s = u;
    const dg_cond *c = &s->d->cond[s->cond];
    if (!(fabs(z) > s->d->def.segment_sigma))
        return AD_OK;
    return push(s->d, s->cond, s->ch, phase_of(c, (a + b) / 2), "residual_segment", mean, sd, c->tg[a],
                c->tg[b - 1]);
}

ad_status dg_map_build(ad_diagnosis *d)
{
    const double of = d->def.onset_fraction;
    double depth[DG_MAX_CONDITIONS], dpk[DG_MAX_CONDITIONS];
    int nd = 0;
    for (int i = 0; i < d->n_cond; i++) {
        dg_cond *c = &d->cond[i];
        const double *yb[DG_NCH];
        for (int ch = 0; ch < DG_NCH; ch++)
            yb[ch] = c->has[ch] ? c->base_g[ch] : NULL;
        const dg_features fr = c->rec_feat;
        dg_features fb, sg;
        dg_features_of(c->tg, yb, c->n, of, &fb);
        dg_feature_sigma(c, of, &sg);
        const double t0 = c->tg[0], t1 = c->tg[c->n - 1];
        const size_t *ps = c->phases.start, *pe = c->phases.end;
#define SPAN(p) (pe[p] > ps[p] ? c->tg[ps[p]] : t0), (pe[p] > ps[p] ? c->tg[pe[p] - 1] : t1)
        AD_TRY(push(d, i, DG_F, AD_PHASE_PEAK, "peak_N", fr.peak_N - fb.peak_N, sg.peak_N, SPAN(AD_PHASE_PEAK)));
        AD_TRY(push(d, i, DG_F, AD_PHASE_PEAK, "peak_time_s", fr.peak_time_s - fb.peak_time_s,
                    sg.peak_time_s, SPAN(AD_PHASE_PEAK)));
        if (c->has[DG_X])
            AD_TRY(push(d, i, DG_X, AD_PHASE_PEAK, "peak_displacement_m", fr.peak_x_m - fb.peak_x_m,
                        sg.peak_x_m, SPAN(AD_PHASE_PEAK)));
        AD_TRY(push(d, i, c->has[DG_X] ? DG_X : DG_F, AD_PHASE_LOADING,
                    c->has[DG_X] ? "stiffness_N_m" : "stiffness_N_s", fr.k0 - fb.k0, sg.k0,
                    SPAN(AD_PHASE_LOADING)));
        if (c->has[DG_X]) /* against time: a compliance outside the probe shows here alone */
            AD_TRY(push(d, i, DG_F, AD_PHASE_LOADING, "loading_rate_N_s", fr.load_rate - fb.load_rate,
                        sg.load_rate, SPAN(AD_PHASE_LOADING)));
        AD_TRY(push(d, i, DG_F, AD_PHASE_TOE, "onset_delay_s", fr.onset_s - fb.onset_s, sg.onset_s,
                    SPAN(AD_PHASE_TOE)));
        AD_TRY(push(d, i, DG_F, AD_PHASE_RESIDUAL, "residual_N", fr.residual_N - fb.residual_N,
                    sg.residual_N, SPAN(AD_PHASE_RESIDUAL)));
        if (fr.has_offset && fb.has_offset && sg.has_offset)
            AD_TRY(push(d, i, DG_F, AD_PHASE_TOE, "offset_before_contact", fr.offset_N - fb.offset_N,
                        sg.offset_N, SPAN(AD_PHASE_TOE)));
        if (fr.has_asym && fb.has_asym && sg.has_asym)
            AD_TRY(push(d, i, DG_A2, AD_PHASE_PEAK, "anchor_asymmetry", fr.asym - fb.asym, sg.asym,
                        SPAN(AD_PHASE_PEAK)));
#undef SPAN
        if (c->has_depth) {
            depth[nd] = c->depth_m;
            dpk[nd++] = fr.peak_N - fb.peak_N;
        }
        double *r = malloc(2 * c->n * sizeof *r);
        if (!r)
            return ad_fail(&d->err, AD_ERR_NOMEM, "diagnosis: out of memory");
        ad_status st = AD_OK;
        for (int ch = 0; st == AD_OK && ch < DG_NCH; ch++) {
            if (!c->has[ch])
                continue;
            for (size_t k = 0; k < c->n; k++)
                r[k] = c->y[ch][k] - c->base_g[ch][k];
            seg_map u = {d, i, ch};
            st = segments(c, ch, r, r + c->n, seg_to_map, &u);
        }
        free(r);
        AD_TRY(st);
    }
    if (nd >= 3) {
        ad_trend tr;
        if (ad_trend_fit(depth, dpk, (size_t)nd, 0.05, &tr) == AD_OK)
            AD_TRY(push(d, -1, DG_F, AD_PHASE_PEAK, "depth_trend_peak", tr.slope, tr.slope_stderr, NAN, NAN));
    }
    return AD_OK;
}

typedef struct seg_max {
    double max;
} seg_max;
static ad_status seg_track(void *u, size_t a, size_t b, double mean, double z, double sd)
{
    (void)a;
    (void)b;
    (void)mean;
    (void)sd;
    seg_max *s = u;
    s->max = fabs(z) > s->max ? fabs(z) : s->max;
    return AD_OK;
}

/* −2 ln L of the force residual r of condition c under its noise model with the emulator's
 * term as it stands (the Kalman innovations' Σ ν²/S + ln S, up to a constant). */
static double force_nll(const dg_cond *c, const double *r)
{
    dg_whitener w;
    dg_whitener_init(c, DG_F, &w);
    double q = 0;
    for (size_t k = 0; k < c->n; k++) {
        const double e = dg_whitener_step(&w, k, r[k]);
        q += e * e - 2.0 * log(w.is[k]);
    }
    return q;
}

typedef struct term_profile {
    dg_cond *c;
    const double *r;
    double scale0, s;
} term_profile;

static double profile_nll(double kappa, void *u)
{
    term_profile *p = u;
    p->c->emu_scale = p->scale0 * kappa;
    dg_emu_noise_at(p->c, p->s);
    return force_nll(p->c, p->r);
}

/* The amplitude of the emulator's term that the residual r supports best, as a fraction κ in
 * [0, 1] of the term at strength s (maximum likelihood: a grid of 9 points, then Brent's
 * method, gsl_min_fminimizer_brent, about an interior minimum); the noise model is left at
 * (s, κ). The term is an estimate from the bank's leave-one-out (docs/diagnosis.md §2), sized
 * at the null fit's strength: where the final model's residual is far smaller, whitening it
 * with the full term over-differences it and Ljung–Box reads the filter's own correlation as
 * structure (session 9: a null with a residual of 0.20 N at σ 0.23 N flagged at p 0.005). The
 * term is never raised beyond its estimate. */
static double term_profile_fit(dg_cond *c, const double *r, double s)
{
    term_profile p = {c, r, c->emu_scale, s};
    enum { NGRID = 9 };
    double kg[NGRID], fg[NGRID];
    int jb = 0;
    for (int j = 0; j < NGRID; j++) {
        kg[j] = (double)j / (NGRID - 1);
        fg[j] = profile_nll(kg[j], &p);
        if (fg[j] < fg[jb])
            jb = j;
    }
    double kappa = kg[jb];
    if (jb > 0 && jb < NGRID - 1 && fg[jb] < fg[jb - 1] && fg[jb] < fg[jb + 1]) {
        gsl_function fn = {profile_nll, &p};
        gsl_min_fminimizer *m = gsl_min_fminimizer_alloc(gsl_min_fminimizer_brent);
        if (m && gsl_min_fminimizer_set_with_values(m, &fn, kg[jb], fg[jb], kg[jb - 1], fg[jb - 1], kg[jb + 1],
                                                    fg[jb + 1]) == GSL_SUCCESS) {
            for (int it = 0; it < 30; it++) {
                if (gsl_min_fminimizer_iterate(m) != GSL_SUCCESS)
                    break;
                if (gsl_min_test_interval(gsl_min_fminimizer_x_lower(m), gsl_min_fminimizer_x_upper(m), 1e-3, 0.0) ==
                    GSL_SUCCESS)
                    break;
            }
            kappa = gsl_min_fminimizer_x_minimum(m);
        }
        gsl_min_fminimizer_free(m);
    }
    c->emu_scale = p.scale0 * kappa;
    dg_emu_noise_at(c, s);
    c->emu_scale = p.scale0; /* the amplitude stays in emu_a until the caller restores it */
    return kappa;
}

/* Ljung–Box p and the largest PELT segment of the force residual r of condition c under its
 * noise model as it stands; e: a buffer of c->n. */
static ad_status structure_of(const dg_cond *c, const double *r, double *e, double *lb_p, double *seg_sigma)
{
    dg_whitener w;
    dg_whitener_init(c, DG_F, &w);
    for (size_t k = 0; k < c->n; k++)
        e[k] = dg_whitener_step(&w, k, r[k]);
    const int h = c->n / 10 < 20 ? (int)(c->n / 10) : 20;
    double q;
    *lb_p = 1.0;
    /* with >= 2 seeds the residual holds the realisation's smooth, correlated difference
     * from the seeds' mean, which Ljung–Box would always flag: there only segments beyond
     * segment_sigma of the total σ (noise + seed scatter) count as structure */
    if (c->n_seeds < 2)
        AD_TRY(ad_ljung_box(e, c->n, h, &q, lb_p));
    seg_max sm = {0.0};
    AD_TRY(segments(c, DG_F, r, e, seg_track, &sm)); /* e is no longer needed: the buffer */
    *seg_sigma = sm.max;
    return AD_OK;
}

ad_status dg_structure(ad_diagnosis *d, double s, double *const *g, double *lb_p, double *seg_sigma,
                       double *term_kappa)
{
    double pmin = 1.0, smax = 0.0, kmax = NAN;
    for (int i = 0; i < d->n_cond; i++) {
        dg_cond *c = &d->cond[i];
        double *r = malloc(2 * c->n * sizeof *r);
        if (!r)
            return ad_fail(NULL, AD_ERR_NOMEM, "diagnosis: out of memory");
        double *e = r + c->n;
        for (size_t k = 0; k < c->n; k++)
            r[k] = c->y[DG_F][k] - g[i][k];
        double p, seg;
        const double pcut = d->def.ljung_box_p / d->n_cond; /* Bonferroni, as below */
        ad_status st = structure_of(c, r, e, &p, &seg);
        /* with the emulator's term, a second reading: the term at the final model's own
           strength, its amplitude the residual's maximum likelihood (above); the residual is
           structured only if both readings find structure (the term is an estimate, and
           whitening a small residual with too large a term over-differences it) */
        if (st == AD_OK && c->emu_on && (p < pcut || seg > d->def.segment_sigma)) {
            const double s_was = c->emu_s_at;
            const double kappa = term_profile_fit(c, r, s);
            double p2, seg2;
            st = structure_of(c, r, e, &p2, &seg2);
            dg_emu_noise_at(c, s_was); /* the noise model every fit is judged by */
            if (st == AD_OK && !(p2 < pcut || seg2 > d->def.segment_sigma)) {
                p = p2;
                seg = seg2;
                kmax = isnan(kmax) || kappa > kmax ? kappa : kmax;
            }
        }
        free(r);
        AD_TRY(st);
        pmin = p < pmin ? p : pmin;
        smax = seg > smax ? seg : smax;
    }
    /* Bonferroni over the conditions */
    *lb_p = fmin(1.0, pmin * d->n_cond);
    *seg_sigma = smax;
    if (term_kappa)
        *term_kappa = kmax;
    return AD_OK;
}
