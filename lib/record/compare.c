/* Comparing a simulated with a recorded curve: loading onset, alignment, resampling onto a
 * common grid (GSL interpolation), residual series and metrics (docs/recordings.md). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_fit.h>
#include <gsl/gsl_interp.h>
#include <gsl/gsl_sort.h>
#include <gsl/gsl_statistics_double.h>

#include "record/recording_internal.h"

#define COMPARE_MAX_GRID 10000000.0

ad_compare_def ad_compare_def_default(void)
{
    ad_compare_def d;
    memset(&d, 0, sizeof d);
    d.channel = "force_N";
    d.abscissa = NULL;
    d.onset_fraction = 0.05;
    d.stiffness_lo_fraction = 0.10;
    d.stiffness_hi_fraction = 0.50;
    d.grid_dt_s = 0.0;
    d.interp = AD_INTERP_LINEAR;
    return d;
}

/* What the comparison needs from one curve. */
typedef struct curve {
    const char *what;  /* "sim" or "rec", for messages */
    size_t n;
    const double *t;   /* time_s */
    const double *y;   /* the channel */
    const double *x;   /* the abscissa (== t for time) */
    int x_is_time;
    double peak;       /* max y */
    size_t i_peak;     /* first row of the peak */
    size_t i_onset;    /* first row with y >= onset_fraction·peak */
    double onset_s;    /* interpolated onset time */
    double stiffness;  /* dy/dx over the initial window */
    size_t stiffness_rows;
    double at_peak;    /* x at the peak (time since onset for time) */
    double median_dt;  /* median row interval, s */
} curve;

static double pct(double sim, double rec)
{
    return rec != 0.0 ? 100.0 * (sim - rec) / rec : NAN;
}

/* Peak, onset, initial stiffness, peak location and median interval of one curve. */
static ad_status analyse(curve *c, const ad_compare_def *d, const char *channel,
                         const char *abscissa)
{
    c->i_peak = 0;
    for (size_t i = 1; i < c->n; i++)
        if (c->y[i] > c->y[c->i_peak])
            c->i_peak = i;
    c->peak = c->y[c->i_peak];
    if (!(c->peak > 0.0))
        return ad_fail(NULL, AD_ERR_INVALID,
                       "compare: %s peak of %s = %g; must be > 0 (flip the sign of a curve "
                       "loaded in the negative direction)",
                       c->what, channel, c->peak);
    /* onset: the first crossing of the threshold, linear between the rows around it */
    double thr = d->onset_fraction * c->peak;
    size_t i0 = 0;
    while (c->y[i0] < thr)
        i0++; /* stops at the peak at the latest */
    c->i_onset = i0;
    if (i0 == 0) {
        c->onset_s = c->t[0];
    } else {
        double f = (thr - c->y[i0 - 1]) / (c->y[i0] - c->y[i0 - 1]);
        c->onset_s = c->t[i0 - 1] + f * (c->t[i0] - c->t[i0 - 1]);
    }
    if (!isfinite(c->onset_s))
        return ad_fail(NULL, AD_ERR_NUMERIC,
                       "compare: %s onset is not finite (differences of its rows exceed the "
                       "range of double)",
                       c->what);
    /* initial stiffness: rows from the onset up to the first reaching hi·peak, whose value
     * lies within [lo, hi]·peak; least squares y = c0 + c1·x */
    double lo = d->stiffness_lo_fraction * c->peak, hi = d->stiffness_hi_fraction * c->peak;
    size_t i_hi = i0;
    while (c->y[i_hi] < hi)
        i_hi++;
    size_t m = 0;
    for (size_t i = i0; i <= i_hi; i++)
        if (c->y[i] >= lo && c->y[i] <= hi)
            m++;
    double *wx = malloc((m ? m : 1) * sizeof *wx), *wy = malloc((m ? m : 1) * sizeof *wy);
    if (!wx || !wy) {
        free(wx);
        free(wy);
        return ad_fail(NULL, AD_ERR_NOMEM, "compare: out of memory");
    }
    m = 0;
    for (size_t i = i0; i <= i_hi; i++)
        if (c->y[i] >= lo && c->y[i] <= hi) {
            wx[m] = c->x[i];
            wy[m] = c->y[i];
            m++;
        }
    double xmin = m ? gsl_stats_min(wx, 1, m) : 0, xmax = m ? gsl_stats_max(wx, 1, m) : 0;
    if (m < 2 || !(xmax > xmin)) {
        free(wx);
        free(wy);
        if (m < 2)
            return ad_fail(NULL, AD_ERR_INVALID,
                           "compare: %s has %zu row(s) between %g and %g of its peak before "
                           "first reaching %g of it; the stiffness fit needs >= 2 (sample "
                           "finer or widen stiffness_lo/hi_fraction)",
                           c->what, m, d->stiffness_lo_fraction, d->stiffness_hi_fraction,
                           d->stiffness_hi_fraction);
        return ad_fail(NULL, AD_ERR_INVALID,
                       "compare: %s: the %zu rows of the stiffness window share one %s value "
                       "(%g); the fit needs >= 2 distinct values",
                       c->what, m, abscissa, xmin);
    }
    double c0, c1, cov00, cov01, cov11, sumsq;
    int gs = gsl_fit_linear(wx, 1, wy, 1, m, &c0, &c1, &cov00, &cov01, &cov11, &sumsq);
    free(wx);
    free(wy);
    if (gs != 0 || !isfinite(c1))
        return ad_fail(NULL, AD_ERR_NUMERIC,
                       "compare: %s stiffness fit failed (gsl status %d, slope %g): values "
                       "near the range of double",
                       c->what, gs, c1);
    c->stiffness = c1;
    c->stiffness_rows = m;
    c->at_peak = c->x_is_time ? c->t[c->i_peak] - c->onset_s : c->x[c->i_peak];
    /* median row interval */
    double *dt = malloc((c->n - 1) * sizeof *dt);
    if (!dt)
        return ad_fail(NULL, AD_ERR_NOMEM, "compare: out of memory");
    for (size_t i = 0; i + 1 < c->n; i++)
        dt[i] = c->t[i + 1] - c->t[i];
    gsl_sort(dt, 1, c->n - 1);
    c->median_dt = gsl_stats_median_from_sorted_data(dt, 1, c->n - 1);
    free(dt);
    return AD_OK;
}

