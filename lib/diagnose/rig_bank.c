/* The model side of a rig diagnosis: baseline runs over packing seeds and the banks of the
 * effects that change the granular mechanics (diagnose_rig.h). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "anchordem/diagnose_rig.h"
#include "common/error.h"
#include "common/jobs.h"

ad_rig_diagnosis_def ad_rig_diagnosis_def_default(void)
{
    ad_rig_diagnosis_def d;
    memset(&d, 0, sizeof d);
    d.diagnosis = ad_diagnosis_def_default();
    d.seeds = 3;
    d.first_seed = 1;
    d.bank_runs = 3;
    d.strength_runs = 4; /* nodes at exp(±1.25 sd) and exp(±2.5 sd): docs/diagnosis.md §13 */
    d.final_run = 1;
    d.null_run = 1;
    d.null_strength_runs = 2;
    d.at_rest_z = 4.0; /* docs/diagnosis.md §6: the at-rest reading of seeds 1-4 (session 21) */
    return d;
}

int ad_rig_rope_bank_runs(const ad_rig_diagnosis_def *d)
{
    if (!d->rope_bank || !(d->diagnosis.effects & (1u << AD_EFFECT_ROPE)))
        return 0;
    const int k = 2 * d->bank_runs;
    return k > 8 ? 8 : k;
}

/* The first run of a bank geometric toward a null at zero, as a fraction of the bound. */
#define BANK_NEAR_NULL (1.0 / 16.0)

ad_status ad_rig_bank_values(int effect, int k, double *values)
{
    if (!values)
        return ad_fail(NULL, AD_ERR_NULL, "ad_rig_bank_values: values is NULL");
    if (!ad_effect_banked(effect))
        return ad_fail(NULL, AD_ERR_INVALID, "ad_rig_bank_values: effect %d (%s) takes no bank (an R effect or "
                       "the rope)", effect, ad_effect_name(effect));
    if (k < 2 || k > 8)
        return ad_fail(NULL, AD_ERR_INVALID, "ad_rig_bank_values: k = %d; must be in 2..8", k);
    ad_effect_param p;
    AD_TRY(ad_effect_param_info(effect, 0, &p));
    if (effect == AD_EFFECT_ROPE) {
        /* the soft side only, k points evenly in log from the bound up to the null left out: a
           rig adds compliance in series (load cell, fixtures, knots), it does not stiffen the
           rope; a stiffer rope than the model's is fitted by the transform's exact series
           spring within the bank's 10 % beyond */
        for (int j = 0; j < k; j++)
            values[j] = j == 0 ? p.lo : exp(log(p.lo) + (log(p.null_value) - log(p.lo)) * j / k);
        return AD_OK;
    }
    if (!p.log_scale && p.null_value == p.lo && p.lo == 0 && p.hi > 0) {
        /* a compliance or a gap whose effect grows from nothing at the null (the bending, the
           clearance): k points geometric from the bound down to 1/16 of it, so that the
           emulator's segment from the baseline to the first run is short where the floors lie
           (the bending's was 0.0022 emulated, 1/14 of its bound, and is 0.00074 in DEM, 1/40:
           docs/diagnosis.md §13) */
        for (int j = 0; j < k; j++)
            values[j] = j == k - 1 ? p.hi : p.hi * pow(BANK_NEAR_NULL, (double)(k - 1 - j) / (k - 1));
        return AD_OK;
    }
    /* k + 1 points evenly over the bounds (a factor: on a log scale), the one nearest the null
       value left out, since the baseline stands for the null */
    const int lg = p.log_scale && p.lo > 0;
    const double a = lg ? log(p.lo) : p.lo, b = lg ? log(p.hi) : p.hi;
    const double nul = lg ? log(p.null_value) : p.null_value;
    int skip = 0;
    for (int j = 1; j <= k; j++)
        if (fabs(a + (b - a) * j / k - nul) < fabs(a + (b - a) * skip / k - nul))
            skip = j;
    for (int j = 0, i = 0; j <= k; j++) {
        if (j == skip)
            continue;
        const double u = a + (b - a) * j / k;
        /* the ends exactly on the bounds (exp(log(10)) is not 10) */
        values[i++] = j == 0 ? p.lo : j == k ? p.hi : (lg ? exp(u) : u);
    }
    return AD_OK;
}

