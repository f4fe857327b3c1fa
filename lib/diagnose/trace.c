/* Curves as arrays: copying a recording's channels, interpolation, reference quantities. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "diagnose/diagnose_internal.h"

const char *const dg_channel_names[DG_NCH] = {"force_N", "displacement_m", "anchor1_force_N",
                                              "anchor2_force_N"};

ad_status dg_trace_alloc(dg_trace *tr, size_t n, const int *has)
{
    memset(tr, 0, sizeof *tr);
    tr->n = n;
    tr->t = malloc((n ? n : 1) * sizeof *tr->t);
    int bad = !tr->t;
    for (int c = 0; c < DG_NCH; c++)
        if (has[c] && !bad) {
            tr->ch[c] = malloc((n ? n : 1) * sizeof *tr->ch[c]);
            bad = !tr->ch[c];
        }
    if (bad) {
        dg_trace_free(tr);
        return ad_fail(NULL, AD_ERR_NOMEM, "diagnosis: out of memory for a curve of %zu points", n);
    }
    return AD_OK;
}

void dg_trace_free(dg_trace *tr)
{
    if (!tr)
        return;
    free(tr->t);
    for (int c = 0; c < DG_NCH; c++)
        free(tr->ch[c]);
    memset(tr, 0, sizeof *tr);
}

ad_status dg_trace_from_recording(const ad_recording *rec, const char *what, dg_trace *tr)
{
    memset(tr, 0, sizeof *tr);
    const size_t n = ad_recording_row_count(rec);
    const double *t = ad_recording_column_named(rec, "time_s");
    if (!t || !ad_recording_column_named(rec, "force_N") || n < 2)
        return ad_fail(NULL, AD_ERR_INVALID,
                       "diagnosis: %s has %zu row(s)%s; needs columns time_s and force_N and >= 2 rows",
                       what, n, ad_recording_column_named(rec, "force_N") ? "" : " and no force_N");
    int has[DG_NCH];
    for (int c = 0; c < DG_NCH; c++)
        has[c] = ad_recording_column_named(rec, dg_channel_names[c]) != NULL;
    AD_TRY(dg_trace_alloc(tr, n, has));
    memcpy(tr->t, t, n * sizeof *t);
    for (int c = 0; c < DG_NCH; c++)
        if (has[c])
            memcpy(tr->ch[c], ad_recording_column_named(rec, dg_channel_names[c]), n * sizeof(double));
    return AD_OK;
}

double dg_interp_at(const double *t, const double *y, size_t n, double q, size_t *j)
{
    if (q <= t[0])
        return y[0];
    if (q >= t[n - 1])
        return y[n - 1];
    size_t i = j && *j < n - 1 && t[*j] <= q ? *j : 0;
    while (i + 1 < n - 1 && t[i + 1] <= q)
        i++;
    if (j)
        *j = i;
    const double w = (q - t[i]) / (t[i + 1] - t[i]);
    return y[i] + w * (y[i + 1] - y[i]);
}

void dg_reference(const dg_trace *tr, double onset_frac, dg_ref *out)
{
    const double *ch[DG_NCH] = {tr->ch[DG_F], tr->ch[DG_X], tr->ch[DG_A1], tr->ch[DG_A2]};
    dg_features f;
    dg_features_of(tr->t, ch, tr->n, onset_frac, &f);
    out->peak_N = f.peak_N;
    out->peak_time_s = f.peak_time_s - tr->t[0];
    out->peak_x_m = f.has_x ? f.peak_x_m : NAN;
    out->k0_N_m = f.k0;
}