/* The channel of c at times since onset tau[0..n) (clamped into the rows' span). */
static ad_status resample(const curve *c, const gsl_interp_type *type, const double *tau,
                          size_t n, double *out)
{
    gsl_interp *ip = gsl_interp_alloc(type, c->n);
    gsl_interp_accel *acc = gsl_interp_accel_alloc();
    if (!ip || !acc) {
        gsl_interp_free(ip);
        gsl_interp_accel_free(acc);
        return ad_fail(NULL, AD_ERR_NOMEM, "compare: out of memory");
    }
    /* time is strictly increasing (append and the reader check), as gsl_interp_init needs */
    int gs = gsl_interp_init(ip, c->t, c->y, c->n);
    double t_first = c->t[0], t_last = c->t[c->n - 1];
    for (size_t k = 0; gs == 0 && k < n; k++) {
        double t = tau[k] + c->onset_s;
        if (!(t > t_first)) /* NaN-safe clamp into the rows' span */
            t = t_first;
        else if (t > t_last)
            t = t_last;
        gs = gsl_interp_eval_e(ip, c->t, c->y, t, acc, &out[k]);
    }
    gsl_interp_free(ip);
    gsl_interp_accel_free(acc);
    if (gs != 0)
        return ad_fail(NULL, AD_ERR_NUMERIC, "compare: %s interpolation failed (gsl %d)", c->what,
                       gs);
    return AD_OK;
}

static ad_status setup_curve(curve *c, const char *what, const ad_recording *r,
                             const char *channel, const char *abscissa, size_t min_rows)
{
    memset(c, 0, sizeof *c);
    c->what = what;
    c->n = r->rows;
    int ci = ad_recording_column_index(r, channel), xi = ad_recording_column_index(r, abscissa);
    if (ci < 0 || xi < 0)
        return ad_fail(NULL, AD_ERR_INVALID, "compare: the %s recording has no column '%s'",
                       what, ci < 0 ? channel : abscissa);
    if (c->n < min_rows)
        return ad_fail(NULL, AD_ERR_INVALID,
                       "compare: the %s recording has %zu row(s); the interpolation needs >= %zu",
                       what, c->n, min_rows);
    c->t = r->cols[0];
    c->y = r->cols[ci];
    c->x = r->cols[xi];
    c->x_is_time = xi == 0;
    return AD_OK;
}

