/* Re-scoring a candidate on real DEM re-runs at its fitted values (mismatch.md B5: report
 * the improvement on the re-run, not on the emulator or the transform). */
#include <math.h>
#include <string.h>

#include "diagnose/diagnose_internal.h"

ad_status ad_diagnosis_rescore(ad_diagnosis *d, int effect, const ad_recording *const *runs, int n,
                               ad_rescore *out)
{
    if (!d || !runs || !out)
        return ad_fail(d ? &d->err : NULL, AD_ERR_NULL, "ad_diagnosis_rescore: NULL argument");
    if (!d->ran)
        return ad_fail(&d->err, AD_ERR_STATE, "ad_diagnosis_rescore: call ad_diagnosis_run first");
    int k = -1;
    for (int i = 1; i < d->n_cand; i++)
        if (d->cand[i].effect == effect)
            k = i;
    if (k < 0)
        return ad_fail(&d->err, AD_ERR_INVALID,
                       "ad_diagnosis_rescore: effect %d (%s) is not a fitted candidate", effect,
                       ad_effect_name(effect));
    if (n != d->n_cond)
        return ad_fail(&d->err, AD_ERR_INVALID, "ad_diagnosis_rescore: n = %d runs; must be the %d conditions",
                       n, d->n_cond);
    dg_trace tr[DG_MAX_CONDITIONS];
    memset(tr, 0, sizeof tr);
    ad_status st = AD_OK;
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
    /* the re-runs stand in for the baselines while the strength scale is fitted again */
    dg_trace saved[DG_MAX_CONDITIONS];
    dg_ref saved_ref[DG_MAX_CONDITIONS];
    if (st == AD_OK) {
        for (int i = 0; i < n; i++) {
            saved[i] = d->cond[i].base;
            saved_ref[i] = d->cond[i].ref;
            d->cond[i].base = tr[i];
            d->cond[i].base_rerun = 1;
            dg_reference(&tr[i], d->def.onset_fraction, &d->cond[i].ref);
        }
        dg_fit f;
        st = dg_fit_run(d, AD_EFFECT_NONE, NULL, NULL, NULL, 1, &f);
        double ss = 0;
        size_t nn = 0;
        for (int i = 0; st == AD_OK && i < n; i++) {
            dg_cond *c = &d->cond[i];
            double *o[DG_NCH];
            for (int ch = 0; ch < DG_NCH; ch++)
                o[ch] = c->has[ch] ? c->scratch[ch] : NULL;
            st = dg_model_eval(d, c, &f, o);
            for (size_t j = 0; st == AD_OK && j < c->n; j++)
                ss += (c->y[DG_F][j] - o[DG_F][j]) * (c->y[DG_F][j] - o[DG_F][j]);
            nn += c->n;
        }
        for (int i = 0; i < n; i++) {
            d->cond[i].base = saved[i];
            d->cond[i].base_rerun = 0;
            d->cond[i].ref = saved_ref[i];
        }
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
            d->rescore = *out;
            d->rescored = 1;
        }
    }
    for (int i = 0; i < n; i++)
        dg_trace_free(&tr[i]);
    return st == AD_OK ? AD_OK : ad_fail_keep(&d->err, st);
}
