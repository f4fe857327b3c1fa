/* ad_diagnosis_run: fit ranges, the null fit, the mismatch map, every candidate's fit; then
 * the selection (select.c). */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "diagnose/diagnose_internal.h"

ad_status dg_ranges(ad_diagnosis *d)
{
    /* the strength s: through the strength banks, their common span and 10 % beyond */
    d->s_lo = d->s_hi = 0;
    double a = -INFINITY, b = INFINITY;
    for (int i = 0; i < d->n_cond; i++)
        if (d->cond[i].emu_s) {
            double l, h;
            dg_emulator_span(d->cond[i].emu_s, &l, &h);
            a = fmax(a, l);
            b = fmin(b, h);
        }
    if (isfinite(a) && isfinite(b) && b > a) {
        d->s_lo = fmax(0.5 * a, a - 0.1 * (b - a));
        d->s_hi = b + 0.1 * (b - a);
    }
    for (int e = 0; e < AD_EFFECT_COUNT; e++) {
        const dg_effect_row *row = dg_effect(e);
        for (int k = 0; k < row->np; k++) {
            const ad_effect_param *p = &row->p[k];
            /* the widest reference over the conditions */
            double ref = 0;
            for (int i = 0; i < d->n_cond; i++) {
                const double v = dg_reference_value(p->reference, &d->cond[i].ref, &d->cond[i].rig);
                if (isfinite(v) && fabs(v) > ref)
                    ref = fabs(v);
            }
            if (strcmp(p->reference, "1") && !(ref > 0))
                ref = NAN; /* e.g. no stiffness: the effect cannot be bounded */
            double lo = strcmp(p->reference, "1") ? p->lo * ref : p->lo;
            double hi = strcmp(p->reference, "1") ? p->hi * ref : p->hi;
            if (!isnan(d->def.bound_lo[e][k])) {
                lo = d->def.bound_lo[e][k];
                hi = d->def.bound_hi[e][k];
            }
            d->phys_lo[e][k] = lo;
            d->phys_hi[e][k] = hi;
            if (row->kind == AD_EFFECT_RERUN || (k == 0 && dg_emulated(d, e))) {
                /* the banks' common span, 10 % beyond on each side */
                double a = -INFINITY, b = INFINITY;
                for (int i = 0; i < d->n_cond; i++)
                    if (d->cond[i].emu[e]) {
                        double l, h;
                        dg_emulator_span(d->cond[i].emu[e], &l, &h);
                        a = fmax(a, l);
                        b = fmin(b, h);
                    }
                if (isfinite(a) && isfinite(b) && b > a && row->kind != AD_EFFECT_RERUN && p->log_scale && a > 0) {
                    /* the rope's bank, spaced in ln f: 10 % of its span beyond in ln */
                    lo = a * pow(a / b, 0.1);
                    hi = b * pow(b / a, 0.1);
                } else if (isfinite(a) && isfinite(b) && b > a) {
                    lo = a - 0.1 * (b - a);
                    hi = b + 0.1 * (b - a);
                    if (p->log_scale && !(lo > 0))
                        lo = 0.5 * a;
                }
            }
            /* a null value on a bound: extend the fit range past it by 10 %, so that the null
             * is interior and the Wald interval regular (estimates there are not accepted) */
            const double w = hi - lo;
            if (!p->log_scale && p->null_value <= lo)
                lo = p->null_value - 0.1 * w;
            if (!p->log_scale && p->null_value >= hi)
                hi = p->null_value + 0.1 * w;
            d->fit_lo[e][k] = lo;
            d->fit_hi[e][k] = hi;
        }
    }
    return AD_OK;
}

int dg_emulated(const ad_diagnosis *d, int e)
{
    if (ad_effect_kind_of(e) == AD_EFFECT_RERUN)
        return 1;
    for (int i = 0; i < d->n_cond; i++)
        if (d->cond[i].emu[e])
            return 1;
    return 0;
}

