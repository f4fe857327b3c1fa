/* The proof's detection floors: how far each effect parameter must move from its null
 * value before the force curves move by 2 σ somewhere (σ: the sensor's noise and the model's
 * realisation scatter, as the diagnosis's noise model has them). T effects are measured through the catalogue's
 * transform of the mean baseline, R effects through the bank's runs. The floors only set the
 * planted strengths; the data themselves are full DEM runs. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "common/error.h"
#include "diagnose/prove_internal.h"

static const char *const chan[3] = {"force_N", "anchor1_force_N", "anchor2_force_N"};

static double interp(const double *t, const double *y, size_t n, double q, size_t *j)
{
    if (q <= t[0])
        return y[0];
    while (*j + 1 < n && t[*j + 1] < q)
        (*j)++;
    if (*j + 1 >= n)
        return y[n - 1];
    return y[*j] + (q - t[*j]) / (t[*j + 1] - t[*j]) * (y[*j + 1] - y[*j]);
}

void pv_noise_free(pv_noise *n)
{
    for (int c = 0; c < 3; c++) {
        free(n->mean[c]);
        free(n->sigma[c]);
    }
    ad_recording_destroy(n->mean_rec);
    memset(n, 0, sizeof *n);
}

ad_status pv_noise_make(const ad_rig_bank *b, double sd, int with_scatter, pv_noise *o)
{
    memset(o, 0, sizeof *o);
    const ad_recording *r0 = b->baseline[0];
    o->n = ad_recording_row_count(r0);
    o->t = ad_recording_column_named(r0, "time_s");
    for (int c = 0; c < 3; c++) {
        o->mean[c] = calloc(o->n, sizeof(double));
        o->sigma[c] = calloc(o->n, sizeof(double));
        if (!o->mean[c] || !o->sigma[c]) {
            pv_noise_free(o);
            return ad_fail(NULL, AD_ERR_NOMEM, "proof: no memory for the noise model");
        }
        for (int s = 0; s < b->seeds; s++) {
            const ad_recording *r = b->baseline[s];
            const double *t = ad_recording_column_named(r, "time_s"), *y = ad_recording_column_named(r, chan[c]);
            const size_t m = ad_recording_row_count(r);
            size_t j = 0;
            for (size_t i = 0; i < o->n; i++) {
                const double v = interp(t, y, m, o->t[i], &j);
                o->mean[c][i] += v / b->seeds;
                o->sigma[c][i] += v * v / b->seeds;
            }
        }
        /* the diagnosis's own noise model: the sensor's σ and the seeds' variance averaged
           over the curve, × (1 + 1/n) for a recording that is one more realisation */
        double var = 0;
        for (size_t i = 0; i < o->n; i++)
            var += b->seeds > 1 ? fmax(0.0, o->sigma[c][i] - o->mean[c][i] * o->mean[c][i]) * b->seeds /
                                      (b->seeds - 1) / (double)o->n
                                : 0.0;
        for (size_t i = 0; i < o->n; i++)
            o->sigma[c][i] = sqrt(sd * sd + (with_scatter ? var * (1.0 + 1.0 / b->seeds) : 0.0));
    }
    /* the mean as a recording on the first seed's times */
    const int nc = ad_recording_column_count(r0);
    const char *names[AD_RECORDING_MAX_COLUMNS];
    for (int c = 0; c < nc; c++)
        names[c] = ad_recording_column_name(r0, c);
    ad_status st = ad_recording_create(names, nc, &o->mean_rec);
    for (int i = 0; i < ad_recording_meta_count(r0) && st == AD_OK; i++)
        st = ad_recording_set_meta(o->mean_rec, ad_recording_meta_key(r0, i), ad_recording_meta_value(r0, i));
    double row[AD_RECORDING_MAX_COLUMNS];
    for (size_t i = 0; i < o->n && st == AD_OK; i++) {
        for (int c = 0; c < nc; c++) {
            row[c] = ad_recording_column(r0, c)[i];
            for (int k = 0; k < 3; k++)
                if (!strcmp(names[c], chan[k]))
                    row[c] = o->mean[k][i];
        }
        st = ad_recording_append(o->mean_rec, row);
    }
    if (st != AD_OK)
        pv_noise_free(o);
    return st;
}

double pv_param_at(int effect, int k, double delta, int sign)
{
    ad_effect_param p;
    if (ad_effect_param_info(effect, k, &p) != AD_OK)
        return NAN;
    return p.log_scale ? p.null_value * exp(sign * delta) : p.null_value + sign * delta;
}

/* largest |curve − mean| / σ over the force channels present in both */
static double move_sigma(const ad_recording *r, const pv_noise *nz)
{
    const double *t = ad_recording_column_named(r, "time_s");
    const size_t m = ad_recording_row_count(r);
    double worst = 0;
    for (int c = 0; c < 3; c++) {
        const double *y = ad_recording_column_named(r, chan[c]);
        if (!y)
            continue;
        size_t j = 0;
        for (size_t i = 0; i < nz->n; i++)
            worst = fmax(worst, fabs(interp(t, y, m, nz->t[i], &j) - nz->mean[c][i]) / nz->sigma[c][i]);
    }
    return worst;
}

/* The quantities the catalogue's bounds are relative to, from the mean baseline. */
typedef struct refs {
    double peak_N, peak_time_s, k0_N_m, k_rope, v_rope;
} refs;