void ad_rig_bank_free(ad_rig_bank *b)
{
    if (!b)
        return;
    for (int i = 0; i < 16; i++)
        ad_recording_destroy(b->baseline[i]);
    for (int e = 0; e < AD_EFFECT_COUNT; e++)
        for (int s = 0; s < 16; s++)
            for (int i = 0; i < 8; i++)
                ad_recording_destroy(b->run[e][s][i]);
    for (int s = 0; s < 16; s++)
        for (int i = 0; i < 8; i++) {
            ad_recording_destroy(b->strength_run[s][i]);
            ad_recording_destroy(b->rope_run[s][i]);
        }
    memset(b, 0, sizeof *b);
}

ad_status ad_rig_strength_values(double sd, int k, double *f)
{
    if (!f)
        return ad_fail(NULL, AD_ERR_NULL, "ad_rig_strength_values: factors is NULL");
    if (!(sd > 0 && sd <= 0.2))
        return ad_fail(NULL, AD_ERR_INVALID, "ad_rig_strength_values: sd = %g; must be in (0, 0.2]", sd);
    if (k < 1 || k > 8)
        return ad_fail(NULL, AD_ERR_INVALID, "ad_rig_strength_values: k = %d; must be in 1..8", k);
    int skip = 0;
    for (int j = 1; j <= k; j++)
        if (fabs(-1.0 + 2.0 * j / k) < fabs(-1.0 + 2.0 * skip / k))
            skip = j;
    for (int j = 0, i = 0; j <= k; j++)
        if (j != skip)
            f[i++] = exp(2.5 * sd * (-1.0 + 2.0 * j / k));
    return AD_OK;
}

typedef struct sim_jobs {
    const ad_rig_diagnosis_def *d;
    ad_rig_def *rigs;
    const char *const *what;
    ad_recording **out;
} sim_jobs;

static ad_status sim_job(int i, int inner, void *ctx)
{
    sim_jobs *j = ctx;
    j->rigs[i].threads = inner;
    if (j->d->log) {
#pragma omp critical(ad_rig_log)
        j->d->log(j->what[i], j->d->user);
    }
    return ad_rig_simulate(&j->rigs[i], "libanchordem rig simulation", &j->out[i], NULL);
}

