/* Selection (mismatch.md B6): the acceptance threshold from a parametric bootstrap on null
 * data, the three acceptance tests, the verdict, the final model's residual structure and the
 * leave-one-condition-out check.
 *
 * Threshold: B null datasets y* = re-tuned baseline + AR(1) noise at the estimated (σ, ρ) of
 * each channel (+ the emulator's realisation error a_i z_i where the noise model has it); every candidate and the null are fitted to each (from the null point); the
 * threshold is the 95th percentile of max_k ΔBIC_k, at least min_threshold. This calibrates
 * the family-wise false-positive rate over the catalogue and sidesteps the boundary problem of
 * one-sided strengths, whose likelihood ratio is a χ̄² mixture (Self & Liang, JASA 82, 1987). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <gsl/gsl_sort.h>
#include <gsl/gsl_statistics_double.h>

#include "diagnose/diagnose_internal.h"

static ad_status bootstrap(ad_diagnosis *d, double *q95)
{
    const int B = d->def.bootstrap_sets;
    double *data[DG_MAX_CONDITIONS * DG_NCH] = {0};
    double *maxima = malloc((size_t)B * sizeof *maxima);
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    ad_status st = maxima && rng ? AD_OK : ad_fail(&d->err, AD_ERR_NOMEM, "diagnosis: out of memory");
    for (int i = 0; st == AD_OK && i < d->n_cond; i++)
        for (int ch = 0; ch < DG_NCH; ch++)
            if (d->cond[i].has[ch] && !(data[i * DG_NCH + ch] = malloc(d->cond[i].n * sizeof(double))))
                st = ad_fail(&d->err, AD_ERR_NOMEM, "diagnosis: out of memory");
    if (rng)
        gsl_rng_set(rng, d->def.seed);
    const double ln_neff = log(d->n_eff);
    for (int b = 0; st == AD_OK && b < B; b++) {
        for (int i = 0; i < d->n_cond; i++) {
            const dg_cond *c = &d->cond[i];
            for (int ch = 0; ch < DG_NCH; ch++) {
                if (!c->has[ch])
                    continue;
                const double sg = c->sigma[ch], rho = c->rho[ch], si = sg * sqrt(1 - rho * rho);
                double e = gsl_ran_gaussian(rng, sg);
                for (size_t k = 0; k < c->n; k++) {
                    if (k > 0)
                        e = rho * e + gsl_ran_gaussian(rng, si);
                    data[i * DG_NCH + ch][k] = c->null_g[ch][k] + e;
                }
                if (c->emu_on) {
                    /* the emulator's realisation error: a_k z_k, z a unit AR(1) (ρ_e) */
                    const double re = c->emu_rho[ch], zi = sqrt(1 - re * re);
                    double z = gsl_ran_gaussian(rng, 1.0);
                    for (size_t k = 0; k < c->n; k++) {
                        if (k > 0)
                            z = re * z + gsl_ran_gaussian(rng, zi);
                        data[i * DG_NCH + ch][k] += c->emu_a[ch][k] * z;
                    }
                }
            }
        }
        dg_fit f0, fk;
        st = dg_fit_run(d, AD_EFFECT_NONE, NULL, NULL, data, 1, &f0);
        double mx = -INFINITY;
        for (int k = 1; st == AD_OK && k < d->n_cand; k++) {
            st = dg_fit_run(d, d->cand[k].effect, NULL, NULL, data, 1, &fk);
            const double delta = f0.chi2 - fk.chi2 - fk.np * ln_neff;
            mx = delta > mx ? delta : mx;
        }
        maxima[b] = mx;
    }
    if (st == AD_OK) {
        gsl_sort(maxima, 1, (size_t)B);
        *q95 = d->n_cand > 1 ? gsl_stats_quantile_from_sorted_data(maxima, 1, (size_t)B, 0.95) : 0.0;
    }
    for (int i = 0; i < DG_MAX_CONDITIONS * DG_NCH; i++)
        free(data[i]);
    free(maxima);
    gsl_rng_free(rng);
    return st;
}

