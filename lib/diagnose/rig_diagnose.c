/* A diagnosis of recorded rig tests against the DEM model: conditions and banks into the
 * statistics, then the final DEM run at the fitted values (diagnose_rig.h). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "anchordem/diagnose_rig.h"
#include "common/error.h"

/* y(t) of a recording column by linear interpolation, held at the ends */
static double value_at(const ad_recording *r, const double *y, double t, size_t *j)
{
    const size_t n = ad_recording_row_count(r);
    const double *tt = ad_recording_column_named(r, "time_s");
    if (t <= tt[0])
        return y[0];
    while (*j + 1 < n && tt[*j + 1] < t)
        (*j)++;
    if (*j + 1 >= n)
        return y[n - 1];
    const double w = (t - tt[*j]) / (tt[*j + 1] - tt[*j]);
    return y[*j] + fmin(1.0, w) * (y[*j + 1] - y[*j]);
}

/* A run of one packing seed carried over to the seeds' mean: run + (mean − base), channel by
 * channel at the run's own times (with base = run: the seeds' mean itself, at run's times). */
static ad_status shifted(const ad_recording *run, const ad_recording *base, const ad_recording *const *seeds,
                         int n_seeds, ad_recording **out)
{
    const int nc = ad_recording_column_count(run);
    ad_recording *r;
    AD_TRY(ad_recording_create_like(run, &r));
    ad_status st = AD_OK;
    const size_t n = ad_recording_row_count(run);
    double *row = malloc(sizeof *row * (size_t)nc);
    size_t *jb = calloc((size_t)nc * (size_t)(n_seeds + 1), sizeof *jb);
    if (!row || !jb)
        st = ad_fail(NULL, AD_ERR_NOMEM, "rig diagnosis: no memory for a bank run");
    for (size_t i = 0; i < n && st == AD_OK; i++) {
        const double t = ad_recording_column(run, 0)[i];
        row[0] = t;
        for (int c = 1; c < nc; c++) {
            const char *name = ad_recording_column_name(run, c);
            const double *yb = ad_recording_column_named(base, name);
            double v = ad_recording_column(run, c)[i];
            if (yb) {
                double mean = 0;
                int m = 0;
                for (int s = 0; s < n_seeds; s++) {
                    const double *ys = ad_recording_column_named(seeds[s], name);
                    if (ys) {
                        mean += value_at(seeds[s], ys, t, &jb[(size_t)c * (size_t)(n_seeds + 1) + (size_t)s]);
                        m++;
                    }
                }
                if (m)
                    v += mean / m - value_at(base, yb, t, &jb[(size_t)c * (size_t)(n_seeds + 1) + (size_t)n_seeds]);
            }
            row[c] = v;
        }
        st = ad_recording_append(r, row);
    }
    free(row);
    free(jb);
    if (st != AD_OK) {
        ad_recording_destroy(r);
        return st;
    }
    *out = r;
    return AD_OK;
}

/* The instrument's effects: exact transforms, "run" by reading the baseline through a sensor. */
static int instrument(int effect) { return effect == AD_EFFECT_SENSOR || effect == AD_EFFECT_DELAY; }

/* The sensor effects are the instrument's: their "real run" is the baseline read through a
 * noiseless sensor with the fitted settings or, given the null's DEM run at the fitted
 * strength, those settings applied to it at its own times. Every other effect is a DEM run with the option switched on; AD_EFFECT_NONE, the
 * model's DEM run at the strength alone. */
