/* Re-scoring a candidate on real DEM re-runs at its fitted values (mismatch.md B5: report
 * the improvement on the re-run, not on the emulator or the transform), and the re-run as the
 * judge of the structure a transform leaves (ad_diagnosis_confirm). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "diagnose/diagnose_internal.h"

/* The final curves before a re-score, to put back or to forget. */
typedef struct final_curves {
    double *g[DG_MAX_CONDITIONS][DG_NCH];
} final_curves;

static void final_forget(final_curves *fc)
{
    for (int i = 0; i < DG_MAX_CONDITIONS; i++)
        for (int ch = 0; ch < DG_NCH; ch++) {
            free(fc->g[i][ch]);
            fc->g[i][ch] = NULL;
        }
}

static void final_put_back(ad_diagnosis *d, final_curves *fc)
{
    for (int i = 0; i < d->n_cond; i++)
        for (int ch = 0; ch < DG_NCH; ch++)
            if (fc->g[i][ch])
                memcpy(d->cond[i].final_g[ch], fc->g[i][ch], d->cond[i].n * sizeof **fc->g[i]);
    final_forget(fc);
}

/* The re-runs, made at bond strength × strength, stand in for the baselines while the
 * strength scale is fitted again from there (the strength bank's change from that strength
 * on top: emu_s(s) − emu_s(strength)); the residual's structure is read as the summary's is.
 * The re-runs' curves are left as the final ones, the earlier ones in *was (the caller puts
 * them back or forgets them; on an error they are back). */
static ad_status rescore_on(ad_diagnosis *d, int k, const ad_recording *const *runs, int n, double strength,
                            final_curves *was, ad_rescore *out)
{
    const int effect = d->cand[k].effect;
    if (n != d->n_cond)
        return ad_fail(&d->err, AD_ERR_INVALID, "ad_diagnosis_rescore: n = %d runs; must be the %d conditions",
                       n, d->n_cond);
    memset(was, 0, sizeof *was);
    const int banked = d->summary.strength_banked;
    if (!isfinite(strength) || (banked ? !(strength >= d->s_lo && strength <= d->s_hi) : strength != 1.0))
        return ad_fail(&d->err, AD_ERR_INVALID,
                       "ad_diagnosis_rescore: strength = %g; must be %s", strength,
                       banked ? "within the strength banks' span" : "1 (a condition has no strength bank)");
    dg_trace tr[DG_MAX_CONDITIONS], at[DG_MAX_CONDITIONS];
    int swapped[DG_MAX_CONDITIONS] = {0};
    memset(tr, 0, sizeof tr);
    memset(at, 0, sizeof at);
    ad_status st = AD_OK;
    /* the strength bank's curve at the re-runs' strength, in place of its curve at 1 */
    for (int i = 0; st == AD_OK && banked && strength != 1.0 && i < n; i++) {
        dg_cond *c = &d->cond[i];
        st = dg_trace_alloc(&at[i], DG_EMU_MAX_POINTS, c->has);
        if (st == AD_OK)
            st = dg_emulator_eval(c->emu_s, strength, &at[i]);
        if (st == AD_OK) {
            const dg_trace t = c->emu_s_null;
            c->emu_s_null = at[i];
            at[i] = t;
            swapped[i] = 1;
        }
    }
    for (int i = 0; st == AD_OK && i < n; i++) {
        if (!runs[i])
            st = ad_fail(NULL, AD_ERR_NULL, "ad_diagnosis_rescore: runs[%d] is NULL", i);
        else
            st = dg_trace_from_recording(runs[i], "a re-run", &tr[i]);
        for (int ch = 0; st == AD_OK && ch < DG_NCH; ch++)
            if (d->cond[i].has[ch] && !tr[i].ch[ch])
                st = ad_fail(NULL, AD_ERR_INVALID, "ad_diagnosis_rescore: runs[%d] lacks column %s", i,
                             dg_channel_names[ch]);
    }
    dg_trace saved[DG_MAX_CONDITIONS];
    dg_ref saved_ref[DG_MAX_CONDITIONS];
    if (st == AD_OK) {
        for (int i = 0; i < n; i++) {
            saved[i] = d->cond[i].base;
            saved_ref[i] = d->cond[i].ref;
            d->cond[i].base = tr[i];
            d->cond[i].base_rerun = 1;
            dg_reference(&tr[i], d->def.onset_fraction, &d->cond[i].ref);
            /* the final curves are overwritten below */
            for (int ch = 0; st == AD_OK && ch < DG_NCH; ch++)
                if (d->cond[i].has[ch]) {
                    was->g[i][ch] = malloc(d->cond[i].n * sizeof **was->g[i]);
                    if (!was->g[i][ch])
                        st = ad_fail(&d->err, AD_ERR_NOMEM, "ad_diagnosis_rescore: out of memory");
                    else
                        memcpy(was->g[i][ch], d->cond[i].final_g[ch], d->cond[i].n * sizeof **was->g[i]);
                }
        }
        dg_fit f;
        if (st == AD_OK)
            st = dg_fit_run_from(d, AD_EFFECT_NONE, NULL, NULL, NULL, 1, strength, &f);
        if (st == AD_OK)
            st = dg_fit_curves(d, &f, 1);
        double lb = 1.0, seg = 0.0;
        double *gf[DG_MAX_CONDITIONS];
        for (int i = 0; i < n; i++)
            gf[i] = d->cond[i].final_g[DG_F];
        if (st == AD_OK)
            st = dg_structure(d, f.s, gf, &lb, &seg, NULL);
        double ss = 0;
        size_t nn = 0;
        for (int i = 0; st == AD_OK && i < n; i++) {
            const dg_cond *c = &d->cond[i];
            for (size_t j = 0; j < c->n; j++)
                ss += (c->y[DG_F][j] - gf[i][j]) * (c->y[DG_F][j] - gf[i][j]);
            nn += c->n;
        }
        for (int i = 0; i < n; i++) {
            d->cond[i].base = saved[i];
            d->cond[i].base_rerun = 0;
            d->cond[i].ref = saved_ref[i];
        }
        if (st != AD_OK)
            final_put_back(d, was);
        if (st == AD_OK) {
            memset(out, 0, sizeof *out);
            out->effect = effect;
            out->chi2 = f.chi2;
            out->strength_scale = f.s;
            /* the effect's parameter was fitted: it counts in the penalty */
            out->delta_bic = d->cand[0].bic - (f.chi2 + (ad_effect_param_count(effect) + 1.0) * log(d->n_eff));
            out->rms_emulator_N = d->cand[k].rms_after_N;
            out->rms_rerun_N = sqrt(ss / (double)nn);
            out->rms_null_N = d->summary.rms_null_N;
            out->ljung_box_p = lb;
            out->max_segment_sigma = seg;
            out->residual_structured = lb < d->def.ljung_box_p || seg > d->def.segment_sigma;
            out->at_rest_z = NAN;
            out->at_rest_level_N = NAN;
            d->rescore = *out;
            d->rescored = 1;
        }
    }
    for (int i = 0; i < n; i++) {
        dg_trace_free(&tr[i]);
        if (swapped[i]) { /* the curve at 1 back in place */
            const dg_trace t = d->cond[i].emu_s_null;
            d->cond[i].emu_s_null = at[i];
            at[i] = t;
        }
        if (at[i].t)
            dg_trace_free(&at[i]);
    }
    return st == AD_OK ? AD_OK : ad_fail_keep(&d->err, st);
}