/* Leave one condition out: fit the null and effect on the others, predict the one left out. */
ad_status dg_loco(ad_diagnosis *d, int effect, ad_diagnosis_summary *s)
{
    int use[DG_MAX_CONDITIONS];
    double ss0 = 0, ss1 = 0;
    size_t nn = 0;
    for (int h = 0; h < d->n_cond; h++) {
        for (int i = 0; i < d->n_cond; i++)
            use[i] = i != h;
        dg_fit f0, f1;
        AD_TRY(dg_fit_run(d, AD_EFFECT_NONE, NULL, use, NULL, 1, &f0));
        AD_TRY(dg_fit_run(d, effect, NULL, use, NULL, d->def.starts, &f1));
        dg_cond *c = &d->cond[h];
        double *out[DG_NCH];
        for (int ch = 0; ch < DG_NCH; ch++)
            out[ch] = c->has[ch] ? c->scratch[ch] : NULL;
        AD_TRY(dg_model_eval(d, c, &f0, out));
        for (size_t k = 0; k < c->n; k++)
            ss0 += (c->y[DG_F][k] - out[DG_F][k]) * (c->y[DG_F][k] - out[DG_F][k]);
        AD_TRY(dg_model_eval(d, c, &f1, out));
        for (size_t k = 0; k < c->n; k++)
            ss1 += (c->y[DG_F][k] - out[DG_F][k]) * (c->y[DG_F][k] - out[DG_F][k]);
        nn += c->n;
    }
    s->loco_conditions = d->n_cond;
    s->loco_rms_null_N = sqrt(ss0 / (double)nn);
    s->loco_rms_effect_N = sqrt(ss1 / (double)nn);
    return AD_OK;
}

static double force_rms(const ad_diagnosis *d, int which)
{
    double ss = 0;
    size_t nn = 0;
    for (int i = 0; i < d->n_cond; i++) {
        const dg_cond *c = &d->cond[i];
        const double *g = which == 0 ? c->base_g[DG_F] : which == 1 ? c->null_g[DG_F] : c->final_g[DG_F];
        for (size_t k = 0; k < c->n; k++)
            ss += (c->y[DG_F][k] - g[k]) * (c->y[DG_F][k] - g[k]);
        nn += c->n;
    }
    return sqrt(ss / (double)nn);
}

/* Whether candidate k ties with candidate b: above the threshold, in bounds, and within the
 * ambiguity band in ΔBIC or fitting as well (χ² within the band) with more parameters — a
 * parameter count alone does not tell which physics it is. */
static int ties(const ad_diagnosis *d, int k, int b, double threshold)
{
    const ad_candidate *c = &d->cand[k], *bc = &d->cand[b];
    return k != b && c->delta_bic > threshold && c->in_bounds &&
           (c->delta_bic >= bc->delta_bic - d->def.ambiguity_delta_bic ||
            c->chi2 <= bc->chi2 + d->def.ambiguity_delta_bic);
}

void dg_summary_take(ad_diagnosis_summary *s, const ad_candidate *c)
{
    s->effect = c->effect;
    s->n_params = c->n_params;
    for (int k = 0; k < c->n_params; k++) {
        s->params[k] = c->params[k];
        s->ci_lo[k] = c->ci_lo[k];
        s->ci_hi[k] = c->ci_hi[k];
    }
}

void dg_summary_partial(ad_diagnosis_summary *s, int effect)
{
    s->verdict = AD_VERDICT_UNEXPLAINED;
    s->advice[0] = '\0';
    s->effect = AD_EFFECT_NONE;
    s->partial_effect = effect;
    s->n_tied = s->n_params = 0;
}

void dg_summary_refuted(ad_diagnosis_summary *s, int effect)
{
    dg_summary_partial(s, effect);
    s->confirmed_by_rerun = 0;
    s->effect2 = AD_EFFECT_NONE;
    s->n_params2 = 0;
    s->loco_conditions = 0;
}

