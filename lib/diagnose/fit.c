/* Fitting a candidate jointly with the baseline's strength scale s (mismatch.md B5):
 * whitened AR(1) residuals of every used channel and condition, plus the Gaussian prior row
 * (s − 1)/σ_s; GSL's trust-region nonlinear least squares (gsl_multifit_nlinear_trust, finite
 * difference Jacobian) on unbounded variables z, the parameters being logit images of z over
 * their fit ranges (on a log scale for factors); multi-start from the null point and Sobol
 * points (gsl_qrng_sobol); covariance (JᵀJ)⁻¹ in z (gsl_multifit_nlinear_covar), scaled by
 * max(1, χ²/dof), mapped into 95 % intervals; condition number from the SVD of J. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_blas.h>
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_matrix.h>
#include <gsl/gsl_multifit_nlinear.h>
#include <gsl/gsl_qrng.h>
#include <gsl/gsl_vector.h>

#include "diagnose/diagnose_internal.h"

#define FIT_BAD_RESIDUAL 1e6 /* stands for a non-finite model value */

/* The rope's stiffness emulated over its bank (c->emu_tr holds E(f)): the model is
 * T'(E) + T(S) - T(B) (ad_diagnosis_add_bank_on): S the condition's curve at its strength, B
 * the bank's null, T the transform with every fitted T parameter, T' without the rope's
 * stiffness (E has it). The difference carries the condition's own cast and strength through
 * the rope at f, to first order; at f = 1 (E = B) the model is T(S), as without a bank. */
static ad_status rope_banked_eval(dg_cond *c, const dg_tparams *p, double s, double *const out[DG_NCH])
{
    dg_tparams pt = *p;
    const dg_trace *S = &c->base;
    if (c->emu_s) {
        AD_TRY(dg_emulator_eval(c->emu_s, s, &c->emu_s_tr));
        pt.strength = 1.0;
        S = &c->emu_s_tr;
    }
    const dg_trace *B = c->rope_bb.n ? &c->rope_bb : &c->base;
    dg_tparams pe = pt;
    pe.rope_factor = 1.0;
    AD_TRY(dg_transform(&c->emu_tr, &pe, &c->rig, c->tg, c->n, out, &c->work));
    if (S == B)
        return AD_OK;
    double *gs[DG_NCH] = {0}, *gb[DG_NCH] = {0};
    for (int ch = 0; ch < DG_NCH; ch++) {
        if (!out[ch])
            continue;
        for (int j = 0; j < 2; j++)
            if (!c->rope_g[j][ch] && !(c->rope_g[j][ch] = malloc((c->n ? c->n : 1) * sizeof(double))))
                return ad_fail(NULL, AD_ERR_NOMEM, "diagnosis: out of memory for the rope's bank");
        gs[ch] = c->rope_g[0][ch];
        gb[ch] = c->rope_g[1][ch];
    }
    AD_TRY(dg_transform(S, &pt, &c->rig, c->tg, c->n, gs, &c->work));
    AD_TRY(dg_transform(B, &pt, &c->rig, c->tg, c->n, gb, &c->work));
    for (int ch = 0; ch < DG_NCH; ch++)
        if (out[ch])
            for (size_t i = 0; i < c->n; i++)
                out[ch][i] += gs[ch][i] - gb[ch][i];
    return AD_OK;
}