static int candidate_index(const ad_diagnosis *d, int effect)
{
    for (int i = 1; i < d->n_cand; i++)
        if (d->cand[i].effect == effect)
            return i;
    return -1;
}

ad_status ad_diagnosis_rescore_at(ad_diagnosis *d, int effect, const ad_recording *const *runs, int n,
                                  double strength, ad_rescore *out)
{
    if (!d || !runs || !out)
        return ad_fail(d ? &d->err : NULL, AD_ERR_NULL, "ad_diagnosis_rescore: NULL argument");
    if (!d->ran)
        return ad_fail(&d->err, AD_ERR_STATE, "ad_diagnosis_rescore: call ad_diagnosis_run first");
    const int k = candidate_index(d, effect);
    if (k < 0)
        return ad_fail(&d->err, AD_ERR_INVALID,
                       "ad_diagnosis_rescore: effect %d (%s) is not a fitted candidate", effect,
                       ad_effect_name(effect));
    final_curves was;
    AD_TRY(rescore_on(d, k, runs, n, strength, &was, out));
    final_put_back(d, &was); /* a re-score reports; the final curves stay the fit's */
    return AD_OK;
}

ad_status ad_diagnosis_rescore(ad_diagnosis *d, int effect, const ad_recording *const *runs, int n,
                               ad_rescore *out)
{
    return ad_diagnosis_rescore_at(d, effect, runs, n, 1.0, out);
}

/* An explained verdict the DEM re-run does not bear out: the re-run at the fitted values
 * fits the recording no better than the calibrated simulation did (force RMS before), so the
 * fit has not improved (the "show the fit improve"; docs/diagnosis.md §6). The
 * verdict becomes UNEXPLAINED, the effect named as the partial one; the curves stay the fit's. */