ad_status ad_rig_simulate_many(const ad_rig_diagnosis_def *d, ad_rig_def *rigs, const char *const *what,
                               int n, ad_recording **out)
{
    if (!d || !rigs || !what || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_rig_simulate_many: NULL argument");
    sim_jobs j = {d, rigs, what, out};
    return ad_run_jobs(n, d->threads, sim_job, &j, "rig simulation");
}

/* The model rig of packing seed index s with its bond strengths scaled by f, and its label. */
static ad_status strength_job(const ad_rig_diagnosis_def *d, const ad_rig_def *rig, int s, double f,
                              ad_rig_def *job, char *what, size_t cap)
{
    *job = *rig;
    job->bed.seed = d->first_seed + (unsigned long)s;
    job->soil.bond.critical_normal_stress_Pa *= f;
    job->soil.bond.critical_shear_stress_Pa *= f;
    snprintf(what, cap, "model: bond strength x %.4g, depth %.0f mm, packing seed %lu", f,
             1e3 * rig->probe.anchor_depth_m, job->bed.seed);
    return AD_OK;
}

/* The model rig of packing seed index s with a rope f as stiff (slack 0), and its label. */
static ad_status rope_job(const ad_rig_diagnosis_def *d, const ad_rig_def *rig, int s, double f, ad_rig_def *job,
                          char *what, size_t cap)
{
    *job = *rig;
    job->bed.seed = d->first_seed + (unsigned long)s;
    const double p[AD_EFFECT_MAX_PARAMS] = {f, 0};
    snprintf(what, cap, "model: bank of rope at %.4g, depth %.0f mm, packing seed %lu", f,
             1e3 * rig->probe.anchor_depth_m, job->bed.seed);
    return ad_rig_set_effect(job, NULL, AD_EFFECT_ROPE, p);
}

enum { BANK_MAXJ = 16 + (AD_EFFECT_COUNT + 2) * 16 * 8 };
typedef struct bank_jobs {
    ad_rig_def jobs[BANK_MAXJ]; /* 6 MB: on the heap */
    char what[BANK_MAXJ][128];
    const char *wp[BANK_MAXJ];
    ad_recording *res[BANK_MAXJ];
    int n, n_rope, n_strength;
} bank_jobs;

/* The bank's runs as jobs, in the order they go into the bank: the baselines, the R effects'
   per seed, the rope's per seed, the strength's per seed; the values into out. */
static ad_status bank_jobs_fill(const ad_rig_diagnosis_def *d, const ad_rig_def *rig, ad_rig_bank *out, bank_jobs *b)
{
    int n = 0;
    for (int s = 0; s < d->seeds; s++, n++) {
        b->jobs[n] = *rig;
        b->jobs[n].bed.seed = d->first_seed + (unsigned long)s;
        snprintf(b->what[n], sizeof b->what[n], "model: baseline, depth %.0f mm, packing seed %lu",
                 1e3 * rig->probe.anchor_depth_m, b->jobs[n].bed.seed);
    }
    for (int e = 0; e < AD_EFFECT_COUNT; e++) {
        if (ad_effect_kind_of(e) != AD_EFFECT_RERUN || !(d->diagnosis.effects & (1u << e)))
            continue;
        AD_TRY(ad_rig_bank_values(e, d->bank_runs, out->value[e]));
        for (int s = 0; s < d->seeds; s++)
            for (int i = 0; i < d->bank_runs; i++, n++) {
                b->jobs[n] = *rig;
                b->jobs[n].bed.seed = d->first_seed + (unsigned long)s;
                const double p[AD_EFFECT_MAX_PARAMS] = {out->value[e][i], 0};
                AD_TRY(ad_rig_set_effect(&b->jobs[n], NULL, e, p));
                snprintf(b->what[n], sizeof b->what[n], "model: bank of %s at %g, depth %.0f mm, packing seed %lu",
                         ad_effect_name(e), p[0], 1e3 * rig->probe.anchor_depth_m, b->jobs[n].bed.seed);
            }
    }
    b->n_rope = ad_rig_rope_bank_runs(d);
    if (b->n_rope > 0)
        AD_TRY(ad_rig_bank_values(AD_EFFECT_ROPE, b->n_rope, out->rope_value));
    for (int s = 0; s < d->seeds; s++)
        for (int i = 0; i < b->n_rope; i++, n++)
            AD_TRY(rope_job(d, rig, s, out->rope_value[i], &b->jobs[n], b->what[n], sizeof b->what[n]));
    b->n_strength = d->strength_runs;
    if (b->n_strength < 0 || b->n_strength > 8)
        return ad_fail(NULL, AD_ERR_INVALID, "rig diagnosis: strength_runs = %d; must be in 0..8", b->n_strength);
    if (b->n_strength > 0)
        AD_TRY(ad_rig_strength_values(d->diagnosis.strength_prior_sd, b->n_strength, out->strength_value));
    for (int s = 0; s < d->seeds && b->n_strength > 0; s++)
        for (int i = 0; i < b->n_strength; i++, n++)
            AD_TRY(strength_job(d, rig, s, out->strength_value[i], &b->jobs[n], b->what[n], sizeof b->what[n]));
    for (int i = 0; i < n; i++)
        b->wp[i] = b->what[i];
    b->n = n;
    return AD_OK;
}

ad_status ad_rig_bank_make(const ad_rig_diagnosis_def *d, const ad_rig_def *rig, ad_rig_bank *out)
{
    if (!d || !rig || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_rig_bank_make: NULL argument");
    memset(out, 0, sizeof *out);
    if (d->seeds < 1 || d->seeds > 16)
        return ad_fail(NULL, AD_ERR_INVALID, "rig diagnosis: seeds = %d; must be in 1..16", d->seeds);
    if (d->bank_runs < 2 || d->bank_runs > 8)
        return ad_fail(NULL, AD_ERR_INVALID, "rig diagnosis: bank_runs = %d; must be in 2..8", d->bank_runs);
    if (d->rope_bank != 0 && d->rope_bank != 1)
        return ad_fail(NULL, AD_ERR_INVALID, "rig diagnosis: rope_bank = %d; must be 0 or 1", d->rope_bank);
    bank_jobs *b = calloc(1, sizeof *b);
    if (!b)
        return ad_fail(NULL, AD_ERR_NOMEM, "ad_rig_bank_make: out of memory");
    ad_status st = bank_jobs_fill(d, rig, out, b);
    if (st == AD_OK)
        st = ad_rig_simulate_many(d, b->jobs, b->wp, b->n, b->res);
    /* into the bank, in job order */
    int j = 0;
    for (int s = 0; s < d->seeds; s++)
        out->baseline[s] = b->res[j++];
    out->seeds = d->seeds;
    for (int e = 0; e < AD_EFFECT_COUNT; e++) {
        if (ad_effect_kind_of(e) != AD_EFFECT_RERUN || !(d->diagnosis.effects & (1u << e)))
            continue;
        for (int s = 0; s < d->seeds; s++)
            for (int i = 0; i < d->bank_runs; i++)
                out->run[e][s][i] = b->res[j++];
        out->runs[e] = d->bank_runs;
    }
    for (int s = 0; s < d->seeds; s++)
        for (int i = 0; i < b->n_rope; i++)
            out->rope_run[s][i] = b->res[j++];
    out->rope_runs = b->n_rope;
    for (int s = 0; s < d->seeds && b->n_strength > 0; s++)
        for (int i = 0; i < b->n_strength; i++)
            out->strength_run[s][i] = b->res[j++];
    out->strength_runs = b->n_strength;
    free(b);
    if (st != AD_OK)
        ad_rig_bank_free(out);
    return st;
}

typedef ad_status (*seed_job_fn)(const ad_rig_diagnosis_def *d, const ad_rig_def *rig, int s, double v,
                                  ad_rig_def *job, char *what, size_t cap);

/* k runs per seed at values[0..k) made by job, simulated side by side into run[seed][value]
   (the strength's and the rope's part of a bank; run[][] left empty on a failure). */
static ad_status seed_runs_make(const ad_rig_diagnosis_def *d, const ad_rig_def *rig, int k, const double *values,
                                seed_job_fn job, ad_recording *run[16][8])
{
    bank_jobs *j = calloc(1, sizeof *j);
    if (!j)
        return ad_fail(NULL, AD_ERR_NOMEM, "rig diagnosis: out of memory for a bank");
    int n = 0;
    ad_status st = AD_OK;
    for (int s = 0; s < d->seeds && st == AD_OK; s++)
        for (int i = 0; i < k && st == AD_OK; i++, n++) {
            st = job(d, rig, s, values[i], &j->jobs[n], j->what[n], sizeof j->what[n]);
            j->wp[n] = j->what[n];
        }
    if (st == AD_OK)
        st = ad_rig_simulate_many(d, j->jobs, j->wp, n, j->res);
    for (int q = 0; q < n; q++) {
        if (st == AD_OK)
            run[q / k][q % k] = j->res[q];
        else
            ad_recording_destroy(j->res[q]);
    }
    free(j);
    return st;
}

/* Empties run[16][8]. */
static void seed_runs_free(ad_recording *run[16][8])
{
    for (int s = 0; s < 16; s++)
        for (int i = 0; i < 8; i++) {
            ad_recording_destroy(run[s][i]);
            run[s][i] = NULL;
        }
}

ad_status ad_rig_rope_bank_make(const ad_rig_diagnosis_def *d, const ad_rig_def *rig, ad_rig_bank *b)
{
    if (!d || !rig || !b)
        return ad_fail(NULL, AD_ERR_NULL, "ad_rig_rope_bank_make: NULL argument");
    if (d->seeds < 1 || d->seeds > 16 || d->bank_runs < 2 || d->bank_runs > 8)
        return ad_fail(NULL, AD_ERR_INVALID, "rig diagnosis: seeds = %d, bank_runs = %d; must be in 1..16, 2..8",
                       d->seeds, d->bank_runs);
    if (d->rope_bank != 0 && d->rope_bank != 1)
        return ad_fail(NULL, AD_ERR_INVALID, "rig diagnosis: rope_bank = %d; must be 0 or 1", d->rope_bank);
    seed_runs_free(b->rope_run);
    b->rope_runs = 0;
    const int k = ad_rig_rope_bank_runs(d);
    if (k == 0)
        return AD_OK;
    AD_TRY(ad_rig_bank_values(AD_EFFECT_ROPE, k, b->rope_value));
    AD_TRY(seed_runs_make(d, rig, k, b->rope_value, rope_job, b->rope_run));
    b->rope_runs = k;
    return AD_OK;
}

ad_status ad_rig_strength_bank_make(const ad_rig_diagnosis_def *d, const ad_rig_def *rig, ad_rig_bank *b)
{
    if (!d || !rig || !b)
        return ad_fail(NULL, AD_ERR_NULL, "ad_rig_strength_bank_make: NULL argument");
    if (d->strength_runs < 0 || d->strength_runs > 8 || d->seeds < 1 || d->seeds > 16)
        return ad_fail(NULL, AD_ERR_INVALID, "rig diagnosis: strength_runs = %d, seeds = %d; must be in 0..8, 1..16",
                       d->strength_runs, d->seeds);
    seed_runs_free(b->strength_run);
    b->strength_runs = 0;
    const int k = d->strength_runs;
    if (k == 0)
        return AD_OK;
    AD_TRY(ad_rig_strength_values(d->diagnosis.strength_prior_sd, k, b->strength_value));
    AD_TRY(seed_runs_make(d, rig, k, b->strength_value, strength_job, b->strength_run));
    b->strength_runs = k;
    return AD_OK;
}