static ad_status check_def(const ad_compare_def *d)
{
    if (!d->channel)
        return ad_fail(NULL, AD_ERR_NULL, "compare: def.channel is NULL");
    if (!strcmp(d->channel, "time_s"))
        return ad_fail(NULL, AD_ERR_INVALID, "compare: channel = 'time_s'; must be a channel");
    if (d->abscissa && !strcmp(d->abscissa, d->channel))
        return ad_fail(NULL, AD_ERR_INVALID, "compare: abscissa = channel = '%s'; must differ",
                       d->channel);
    if (!(d->onset_fraction > 0.0 && d->onset_fraction < 1.0))
        return ad_fail(NULL, AD_ERR_INVALID, "compare: onset_fraction = %g; must be in (0, 1)",
                       d->onset_fraction);
    if (!(d->stiffness_lo_fraction >= 0.0 && d->stiffness_lo_fraction < d->stiffness_hi_fraction &&
          d->stiffness_hi_fraction <= 1.0))
        return ad_fail(NULL, AD_ERR_INVALID,
                       "compare: stiffness_lo_fraction = %g, stiffness_hi_fraction = %g; must "
                       "satisfy 0 <= lo < hi <= 1",
                       d->stiffness_lo_fraction, d->stiffness_hi_fraction);
    if (!(d->grid_dt_s >= 0.0 && isfinite(d->grid_dt_s)))
        return ad_fail(NULL, AD_ERR_INVALID, "compare: grid_dt_s = %g s; must be >= 0 (0 = auto)",
                       d->grid_dt_s);
    if (d->interp != AD_INTERP_LINEAR && d->interp != AD_INTERP_STEFFEN)
        return ad_fail(NULL, AD_ERR_INVALID,
                       "compare: interp = %d; must be AD_INTERP_LINEAR or AD_INTERP_STEFFEN",
                       (int)d->interp);
    return AD_OK;
}

/* The residual series as a recording on the grid. */
static ad_status residual_recording(const char *channel, const double *tau, const double *ys,
                                    const double *yr, size_t n, const ad_compare_result *res,
                                    ad_recording **out)
{
    char names[3][AD_RECORDING_NAME_MAX + 16];
    snprintf(names[0], sizeof names[0], "sim_%s", channel);
    snprintf(names[1], sizeof names[1], "rec_%s", channel);
    snprintf(names[2], sizeof names[2], "residual_%s", channel);
    const char *cols[4] = {"time_s", names[0], names[1], names[2]};
    ad_recording *r = NULL;
    AD_TRY(ad_recording_create(cols, 4, &r));
    ad_status st = ad_recording_set_meta(r, "source", "ad_compare_curves (time since onset)");
    if (st == AD_OK)
        st = ad_recording_set_meta(r, "channel", channel);
    if (st == AD_OK)
        st = ad_recording_set_meta_double(r, "onset_sim_s", res->onset_sim_s);
    if (st == AD_OK)
        st = ad_recording_set_meta_double(r, "onset_rec_s", res->onset_rec_s);
    if (st == AD_OK)
        st = ad_recording_set_meta_double(r, "delay_s", res->delay_s);
    for (size_t k = 0; st == AD_OK && k < n; k++) {
        double row[4] = {tau[k], ys[k], yr[k], ys[k] - yr[k]};
        st = ad_recording_append(r, row);
    }
    if (st != AD_OK) {
        char msg[AD_ERRMSG_LEN];
        snprintf(msg, sizeof msg, "%s", ad_last_error());
        ad_recording_destroy(r);
        return ad_fail(NULL, st, "compare: residual series: %s", msg);
    }
    *out = r;
    return AD_OK;
}