/* Whether effect e can be fitted here. */
int dg_eligible(const ad_diagnosis *d, int e)
{
    if (!(d->def.effects & (1u << e)))
        return 0;
    for (int k = 0; k < ad_effect_param_count(e); k++)
        if (!isfinite(d->fit_lo[e][k]) || !isfinite(d->fit_hi[e][k]) || !(d->fit_hi[e][k] > d->fit_lo[e][k]))
            return 0;
    for (int i = 0; i < d->n_cond; i++) {
        if (ad_effect_kind_of(e) == AD_EFFECT_RERUN && !d->cond[i].emu[e])
            return 0;
        if ((e == AD_EFFECT_BEARING || e == AD_EFFECT_TILT) && !(d->cond[i].rig.mass_kg > 0))
            return 0;
    }
    return 1;
}

/* Model curves of fit f on every condition into null_g or final_g. */
ad_status dg_fit_curves(ad_diagnosis *d, const dg_fit *f, int final)
{
    for (int i = 0; i < d->n_cond; i++) {
        dg_cond *c = &d->cond[i];
        double *out[DG_NCH];
        for (int ch = 0; ch < DG_NCH; ch++)
            out[ch] = !c->has[ch] ? NULL : final ? c->final_g[ch] : c->null_g[ch];
        AD_TRY(dg_model_eval(d, c, f, out));
    }
    return AD_OK;
}

void dg_candidate_fill(ad_diagnosis *d, const dg_fit *f, ad_candidate *c)
{
    memset(c, 0, sizeof *c);
    c->effect = f->effect;
    c->n_params = f->np;
    for (int k = 0; k < f->np; k++) {
        c->params[k] = f->theta[k];
        c->ci_lo[k] = f->ci_lo[k];
        c->ci_hi[k] = f->ci_hi[k];
    }
    c->strength_scale = f->s;
    c->strength_scale_sd = f->s_sd;
    c->chi2 = f->chi2;
    c->bic = f->chi2 + (f->np + 1.0) * log(d->n_eff);
    c->max_corr = f->max_corr;
    c->condition_number = f->cond;
    c->identifiable = f->np == 0 || (f->max_corr <= d->def.corr_limit && f->cond <= d->def.cond_limit);
    c->in_bounds = 1;
    for (int k = 0; k < f->np; k++) {
        const double nv = dg_effect(f->effect)->p[k].null_value;
        if (nv < f->ci_lo[k] || nv > f->ci_hi[k])
            c->ci_excludes_null = 1;
        /* out of bounds only if the whole interval is: an estimate just past a bound that its
         * interval covers is consistent with the bound */
        if (f->ci_hi[k] < d->phys_lo[f->effect][k] || f->ci_lo[k] > d->phys_hi[f->effect][k])
            c->in_bounds = 0;
        /* pegged at the edge of the fit range: the data want more than the range allows */
        const double lo = d->fit_lo[f->effect][k], hi = d->fit_hi[f->effect][k], w = 1e-3 * (hi - lo);
        if (f->theta[k] < lo + w || f->theta[k] > hi - w)
            c->in_bounds = 0;
    }
    if (!c->identifiable)
        snprintf(c->warning, sizeof c->warning,
                 "%s is not identifiable with these channels (|corr| with the strength scale %.3f, "
                 "condition number %.3g); would resolve it: %s", ad_effect_name(f->effect), f->max_corr,
                 f->cond, ad_effect_discriminator(f->effect));
}