static void refute(ad_diagnosis *d, const ad_rescore *rs)
{
    ad_diagnosis_summary *s = &d->summary;
    const int effect = s->effect;
    dg_summary_refuted(s, effect);
    s->refuted_by_rerun = 1;
    snprintf(s->message, sizeof s->message,
             "%s fits through its %s (force RMS %.4g N) but the DEM run at its fitted values fits the "
             "recording no better than the calibrated simulation (%.4g N against %.4g N before): the fit "
             "does not improve; not explained by the catalogue",
             ad_effect_name(effect), dg_emulated(d, effect) ? "emulator" : "transform",
             s->rms_after_N, rs->rms_rerun_N, s->rms_before_N);
}

ad_status ad_diagnosis_confirm(ad_diagnosis *d, const ad_recording *const *runs, int n, double strength,
                               ad_rescore *out)
{
    if (!d || !runs || !out)
        return ad_fail(d ? &d->err : NULL, AD_ERR_NULL, "ad_diagnosis_confirm: NULL argument");
    if (!d->ran)
        return ad_fail(&d->err, AD_ERR_STATE, "ad_diagnosis_confirm: call ad_diagnosis_run first");
    ad_diagnosis_summary *s = &d->summary;
    const int judge_explained = s->verdict == AD_VERDICT_EXPLAINED && !s->confirmed_by_rerun;
    if (!judge_explained && (s->verdict != AD_VERDICT_UNEXPLAINED || s->partial_effect < 0 || s->refuted_by_rerun ||
                             s->refuted_at_rest || s->refuted_by_null_run))
        return ad_fail(&d->err, AD_ERR_STATE,
                       "ad_diagnosis_confirm: the verdict holds no effect for a DEM re-run to judge (neither "
                       "explained through a transform or emulator, nor an accepted candidate that left "
                       "structure; or judged already, or refuted at rest or by the null's run)");
    const int k = candidate_index(d, judge_explained ? s->effect : s->partial_effect);
    if (k < 0)
        return ad_fail(&d->err, AD_ERR_STATE, "ad_diagnosis_confirm: the effect is not a candidate");
    /* the re-runs' curves become the final ones only if they confirm a partial effect */
    final_curves was;
    AD_TRY(rescore_on(d, k, runs, n, strength, &was, out));
    const int improves = out->rms_rerun_N < s->rms_before_N;
    if (judge_explained) {
        final_put_back(d, &was);
        if (!improves)
            refute(d, out);
        return AD_OK;
    }
    if (out->residual_structured || !(out->delta_bic > s->threshold) || !improves) {
        final_put_back(d, &was);
        return AD_OK;
    }
    final_forget(&was);
    const ad_candidate *c = &d->cand[k];
    const double lb_t = s->ljung_box_p, seg_t = s->max_segment_sigma;
    s->verdict = AD_VERDICT_EXPLAINED;
    s->confirmed_by_rerun = 1;
    dg_summary_take(s, c);
    s->n_tied = 1;
    s->tied[0] = c->effect;
    s->ljung_box_p = out->ljung_box_p;
    s->max_segment_sigma = out->max_segment_sigma;
    s->residual_structured = 0;
    s->rms_after_N = out->rms_rerun_N;
    s->advice[0] = '\0';
    snprintf(s->message, sizeof s->message,
             "explained by %s: ΔBIC %.3g > threshold %.3g, CI excludes the null; its transform leaves "
             "structure (Ljung-Box p %.3g, PELT segment %.3g sigma), the DEM run at the fitted values "
             "does not (p %.3g, %.3g sigma; ΔBIC %.3g)",
             ad_effect_name(c->effect), c->delta_bic, s->threshold, lb_t, seg_t, out->ljung_box_p,
             out->max_segment_sigma, out->delta_bic);
    if (d->n_cond >= 2)
        AD_TRY(dg_loco(d, c->effect, s));
    return AD_OK;
}

