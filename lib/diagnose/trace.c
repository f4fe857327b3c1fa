/* Curves as arrays: copying a recording's channels, interpolation, reference quantities. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_fit.h>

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
    memset(out, 0, sizeof *out);
    const double *f = tr->ch[DG_F];
    size_t ip = 0;
    for (size_t i = 1; i < tr->n; i++)
        if (f[i] > f[ip])
            ip = i;
    out->i_peak = ip;
    out->peak_N = f[ip];
    out->peak_time_s = tr->t[ip] - tr->t[0];
    const double *x = tr->ch[DG_X];
    out->peak_x_m = x ? x[ip] - x[0] : NAN;
    size_t i0 = 0;
    while (i0 < ip && f[i0] < onset_frac * f[ip])
        i0++;
    out->i_onset = i0;
    /* initial stiffness: least squares of force against displacement (else time) over the
     * rows between 10 and 50 % of the peak before it */
    const double *a = x ? x : tr->t;
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    size_t m = 0;
    for (size_t i = i0; i <= ip; i++)
        if (f[i] >= 0.1 * f[ip] && f[i] <= 0.5 * f[ip]) {
            sx += a[i];
            sy += f[i];
            sxx += a[i] * a[i];
            sxy += a[i] * f[i];
            m++;
        }
    const double den = m * sxx - sx * sx;
    out->k0_N_m = m >= 2 && den > 0 ? (m * sxy - sx * sy) / den : NAN;
}
