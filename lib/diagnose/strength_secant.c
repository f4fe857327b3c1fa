/* The null's bond strength searched in DEM (docs/diagnosis.md §6): the least-squares
 * strength on the secant between two sets of DEM runs. A bonded bed's force curve is smooth
 * in the bonds' strength at a fixed packing (cast 1 against a lab of it at 1.0474: force RMS
 * 0.20 N there, the sensor's noise; 0.42 N at 1.046, 1.56 N at 1.040, 3.5 N at 1.028; session
 * 20), so one secant step from two runs lands close to the best strength, where the strength
 * bank's emulator, mixing runs 0.065 apart, may miss it by 0.02. */
#include <math.h>

#include "diagnose/diagnose_internal.h"

ad_status ad_diagnosis_strength_secant(ad_diagnosis *d, const ad_recording *const *runs_a, double sa,
                                       const ad_recording *const *runs_b, double sb, int n,
                                       ad_strength_step *out)
{
    if (!d || !runs_a || !runs_b || !out)
        return ad_fail(d ? &d->err : NULL, AD_ERR_NULL, "ad_diagnosis_strength_secant: NULL argument");
    if (!d->ran)
        return ad_fail(&d->err, AD_ERR_STATE, "ad_diagnosis_strength_secant: call ad_diagnosis_run first");
    if (!d->summary.strength_banked)
        return ad_fail(&d->err, AD_ERR_STATE,
                       "ad_diagnosis_strength_secant: a condition has no strength bank (the strength is fixed at 1)");
    if (n != d->n_cond)
        return ad_fail(&d->err, AD_ERR_INVALID, "ad_diagnosis_strength_secant: n = %d runs; must be the %d conditions",
                       n, d->n_cond);
    if (!(sa >= d->s_lo && sa <= d->s_hi && sb >= d->s_lo && sb <= d->s_hi) || sa == sb)
        return ad_fail(&d->err, AD_ERR_INVALID,
                       "ad_diagnosis_strength_secant: strengths %g and %g; must differ and lie within the strength "
                       "banks' span [%g, %g]", sa, sb, d->s_lo, d->s_hi);
    /* F(s) ≈ A + u (B − A), u = (s − sa)/(sb − sa): χ²(u) = Σ w (r − u Δ)², r = y − A,
       Δ = B − A, w = 1/σ² of the condition's force; the minimum at u = Σ w r Δ / Σ w Δ² */
    double srd = 0.0, sdd = 0.0, ca = 0.0, cb = 0.0;
    for (int i = 0; i < n; i++) {
        const dg_cond *c = &d->cond[i];
        const ad_recording *ab[2] = {runs_a[i], runs_b[i]};
        const double *t[2], *f[2];
        size_t m[2];
        for (int k = 0; k < 2; k++) {
            if (!ab[k])
                return ad_fail(&d->err, AD_ERR_NULL, "ad_diagnosis_strength_secant: runs_%c[%d] is NULL", "ab"[k], i);
            t[k] = ad_recording_column_named(ab[k], "time_s");
            f[k] = ad_recording_column_named(ab[k], "force_N");
            m[k] = ad_recording_row_count(ab[k]);
            if (!t[k] || !f[k] || m[k] < 2)
                return ad_fail(&d->err, AD_ERR_INVALID,
                               "ad_diagnosis_strength_secant: runs_%c[%d] needs time_s and force_N columns and "
                               "at least 2 rows", "ab"[k], i);
        }
        const double sg = c->sigma[DG_F];
        const double w = sg > 0.0 && isfinite(sg) ? 1.0 / (sg * sg) : 1.0; /* a noiseless recording: unweighted */
        size_t ja = 0, jb = 0;
        for (size_t j = 0; j < c->n; j++) {
            const double a = dg_interp_at(t[0], f[0], m[0], c->tg[j], &ja);
            const double b = dg_interp_at(t[1], f[1], m[1], c->tg[j], &jb);
            const double r = c->y[DG_F][j] - a, dl = b - a;
            srd += w * r * dl;
            sdd += w * dl * dl;
            ca += w * r * r;
            cb += w * (r - dl) * (r - dl);
        }
    }
    if (!(sdd > 0.0))
        return ad_fail(&d->err, AD_ERR_INVALID,
                       "ad_diagnosis_strength_secant: the runs at %g and %g have the same force curve: no slope to "
                       "step along", sa, sb);
    const double s = sa + (srd / sdd) * (sb - sa);
    out->strength = s < d->s_lo ? d->s_lo : s > d->s_hi ? d->s_hi : s;
    out->clamped = out->strength != s;
    out->chi2_a = ca;
    out->chi2_b = cb;
    /* the step's standard error: χ² rises by 1 at u ± 1/√(Σ w Δ²) */
    out->strength_sd = fabs(sb - sa) / sqrt(sdd);
    return AD_OK;
}