ad_status dg_candidate_features(ad_diagnosis *d, const dg_fit *f, int against_final, ad_candidate *cand)
{
    double ss = 0;
    size_t nn = 0;
    for (int i = 0; i < d->n_cond; i++) {
        dg_cond *c = &d->cond[i];
        double *out[DG_NCH];
        const double *cm[DG_NCH], *cn[DG_NCH];
        for (int ch = 0; ch < DG_NCH; ch++) {
            out[ch] = c->has[ch] ? c->scratch[ch] : NULL;
            cm[ch] = out[ch];
            cn[ch] = !c->has[ch] ? NULL : against_final ? c->final_g[ch] : c->null_g[ch];
        }
        AD_TRY(dg_model_eval(d, c, f, out));
        dg_features fm, fnull, sg;
        dg_features_of(c->tg, cm, c->n, d->def.onset_fraction, &fm);
        dg_features_of(c->tg, cn, c->n, d->def.onset_fraction, &fnull);
        dg_feature_sigma(c, d->def.onset_fraction, &sg);
        /* a feature counts only where the recording bears the move out: its recorded value
           nearer to the candidate's than to the re-tuned baseline's. Without that a candidate
           fitted to a residual elsewhere (a tilt of 3° taking up a null lab's realisation
           error after the first break) was credited with the move its fit makes in the
           loading stiffness, where the recording agrees with the baseline (2026-12-23) */
        const char *name;
        const double z = dg_feature_shift_toward(&fm, &fnull, &c->rec_feat, &sg, &name);
        if (z > cand->feature_sigma) {
            cand->feature_sigma = z;
            snprintf(cand->feature, sizeof cand->feature, "%s@%s", name, c->name);
        }
        for (size_t k = 0; k < c->n; k++) {
            const double r = c->y[DG_F][k] - c->scratch[DG_F][k];
            ss += r * r;
        }
        nn += c->n;
    }
    cand->rms_after_N = sqrt(ss / (double)nn);
    return AD_OK;
}

static void effective_n(ad_diagnosis *d)
{
    d->n_eff = 0;
    for (int i = 0; i < d->n_cond; i++)
        for (int ch = 0; ch < DG_NCH; ch++)
            if (d->cond[i].has[ch]) {
                const dg_cond *c = &d->cond[i];
                const double r = c->rho[ch];
                if (!c->emu_on)
                    d->n_eff += c->n * (1 - r) / (1 + r); /* n_eff = n(1−ρ)/(1+ρ) */
                else /* each point counts as its marginal over its long-run variance */
                    for (size_t k = 0; k < c->n; k++)
                        d->n_eff += dg_noise_var(c, ch, k) / dg_noise_lrv(c, ch, k);
            }
}

/* The null fit, the mismatch map and every eligible candidate's fit; the enabled effects
   that could not be fitted into *skipped. */
static ad_status fit_all(ad_diagnosis *d, unsigned *skipped)
{
    effective_n(d);
    /* the null: the re-tuned baseline */
    AD_TRY(dg_fit_run(d, AD_EFFECT_NONE, NULL, NULL, NULL, 1, &d->fits[0]));
    AD_TRY(dg_fit_curves(d, &d->fits[0], 0));
    d->map_n = 0;
    AD_TRY(dg_map_build(d));
    d->n_cand = 1;
    dg_candidate_fill(d, &d->fits[0], &d->cand[0]);
    AD_TRY(dg_candidate_features(d, &d->fits[0], 0, &d->cand[0]));
    *skipped = 0;
    for (int e = 0; e < AD_EFFECT_COUNT; e++) {
        if (!dg_eligible(d, e)) {
            *skipped |= d->def.effects & (1u << e);
            continue;
        }
        dg_fit *f = &d->fits[d->n_cand];
        AD_TRY(dg_fit_run(d, e, NULL, NULL, NULL, d->def.starts, f));
        ad_candidate *c = &d->cand[d->n_cand];
        dg_candidate_fill(d, f, c);
        c->delta_bic = d->cand[0].bic - c->bic;
        AD_TRY(dg_candidate_features(d, f, 0, c));
        d->n_cand++;
    }
    return AD_OK;
}

/* The noise seen through the best-fitting model (mismatch.md B6: σ_sensor by a difference
 * estimator when nothing better is known). The difference estimator on rec − baseline takes
 * every mismatch finer than its lags for noise: a delayed or shifted DEM curve, whose residual
 * is rough wherever the DEM curve is. Once every candidate is fitted, the residual of the one
 * with the smallest χ² (the null included) is a better measure of the sensor's noise (as
 * Mallows' C_p takes σ² from the fullest model): where its RMS is below 0.8 of the first
 * estimate, σ and ρ are taken from it (the seed scatter added back) and everything is fitted
 * again, the bootstrap threshold included. *changed = 1 when it did. */