ad_status dg_model_eval(ad_diagnosis *d, dg_cond *c, const dg_fit *m, double *const out[DG_NCH])
{
    dg_tparams p;
    dg_tparams_null(&p);
    p.strength = m->s;
    const dg_trace *src = &c->base;
    int rope_banked = 0;
    const int effects[2] = {m->fixed_effect, m->effect};
    const double *thetas[2] = {m->fixed_theta, m->theta};
    for (int k = 0; k < 2; k++) {
        const int e = effects[k];
        if (e < 0)
            continue;
        if (ad_effect_kind_of(e) == AD_EFFECT_TRANSFORM) {
            AD_TRY(dg_tparams_set(e, thetas[k], &c->rig, &p));
            if (!c->emu[e])
                continue;
        } else if (!c->emu[e])
            return ad_fail(&d->err, AD_ERR_STATE, "diagnosis: condition %s has no bank for %s", c->name,
                           ad_effect_name(e));
        if (src != &c->base)
            return ad_fail(&d->err, AD_ERR_INVALID, "diagnosis: two emulated effects (%s, %s) cannot be combined",
                           ad_effect_name(effects[0]), ad_effect_name(e));
        AD_TRY(dg_emulator_eval(c->emu[e], thetas[k][0], &c->emu_tr));
        src = &c->emu_tr;
        rope_banked = ad_effect_kind_of(e) == AD_EFFECT_TRANSFORM;
    }
    if (rope_banked)
        return rope_banked_eval(c, &p, m->s, out);
    if (c->emu_s) {
        /* the re-tuning through DEM: the bond strength s emulated over its bank, not a force
           scale; an R effect (or a re-run) carries the strength's change on top of it */
        AD_TRY(dg_emulator_eval(c->emu_s, m->s, &c->emu_s_tr));
        p.strength = 1.0;
        if (src == &c->base && !c->base_rerun)
            src = &c->emu_s_tr;
        else {
            if (c->mix_cap < src->n) {
                int has[DG_NCH];
                for (int ch = 0; ch < DG_NCH; ch++)
                    has[ch] = c->has[ch];
                dg_trace_free(&c->emu_mix_tr);
                c->mix_cap = 0;
                AD_TRY(dg_trace_alloc(&c->emu_mix_tr, src->n, has));
                c->mix_cap = src->n;
            }
            AD_TRY(dg_emulator_combine(src, &c->emu_s_tr, &c->emu_s_null, &c->emu_mix_tr));
            src = &c->emu_mix_tr;
        }
    }
    return dg_transform(src, &p, &c->rig, c->tg, c->n, out, &c->work);
}

typedef struct fit_ctx {
    ad_diagnosis *d;
    int effect, np;
    const dg_fit *fixed;
    const int *use;
    double *const *data;
    double lo[DG_MAXP], hi[DG_MAXP];
    int log_scale[DG_MAXP];
    ad_status st;
} fit_ctx;

static double z_to_value(const fit_ctx *x, int k, double z)
{
    const double u = 1.0 / (1.0 + exp(-z));
    if (x->log_scale[k])
        return exp(log(x->lo[k]) + u * (log(x->hi[k]) - log(x->lo[k])));
    return x->lo[k] + u * (x->hi[k] - x->lo[k]);
}

static double value_to_z(const fit_ctx *x, int k, double v)
{
    double u = x->log_scale[k] ? (log(v) - log(x->lo[k])) / (log(x->hi[k]) - log(x->lo[k]))
                               : (v - x->lo[k]) / (x->hi[k] - x->lo[k]);
    u = u < 1e-9 ? 1e-9 : u > 1 - 1e-9 ? 1 - 1e-9 : u;
    return log(u / (1.0 - u));
}

static int residuals(const gsl_vector *z, void *params, gsl_vector *f)
{
    fit_ctx *x = params;
    ad_diagnosis *d = x->d;
    dg_fit m = {.effect = x->effect, .fixed_effect = AD_EFFECT_NONE};
    m.s = z_to_value(x, 0, gsl_vector_get(z, 0));
    const double s = m.s;
    for (int k = 0; k < x->np; k++)
        m.theta[k] = z_to_value(x, k + 1, gsl_vector_get(z, (size_t)k + 1));
    if (x->fixed) {
        m.fixed_effect = x->fixed->effect;
        memcpy(m.fixed_theta, x->fixed->theta, sizeof m.fixed_theta);
    }
    size_t row = 0;
    for (int i = 0; i < d->n_cond; i++) {
        if (x->use && !x->use[i])
            continue;
        dg_cond *c = &d->cond[i];
        double *out[DG_NCH];
        for (int ch = 0; ch < DG_NCH; ch++)
            out[ch] = c->has[ch] ? c->scratch[ch] : NULL;
        ad_status st = dg_model_eval(d, c, &m, out);
        if (st != AD_OK && x->st == AD_OK)
            x->st = st;
        for (int ch = 0; ch < DG_NCH; ch++) {
            if (!c->has[ch])
                continue;
            const double *y = x->data ? x->data[i * DG_NCH + ch] : c->y[ch];
            dg_whitener w;
            dg_whitener_init(c, ch, &w);
            for (size_t j = 0; j < c->n; j++) {
                const double r = st == AD_OK ? y[j] - out[ch][j] : NAN;
                const double e = dg_whitener_step(&w, j, r);
                gsl_vector_set(f, row++, isfinite(e) ? e : FIT_BAD_RESIDUAL);
            }
        }
    }
    gsl_vector_set(f, row, (s - 1.0) / d->def.strength_prior_sd);
    return GSL_SUCCESS;
}

