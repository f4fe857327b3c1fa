/* The size of an effect in feature σ (mismatch.md C3: the detection floor is the strength at
 * which an effect moves some feature by 2σ). */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "diagnose/diagnose_internal.h"

ad_status ad_diagnosis_effect_shift(ad_diagnosis *d, int effect, const double *params, double *shift_sigma,
                                    char *feature, size_t cap)
{
    if (!d || !params || !shift_sigma)
        return ad_fail(d ? &d->err : NULL, AD_ERR_NULL, "ad_diagnosis_effect_shift: NULL argument");
    if (!dg_effect(effect))
        return ad_fail(&d->err, AD_ERR_INVALID, "ad_diagnosis_effect_shift: effect = %d; must be in 0..%d",
                       effect, AD_EFFECT_COUNT - 1);
    if (d->n_cond == 0)
        return ad_fail(&d->err, AD_ERR_STATE, "ad_diagnosis_effect_shift: no condition added");
    dg_fit m = {.effect = effect, .s = 1.0, .fixed_effect = AD_EFFECT_NONE};
    memcpy(m.theta, params, (size_t)ad_effect_param_count(effect) * sizeof *params);
    double best = 0;
    char name[64] = "none";
    for (int i = 0; i < d->n_cond; i++) {
        dg_cond *c = &d->cond[i];
        double *out[DG_NCH];
        const double *cm[DG_NCH], *cb[DG_NCH];
        for (int ch = 0; ch < DG_NCH; ch++) {
            out[ch] = c->has[ch] ? c->scratch[ch] : NULL;
            cm[ch] = out[ch];
            cb[ch] = c->has[ch] ? c->base_g[ch] : NULL;
        }
        ad_status st = dg_model_eval(d, c, &m, out);
        if (st != AD_OK)
            return ad_fail_keep(&d->err, st);
        dg_features fm, fb, sg;
        dg_features_of(c->tg, cm, c->n, d->def.onset_fraction, &fm);
        dg_features_of(c->tg, cb, c->n, d->def.onset_fraction, &fb);
        dg_feature_sigma(c, d->def.onset_fraction, &sg);
        const char *which;
        const double z = dg_feature_shift(&fm, &fb, &sg, &which);
        if (z > best) {
            best = z;
            snprintf(name, sizeof name, "%s@%s", which, c->name);
        }
    }
    *shift_sigma = best;
    if (feature && cap)
        snprintf(feature, cap, "%s", name);
    return AD_OK;
}
