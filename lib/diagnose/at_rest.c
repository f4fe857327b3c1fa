/* The sensor's own signature, read where the model carries no load (docs/diagnosis.md §6).
 * A sensor reads g F + F0: where the model's force F is nil (before contact, after the
 * anchors are out) the reading is the offset F0 and the sensor's noise alone, whatever the
 * gain and the strength. A fit that names the sensor for a reading whose level there
 * differs from its offset, or drifts (a load cell's creep recovering after the pull: the
 * session-20 proof's creep of 11 % read as gain 0.958, offset −0.81 N), is contradicted by
 * the one phase where the sensor is observed directly. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_fit.h>

#include "diagnose/diagnose_internal.h"

#define AT_REST_FRAC 0.01  /* at rest: the model's force within 1 % of its peak ... */
#define AT_REST_MARGIN 2   /* ... at this many grid points on either side too */
#define AT_REST_MIN 8      /* samples at rest needed to read the level and the trend */
#define AT_REST_RHO_MAX 0.9 /* the AR(1) coefficient of the residual there, clamped */

/* z of the level and of the trend of the residual r = y − ref at the n rest points idx of
 * condition c: least squares on a + b (t − t̄) (gsl_fit_linear), the residual's σ from its
 * scatter about the line and ρ from its lag-1 products over consecutive grid points, the
 * variances of a and b inflated by the AR(1) factor (1 + ρ)/(1 − ρ). For the sensor the
 * level is the reading at rest less the fitted offset, two estimates of one offset: its
 * variance adds the fitted offset's, off_sd² (a fit whose offset is loose, its interval
 * ±1.6 N, is not contradicted by a level 0.27 N away: the session-21 proof's seed 4, case
 * 48, a true offset of 3.17 N). */
static void level_trend(const dg_cond *c, const double *ref, const size_t *idx, size_t n, double off_sd,
                        double *work, double *level, double *z_level, double *z_trend)
{
    double *t = work, *r = work + n;
    double tm = 0;
    for (size_t k = 0; k < n; k++)
        tm += c->tg[idx[k]] / (double)n;
    for (size_t k = 0; k < n; k++) {
        t[k] = c->tg[idx[k]] - tm;
        r[k] = c->y[DG_F][idx[k]] - ref[idx[k]];
    }
    double a, b, c00, c01, c11, sumsq;
    gsl_fit_linear(t, 1, r, 1, n, &a, &b, &c00, &c01, &c11, &sumsq);
    double num = 0, den = 0;
    for (size_t k = 0; k < n; k++) {
        const double e = r[k] - a - b * t[k];
        den += e * e;
        if (k + 1 < n && idx[k + 1] == idx[k] + 1)
            num += e * (r[k + 1] - a - b * t[k + 1]);
    }
    const double rho = den > 0 ? fmin(AT_REST_RHO_MAX, fmax(0.0, num / den)) : 0.0;
    const double infl = (1 + rho) / (1 - rho);
    /* gsl_fit_linear's covariances are σ̂²-scaled (sumsq/(n − 2)) for a white residual */
    const double sa = sqrt(c00 * infl + off_sd * off_sd), sb = sqrt(c11 * infl);
    *level = a;
    *z_level = sa > 0 ? a / sa : 0.0;
    *z_trend = sb > 0 ? b / sb : 0.0;
}

/* at rest on curve f about its level f0: |f − f0| within AT_REST_FRAC of its peak there and
 * at the AT_REST_MARGIN grid points on either side; mask[j] cleared where it is not */
static void keep_at_rest(const double *f, double f0, size_t n, unsigned char *mask)
{
    double peak = 0;
    for (size_t j = 0; j < n; j++)
        peak = fmax(peak, fabs(f[j] - f0));
    for (size_t j = 0; j < n; j++) {
        const size_t lo = j >= AT_REST_MARGIN ? j - AT_REST_MARGIN : 0;
        const size_t hi = j + AT_REST_MARGIN < n ? j + AT_REST_MARGIN : n - 1;
        for (size_t k = lo; k <= hi && mask[j]; k++)
            mask[j] = fabs(f[k] - f0) <= AT_REST_FRAC * peak;
    }
}