static ad_status renoise(ad_diagnosis *d, int *changed)
{
    *changed = 0;
    int best = 0;
    for (int k = 1; k < d->n_cand; k++)
        if (d->cand[k].chi2 < d->cand[best].chi2)
            best = k;
    for (int i = 0; i < d->n_cond; i++) {
        dg_cond *c = &d->cond[i];
        double *out[DG_NCH];
        for (int ch = 0; ch < DG_NCH; ch++)
            out[ch] = c->has[ch] ? c->scratch[ch] : NULL;
        AD_TRY(dg_model_eval(d, c, &d->fits[best], out));
        for (int ch = 0; ch < DG_NCH; ch++) {
            if (!c->has[ch])
                continue;
            double ss = 0, lo = INFINITY, hi = -INFINITY;
            for (size_t k = 0; k < c->n; k++) {
                out[ch][k] = c->y[ch][k] - out[ch][k];
                ss += out[ch][k] * out[ch][k];
                lo = fmin(lo, c->y[ch][k]);
                hi = fmax(hi, c->y[ch][k]);
            }
            double rho = 0;
            AD_TRY(ad_ar1_estimate(out[ch], c->n, &rho));
            if (c->emu_on) {
                /* the residual holds the emulator's smooth realisation error as well, which the
                   noise model carries as its own term: the first component is taken from the
                   residual's second differences, which cancel a smooth term (§2), not from its
                   RMS (subtracting the term's variance would need the term exact, and it is an
                   upper bound) */
                double sd = 0;
                AD_TRY(ad_noise_estimate(out[ch], c->n, &sd, &rho));
                ss = sd * sd * (double)c->n;
            }
            rho = fmin(0.95, fmax(0.0, rho));
            const double seed2 = c->seed_sigma[ch] * c->seed_sigma[ch] * (1.0 + 1.0 / c->n_seeds);
            const double sg = fmax(sqrt(ss / (double)c->n + seed2), fmax(d->def.sigma_floor_rel * (hi - lo), 1e-300));
            if (sg < 0.8 * c->sigma[ch]) {
                c->sigma[ch] = sg;
                c->rho[ch] = rho;
                *changed = 1;
            }
        }
        dg_noise_prepare(c);
    }
    return AD_OK;
}

/* The emulator's realisation error at the re-tuned strength: its size depends on how far the
 * lab's strength lies from the bank's nodes (noise.c), so it is set at the null fit's s, and
 * again once that fit is redone with it (a plug-in, as renoise is: the noise model then stays
 * fixed while every candidate is fitted and the threshold calibrated). */
static ad_status emulator_noise(ad_diagnosis *d)
{
    int any = 0;
    for (int i = 0; i < d->n_cond; i++)
        any |= d->cond[i].emu_on;
    if (!any)
        return AD_OK;
    for (int pass = 0; pass < 2; pass++) {
        effective_n(d);
        dg_fit f0;
        AD_TRY(dg_fit_run(d, AD_EFFECT_NONE, NULL, NULL, NULL, 1, &f0));
        for (int i = 0; i < d->n_cond; i++)
            dg_emu_noise_at(&d->cond[i], f0.s);
    }
    return AD_OK;
}

static ad_status run(ad_diagnosis *d)
{
    AD_TRY(dg_ranges(d));
    AD_TRY(emulator_noise(d));
    unsigned skipped = 0;
    AD_TRY(fit_all(d, &skipped));
    int changed = 0;
    AD_TRY(renoise(d, &changed));
    if (changed) {
        AD_TRY(emulator_noise(d));
        AD_TRY(fit_all(d, &skipped));
    }
    AD_TRY(dg_select(d));
    d->summary.skipped = skipped;
    return AD_OK;
}

ad_status ad_diagnosis_run(ad_diagnosis *d)
{
    if (!d)
        return ad_fail(NULL, AD_ERR_NULL, "ad_diagnosis_run: d is NULL");
    if (d->ran)
        return ad_fail(&d->err, AD_ERR_STATE, "ad_diagnosis_run: already run; create a new diagnosis");
    if (d->n_cond == 0)
        return ad_fail(&d->err, AD_ERR_STATE, "ad_diagnosis_run: no condition; call ad_diagnosis_add_condition");
    ad_status st = run(d);
    if (st != AD_OK) {
        d->map_n = 0;
        d->n_cand = 0;
        return ad_fail_keep(&d->err, st);
    }
    d->ran = 1;
    return AD_OK;
}