ad_status ad_compare_curves(const ad_recording *sim, const ad_recording *rec,
                            const ad_compare_def *def, ad_compare_result *out,
                            ad_recording **residual)
{
    if (out)
        memset(out, 0, sizeof *out);
    if (residual)
        *residual = NULL;
    if (!sim || !rec || !out)
        return ad_fail(NULL, AD_ERR_NULL, "compare: %s is NULL",
                       !sim ? "sim" : !rec ? "rec" : "out");
    ad_compare_def d = def ? *def : ad_compare_def_default();
    AD_TRY(check_def(&d));
    const char *abscissa = d.abscissa;
    if (!abscissa)
        abscissa = ad_recording_column_index(sim, "displacement_m") >= 0 &&
                           ad_recording_column_index(rec, "displacement_m") >= 0
                       ? "displacement_m"
                       : "time_s";
    if (residual && strlen(d.channel) + 9 >= AD_RECORDING_NAME_MAX)
        return ad_fail(NULL, AD_ERR_INVALID,
                       "compare: channel name of %zu bytes; the residual column "
                       "'residual_<channel>' must stay below %d bytes",
                       strlen(d.channel), AD_RECORDING_NAME_MAX);
    const gsl_interp_type *type =
        d.interp == AD_INTERP_STEFFEN ? gsl_interp_steffen : gsl_interp_linear;
    size_t min_rows = gsl_interp_type_min_size(type);
    if (min_rows < 2)
        min_rows = 2;
    curve cs, cr;
    AD_TRY(setup_curve(&cs, "sim", sim, d.channel, abscissa, min_rows));
    AD_TRY(setup_curve(&cr, "rec", rec, d.channel, abscissa, min_rows));
    AD_TRY(analyse(&cs, &d, d.channel, abscissa));
    AD_TRY(analyse(&cr, &d, d.channel, abscissa));

    /* the common grid in time since onset */
    double lo = fmax(cs.t[0] - cs.onset_s, cr.t[0] - cr.onset_s);
    double hi = fmin(cs.t[cs.n - 1] - cs.onset_s, cr.t[cr.n - 1] - cr.onset_s);
    if (!(hi > lo))
        return ad_fail(NULL, AD_ERR_INVALID,
                       "compare: after alignment at the onsets the curves share no time span "
                       "(%g s to %g s since onset)",
                       lo, hi);
    if (!isfinite(hi - lo))
        return ad_fail(NULL, AD_ERR_INVALID,
                       "compare: the aligned time span (%g s to %g s since onset) exceeds the "
                       "range of double; cannot grid more than %.0f points over it",
                       lo, hi, COMPARE_MAX_GRID);
    double dt = d.grid_dt_s > 0 ? d.grid_dt_s : fmax(cs.median_dt, cr.median_dt);
    double span_steps = (hi - lo) / dt;
    if (!(span_steps <= COMPARE_MAX_GRID))
        return ad_fail(NULL, AD_ERR_INVALID,
                       "compare: grid_dt_s = %g s over %g s makes more than %.0f points; use a "
                       "larger step",
                       dt, hi - lo, COMPARE_MAX_GRID);
    size_t n = (size_t)floor(span_steps + 1e-9) + 1;
    double *tau = malloc(n * sizeof *tau), *ys = malloc(n * sizeof *ys),
           *yr = malloc(n * sizeof *yr);
    ad_status st = AD_OK;
    if (!tau || !ys || !yr)
        st = ad_fail(NULL, AD_ERR_NOMEM, "compare: out of memory for %zu grid points", n);
    for (size_t k = 0; st == AD_OK && k < n; k++)
        tau[k] = lo + (double)k * dt;
    if (st == AD_OK)
        st = resample(&cs, type, tau, n, ys);
    if (st == AD_OK)
        st = resample(&cr, type, tau, n, yr);

    ad_compare_result r;
    memset(&r, 0, sizeof r);
    if (st == AD_OK) {
        double ss = 0.0;
        for (size_t k = 0; k < n; k++)
            ss += (ys[k] - yr[k]) * (ys[k] - yr[k]);
        snprintf(r.channel, sizeof r.channel, "%s", d.channel);
        snprintf(r.abscissa, sizeof r.abscissa, "%s", abscissa);
        r.onset_sim_s = cs.onset_s;
        r.onset_rec_s = cr.onset_s;
        r.delay_s = cr.onset_s - cs.onset_s;
        r.peak_sim = cs.peak;
        r.peak_rec = cr.peak;
        r.peak_error = cs.peak - cr.peak;
        r.peak_error_pct = pct(cs.peak, cr.peak);
        r.rms_residual = sqrt(ss / (double)n);
        r.rms_residual_pct = 100.0 * r.rms_residual / cr.peak;
        r.stiffness_sim = cs.stiffness;
        r.stiffness_rec = cr.stiffness;
        r.stiffness_error = cs.stiffness - cr.stiffness;
        r.stiffness_error_pct = pct(cs.stiffness, cr.stiffness);
        r.at_peak_sim = cs.at_peak;
        r.at_peak_rec = cr.at_peak;
        r.at_peak_error = cs.at_peak - cr.at_peak;
        r.at_peak_error_pct = pct(cs.at_peak, cr.at_peak);
        r.stiffness_rows_sim = cs.stiffness_rows;
        r.stiffness_rows_rec = cr.stiffness_rows;
        r.grid_points = n;
        r.grid_dt_s = dt;
        r.grid_start_s = lo;
        r.grid_end_s = tau[n - 1];
        /* rows near the limits of double can overflow differences: refuse, do not report */
        const double must_be_finite[] = {r.delay_s,       r.peak_error,    r.rms_residual,
                                         r.rms_residual_pct, r.stiffness_sim, r.stiffness_rec,
                                         r.stiffness_error, r.at_peak_sim,  r.at_peak_rec,
                                         r.at_peak_error, r.grid_dt_s,     r.grid_start_s,
                                         r.grid_end_s};
        for (size_t k = 0; st == AD_OK && k < sizeof must_be_finite / sizeof(double); k++)
            if (!isfinite(must_be_finite[k]))
                st = ad_fail(NULL, AD_ERR_NUMERIC,
                             "compare: a result is not finite (the rows' values or their "
                             "differences exceed the range of double)");
        /* percentages: NaN for a recorded 0, never infinite */
        if (st == AD_OK && (isinf(r.peak_error_pct) || isinf(r.stiffness_error_pct) ||
                            isinf(r.at_peak_error_pct)))
            st = ad_fail(NULL, AD_ERR_NUMERIC,
                         "compare: a percentage error overflows (values near the range of "
                         "double)");
    }
    if (st == AD_OK && residual)
        st = residual_recording(d.channel, tau, ys, yr, n, &r, residual);
    free(tau);
    free(ys);
    free(yr);
    if (st == AD_OK)
        *out = r;
    return st;
}