ad_status dg_at_rest(ad_diagnosis *d, double *const *ref, double ref_level, double *const *also,
                     double also_level, double off_sd, ad_at_rest *out)
{
    *out = (ad_at_rest){.condition = -1, .level_N = NAN, .z_level = NAN, .z_trend = NAN, .z = NAN};
    size_t cap = 0;
    for (int i = 0; i < d->n_cond; i++)
        cap = d->cond[i].n > cap ? d->cond[i].n : cap;
    size_t *idx = malloc(cap * sizeof *idx);
    double *work = malloc(2 * cap * sizeof *work);
    unsigned char *mask = malloc(cap);
    if (!idx || !work || !mask) {
        free(idx);
        free(work);
        free(mask);
        return ad_fail(&d->err, AD_ERR_NOMEM, "the reading at rest: out of memory for %zu points", cap);
    }
    for (int i = 0; i < d->n_cond; i++) {
        const dg_cond *c = &d->cond[i];
        memset(mask, 1, c->n);
        keep_at_rest(ref[i], ref_level, c->n, mask);
        if (also)
            keep_at_rest(also[i], also_level, c->n, mask);
        size_t n = 0;
        for (size_t j = 0; j < c->n; j++)
            if (mask[j])
                idx[n++] = j;
        if (n < AT_REST_MIN)
            continue;
        double level, zl, zt;
        level_trend(c, ref[i], idx, n, off_sd, work, &level, &zl, &zt);
        const double z = fmax(fabs(zl), fabs(zt));
        if (!out->checked || z > out->z) {
            *out = (ad_at_rest){.checked = 1, .condition = i, .n_at_rest = n, .level_N = level, .z_level = zl,
                                .z_trend = zt, .z = z};
        }
    }
    free(idx);
    free(work);
    free(mask);
    return AD_OK;
}

double dg_sensor_offset(const ad_diagnosis_summary *s)
{
    return s->effect == AD_EFFECT_SENSOR ? s->params[0] : s->effect2 == AD_EFFECT_SENSOR ? s->params2[0] : 0.0;
}

ad_status dg_final_at_rest(ad_diagnosis *d, ad_at_rest *out)
{
    const ad_diagnosis_summary *s = &d->summary;
    const int first = s->effect == AD_EFFECT_SENSOR, second = s->effect2 == AD_EFFECT_SENSOR;
    /* the fitted offset's sd from its 95 % interval (mapped through the bound: half its width;
       0 where the interval is not finite, or no sensor is named) */
    const double off_w = first ? s->ci_hi[0] - s->ci_lo[0] : second ? s->ci_hi2[0] - s->ci_lo2[0] : NAN;
    const double off_sd = isfinite(off_w) ? off_w / (2.0 * DG_Z95) : 0.0;
    double *fin[DG_MAX_CONDITIONS];
    for (int i = 0; i < d->n_cond; i++)
        fin[i] = d->cond[i].final_g[DG_F];
    return dg_at_rest(d, fin, dg_sensor_offset(s), NULL, 0.0, off_sd, out);
}

ad_status ad_diagnosis_check_at_rest(ad_diagnosis *d, double z_limit, ad_at_rest *out)
{
    if (!d || !out)
        return ad_fail(d ? &d->err : NULL, AD_ERR_NULL, "ad_diagnosis_check_at_rest: NULL argument");
    if (!d->ran)
        return ad_fail(&d->err, AD_ERR_STATE, "ad_diagnosis_check_at_rest: call ad_diagnosis_run first");
    if (!(z_limit > 0) || !isfinite(z_limit))
        return ad_fail(&d->err, AD_ERR_INVALID, "ad_diagnosis_check_at_rest: z_limit = %g; must be > 0 and finite",
                       z_limit);
    *out = (ad_at_rest){.condition = -1, .level_N = NAN, .z_level = NAN, .z_trend = NAN, .z = NAN};
    ad_diagnosis_summary *s = &d->summary;
    const int first = s->effect == AD_EFFECT_SENSOR, second = s->effect2 == AD_EFFECT_SENSOR;
    if ((s->verdict != AD_VERDICT_EXPLAINED && s->verdict != AD_VERDICT_AMBIGUOUS) || !(first || second))
        return AD_OK;
    AD_TRY(dg_final_at_rest(d, out));
    if (!out->checked)
        return AD_OK;
    s->at_rest_z = out->z;
    if (out->z <= z_limit)
        return AD_OK;
    dg_summary_refuted(s, AD_EFFECT_SENSOR);
    s->refuted_at_rest = 1;
    snprintf(s->message, sizeof s->message,
             "the sensor fits, but where the model carries no load (%zu samples of %s) the reading is not its "
             "offset and the noise: level %+.3g N from the offset (z %.3g), trend z %.3g, beyond %.3g; physics "
             "outside the catalogue",
             out->n_at_rest, d->cond[out->condition].name, out->level_N, out->z_level, out->z_trend, z_limit);
    return AD_OK;
}