static size_t residual_count(const ad_diagnosis *d, const int *use)
{
    size_t n = 1;
    for (int i = 0; i < d->n_cond; i++)
        if (!use || use[i])
            for (int ch = 0; ch < DG_NCH; ch++)
                n += d->cond[i].has[ch] ? d->cond[i].n : 0;
    return n;
}

/* Largest / smallest singular value of J. */
static double condition_number(const gsl_matrix *J)
{
    const size_t p = J->size2;
    gsl_matrix *A = gsl_matrix_alloc(J->size1, p), *V = gsl_matrix_alloc(p, p);
    gsl_vector *S = gsl_vector_alloc(p), *work = gsl_vector_alloc(p);
    double cond = INFINITY;
    if (A && V && S && work) {
        gsl_matrix_memcpy(A, J);
        if (gsl_linalg_SV_decomp(A, V, S, work) == 0) {
            const double smax = gsl_vector_get(S, 0), smin = gsl_vector_get(S, p - 1);
            cond = smin > 0 ? smax / smin : INFINITY;
        }
    }
    gsl_matrix_free(A);
    gsl_matrix_free(V);
    gsl_vector_free(S);
    gsl_vector_free(work);
    return cond;
}

ad_status dg_fit_run(ad_diagnosis *d, int effect, const dg_fit *fixed, const int *use, double *const *data,
                     int starts, dg_fit *out)
{
    return dg_fit_run_from(d, effect, fixed, use, data, starts, 1.0, out);
}