static ad_status final_run(const ad_rig_diagnosis_def *d, const ad_rig_def *rig, const ad_rig_bank *bank,
                           int cast, int effect, const double *params, double strength,
                           const ad_recording *null_run, ad_recording **out)
{
    ad_sensor_def sn = ad_sensor_def_default();
    sn.noise_sd_N = 0.0;
    ad_rig_def r = *rig;
    r.bed.seed = d->first_seed + (unsigned long)(cast >= 0 ? cast : 0);
    r.threads = d->threads;
    /* the fit may go a little past a bound at the null value (a slack of −4 µm): the run is
       made at the nearest physical value */
    double p[AD_EFFECT_MAX_PARAMS];
    for (int k = 0; k < ad_effect_param_count(effect); k++) {
        ad_effect_param info;
        AD_TRY(ad_effect_param_info(effect, k, &info));
        p[k] = !info.log_scale && info.lo >= 0 && params[k] < 0 ? 0.0 : params[k];
    }
    if (effect != AD_EFFECT_NONE)
        AD_TRY(ad_rig_set_effect(&r, &sn, effect, p));
    const ad_recording *base = bank->baseline[cast >= 0 ? cast : 0];
    if (instrument(effect)) {
        sn.sample_rate_Hz = r.sample_rate_Hz;
        sn.anchor_channels = ad_recording_column_index(base, "anchor1_force_N") >= 0;
        if (null_run) /* already the cast's, or carried over to the seeds' mean; at its own
                         times, its whole span (ad_sensor_apply) */
            return ad_sensor_apply(&sn, null_run, out);
        if (cast >= 0)
            return ad_sensor_read(&sn, base, "final run: the cast's run through the fitted sensor", out);
        /* the seeds' mean through the sensor: the mean first (a zero effect), then read */
        ad_recording *mean;
        AD_TRY(shifted(base, base, (const ad_recording *const *)bank->baseline, bank->seeds, &mean));
        const ad_status st = ad_sensor_read(&sn, mean, "final run: the model's mean through the fitted sensor", out);
        ad_recording_destroy(mean);
        return st;
    }
    /* the bonds at the fitted strength too: a bonded bed's break sequence changes with it (a
       rope 0.91 as stiff on a cast 1.07 as strong: 0.5 N RMS from the lab run at the null's
       1.05, 28 N at the calibrated 1; docs/diagnosis.md §13) */
    r.soil.bond.critical_normal_stress_Pa *= strength;
    r.soil.bond.critical_shear_stress_Pa *= strength;
    if (d->log) {
        char line[200];
        snprintf(line, sizeof line,
                 "model: final run with %s%s, bond strength x %.4g, depth %.0f mm, packing seed %lu",
                 effect == AD_EFFECT_NONE ? "no effect (the null's judge)" : ad_effect_name(effect),
                 effect == AD_EFFECT_NONE ? "" : " at its fitted values", strength, 1e3 * r.probe.anchor_depth_m,
                 r.bed.seed);
        d->log(line, d->user);
    }
    ad_recording *run;
    AD_TRY(ad_rig_simulate(&r, "libanchordem rig simulation: final run at the fitted values", &run, NULL));
    if (cast >= 0) {
        *out = run;
        return AD_OK;
    }
    /* carried over to the seeds' mean as the bank is */
    const ad_status st = shifted(run, base, (const ad_recording *const *)bank->baseline, bank->seeds, out);
    ad_recording_destroy(run);
    return st;
}

/* The named sensor judged at rest (ad_diagnosis_check_at_rest), the line logged; *s read
 * again after it. */
static ad_status judge_at_rest(const ad_rig_diagnosis_def *d, ad_diagnosis *g, const char *const *names,
                               ad_diagnosis_summary *s)
{
    if (!(d->at_rest_z > 0))
        return AD_OK;
    ad_at_rest ar;
    AD_TRY(ad_diagnosis_check_at_rest(g, d->at_rest_z, &ar));
    if (ar.checked && d->log) {
        char line[512];
        snprintf(line, sizeof line, "diagnosis: the sensor at rest (%zu points of %s): level %+.4g N from its offset, "
                 "z %.3g, trend z %.3g (limit %.3g): %s", ar.n_at_rest, names && names[ar.condition] ?
                 names[ar.condition] : "a condition", ar.level_N, ar.z_level, ar.z_trend, d->at_rest_z,
                 ar.z > d->at_rest_z ? "refuted" : "stands");
#pragma omp critical(ad_rig_log)
        d->log(line, d->user);
    }
    return ad_diagnosis_summary_get(g, s);
}

/* The null's DEM runs at the strength, one per condition, those not made yet. */
static ad_status null_runs(const ad_rig_diagnosis_def *d, const ad_rig_def *rigs, const ad_rig_bank *banks,
                           const int *casts, int n, double strength, ad_recording **nulls)
{
    ad_status st = AD_OK;
    for (int i = 0; i < n && st == AD_OK; i++)
        if (!nulls[i])
            st = final_run(d, &rigs[i], &banks[i], casts[i], AD_EFFECT_NONE, NULL, strength, NULL, &nulls[i]);
    return st;
}

