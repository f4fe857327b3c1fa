/* ad_effect_apply: one T effect on a baseline recording, through the fitter's transform. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "diagnose/diagnose_internal.h"

ad_status ad_effect_apply(int effect, const double *params, const ad_diag_rig *rig,
                          const ad_recording *baseline, ad_recording **out)
{
    if (!params || !rig || !baseline || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_effect_apply: %s is NULL",
                       !params ? "params" : !rig ? "rig" : !baseline ? "baseline" : "out");
    *out = NULL;
    const dg_effect_row *row = dg_effect(effect);
    if (!row || row->kind != AD_EFFECT_TRANSFORM)
        return ad_fail(NULL, AD_ERR_INVALID,
                       "ad_effect_apply: effect = %d (%s); must be a T effect (sensor, delay, rope, "
                       "anchor_compliance, bearing, tilt)", effect, ad_effect_name(effect));
    dg_rig r;
    AD_TRY(dg_rig_resolve(rig, baseline, NULL, &r));
    dg_trace b;
    AD_TRY(dg_trace_from_recording(baseline, "the baseline", &b));
    ad_status st = AD_OK;
    if ((effect == AD_EFFECT_ANCHOR_COMPLIANCE || effect == AD_EFFECT_BEARING) && !b.ch[DG_X])
        st = ad_fail(NULL, AD_ERR_INVALID, "ad_effect_apply: effect %s needs the baseline's displacement_m",
                     row->name);
    dg_ref ref;
    dg_reference(&b, 0.05, &ref);
    for (int k = 0; st == AD_OK && k < row->np; k++) {
        const ad_effect_param *p = &row->p[k];
        const double rv = strcmp(p->reference, "1") ? dg_reference_value(p->reference, &ref, &r) : 1.0;
        const double lo = p->lo * rv, hi = p->hi * rv;
        if (!isfinite(params[k]) || (isfinite(lo) && isfinite(hi) && !(params[k] >= lo && params[k] <= hi)))
            st = ad_fail(NULL, AD_ERR_INVALID, "ad_effect_apply: %s.%s = %g %s; must be in [%g, %g] (%g..%g × %s)",
                         row->name, p->name, params[k], p->unit, lo, hi, p->lo, p->hi, p->reference);
    }
    dg_tparams tp;
    dg_tparams_null(&tp);
    if (st == AD_OK)
        st = dg_tparams_set(effect, params, &r, &tp);
    double *ch[DG_NCH] = {0};
    dg_work w;
    memset(&w, 0, sizeof w);
    for (int c = 0; st == AD_OK && c < DG_NCH; c++)
        if (b.ch[c] && !(ch[c] = malloc(b.n * sizeof(double))))
            st = ad_fail(NULL, AD_ERR_NOMEM, "ad_effect_apply: out of memory");
    if (st == AD_OK)
        st = dg_transform(&b, &tp, &r, b.t, b.n, ch, &w);
    /* the result: the baseline's columns and metadata, the transformed channels replaced */
    const int nc = ad_recording_column_count(baseline);
    const char *names[AD_RECORDING_MAX_COLUMNS];
    int map[AD_RECORDING_MAX_COLUMNS];
    for (int j = 0; j < nc; j++) {
        names[j] = ad_recording_column_name(baseline, j);
        map[j] = -1;
        for (int c = 0; c < DG_NCH; c++)
            if (!strcmp(names[j], dg_channel_names[c]))
                map[j] = c;
    }
    ad_recording *o = NULL;
    if (st == AD_OK)
        st = ad_recording_create(names, nc, &o);
    for (int k = 0; st == AD_OK && k < ad_recording_meta_count(baseline); k++)
        st = ad_recording_set_meta(o, ad_recording_meta_key(baseline, k), ad_recording_meta_value(baseline, k));
    double row_v[AD_RECORDING_MAX_COLUMNS];
    for (size_t i = 0; st == AD_OK && i < b.n; i++) {
        for (int j = 0; j < nc; j++)
            row_v[j] = map[j] >= 0 ? ch[map[j]][i] : ad_recording_column(baseline, j)[i];
        st = ad_recording_append(o, row_v);
    }
    for (int c = 0; c < DG_NCH; c++)
        free(ch[c]);
    dg_work_free(&w);
    dg_trace_free(&b);
    if (st != AD_OK) {
        ad_recording_destroy(o);
        return st;
    }
    *out = o;
    return AD_OK;
}