ad_status ad_diagnosis_rescore_null(ad_diagnosis *d, const ad_recording *const *runs, int n, double strength,
                                    ad_rescore *out)
{
    if (!d || !runs || !out)
        return ad_fail(d ? &d->err : NULL, AD_ERR_NULL, "ad_diagnosis_rescore_null: NULL argument");
    if (!d->ran)
        return ad_fail(&d->err, AD_ERR_STATE, "ad_diagnosis_rescore_null: call ad_diagnosis_run first");
    const ad_rescore kept = d->rescore;
    const int kept_flag = d->rescored;
    final_curves was;
    AD_TRY(rescore_on(d, 0, runs, n, strength, &was, out));
    /* the reading at rest against the null's runs (its final curves now), where the
       diagnosis's own final curves (in was) carry no load too */
    double *nul[DG_MAX_CONDITIONS], *fin[DG_MAX_CONDITIONS];
    for (int i = 0; i < d->n_cond; i++) {
        nul[i] = d->cond[i].final_g[DG_F];
        fin[i] = was.g[i][DG_F];
    }
    ad_at_rest ar;
    ad_status st = dg_at_rest(d, nul, 0.0, fin, dg_sensor_offset(&d->summary), 0.0, &ar);
    final_put_back(d, &was);
    if (st != AD_OK)
        return st;
    out->at_rest_z = ar.checked ? ar.z : NAN;
    out->at_rest_level_N = ar.checked ? ar.level_N : NAN;
    d->rescore = kept;
    d->rescored = kept_flag;
    return AD_OK;
}

ad_status ad_diagnosis_judge_by_null_run(ad_diagnosis *d, const ad_recording *const *runs, int n, double strength,
                                         double at_rest_z, ad_rescore *out)
{
    if (!d || !runs)
        return ad_fail(d ? &d->err : NULL, AD_ERR_NULL, "ad_diagnosis_judge_by_null_run: NULL argument");
    if (!d->ran)
        return ad_fail(&d->err, AD_ERR_STATE, "ad_diagnosis_judge_by_null_run: call ad_diagnosis_run first");
    if (!(at_rest_z == 0 || (at_rest_z >= 1 && at_rest_z <= 1000)))
        return ad_fail(&d->err, AD_ERR_INVALID,
                       "ad_diagnosis_judge_by_null_run: at_rest_z = %g; must be 0 or in [1, 1000]", at_rest_z);
    ad_diagnosis_summary *s = &d->summary;
    if ((s->verdict != AD_VERDICT_EXPLAINED && s->verdict != AD_VERDICT_AMBIGUOUS) || !d->rescored ||
        d->rescore.effect != s->effect || isfinite(s->null_run_margin_bic))
        return ad_fail(&d->err, AD_ERR_STATE,
                       "ad_diagnosis_judge_by_null_run: needs an explained or ambiguous verdict whose effect's "
                       "DEM re-runs were scored (ad_diagnosis_confirm or ad_diagnosis_rescore_at), not judged yet");
    /* the null's re-score, the effect's kept as the diagnosis's */
    const ad_rescore eff = d->rescore;
    ad_rescore nul;
    AD_TRY(ad_diagnosis_rescore_null(d, runs, n, strength, &nul));
    if (out)
        *out = nul;
    /* both re-scores are against the same BIC of the emulated null: their difference is the
       effect's gain over the null's DEM run, its parameters' penalty included */
    s->null_run_margin_bic = eff.delta_bic - nul.delta_bic;
    s->rms_null_run_N = nul.rms_rerun_N;
    s->null_run_strength = strength;
    s->null_at_rest_z = nul.at_rest_z;
    if (s->null_run_margin_bic > s->threshold)
        return AD_OK;
    /* the reading at rest judges the judge: a null run it refutes refutes nothing the final
       model explains there */
    int at_rest_neither = 0;
    if (at_rest_z > 0 && nul.at_rest_z > at_rest_z) {
        ad_at_rest fin;
        AD_TRY(dg_final_at_rest(d, &fin));
        if (fin.checked && !isfinite(s->at_rest_z))
            s->at_rest_z = fin.z;
        if (fin.checked && fin.z <= at_rest_z) {
            s->null_refuted_at_rest = 1;
            return AD_OK;
        }
        at_rest_neither = 1;
    }
    const int effect = s->effect;
    const int no_mismatch = !nul.residual_structured && !at_rest_neither;
    dg_summary_refuted(s, effect);
    s->refuted_by_null_run = 1;
    if (no_mismatch) {
        s->verdict = AD_VERDICT_NO_MISMATCH;
        s->partial_effect = AD_EFFECT_NONE;
    }
    snprintf(s->message, sizeof s->message,
             "%s fits (DEM re-run force RMS %.4g N) but the model's DEM run without it at the same bond "
             "strength (x %.4g) fits as well (%.4g N; ΔBIC margin %.3g, threshold %.3g): re-tuning explains "
             "%s; %s",
             ad_effect_name(effect), eff.rms_rerun_N, strength, nul.rms_rerun_N, s->null_run_margin_bic,
             s->threshold, no_mismatch ? "the recording" : "as much",
             no_mismatch ? "no mismatch (the null run's residual is at the noise level)"
             : at_rest_neither ? "but where the model carries no load the reading is neither's: not explained by "
                                 "the catalogue"
                               : "the residual it leaves is structured: not explained by the catalogue");
    return AD_OK;
}
