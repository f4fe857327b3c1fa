/* The diagnosis handle: its def, the conditions (recorded curve on its grid, mean simulated
 * curve, noise model) and banks, and the read-out of the results. */
#include <math.h>
#include <stdlib.h>
#include <stdio.h>
#include <string.h>

#include "diagnose/diagnose_internal.h"

ad_diagnosis_def ad_diagnosis_def_default(void)
{
    ad_diagnosis_def d;
    memset(&d, 0, sizeof d);
    d.rig = ad_diag_rig_default();
    d.effects = AD_EFFECT_ALL;
    d.strength_prior_sd = 0.05;
    d.bootstrap_sets = 200;
    d.threshold = NAN;
    d.seed = 1;
    d.starts = 4;
    d.max_points = 1000;
    d.min_threshold = 2.0;
    d.feature_sigma = 2.0;
    d.ljung_box_p = 0.01;
    d.segment_sigma = 3.0;
    d.ambiguity_delta_bic = 2.0;
    d.corr_limit = 0.95;
    d.cond_limit = 1e8;
    d.sigma_floor_rel = 1e-3;
    d.onset_fraction = 0.05;
    d.second_effect = 1;
    d.emulator_noise = 1;
    d.emulator_noise_scale = 1.0;
    d.emulator_noise_pool_anchors = 1;
    for (int e = 0; e < AD_EFFECT_COUNT; e++)
        for (int k = 0; k < AD_EFFECT_MAX_PARAMS; k++)
            d.bound_lo[e][k] = d.bound_hi[e][k] = NAN;
    return d;
}

#define REQ(cond, ...)                                        \
    do {                                                      \
        if (!(cond))                                          \
            return ad_fail(NULL, AD_ERR_INVALID, __VA_ARGS__); \
    } while (0)

static ad_status check_def(const ad_diagnosis_def *d)
{
    REQ(d->strength_prior_sd > 0 && d->strength_prior_sd <= 0.5,
        "diagnosis: strength_prior_sd = %g; must be in (0, 0.5]", d->strength_prior_sd);
    REQ(d->bootstrap_sets >= 10 && d->bootstrap_sets <= 100000,
        "diagnosis: bootstrap_sets = %d; must be in 10..100000", d->bootstrap_sets);
    REQ(isnan(d->threshold) || (d->threshold >= 0 && isfinite(d->threshold)),
        "diagnosis: threshold = %g; must be >= 0 (or NaN: bootstrap)", d->threshold);
    REQ(d->starts >= 1 && d->starts <= 64, "diagnosis: starts = %d; must be in 1..64", d->starts);
    REQ(d->max_points >= 50 && d->max_points <= 1000000,
        "diagnosis: max_points = %zu; must be in 50..1000000", d->max_points);
    REQ(d->min_threshold >= 0 && isfinite(d->min_threshold),
        "diagnosis: min_threshold = %g; must be >= 0", d->min_threshold);
    REQ(d->feature_sigma >= 0 && isfinite(d->feature_sigma),
        "diagnosis: feature_sigma = %g; must be >= 0", d->feature_sigma);
    REQ(d->ljung_box_p > 0 && d->ljung_box_p < 1, "diagnosis: ljung_box_p = %g; must be in (0, 1)",
        d->ljung_box_p);
    REQ(d->segment_sigma > 0 && isfinite(d->segment_sigma),
        "diagnosis: segment_sigma = %g; must be > 0", d->segment_sigma);
    REQ(d->ambiguity_delta_bic >= 0 && isfinite(d->ambiguity_delta_bic),
        "diagnosis: ambiguity_delta_bic = %g; must be >= 0", d->ambiguity_delta_bic);
    REQ(d->corr_limit > 0 && d->corr_limit <= 1, "diagnosis: corr_limit = %g; must be in (0, 1]",
        d->corr_limit);
    REQ(d->cond_limit > 1, "diagnosis: cond_limit = %g; must be > 1", d->cond_limit);
    REQ(d->sigma_floor_rel >= 0 && d->sigma_floor_rel < 1,
        "diagnosis: sigma_floor_rel = %g; must be in [0, 1)", d->sigma_floor_rel);
    REQ(d->onset_fraction > 0 && d->onset_fraction < 0.5,
        "diagnosis: onset_fraction = %g; must be in (0, 0.5)", d->onset_fraction);
    REQ(d->second_effect == 0 || d->second_effect == 1, "diagnosis: second_effect = %d; must be 0 or 1",
        d->second_effect);
    REQ(d->emulator_noise == 0 || d->emulator_noise == 1, "diagnosis: emulator_noise = %d; must be 0 or 1",
        d->emulator_noise);
    REQ(d->emulator_noise_scale > 0 && d->emulator_noise_scale <= 100,
        "diagnosis: emulator_noise_scale = %g; must be in (0, 100]", d->emulator_noise_scale);
    REQ(d->emulator_noise_pool_anchors == 0 || d->emulator_noise_pool_anchors == 1,
        "diagnosis: emulator_noise_pool_anchors = %d; must be 0 or 1", d->emulator_noise_pool_anchors);
    REQ((d->effects & ~AD_EFFECT_ALL) == 0, "diagnosis: effects = 0x%x; only bits 0..%d exist",
        d->effects, AD_EFFECT_COUNT - 1);
    for (int e = 0; e < AD_EFFECT_COUNT; e++)
        for (int k = 0; k < ad_effect_param_count(e); k++) {
            const double lo = d->bound_lo[e][k], hi = d->bound_hi[e][k];
            if (isnan(lo) && isnan(hi))
                continue;
            const ad_effect_param *p = &dg_effect(e)->p[k];
            REQ(isfinite(lo) && isfinite(hi) && lo < hi && p->null_value >= lo && p->null_value <= hi &&
                    (!p->log_scale || lo > 0),
                "diagnosis: bounds of %s.%s = [%g, %g] %s; must be finite, lo < hi, contain the null "
                "value %g%s", dg_effect(e)->name, p->name, lo, hi, p->unit, p->null_value,
                p->log_scale ? " and be > 0 (a factor)" : "");
        }
    return dg_rig_check(&d->rig);
}