static ad_status baseline_refs(const pv_noise *nz, refs *r)
{
    memset(r, 0, sizeof *r);
    AD_TRY(ad_recording_meta_double(nz->mean_rec, "rope_stiffness_N_m", &r->k_rope));
    AD_TRY(ad_recording_meta_double(nz->mean_rec, "rope_speed_m_s", &r->v_rope));
    size_t ipk = 0;
    for (size_t i = 0; i < nz->n; i++)
        if (nz->mean[0][i] > r->peak_N)
            r->peak_N = nz->mean[0][i], r->peak_time_s = nz->t[i], ipk = i;
    /* initial stiffness: least-squares slope of force against displacement, 10–50 % of the
       peak before it */
    const double *x = ad_recording_column_named(nz->mean_rec, "displacement_m");
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    int m = 0;
    for (size_t i = 0; x && i < ipk; i++) {
        const double f = nz->mean[0][i];
        if (f < 0.1 * r->peak_N || f > 0.5 * r->peak_N)
            continue;
        sx += x[i], sy += f, sxx += x[i] * x[i], sxy += x[i] * f, m++;
    }
    r->k0_N_m = m >= 3 && m * sxx - sx * sx > 0 ? (m * sxy - sx * sy) / (m * sxx - sx * sx) : NAN;
    return AD_OK;
}

static double reference_of(const char *name, const refs *r)
{
    if (!strcmp(name, "peak_N"))
        return r->peak_N;
    if (!strcmp(name, "peak_time_s"))
        return r->peak_time_s;
    if (!strcmp(name, "rope_travel_m"))
        return r->v_rope * r->peak_time_s;
    if (!strcmp(name, "1/stiffness_N_m"))
        return 1.0 / r->k0_N_m;
    if (!strcmp(name, "peak_N/rope_speed_m_s"))
        return r->peak_N / r->v_rope;
    return 1.0;
}

/* the bound of a parameter on the planting side as a distance from its null value */
static double bound_distance(const ad_effect_param *p, int sign, const refs *r)
{
    const double b = (sign > 0 ? p->hi : p->lo) * reference_of(p->reference, r);
    return p->log_scale ? sign * log(b / p->null_value) : sign * (b - p->null_value);
}

int pv_plant_sign(int effect, int k)
{
    /* a softer rope (a stiffer one hardly shows), a weaker second site; otherwise upward */
    if ((effect == AD_EFFECT_ROPE && k == 0) || effect == AD_EFFECT_SITE_STRENGTH)
        return -1;
    return +1;
}

ad_status pv_floors(const ad_rig_proof_def *d, const ad_rig_bank *bank, const pv_noise *nz,
                    double floor[AD_EFFECT_COUNT][AD_EFFECT_MAX_PARAMS])
{
    refs rf;
    AD_TRY(baseline_refs(nz, &rf));
    for (int e = 0; e < AD_EFFECT_COUNT; e++)
        for (int k = 0; k < AD_EFFECT_MAX_PARAMS; k++)
            floor[e][k] = NAN;
    for (int e = 0; e < AD_EFFECT_COUNT; e++) {
        if (!(d->diagnose.diagnosis.effects & (1u << e)))
            continue;
        for (int k = 0; k < ad_effect_param_count(e); k++) {
            ad_effect_param p;
            AD_TRY(ad_effect_param_info(e, k, &p));
            if (ad_effect_kind_of(e) == AD_EFFECT_RERUN) {
                /* the bank: the smallest distance at which a run moves 2 σ, interpolated
                   linearly from the null (0 σ) through the runs in order of distance */
                double best = NAN, dprev = 0, mprev = 0;
                for (int pass = 0; pass < bank->runs[e]; pass++) {
                    int near = -1;
                    double dn = INFINITY;
                    for (int i = 0; i < bank->runs[e]; i++) {
                        const double v = bank->value[e][i];
                        const double di = pv_plant_sign(e, k) * (p.log_scale ? log(v / p.null_value) : v - p.null_value);
                        if (di > dprev && di < dn)
                            dn = di, near = i;
                    }
                    if (near < 0)
                        break;
                    const double m = move_sigma(bank->run[e][near], nz);
                    if (m >= 2.0) {
                        best = dprev + (2.0 - mprev) / (m - mprev) * (dn - dprev);
                        break;
                    }
                    dprev = dn, mprev = m;
                }
                floor[e][k] = best;
                continue;
            }
            /* T: bisection in log distance between 1e-6 of the bound and the bound */
            const int sg = pv_plant_sign(e, k);
            const double dmax = bound_distance(&p, sg, &rf);
            if (!(dmax > 0) || !isfinite(dmax))
                continue;
            double val[AD_EFFECT_MAX_PARAMS];
            for (int q = 0; q < ad_effect_param_count(e); q++) {
                ad_effect_param pq;
                AD_TRY(ad_effect_param_info(e, q, &pq));
                val[q] = pq.null_value;
            }
            ad_diag_rig rig = d->diagnose.diagnosis.rig;
            double lo = log(1e-6 * dmax), hi = log(dmax);
            val[k] = pv_param_at(e, k, dmax, sg);
            ad_recording *tr;
            AD_TRY(ad_effect_apply(e, val, &rig, nz->mean_rec, &tr));
            const double mmax = move_sigma(tr, nz);
            ad_recording_destroy(tr);
            if (mmax < 2.0)
                continue;
            for (int it = 0; it < 40; it++) {
                const double mid = 0.5 * (lo + hi);
                val[k] = pv_param_at(e, k, exp(mid), sg);
                AD_TRY(ad_effect_apply(e, val, &rig, nz->mean_rec, &tr));
                const double m = move_sigma(tr, nz);
                ad_recording_destroy(tr);
                if (m >= 2.0)
                    hi = mid;
                else
                    lo = mid;
            }
            floor[e][k] = exp(hi);
        }
    }
    return AD_OK;
}