/* Lists b and its ties in s->tied, and the measurements that would tell them apart. */
static void list_ties(const ad_diagnosis *d, int b, ad_diagnosis_summary *s)
{
    const ad_candidate *bc = &d->cand[b];
    dg_summary_take(s, bc);
    s->n_tied = 0;
    s->tied[s->n_tied++] = bc->effect;
    for (int k = 1; k < d->n_cand; k++)
        if (ties(d, k, b, s->threshold))
            s->tied[s->n_tied++] = d->cand[k].effect;
    size_t len = (size_t)snprintf(s->advice, sizeof s->advice, "to tell apart:");
    for (int k = 0; k < s->n_tied && len < sizeof s->advice; k++)
        len += (size_t)snprintf(s->advice + len, sizeof s->advice - len, " %s: %s;",
                                ad_effect_name(s->tied[k]), ad_effect_discriminator(s->tied[k]));
    if (!bc->identifiable && len < sizeof s->advice)
        snprintf(s->advice + len, sizeof s->advice - len, " %s", bc->warning);
}

/* Final curves and residual structure of candidate k. */
static ad_status final_of(ad_diagnosis *d, int k, ad_diagnosis_summary *s)
{
    double *gf[DG_MAX_CONDITIONS];
    for (int i = 0; i < d->n_cond; i++)
        gf[i] = d->cond[i].final_g[DG_F];
    AD_TRY(dg_fit_curves(d, &d->fits[k], 1));
    AD_TRY(dg_structure(d, d->fits[k].s, gf, &s->ljung_box_p, &s->max_segment_sigma, &s->residual_term_kappa));
    s->residual_structured = s->ljung_box_p < d->def.ljung_box_p || s->max_segment_sigma > d->def.segment_sigma;
    s->rms_after_N = force_rms(d, 2);
    return AD_OK;
}

/* The forward step (mismatch.md B2.6): with the chosen effect held at its fit, fit every other
 * candidate on top; the best whose ΔBIC against the first alone passes the same threshold, whose
 * interval excludes its null, that is in bounds and moves a feature beyond the first's curves,
 * joins if it leaves the residual unstructured. */
static ad_status forward_step(ad_diagnosis *d, int best, ad_diagnosis_summary *s)
{
    const dg_fit *f1 = &d->fits[best];
    const int e1 = f1->effect;
    const double ln_neff = log(d->n_eff);
    int found = 0;
    dg_fit f2, bestf;
    ad_candidate c2, bestc;
    for (int k = 1; k < d->n_cand; k++) {
        const int e2 = d->cand[k].effect;
        if (e2 == e1 || (dg_emulated(d, e1) && dg_emulated(d, e2)))
            continue;
        AD_TRY(dg_fit_run(d, e2, f1, NULL, NULL, d->def.starts, &f2));
        dg_candidate_fill(d, &f2, &c2);
        c2.delta_bic = f1->chi2 - f2.chi2 - f2.np * ln_neff;
        AD_TRY(dg_candidate_features(d, &f2, 1, &c2));
        c2.accepted = c2.delta_bic > s->threshold && c2.ci_excludes_null && c2.in_bounds &&
                      c2.feature_sigma > d->def.feature_sigma;
        if (c2.accepted && (!found || c2.delta_bic > bestc.delta_bic)) {
            found = 1;
            bestf = f2;
            bestc = c2;
        }
    }
    if (!found)
        return AD_OK;
    /* the first was fitted without the second: refit each with the other held, twice (block
     * coordinate descent; each interval is conditional on the other effect) */
    dg_fit f1b = *f1;
    for (int round = 0; round < 2; round++) {
        AD_TRY(dg_fit_run(d, e1, &bestf, NULL, NULL, d->def.starts, &f1b));
        AD_TRY(dg_fit_run(d, bestf.effect, &f1b, NULL, NULL, d->def.starts, &bestf));
    }
    dg_candidate_fill(d, &bestf, &bestc);
    bestc.delta_bic = f1->chi2 - bestf.chi2 - bestf.np * ln_neff;
    /* the pair's curves become the final ones if they leave no structure */
    d->fits[DG_PAIR_SLOT] = bestf;
    ad_diagnosis_summary trial = *s;
    AD_TRY(final_of(d, DG_PAIR_SLOT, &trial));
    if (trial.residual_structured) {
        AD_TRY(final_of(d, best, s)); /* back to the first alone */
        return AD_OK;
    }
    *s = trial;
    for (int k = 0; k < f1b.np; k++) {
        s->params[k] = f1b.theta[k];
        s->ci_lo[k] = f1b.ci_lo[k];
        s->ci_hi[k] = f1b.ci_hi[k];
    }
    d->has_pair = 1;
    d->pair = bestf;
    d->pair_cand = bestc;
    s->effect2 = bestc.effect;
    s->n_params2 = bestc.n_params;
    for (int k = 0; k < bestc.n_params; k++) {
        s->params2[k] = bestc.params[k];
        s->ci_lo2[k] = bestc.ci_lo[k];
        s->ci_hi2[k] = bestc.ci_hi[k];
    }
    s->delta_bic2 = bestc.delta_bic;
    return AD_OK;
}