ad_status ad_diagnosis_create(const ad_diagnosis_def *def, ad_diagnosis **out)
{
    if (!def || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_diagnosis_create: %s is NULL", !def ? "def" : "out");
    *out = NULL;
    AD_TRY(check_def(def));
    ad_diagnosis *d = calloc(1, sizeof *d);
    if (!d)
        return ad_fail(NULL, AD_ERR_NOMEM, "diagnosis: out of memory");
    d->def = *def;
    *out = d;
    return AD_OK;
}

static void cond_free(dg_cond *c)
{
    dg_trace_free(&c->base);
    dg_trace_free(&c->emu_tr);
    dg_work_free(&c->work);
    free(c->tg);
    for (int ch = 0; ch < DG_NCH; ch++) {
        free(c->y[ch]);
        free(c->base_g[ch]);
        free(c->null_g[ch]);
        free(c->final_g[ch]);
        free(c->scratch[ch]);
        free(c->emu_c[ch]);
        free(c->emu_a[ch]);
        free(c->kf_ku[ch]);
        free(c->kf_kz[ch]);
        free(c->kf_is[ch]);
    }
    for (int e = 0; e < AD_EFFECT_COUNT; e++)
        dg_emulator_destroy(c->emu[e]);
    dg_emulator_destroy(c->emu_s);
    dg_trace_free(&c->emu_s_tr);
    dg_trace_free(&c->emu_s_null);
    dg_trace_free(&c->emu_mix_tr);
    dg_trace_free(&c->rope_bb);
    for (int j = 0; j < 2; j++)
        for (int ch = 0; ch < DG_NCH; ch++)
            free(c->rope_g[j][ch]);
    memset(c, 0, sizeof *c);
}

void ad_diagnosis_destroy(ad_diagnosis *d)
{
    if (!d)
        return;
    for (int i = 0; i < d->n_cond; i++)
        cond_free(&d->cond[i]);
    free(d->map);
    free(d);
}

const char *ad_diagnosis_errmsg(const ad_diagnosis *d) { return d ? d->err.msg : ""; }
int ad_diagnosis_condition_count(const ad_diagnosis *d) { return d ? d->n_cond : 0; }

/* The baseline: the mean of the seeds at seed 0's times; seed scatter on the grid. */
static ad_status mean_baseline(dg_cond *c, const dg_trace *seeds, int n_seeds)
{
    int has[DG_NCH];
    for (int ch = 0; ch < DG_NCH; ch++)
        has[ch] = seeds[0].ch[ch] != NULL;
    AD_TRY(dg_trace_alloc(&c->base, seeds[0].n, has));
    memcpy(c->base.t, seeds[0].t, seeds[0].n * sizeof(double));
    for (int ch = 0; ch < DG_NCH; ch++) {
        if (!has[ch])
            continue;
        for (size_t i = 0; i < seeds[0].n; i++) {
            double s = 0;
            size_t hint = 0;
            for (int k = 0; k < n_seeds; k++)
                s += dg_interp_at(seeds[k].t, seeds[k].ch[ch], seeds[k].n, seeds[0].t[i], &hint);
            c->base.ch[ch][i] = s / n_seeds;
        }
    }
    return AD_OK;
}

static ad_status cond_setup(ad_diagnosis *d, dg_cond *c, const dg_trace *rec, const dg_trace *seeds,
                            int n_seeds)
{
    AD_TRY(mean_baseline(c, seeds, n_seeds));
    dg_reference(&c->base, d->def.onset_fraction, &c->ref);
    dg_ref rref;
    dg_reference(rec, d->def.onset_fraction, &rref);
    if (!(c->ref.peak_N > 0) || !(rref.peak_N > 0) || !(c->ref.peak_time_s > 0))
        return ad_fail(NULL, AD_ERR_INVALID,
                       "diagnosis: condition %s: force peak recorded %g N, simulated %g N at %g s; "
                       "both must be > 0 and after the start", c->name, rref.peak_N, c->ref.peak_N,
                       c->ref.peak_time_s);
    /* the grid: recorded times within the simulated span, decimated to max_points */
    const double t0 = c->base.t[0], t1 = c->base.t[c->base.n - 1];
    size_t a = 0, b = rec->n;
    while (a < rec->n && rec->t[a] < t0)
        a++;
    while (b > a && rec->t[b - 1] > t1)
        b--;
    const size_t m = b - a, step = m > d->def.max_points ? (m + d->def.max_points - 1) / d->def.max_points : 1;
    c->n = m / step;
    if (c->n < 50)
        return ad_fail(NULL, AD_ERR_INVALID,
                       "diagnosis: condition %s: %zu recorded point(s) within the simulated span "
                       "[%g, %g] s; needs >= 50", c->name, c->n, t0, t1);
    for (int ch = 0; ch < DG_NCH; ch++)
        c->has[ch] = rec->ch[ch] && c->base.ch[ch];
    c->tg = malloc(c->n * sizeof *c->tg);
    int bad = !c->tg;
    for (int ch = 0; ch < DG_NCH && !bad; ch++) {
        if (!c->has[ch])
            continue;
        double **arrs[5] = {&c->y[ch], &c->base_g[ch], &c->null_g[ch], &c->final_g[ch], &c->scratch[ch]};
        for (int k = 0; k < 5 && !bad; k++)
            bad = !(*arrs[k] = malloc(c->n * sizeof(double)));
    }
    int has_all[DG_NCH];
    for (int ch = 0; ch < DG_NCH; ch++)
        has_all[ch] = c->has[ch];
    if (bad || dg_trace_alloc(&c->emu_tr, DG_EMU_MAX_POINTS, has_all) != AD_OK)
        return ad_fail(NULL, AD_ERR_NOMEM, "diagnosis: out of memory for condition %s", c->name);
    for (size_t i = 0; i < c->n; i++)
        c->tg[i] = rec->t[a + i * step];
    double *r = malloc(c->n * sizeof *r);
    if (!r)
        return ad_fail(NULL, AD_ERR_NOMEM, "diagnosis: out of memory");
    for (int ch = 0; ch < DG_NCH; ch++) {
        if (!c->has[ch])
            continue;
        size_t hint = 0;
        double lo = INFINITY, hi = -INFINITY;
        for (size_t i = 0; i < c->n; i++) {
            c->y[ch][i] = rec->ch[ch][a + i * step];
            c->base_g[ch][i] = dg_interp_at(c->base.t, c->base.ch[ch], c->base.n, c->tg[i], &hint);
            r[i] = c->y[ch][i] - c->base_g[ch][i];
            lo = fmin(lo, c->y[ch][i]);
            hi = fmax(hi, c->y[ch][i]);
        }
        ad_status st = ad_noise_estimate(r, c->n, &c->sigma[ch], &c->rho[ch]);
        if (st != AD_OK) {
            free(r);
            return st;
        }
        /* seed scatter: RMS over the grid of the seeds' sd; the recorded test is one more
         * realisation, the mean of n seeds carries 1/n of it */
        double ss = 0;
        if (n_seeds >= 2) {
            for (size_t i = 0; i < c->n; i++) {
                double s1 = 0, s2 = 0;
                for (int k = 0; k < n_seeds; k++) {
                    const double v = dg_interp_at(seeds[k].t, seeds[k].ch[ch], seeds[k].n, c->tg[i], NULL);
                    s1 += v;
                    s2 += v * v;
                }
                ss += (s2 - s1 * s1 / n_seeds) / (n_seeds - 1);
            }
            ss /= (double)c->n;
        }
        c->seed_sigma[ch] = sqrt(ss > 0 ? ss : 0);
        double s2 = c->sigma[ch] * c->sigma[ch] + ss * (1.0 + 1.0 / n_seeds);
        const double floor = d->def.sigma_floor_rel * (hi - lo);
        c->sigma[ch] = fmax(sqrt(s2), fmax(floor, 1e-300));
    }
    free(r);
    if (n_seeds >= 2) {
        double s1 = 0, s2 = 0;
        for (int k = 0; k < n_seeds; k++) {
            dg_ref rk;
            dg_reference(&seeds[k], d->def.onset_fraction, &rk);
            s1 += rk.peak_N;
            s2 += rk.peak_N * rk.peak_N;
        }
        const double v = (s2 - s1 * s1 / n_seeds) / (n_seeds - 1);
        c->seed_peak_sd_N = sqrt(v > 0 ? v : 0);
    }
    c->n_seeds = n_seeds;
    dg_phases_find(c->y[DG_F], c->n, d->def.onset_fraction, &c->phases);
    const double *yr[DG_NCH];
    for (int ch = 0; ch < DG_NCH; ch++)
        yr[ch] = c->has[ch] ? c->y[ch] : NULL;
    dg_features_of(c->tg, yr, c->n, d->def.onset_fraction, &c->rec_feat);
    return AD_OK;
}

ad_status ad_diagnosis_add_condition(ad_diagnosis *d, const char *name, const ad_recording *recorded,
                                     const ad_recording *const *baseline, int n_seeds)
{
    if (!d)
        return ad_fail(NULL, AD_ERR_NULL, "ad_diagnosis_add_condition: d is NULL");
    if (!recorded || !baseline)
        return ad_fail(&d->err, AD_ERR_NULL, "ad_diagnosis_add_condition: %s is NULL",
                       !recorded ? "recorded" : "baseline");
    if (d->ran)
        return ad_fail(&d->err, AD_ERR_STATE, "ad_diagnosis_add_condition: the diagnosis has run");
    if (d->n_cond >= DG_MAX_CONDITIONS)
        return ad_fail(&d->err, AD_ERR_CAPACITY, "ad_diagnosis_add_condition: %d conditions; at most %d",
                       d->n_cond, DG_MAX_CONDITIONS);
    if (n_seeds < 1 || n_seeds > 1000)
        return ad_fail(&d->err, AD_ERR_INVALID, "ad_diagnosis_add_condition: n_seeds = %d; must be in 1..1000",
                       n_seeds);
    for (int k = 0; k < n_seeds; k++)
        if (!baseline[k])
            return ad_fail(&d->err, AD_ERR_NULL, "ad_diagnosis_add_condition: baseline[%d] is NULL", k);
    dg_cond *c = &d->cond[d->n_cond];
    memset(c, 0, sizeof *c);
    snprintf(c->name, sizeof c->name, "%s", name && *name ? name : "");
    if (!c->name[0])
        snprintf(c->name, sizeof c->name, "cond%d", d->n_cond);
    for (char *p = c->name; *p; p++) /* a file-name-safe tag */
        if (!((*p >= 'a' && *p <= 'z') || (*p >= 'A' && *p <= 'Z') || (*p >= '0' && *p <= '9') ||
              *p == '_' || *p == '-' || *p == '.'))
            *p = '_';
    dg_trace rec, *seeds = calloc((size_t)n_seeds, sizeof *seeds);
    memset(&rec, 0, sizeof rec);
    ad_status st = seeds ? AD_OK : ad_fail(NULL, AD_ERR_NOMEM, "diagnosis: out of memory");
    if (st == AD_OK)
        st = dg_trace_from_recording(recorded, "the recorded curve", &rec);
    for (int k = 0; st == AD_OK && k < n_seeds; k++) {
        st = dg_trace_from_recording(baseline[k], "a simulated curve", &seeds[k]);
        for (int ch = 0; st == AD_OK && ch < DG_NCH; ch++)
            if ((seeds[k].ch[ch] != NULL) != (seeds[0].ch[ch] != NULL))
                st = ad_fail(NULL, AD_ERR_INVALID,
                             "diagnosis: baseline[%d] %s column %s that baseline[0] %s; the seeds must "
                             "share their columns", k, seeds[k].ch[ch] ? "has" : "lacks",
                             dg_channel_names[ch], seeds[0].ch[ch] ? "has" : "lacks");
    }
    if (st == AD_OK)
        st = dg_rig_resolve(&d->def.rig, baseline[0], recorded, &c->rig);
    if (st == AD_OK)
        st = cond_setup(d, c, &rec, seeds, n_seeds);
    if (st == AD_OK) {
        const ad_recording *src[2] = {recorded, baseline[0]};
        for (int k = 0; k < 2 && !c->has_depth; k++)
            if (ad_recording_meta(src[k], "depth_m") &&
                ad_recording_meta_double(src[k], "depth_m", &c->depth_m) == AD_OK)
                c->has_depth = 1;
    }
    dg_trace_free(&rec);
    for (int k = 0; seeds && k < n_seeds; k++)
        dg_trace_free(&seeds[k]);
    free(seeds);
    if (st != AD_OK) {
        cond_free(c);
        return ad_fail_keep(&d->err, st);
    }
    d->n_cond++;
    return AD_OK;
}

/* The traces of a bank's k runs, each holding every channel condition c uses (what and api
 * name the runs in a message). *out is the array (freed by the caller, also on failure). */
static ad_status bank_traces(const dg_cond *c, const ad_recording *const *runs, int k, const char *what,
                             const char *api, dg_trace **out)
{
    dg_trace *tr = calloc((size_t)k, sizeof *tr);
    *out = tr;
    ad_status st = tr ? AD_OK : ad_fail(NULL, AD_ERR_NOMEM, "diagnosis: out of memory");
    for (int i = 0; st == AD_OK && i < k; i++) {
        st = dg_trace_from_recording(runs[i], what, &tr[i]);
        for (int ch = 0; st == AD_OK && ch < DG_NCH; ch++)
            if (c->has[ch] && !tr[i].ch[ch])
                st = ad_fail(NULL, AD_ERR_INVALID, "%s: runs[%d] lacks column %s, which condition %s uses", api, i,
                             dg_channel_names[ch], c->name);
    }
    return st;
}

ad_status ad_diagnosis_add_bank(ad_diagnosis *d, int condition, int effect, const ad_recording *const *runs,
                                const double *values, int k)
{
    return ad_diagnosis_add_bank_on(d, condition, effect, NULL, runs, values, k);
}

ad_status ad_diagnosis_add_bank_on(ad_diagnosis *d, int condition, int effect, const ad_recording *bank_baseline,
                                   const ad_recording *const *runs, const double *values, int k)
{
    if (!d)
        return ad_fail(NULL, AD_ERR_NULL, "ad_diagnosis_add_bank: d is NULL");
    if (!runs || !values)
        return ad_fail(&d->err, AD_ERR_NULL, "ad_diagnosis_add_bank: %s is NULL", !runs ? "runs" : "values");
    if (d->ran)
        return ad_fail(&d->err, AD_ERR_STATE, "ad_diagnosis_add_bank: the diagnosis has run");
    if (condition < 0 || condition >= d->n_cond)
        return ad_fail(&d->err, AD_ERR_INVALID, "ad_diagnosis_add_bank: condition = %d; must be in 0..%d",
                       condition, d->n_cond - 1);
    if (!ad_effect_banked(effect))
        return ad_fail(&d->err, AD_ERR_INVALID,
                       "ad_diagnosis_add_bank: effect = %d (%s); must be an R effect (rate, clearance, "
                       "site_strength, anchor_bending) or the rope", effect, ad_effect_name(effect));
    if (bank_baseline && effect != AD_EFFECT_ROPE)
        return ad_fail(&d->err, AD_ERR_INVALID,
                       "ad_diagnosis_add_bank_on: effect = %d (%s); a bank on another cast is the rope's only "
                       "(an R effect's runs are shifted to the condition's cast)", effect, ad_effect_name(effect));
    if (k < 2 || k > 64)
        return ad_fail(&d->err, AD_ERR_INVALID, "ad_diagnosis_add_bank: k = %d runs; must be in 2..64", k);
    dg_cond *c = &d->cond[condition];
    if (c->emu[effect])
        return ad_fail(&d->err, AD_ERR_STATE, "ad_diagnosis_add_bank: condition %s has a bank for %s",
                       c->name, ad_effect_name(effect));
    const ad_effect_param *p = &dg_effect(effect)->p[0];
    const double lo = isnan(d->def.bound_lo[effect][0]) ? p->lo : d->def.bound_lo[effect][0];
    const double hi = isnan(d->def.bound_hi[effect][0]) ? p->hi : d->def.bound_hi[effect][0];
    for (int i = 0; i < k; i++) {
        if (!runs[i])
            return ad_fail(&d->err, AD_ERR_NULL, "ad_diagnosis_add_bank: runs[%d] is NULL", i);
        if (!(values[i] >= lo && values[i] <= hi))
            return ad_fail(&d->err, AD_ERR_INVALID,
                           "ad_diagnosis_add_bank: values[%d] = %g %s; %s.%s must be in [%g, %g]", i,
                           values[i], p->unit, ad_effect_name(effect), p->name, lo, hi);
    }
    dg_trace *tr, bb;
    memset(&bb, 0, sizeof bb);
    ad_status st = bank_traces(c, runs, k, "a bank run", "ad_diagnosis_add_bank", &tr);
    if (st == AD_OK && bank_baseline) {
        st = dg_trace_from_recording(bank_baseline, "the bank's baseline", &bb);
        for (int ch = 0; st == AD_OK && ch < DG_NCH; ch++)
            if (c->has[ch] && !bb.ch[ch])
                st = ad_fail(NULL, AD_ERR_INVALID, "ad_diagnosis_add_bank_on: bank_baseline lacks column %s, which "
                             "condition %s uses", dg_channel_names[ch], c->name);
    }
    if (st == AD_OK)
        st = dg_emulator_create(effect, bank_baseline ? &bb : &c->base, p->null_value, tr, values, k,
                                d->def.onset_fraction, 0, &c->emu[effect]);
    if (st == AD_OK && bank_baseline) {
        c->rope_bb = bb; /* the bank's null B, carried over through the rope's transform */
        memset(&bb, 0, sizeof bb);
    }
    dg_trace_free(&bb);
    for (int i = 0; tr && i < k; i++)
        dg_trace_free(&tr[i]);
    free(tr);
    return st == AD_OK ? AD_OK : ad_fail_keep(&d->err, st);
}

ad_status ad_diagnosis_add_strength_bank(ad_diagnosis *d, int condition, const ad_recording *const *runs,
                                         const double *factors, int k)
{
    if (!d)
        return ad_fail(NULL, AD_ERR_NULL, "ad_diagnosis_add_strength_bank: d is NULL");
    if (!runs || !factors)
        return ad_fail(&d->err, AD_ERR_NULL, "ad_diagnosis_add_strength_bank: %s is NULL",
                       !runs ? "runs" : "factors");
    if (d->ran)
        return ad_fail(&d->err, AD_ERR_STATE, "ad_diagnosis_add_strength_bank: the diagnosis has run");
    if (condition < 0 || condition >= d->n_cond)
        return ad_fail(&d->err, AD_ERR_INVALID, "ad_diagnosis_add_strength_bank: condition = %d; must be in 0..%d",
                       condition, d->n_cond - 1);
    if (k < 1 || k > 64)
        return ad_fail(&d->err, AD_ERR_INVALID, "ad_diagnosis_add_strength_bank: k = %d runs; must be in 1..64", k);
    dg_cond *c = &d->cond[condition];
    if (c->emu_s)
        return ad_fail(&d->err, AD_ERR_STATE, "ad_diagnosis_add_strength_bank: condition %s has a strength bank",
                       c->name);
    for (int i = 0; i < k; i++) {
        if (!runs[i])
            return ad_fail(&d->err, AD_ERR_NULL, "ad_diagnosis_add_strength_bank: runs[%d] is NULL", i);
        if (!(factors[i] >= 0.5 && factors[i] <= 2.0) || factors[i] == 1.0)
            return ad_fail(&d->err, AD_ERR_INVALID,
                           "ad_diagnosis_add_strength_bank: factors[%d] = %g; must be in [0.5, 2] and not 1 "
                           "(the baseline stands for 1)", i, factors[i]);
    }
    dg_trace *tr;
    ad_status st = bank_traces(c, runs, k, "a strength bank run", "ad_diagnosis_add_strength_bank", &tr);
    dg_emulator *e = NULL;
    if (st == AD_OK)
        st = dg_emulator_create(DG_EMU_STRENGTH, &c->base, 1.0, tr, factors, k, d->def.onset_fraction, 1, &e);
    int has[DG_NCH];
    for (int ch = 0; ch < DG_NCH; ch++)
        has[ch] = c->has[ch];
    if (st == AD_OK && (dg_trace_alloc(&c->emu_s_tr, DG_EMU_MAX_POINTS, has) != AD_OK ||
                        dg_trace_alloc(&c->emu_s_null, DG_EMU_MAX_POINTS, has) != AD_OK))
        st = ad_fail(NULL, AD_ERR_NOMEM, "diagnosis: out of memory");
    if (st == AD_OK)
        st = dg_emulator_eval(e, 1.0, &c->emu_s_null);
    for (int i = 0; tr && i < k; i++)
        dg_trace_free(&tr[i]);
    free(tr);
    if (st != AD_OK) {
        dg_emulator_destroy(e);
        dg_trace_free(&c->emu_s_tr);
        dg_trace_free(&c->emu_s_null);
        return ad_fail_keep(&d->err, st);
    }
    c->emu_s = e;
    /* the emulator's realisation error, from the bank's leave-one-out (noise.c) */
    if (d->def.emulator_noise &&
        (st = dg_emu_noise_setup(c, d->def.emulator_noise_scale, d->def.emulator_noise_pool_anchors)) != AD_OK) {
        c->emu_on = 0;
        return ad_fail_keep(&d->err, st);
    }
    return AD_OK;
}

/* ---- results ---- */
/* The checks of every read-out: a handle that has run, an out pointer. */
static ad_status need_run(const ad_diagnosis *d, const char *what, const void *out)
{
    if (!d || !out)
        return ad_fail(NULL, AD_ERR_NULL, "%s: %s is NULL", what, !d ? "d" : "out");
    if (!d->ran)
        return ad_fail(NULL, AD_ERR_STATE, "%s: call ad_diagnosis_run first", what);
    return AD_OK;
}

ad_status ad_diagnosis_summary_get(const ad_diagnosis *d, ad_diagnosis_summary *out)
{
    AD_TRY(need_run(d, "ad_diagnosis_summary_get", out));
    *out = d->summary;
    return AD_OK;
}

int ad_diagnosis_candidate_count(const ad_diagnosis *d) { return d && d->ran ? d->n_cand : 0; }

ad_status ad_diagnosis_candidate_get(const ad_diagnosis *d, int index, ad_candidate *out)
{
    AD_TRY(need_run(d, "ad_diagnosis_candidate_get", out));
    if (index < 0 || index >= d->n_cand)
        return ad_fail(NULL, AD_ERR_INVALID, "ad_diagnosis_candidate_get: index = %d; must be in 0..%d",
                       index, d->n_cand - 1);
    *out = d->cand[index];
    return AD_OK;
}

size_t ad_diagnosis_map_count(const ad_diagnosis *d) { return d && d->ran ? d->map_n : 0; }

ad_status ad_diagnosis_map_get(const ad_diagnosis *d, size_t index, ad_mismatch *out)
{
    AD_TRY(need_run(d, "ad_diagnosis_map_get", out));
    if (index >= d->map_n)
        return ad_fail(NULL, AD_ERR_INVALID, "ad_diagnosis_map_get: index = %zu; the map has %zu entries",
                       index, d->map_n);
    *out = d->map[index];
    return AD_OK;
}

static int channel_index(const char *name)
{
    for (int ch = 0; name && ch < DG_NCH; ch++)
        if (!strcmp(name, dg_channel_names[ch]))
            return ch;
    return -1;
}

/* The index of a channel the condition uses, into *ch; else AD_ERR_INVALID naming what. */
static ad_status used_channel(const ad_diagnosis *d, int condition, const char *channel, const char *what, int *ch)
{
    *ch = channel_index(channel);
    if (condition < 0 || condition >= d->n_cond || *ch < 0 || !d->cond[condition].has[*ch])
        return ad_fail(NULL, AD_ERR_INVALID, "%s: condition %d (0..%d), channel %s: not a used channel", what,
                       condition, d->n_cond - 1, channel ? channel : "(null)");
    return AD_OK;
}

/* RMS over the grid of the emulator term's sd at the strength it was last set at. */
static double emu_term_rms(const dg_cond *c, int ch)
{
    if (!c->emu_on)
        return 0.0;
    double ss = 0;
    for (size_t i = 0; i < c->n; i++)
        ss += c->emu_a[ch][i] * c->emu_a[ch][i];
    return sqrt(ss / (double)c->n);
}

ad_status ad_diagnosis_noise(const ad_diagnosis *d, int condition, const char *channel, double *sigma,
                             double *rho, double *seed_sigma)
{
    if (!d || !sigma || !rho || !seed_sigma)
        return ad_fail(NULL, AD_ERR_NULL, "ad_diagnosis_noise: NULL argument");
    int ch;
    AD_TRY(used_channel(d, condition, channel, "ad_diagnosis_noise", &ch));
    *sigma = d->cond[condition].sigma[ch];
    *rho = d->cond[condition].rho[ch];
    *seed_sigma = d->cond[condition].seed_sigma[ch];
    return AD_OK;
}

ad_status ad_diagnosis_emulator_noise(const ad_diagnosis *d, int condition, const char *channel,
                                      double *loo_rms, double *sd, double *rho)
{
    if (!d || !loo_rms || !sd || !rho)
        return ad_fail(NULL, AD_ERR_NULL, "ad_diagnosis_emulator_noise: NULL argument");
    int ch;
    AD_TRY(used_channel(d, condition, channel, "ad_diagnosis_emulator_noise", &ch));
    const dg_cond *c = &d->cond[condition];
    *loo_rms = *sd = *rho = 0.0;
    if (!c->emu_on)
        return AD_OK;
    *loo_rms = c->emu_loo_rms[ch];
    *sd = emu_term_rms(c, ch);
    *rho = c->emu_rho[ch];
    return AD_OK;
}

ad_status ad_diagnosis_null_excess(const ad_diagnosis *d, int condition, const char *channel,
                                   double *excess_rms, double *term_rms)
{
    AD_TRY(need_run(d, "ad_diagnosis_null_excess", excess_rms));
    if (!term_rms)
        return ad_fail(NULL, AD_ERR_NULL, "ad_diagnosis_null_excess: term_rms is NULL");
    int ch;
    AD_TRY(used_channel(d, condition, channel, "ad_diagnosis_null_excess", &ch));
    const dg_cond *c = &d->cond[condition];
    double rr = 0;
    for (size_t i = 0; i < c->n; i++) {
        const double r = c->y[ch][i] - c->null_g[ch][i];
        rr += r * r / (double)c->n;
    }
    *excess_rms = sqrt(fmax(0.0, rr - c->sigma[ch] * c->sigma[ch]));
    *term_rms = emu_term_rms(c, ch);
    return AD_OK;
}

double dg_rms(const double *a, const double *b, size_t lo, size_t hi)
{
    if (hi <= lo)
        return NAN;
    double s = 0;
    for (size_t i = lo; i < hi; i++)
        s += (a[i] - b[i]) * (a[i] - b[i]);
    return sqrt(s / (double)(hi - lo));
}

ad_status ad_diagnosis_phase_rms(const ad_diagnosis *d, int condition, int phase, double *before_N,
                                 double *after_N)
{
    AD_TRY(need_run(d, "ad_diagnosis_phase_rms", before_N));
    if (!after_N)
        return ad_fail(NULL, AD_ERR_NULL, "ad_diagnosis_phase_rms: after_N is NULL");
    if (condition < 0 || condition >= d->n_cond || phase < 0 || phase >= AD_PHASE_COUNT)
        return ad_fail(NULL, AD_ERR_INVALID, "ad_diagnosis_phase_rms: condition %d (0..%d), phase %d (0..%d)",
                       condition, d->n_cond - 1, phase, AD_PHASE_COUNT - 1);
    const dg_cond *c = &d->cond[condition];
    *before_N = dg_rms(c->y[DG_F], c->base_g[DG_F], c->phases.start[phase], c->phases.end[phase]);
    *after_N = dg_rms(c->y[DG_F], c->final_g[DG_F], c->phases.start[phase], c->phases.end[phase]);
    return AD_OK;
}