ad_status dg_fit_run_from(ad_diagnosis *d, int effect, const dg_fit *fixed, const int *use, double *const *data,
                          int starts, double s0, dg_fit *out)
{
    memset(out, 0, sizeof *out);
    out->fixed_effect = fixed ? fixed->effect : AD_EFFECT_NONE;
    if (fixed)
        memcpy(out->fixed_theta, fixed->theta, sizeof out->fixed_theta);
    fit_ctx x = {.d = d, .effect = effect, .fixed = fixed, .use = use, .data = data, .st = AD_OK};
    x.np = effect >= 0 ? ad_effect_param_count(effect) : 0;
    const double sd = d->def.strength_prior_sd;
    /* the prior is the strength scale's regulariser; its range only keeps it positive and must
     * not bind (a pegged s has no derivative and would spoil every covariance) */
    x.lo[0] = 1.0 - 20.0 * sd > 0.05 ? 1.0 - 20.0 * sd : 0.05;
    x.hi[0] = 1.0 + 20.0 * sd;
    /* emulated through strength banks: within their span (10 % beyond) */
    if (d->s_hi > d->s_lo) {
        x.lo[0] = fmax(x.lo[0], d->s_lo);
        x.hi[0] = fmin(x.hi[0], d->s_hi);
    }
    for (int k = 0; k < x.np; k++) {
        x.lo[k + 1] = d->fit_lo[effect][k];
        x.hi[k + 1] = d->fit_hi[effect][k];
        x.log_scale[k + 1] = dg_effect(effect)->p[k].log_scale;
    }
    const size_t p = (size_t)x.np + 1, n = residual_count(d, use);
    gsl_multifit_nlinear_parameters fp = gsl_multifit_nlinear_default_parameters();
    gsl_multifit_nlinear_workspace *w = gsl_multifit_nlinear_alloc(gsl_multifit_nlinear_trust, &fp, n, p);
    gsl_vector *z = gsl_vector_alloc(p), *best = gsl_vector_alloc(p);
    gsl_matrix *cov = gsl_matrix_alloc(p, p);
    gsl_qrng *q = x.np > 0 ? gsl_qrng_alloc(gsl_qrng_sobol, (unsigned)x.np) : NULL;
    ad_status st = AD_OK;
    if (!w || !z || !best || !cov || (x.np > 0 && !q))
        st = ad_fail(&d->err, AD_ERR_NOMEM, "diagnosis: out of memory for a fit (%zu × %zu)", n, p);
    gsl_multifit_nlinear_fdf fdf = {.f = residuals, .df = NULL, .fvv = NULL, .n = n, .p = p, .params = &x};
    double best_chi2 = INFINITY;
    const int n_starts = x.np > 0 ? (starts > 0 ? starts : 1) : 1;
    for (int k = 0; st == AD_OK && k < n_starts; k++) {
        gsl_vector_set(z, 0, value_to_z(&x, 0, s0));
        double u[AD_EFFECT_MAX_PARAMS] = {0.5, 0.5};
        if (k > 0)
            gsl_qrng_get(q, u);
        for (int j = 0; j < x.np; j++) {
            const ad_effect_param *ep = &dg_effect(effect)->p[j];
            double v;
            if (k == 0)
                v = ep->null_value;
            else
                v = x.log_scale[j + 1] ? exp(log(x.lo[j + 1]) + u[j] * (log(x.hi[j + 1]) - log(x.lo[j + 1])))
                                       : x.lo[j + 1] + u[j] * (x.hi[j + 1] - x.lo[j + 1]);
            gsl_vector_set(z, (size_t)j + 1, value_to_z(&x, j + 1, v));
        }
        int info;
        if (gsl_multifit_nlinear_init(z, &fdf, w) != GSL_SUCCESS)
            continue;
        int gs = gsl_multifit_nlinear_driver(60, 1e-8, 1e-8, 1e-10, NULL, NULL, &info, w);
        if (x.st != AD_OK) {
            st = ad_fail_keep(&d->err, x.st);
            break;
        }
        double chi2;
        gsl_blas_ddot(gsl_multifit_nlinear_residual(w), gsl_multifit_nlinear_residual(w), &chi2);
        if (isfinite(chi2) && chi2 < best_chi2) {
            best_chi2 = chi2;
            gsl_vector_memcpy(best, gsl_multifit_nlinear_position(w));
            out->ok = gs == GSL_SUCCESS || gs == GSL_ENOPROG || gs == GSL_EMAXITER;
        }
    }
    if (st == AD_OK && !isfinite(best_chi2))
        st = ad_fail(&d->err, AD_ERR_NUMERIC, "diagnosis: the fit of %s failed from every start",
                     ad_effect_name(effect));
    if (st == AD_OK && gsl_multifit_nlinear_init(best, &fdf, w) != GSL_SUCCESS)
        st = ad_fail(&d->err, AD_ERR_NUMERIC, "diagnosis: the fit of %s: Jacobian failed", ad_effect_name(effect));
    if (st == AD_OK) {
        const gsl_matrix *J = gsl_multifit_nlinear_jac(w);
        gsl_multifit_nlinear_covar(J, 0.0, cov);
        const double dof = n > p ? (double)(n - p) : 1.0;
        const double scale = best_chi2 / dof > 1.0 ? best_chi2 / dof : 1.0;
        gsl_matrix_scale(cov, scale);
        out->effect = effect;
        out->np = x.np;
        out->chi2 = best_chi2;
        out->cond = condition_number(J);
        const double z0 = gsl_vector_get(best, 0), v00 = gsl_matrix_get(cov, 0, 0);
        out->s = z_to_value(&x, 0, z0);
        const double sz = sqrt(v00 > 0 ? v00 : 0);
        out->s_sd = 0.5 * fabs(z_to_value(&x, 0, z0 + sz) - z_to_value(&x, 0, z0 - sz));
        out->max_corr = 0;
        for (int k = 0; k < x.np; k++) {
            const double zk = gsl_vector_get(best, (size_t)k + 1);
            const double vkk = gsl_matrix_get(cov, (size_t)k + 1, (size_t)k + 1);
            out->theta[k] = z_to_value(&x, k + 1, zk);
            if (vkk > 0 && isfinite(vkk)) {
                const double h = DG_Z95 * sqrt(vkk);
                out->ci_lo[k] = z_to_value(&x, k + 1, zk - h);
                out->ci_hi[k] = z_to_value(&x, k + 1, zk + h);
                const double c = v00 > 0 ? fabs(gsl_matrix_get(cov, 0, (size_t)k + 1)) / sqrt(v00 * vkk) : 1.0;
                out->max_corr = c > out->max_corr ? c : out->max_corr;
            } else { /* not determined by the data: the whole range */
                out->ci_lo[k] = x.lo[k + 1];
                out->ci_hi[k] = x.hi[k + 1];
                out->max_corr = 1.0;
            }
        }
    }
    gsl_multifit_nlinear_free(w);
    gsl_vector_free(z);
    gsl_vector_free(best);
    gsl_matrix_free(cov);
    if (q)
        gsl_qrng_free(q);
    return st;
}