ad_status dg_select(ad_diagnosis *d)
{
    ad_diagnosis_summary *s = &d->summary;
    memset(s, 0, sizeof *s);
    if (!isnan(d->def.threshold)) {
        s->bootstrap_q95 = NAN;
        s->threshold = d->def.threshold;
    } else {
        double q95 = 0;
        if (d->n_cand > 1)
            AD_TRY(bootstrap(d, &q95));
        s->bootstrap_q95 = q95;
        s->bootstrap_sets = d->def.bootstrap_sets;
        s->threshold = fmax(q95, d->def.min_threshold);
    }
    s->strength_scale = d->fits[0].s;
    s->strength_banked = d->n_cond > 0;
    for (int i = 0; i < d->n_cond; i++)
        s->strength_banked &= d->cond[i].emu_s != NULL;
    s->rms_before_N = force_rms(d, 0);
    s->rms_null_N = force_rms(d, 1);
    s->effect = AD_EFFECT_NONE;
    s->effect2 = AD_EFFECT_NONE;
    s->partial_effect = AD_EFFECT_NONE;
    s->null_run_margin_bic = NAN;
    s->rms_null_run_N = NAN;
    s->null_run_strength = NAN;
    s->at_rest_z = NAN;
    s->null_at_rest_z = NAN;
    /* acceptance: ΔBIC beyond the threshold, CI excluding the null, a feature moved */
    int best = -1;
    for (int k = 1; k < d->n_cand; k++) {
        ad_candidate *c = &d->cand[k];
        c->accepted = c->delta_bic > s->threshold && c->ci_excludes_null && c->in_bounds &&
                      c->feature_sigma > d->def.feature_sigma;
        if (c->accepted && (best < 0 || c->delta_bic > d->cand[best].delta_bic))
            best = k;
    }
    if (best < 0) {
        AD_TRY(final_of(d, 0, s));
        if (!s->residual_structured) {
            s->verdict = AD_VERDICT_NO_MISMATCH;
            snprintf(s->message, sizeof s->message,
                     "no candidate passes (threshold ΔBIC %.3g); residual at the noise level "
                     "(Ljung-Box p %.3g, largest PELT segment %.3g sigma)",
                     s->threshold, s->ljung_box_p, s->max_segment_sigma);
            return AD_OK;
        }
        /* structured, nothing accepted: does a candidate account for it all the same? Not
         * identifiable with these channels: it ties with a re-tuning, and the verdict is
         * ambiguous (mismatch.md C6: a confound is said, not resolved by a pick). Identifiable
         * but moving no feature beyond the re-tuned baseline's reach, or its interval covering
         * the null: unexplained (mismatch.md B6: ambiguous is a tie among candidates that
         * pass; until 2026-12-23 this case was ambiguous too, docs/diagnosis.md §13), the
         * candidate named with the measurement that would tell it from a re-tuning. */
        const double lb = s->ljung_box_p, seg = s->max_segment_sigma;
        int plaus = -1;
        for (int k = 1; k < d->n_cand; k++)
            if (d->cand[k].delta_bic > s->threshold && d->cand[k].in_bounds &&
                (plaus < 0 || d->cand[k].delta_bic > d->cand[plaus].delta_bic))
                plaus = k;
        char why[200] = "";
        if (plaus > 0) {
            AD_TRY(final_of(d, plaus, s));
            const ad_candidate *pc = &d->cand[plaus];
            if (!s->residual_structured && !pc->identifiable) {
                s->verdict = AD_VERDICT_AMBIGUOUS;
                list_ties(d, plaus, s);
                snprintf(s->message, sizeof s->message,
                         "%s accounts for the structured residual (ΔBIC %.3g > %.3g) but is not identifiable "
                         "with these channels", ad_effect_name(pc->effect), pc->delta_bic, s->threshold);
                return AD_OK;
            }
            if (!s->residual_structured) {
                snprintf(why, sizeof why, "; %s would account for it (ΔBIC %.3g) but %s", ad_effect_name(pc->effect),
                         pc->delta_bic, !pc->ci_excludes_null ? "its interval covers the null value"
                         : "moves no feature beyond the re-tuned baseline's by the required sigma");
                snprintf(s->advice, sizeof s->advice, "to tell %s from a re-tuning: %s", ad_effect_name(pc->effect),
                         ad_effect_discriminator(pc->effect));
            }
        }
        AD_TRY(final_of(d, 0, s)); /* the curves after are the re-tuned baseline's */
        s->verdict = AD_VERDICT_UNEXPLAINED;
        snprintf(s->message, sizeof s->message,
                 "no candidate passes (threshold ΔBIC %.3g) but the residual is structured "
                 "(Ljung-Box p %.3g, PELT segment %.3g sigma)%s",
                 s->threshold, lb, seg, why[0] ? why : ": physics outside the catalogue");
        return AD_OK;
    }
    AD_TRY(final_of(d, best, s));
    const ad_candidate *bc = &d->cand[best];
    list_ties(d, best, s);
    if (s->residual_structured && d->def.second_effect)
        AD_TRY(forward_step(d, best, s));
    if (s->n_tied > 1 || !bc->identifiable) {
        s->verdict = AD_VERDICT_AMBIGUOUS;
        /* a tie that fits better than the chosen one, having failed an acceptance test (the
           2026-12-23 proof: a sensor offset on a rig with no force before contact moves no
           feature by 2 σ, and a tilt, which fits far worse, does) */
        int better = -1;
        for (int k = 1; k < d->n_cand; k++)
            if (ties(d, k, best, s->threshold) && d->cand[k].delta_bic > bc->delta_bic &&
                (better < 0 || d->cand[k].delta_bic > d->cand[better].delta_bic))
                better = k;
        if (better > 0)
            snprintf(s->message, sizeof s->message,
                     "%s is the best accepted candidate (ΔBIC %.3g > %.3g) but %s fits better (ΔBIC %.3g) "
                     "without passing every acceptance test", ad_effect_name(bc->effect), bc->delta_bic,
                     s->threshold, ad_effect_name(d->cand[better].effect), d->cand[better].delta_bic);
        else
            snprintf(s->message, sizeof s->message, "%s fits best (ΔBIC %.3g > %.3g) but %s",
                     ad_effect_name(bc->effect), bc->delta_bic, s->threshold,
                     s->n_tied > 1 ? "other candidates fit as well" : "it is not identifiable with these channels");
    } else if (s->residual_structured) {
        dg_summary_partial(s, bc->effect); /* the curves after are the partial candidate's */
        snprintf(s->message, sizeof s->message,
                 "%s improves the fit (ΔBIC %.3g) but leaves a structured residual (Ljung-Box p %.3g, "
                 "PELT segment %.3g sigma): not explained by the catalogue", ad_effect_name(bc->effect),
                 bc->delta_bic, s->ljung_box_p, s->max_segment_sigma);
    } else {
        s->verdict = AD_VERDICT_EXPLAINED;
        s->advice[0] = '\0';
        if (s->effect2 >= 0)
            snprintf(s->message, sizeof s->message,
                     "explained by %s (ΔBIC %.3g) and %s on top of it (ΔBIC %.3g; threshold %.3g)",
                     ad_effect_name(bc->effect), bc->delta_bic, ad_effect_name(s->effect2), s->delta_bic2,
                     s->threshold);
        else
            snprintf(s->message, sizeof s->message,
                     "explained by %s: ΔBIC %.3g > threshold %.3g, CI excludes the null, moves %s by %.3g sigma",
                     ad_effect_name(bc->effect), bc->delta_bic, s->threshold, bc->feature, bc->feature_sigma);
    }
    if (d->n_cond >= 2 && s->verdict != AD_VERDICT_UNEXPLAINED)
        AD_TRY(dg_loco(d, bc->effect, s));
    return AD_OK;
}