/* The null's strength searched in DEM (docs/diagnosis.md §6): nulls[] (made, at strength)
 * are replaced by the best of up to d->null_strength_runs more sets of runs, by the null's
 * re-score (ad_diagnosis_rescore_null, as the judge reads them): secant steps
 * (ad_diagnosis_strength_secant) from the effect's strength, the first toward the null's own
 * fitted strength s_null (or 0.01 away when they are within 0.002); *best_strength their
 * strength. A step within 0.0005 of the last ends it, and a set the noise does not tell from
 * the last (the step's standard error beyond their spacing: a bed whose bonds do not break)
 * ends it untaken. */
static ad_status null_search(const ad_rig_diagnosis_def *d, ad_diagnosis *g, const ad_rig_def *rigs,
                             const ad_rig_bank *banks, const int *casts, int n, double strength, double s_null,
                             ad_recording **nulls, double *best_strength)
{
    *best_strength = strength;
    if (d->null_strength_runs < 1)
        return AD_OK;
    double lo = 1.0, hi = 1.0; /* the strength bank's nodes, the baseline's 1 among them */
    for (int i = 0; i < n; i++)
        for (int k = 0; k < banks[i].strength_runs; k++) {
            lo = fmin(lo, banks[i].strength_value[k]);
            hi = fmax(hi, banks[i].strength_value[k]);
        }
    double sb = s_null;
    if (!(fabs(sb - strength) >= 0.002))
        sb = strength + 0.01 <= hi ? strength + 0.01 : strength - 0.01;
    if (!(sb >= lo && sb <= hi))
        return AD_OK;
    /* every set kept until the end: set 0 the caller's, set r + 1 the r-th step's */
    enum { MAX_SETS = 9 };
    ad_recording *set[MAX_SETS][64] = {{0}};
    double at[MAX_SETS], score[MAX_SETS];
    for (int i = 0; i < n; i++)
        set[0][i] = nulls[i];
    at[0] = strength;
    ad_rescore nr;
    ad_status st = ad_diagnosis_rescore_null(g, (const ad_recording *const *)set[0], n, strength, &nr);
    score[0] = nr.delta_bic;
    int made = 1, best = 0;
    for (int r = 0; r < d->null_strength_runs && r + 1 < MAX_SETS && st == AD_OK; r++) {
        const int k = made++;
        at[k] = sb;
        score[k] = -INFINITY;
        st = null_runs(d, rigs, banks, casts, n, sb, set[k]);
        ad_strength_step step;
        if (st == AD_OK)
            st = ad_diagnosis_strength_secant(g, (const ad_recording *const *)set[k - 1], at[k - 1],
                                              (const ad_recording *const *)set[k], sb, n, &step);
        if (st == AD_OK)
            st = ad_diagnosis_rescore_null(g, (const ad_recording *const *)set[k], n, sb, &nr);
        if (st != AD_OK)
            break;
        /* the step's standard error beyond the sets' spacing: the noise does not tell them apart */
        const int resolved = step.strength_sd <= fabs(sb - at[k - 1]);
        if (resolved)
            score[k] = nr.delta_bic;
        if (score[k] > score[best])
            best = k;
        if (d->log) {
            char line[300];
            snprintf(line, sizeof line, "diagnosis: the null's strength searched in DEM: at x %.5g ΔBIC %.5g (x %.5g: "
                     "%.5g); the secant's step to x %.5g ± %.2g%s", sb, nr.delta_bic, at[k - 1], score[k - 1],
                     step.strength, step.strength_sd, resolved ? "" : " (not resolved: the search ends)");
#pragma omp critical(ad_rig_log)
            d->log(line, d->user);
        }
        if (fabs(step.strength - sb) < 0.0005 || !resolved)
            break;
        sb = step.strength;
    }
    for (int k = 1; k < made; k++)
        if (k != best)
            for (int i = 0; i < n; i++)
                ad_recording_destroy(set[k][i]);
    if (best != 0) {
        for (int i = 0; i < n; i++) {
            ad_recording_destroy(nulls[i]);
            nulls[i] = set[best][i];
        }
        *best_strength = at[best];
    }
    return st;
}

ad_status ad_rig_diagnose(const ad_rig_diagnosis_def *d, const ad_rig_def *rigs, const ad_rig_bank *banks,
                          const ad_recording *const *recs, const char *const *names, int n,
                          const char *out_dir, ad_diagnosis **out, ad_rescore *final)
{
    if (!d || !rigs || !banks || !recs || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_rig_diagnose: NULL argument");
    *out = NULL;
    if (final) {
        memset(final, 0, sizeof *final);
        final->effect = AD_EFFECT_NONE;
    }
    if (n < 1 || n > 64)
        return ad_fail(NULL, AD_ERR_INVALID, "ad_rig_diagnose: n = %d recordings; must be in 1..64", n);
    if (d->null_run != 0 && d->null_run != 1)
        return ad_fail(NULL, AD_ERR_INVALID, "ad_rig_diagnose: null_run = %d; must be 0 or 1", d->null_run);
    if (d->null_strength_runs < 0 || d->null_strength_runs > 8)
        return ad_fail(NULL, AD_ERR_INVALID, "ad_rig_diagnose: null_strength_runs = %d; must be in 0..8",
                       d->null_strength_runs);
    if (!(d->at_rest_z == 0 || (d->at_rest_z >= 1 && d->at_rest_z <= 1000)))
        return ad_fail(NULL, AD_ERR_INVALID, "ad_rig_diagnose: at_rest_z = %g; must be 0 or in [1, 1000]",
                       d->at_rest_z);
    ad_diagnosis *g;
    AD_TRY(ad_diagnosis_create(&d->diagnosis, &g));
    ad_status st = AD_OK;
    int casts[64];
    for (int i = 0; i < n && st == AD_OK; i++) {
        const ad_rig_bank *b = &banks[i];
        char name[64];
        snprintf(name, sizeof name, "test%02d", i + 1);
        /* a recording that names its cast (packing_seed) when the model has run that cast:
           compared with that run alone (a digital twin of the specimen), the bank carried
           over to it; otherwise with the mean of the model's casts and their scatter */
        const ad_recording *const *base = (const ad_recording *const *)b->baseline;
        int n_base = b->seeds;
        long seed = -1;
        casts[i] = -1;
        if (ad_recording_meta(recs[i], "packing_seed") &&
            ad_recording_meta_int(recs[i], "packing_seed", &seed) == AD_OK && seed >= (long)d->first_seed &&
            seed < (long)d->first_seed + b->seeds) {
            casts[i] = (int)(seed - (long)d->first_seed);
            base = (const ad_recording *const *)&b->baseline[casts[i]];
            n_base = 1;
        }
        st = ad_diagnosis_add_condition(g, names && names[i] ? names[i] : name, recs[i], base, n_base);
        /* the strength bank: the cast's own runs, or the seeds' mean at each factor */
        for (int k = 0; k < b->strength_runs && st == AD_OK && b->seeds >= 1; k++)
            for (int s = 0; s < b->seeds; s++)
                if (!b->strength_run[s][k])
                    st = ad_fail(NULL, AD_ERR_INVALID, "rig diagnosis: the strength bank lacks seed %d's run %d", s, k);
        if (st == AD_OK && b->strength_runs > 0) {
            ad_recording *sr[8] = {0};
            for (int k = 0; k < b->strength_runs && st == AD_OK; k++) {
                if (casts[i] >= 0)
                    continue;
                const ad_recording *per_seed[16];
                for (int s = 0; s < b->seeds; s++)
                    per_seed[s] = b->strength_run[s][k];
                st = shifted(per_seed[0], per_seed[0], per_seed, b->seeds, &sr[k]);
            }
            const ad_recording *use[8];
            for (int k = 0; k < b->strength_runs; k++)
                use[k] = casts[i] >= 0 ? b->strength_run[casts[i]][k] : sr[k];
            if (st == AD_OK)
                st = ad_diagnosis_add_strength_bank(g, i, use, b->strength_value, b->strength_runs);
            if (st != AD_OK && st != AD_ERR_NOMEM && d->log) {
                /* a strength bank the emulator cannot use: the null re-tunes by a force scale */
                char line[512];
                snprintf(line, sizeof line, "diagnosis: the strength bank of %s not used: %s",
                         names && names[i] ? names[i] : name, ad_diagnosis_errmsg(g));
#pragma omp critical(ad_rig_log)
                d->log(line, d->user);
            }
            if (st == AD_ERR_INVALID)
                st = AD_OK;
            for (int k = 0; k < b->strength_runs; k++)
                ad_recording_destroy(sr[k]);
        }
        for (int e = 0; e < AD_EFFECT_COUNT && st == AD_OK; e++) {
            if (b->runs[e] < 2)
                continue;
            /* the cast's own runs (a lab of a model's cast), else the seeds' mean at each value
               against the seeds' mean baseline */
            ad_recording *sh[8] = {0};
            for (int k = 0; k < b->runs[e] && st == AD_OK; k++) {
                const ad_recording *per_seed[16];
                for (int s = 0; s < b->seeds; s++)
                    if (!(per_seed[s] = b->run[e][s][k]))
                        st = ad_fail(NULL, AD_ERR_INVALID, "rig diagnosis: the bank of %s lacks seed %d's run %d",
                                     ad_effect_name(e), s, k);
                if (st == AD_OK && casts[i] >= 0)
                    st = shifted(per_seed[casts[i]], per_seed[casts[i]], &per_seed[casts[i]], 1, &sh[k]);
                else if (st == AD_OK)
                    st = shifted(per_seed[0], per_seed[0], per_seed, b->seeds, &sh[k]);
            }
            if (st == AD_OK) {
                st = ad_diagnosis_add_bank(g, i, e, (const ad_recording *const *)sh, b->value[e], b->runs[e]);
                /* a bank the emulator cannot use (a run that never passes its peak, say) leaves
                   that effect unfitted — the summary lists it as skipped — not the diagnosis */
                if (st == AD_ERR_INVALID) {
                    if (d->log) {
                        char line[AD_RECORDING_LINE_MAX < 512 ? AD_RECORDING_LINE_MAX : 512];
                        snprintf(line, sizeof line, "diagnosis: %s not fitted for %s: %s", ad_effect_name(e),
                                 names && names[i] ? names[i] : name, ad_diagnosis_errmsg(g));
#pragma omp critical(ad_rig_log)
                        d->log(line, d->user);
                    }
                    st = AD_OK;
                }
            }
            for (int k = 0; k < b->runs[e]; k++)
                ad_recording_destroy(sh[k]);
        }
        /* the rope's bank: the cast's own runs (a lab of a model's cast), else the first
           seed's with its baseline, the condition's curve carried over through the rope's
           transform (ad_diagnosis_add_bank_on) */
        if (st == AD_OK && b->rope_runs >= 2) {
            const int s0 = casts[i] >= 0 ? casts[i] : 0;
            st = ad_diagnosis_add_bank_on(g, i, AD_EFFECT_ROPE, casts[i] >= 0 ? NULL : b->baseline[0],
                                          (const ad_recording *const *)b->rope_run[s0], b->rope_value, b->rope_runs);
            if (st == AD_ERR_INVALID) {
                if (d->log) {
                    char line[AD_RECORDING_LINE_MAX < 512 ? AD_RECORDING_LINE_MAX : 512];
                    snprintf(line, sizeof line, "diagnosis: the rope's bank not used for %s (its transform alone): %s",
                             names && names[i] ? names[i] : name, ad_diagnosis_errmsg(g));
#pragma omp critical(ad_rig_log)
                    d->log(line, d->user);
                }
                st = AD_OK;
            }
        }
    }
    if (st == AD_OK)
        st = ad_diagnosis_run(g);
    ad_diagnosis_summary s;
    if (st == AD_OK)
        st = ad_diagnosis_summary_get(g, &s);
    /* the sensor named: its own signature, the reading where the model carries no load,
       judges first (no DEM run: a refuted instrument has nothing to re-run) */
    if (st == AD_OK)
        st = judge_at_rest(d, g, names, &s);
    /* the DEM run at the fitted values judges: an explained effect (the fit must improve in
       DEM too), and an accepted effect whose transform leaves structure; an ambiguous
       verdict's best is re-scored only. The instrument's transforms are exact, but on the
       baseline the structure they leave may be the strength emulator's realisation error
       (the session-21 proof's seed 4, case 30: a delay fitted at its true 0.689 ms, the force
       RMS 14 N): with the null's judge they are applied to the null's DEM run at the fitted
       strength, which has none. A sensor refuted at rest has nothing to re-run. */
    const int judged_in_dem = d->null_run && s.strength_banked;
    const int partial = st == AD_OK && s.verdict == AD_VERDICT_UNEXPLAINED && s.partial_effect >= 0 &&
                                !s.refuted_at_rest && (!instrument(s.partial_effect) || judged_in_dem)
                            ? s.partial_effect : AD_EFFECT_NONE;
    const int chosen = st == AD_OK && (s.verdict == AD_VERDICT_EXPLAINED || s.verdict == AD_VERDICT_AMBIGUOUS)
                           ? s.effect : partial;
    if (st == AD_OK && d->final_run && chosen >= 0) {
        ad_candidate c;
        int idx = -1;
        for (int k = 0; k < ad_diagnosis_candidate_count(g) && st == AD_OK; k++)
            if ((st = ad_diagnosis_candidate_get(g, k, &c)) == AD_OK && c.effect == chosen) {
                idx = k;
                break;
            }
        /* the fitted strength where it is a bond-strength factor (strength banks); the
           instrument's "runs" are the baseline's at the calibrated strength, or with the
           null's judge the null's DEM runs at the fitted strength with the sensor applied */
        const int judge = judged_in_dem && idx >= 0;
        const double strength =
            idx >= 0 && s.strength_banked && (judge || !instrument(chosen)) ? c.strength_scale : 1.0;
        ad_recording *runs[64] = {0}, *nulls[64] = {0};
        if (judge && instrument(chosen))
            st = null_runs(d, rigs, banks, casts, n, strength, nulls);
        for (int i = 0; i < n && st == AD_OK && idx >= 0; i++)
            st = final_run(d, &rigs[i], &banks[i], casts[i], chosen, c.params, strength, nulls[i], &runs[i]);
        ad_rescore rs;
        if (st == AD_OK && idx >= 0)
            st = s.verdict == AD_VERDICT_AMBIGUOUS
                     ? ad_diagnosis_rescore_at(g, chosen, (const ad_recording *const *)runs, n, strength, &rs)
                     : ad_diagnosis_confirm(g, (const ad_recording *const *)runs, n, strength, &rs);
        if (st == AD_OK && idx >= 0 && final)
            *final = rs;
        /* the null's judge: an effect still named (explained, confirmed or ambiguous) must
           beat the model's DEM run without it at the same strength (docs/diagnosis.md §6) */
        ad_diagnosis_summary now;
        if (st == AD_OK && judge)
            st = ad_diagnosis_summary_get(g, &now);
        /* a sensor the DEM run confirmed is judged at rest as one named at first */
        if (st == AD_OK && judge && now.confirmed_by_rerun && s.verdict == AD_VERDICT_UNEXPLAINED)
            st = judge_at_rest(d, g, names, &now);
        if (st == AD_OK && judge && (now.verdict == AD_VERDICT_EXPLAINED || now.verdict == AD_VERDICT_AMBIGUOUS)) {
            /* the null's runs at the effect's strength, then at the null's own searched in DEM
               from there (null_search); the effect keeps its fitted strength (the instrument's
               read off the null's run there): each at its best */
            double s_null = strength;
            ad_candidate c0;
            st = null_runs(d, rigs, banks, casts, n, strength, nulls);
            if (st == AD_OK)
                st = ad_diagnosis_candidate_get(g, 0, &c0);
            if (st == AD_OK)
                st = null_search(d, g, rigs, banks, casts, n, strength, c0.strength_scale, nulls, &s_null);
            if (st == AD_OK)
                st = ad_diagnosis_judge_by_null_run(g, (const ad_recording *const *)nulls, n, s_null, d->at_rest_z, NULL);
            if (st == AD_OK && d->log && ad_diagnosis_summary_get(g, &now) == AD_OK) {
                char line[512];
                snprintf(line, sizeof line, "diagnosis: the null's DEM run at bond strength x %.4g: force RMS %.4g N, "
                         "the effect's margin ΔBIC %.4g (threshold %.4g), at rest z %.3g: %s", s_null,
                         now.rms_null_run_N, now.null_run_margin_bic, now.threshold, now.null_at_rest_z,
                         now.refuted_by_null_run ? "refuted"
                         : now.null_refuted_at_rest ? "stands (the null refuted at rest)" : "stands");
#pragma omp critical(ad_rig_log)
                d->log(line, d->user);
            }
        }
        for (int i = 0; i < n; i++) {
            ad_recording_destroy(runs[i]);
            ad_recording_destroy(nulls[i]);
        }
    }
    if (st == AD_OK && out_dir)
        st = ad_diagnosis_write(g, out_dir);
    if (st != AD_OK) {
        ad_diagnosis_destroy(g);
        return st;
    }
    *out = g;
    return AD_OK;
}
