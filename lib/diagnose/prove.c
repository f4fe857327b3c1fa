/* The proof of the diagnosis on the rig (diagnose_rig.h, docs/diagnosis.md §7): recordings
 * made by full DEM runs of "labs" with planted effects, the truth kept in a file the
 * diagnosis never reads, a blind diagnosis of each, and the score. */
#include <errno.h>
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <gsl/gsl_sort.h>

#include "common/error.h"
#include "common/jobs.h"
#include "diagnose/prove_internal.h"

ad_rig_proof_def ad_rig_proof_def_default(void)
{
    ad_rig_proof_def d;
    memset(&d, 0, sizeof d);
    d.diagnose = ad_rig_diagnosis_def_default();
    d.scale = AD_SCALE_TEST;
    d.depth_m = 0.01;
    d.cases = 40;
    d.seed = 1;
    d.null_fraction = 0.25;
    d.pair_fraction = 0.10;
    d.outside_fraction = 0.15;
    d.strength_lo = 0.3;
    d.strength_hi = 3.0;
    d.theta_sd = NAN;
    d.sensor = ad_sensor_def_default();
    d.sensor.noise_sd_N = 0.2;
    d.sensor.noise_ar1 = 0.3;
    d.sensor.anchor_channels = 1;
    d.lab_seed0 = 1000;
    d.calibrate_emulator_noise = 1; /* on 120 cases: no false alarm, one mistake: docs/diagnosis.md §13 */
    d.floor_pilots = 3;
    d.floor_dem = 1;
    d.floor_named = 1;
    return d;
}

static const char *const outside_name[3] = {"clipping", "stick_slip", "creep"};

static void null_values(int e, double *v)
{
    for (int k = 0; k < ad_effect_param_count(e); k++) {
        ad_effect_param p;
        v[k] = ad_effect_param_info(e, k, &p) == AD_OK ? p.null_value : 0;
    }
}

/* an effect parameter with a finite floor, drawn uniformly among those of the effect */
static int pick_param(const gsl_rng *r, int e, const double floor[AD_EFFECT_COUNT][AD_EFFECT_MAX_PARAMS])
{
    int ok[AD_EFFECT_MAX_PARAMS], n = 0;
    for (int k = 0; k < ad_effect_param_count(e); k++)
        if (isfinite(floor[e][k]))
            ok[n++] = k;
    return n ? ok[gsl_rng_uniform_int(r, (unsigned long)n)] : -1;
}

static void plant(const gsl_rng *r, const ad_rig_proof_def *d, const ad_rig_proof_report *rep, int e, int k,
                  double ratio, pv_case *c, int slot)
{
    const double (*floor)[AD_EFFECT_MAX_PARAMS] = rep->floor;
    c->effect[slot] = e;
    c->param[slot] = k;
    null_values(e, c->value[slot]);
    if (ratio <= 0) /* drawn log-uniformly */
        ratio = exp(log(d->strength_lo) + gsl_rng_uniform(r) * (log(d->strength_hi) - log(d->strength_lo)));
    /* within the catalogue's bounds (rep->plant_max): the draw is kept, so the case stream is
       the same, and only its strength is capped */
    const double cap = rep->plant_max[e][k] / floor[e][k];
    if (isfinite(cap) && ratio > cap)
        ratio = cap;
    c->strength[slot] = ratio;
    c->value[slot][k] = pv_param_at(e, k, ratio * floor[e][k], pv_plant_sign(e, k));
}

static ad_status make_cases(const ad_rig_proof_def *d, const ad_rig_proof_report *rep, double peak_N,
                            double peak_time_s, pv_case *cs)
{
    const double (*floor)[AD_EFFECT_MAX_PARAMS] = rep->floor;
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    if (!r)
        return ad_fail(NULL, AD_ERR_NOMEM, "proof: no memory for the case generator");
    gsl_rng_set(r, d->seed);
    const int n = d->cases;
    const int n_null = (int)lround(d->null_fraction * n), n_pair = (int)lround(d->pair_fraction * n);
    const int n_out = (int)lround(d->outside_fraction * n);
    int plantable[AD_EFFECT_COUNT], n_pl = 0;
    for (int e = 0; e < AD_EFFECT_COUNT; e++)
        if ((d->diagnose.diagnosis.effects & (1u << e)) && pick_param(r, e, floor) >= 0)
            plantable[n_pl++] = e;
    const double theta_sd = isfinite(d->theta_sd) ? d->theta_sd : d->diagnose.diagnosis.strength_prior_sd;
    for (int i = 0; i < n; i++) {
        pv_case *c = &cs[i];
        memset(c, 0, sizeof *c);
        c->effect[0] = c->effect[1] = AD_EFFECT_NONE;
        c->lab_seed = d->lab_seed0 + (unsigned long)i;
        c->sensor_seed = 1000003ul * d->seed + (unsigned long)i;
        c->theta = exp(gsl_ran_gaussian(r, theta_sd));
        if (i < n_null || n_pl == 0)
            c->kind = PV_NULL;
        else if (i < n_null + n_out) {
            c->kind = PV_OUTSIDE;
            c->outside = (i - n_null) % 3;
            if (c->outside == PV_CLIP)
                c->outside_value[0] = (0.6 + 0.25 * gsl_rng_uniform(r)) * peak_N;
            else if (c->outside == PV_STICK_SLIP) {
                c->outside_value[0] = (0.03 + 0.05 * gsl_rng_uniform(r)) * peak_N;
                c->outside_value[1] = (0.05 + 0.15 * gsl_rng_uniform(r)) * peak_time_s;
            } else {
                c->outside_value[0] = 0.05 + 0.15 * gsl_rng_uniform(r);
                c->outside_value[1] = (0.3 + 0.7 * gsl_rng_uniform(r)) * peak_time_s;
            }
        } else if (i < n_null + n_out + n_pair && n_pl >= 2) {
            c->kind = PV_PAIR;
            const int a = (int)gsl_rng_uniform_int(r, (unsigned long)n_pl);
            int b = (int)gsl_rng_uniform_int(r, (unsigned long)(n_pl - 1));
            b += b >= a;
            plant(r, d, rep, plantable[a], pick_param(r, plantable[a], floor), 2.0, c, 0);
            plant(r, d, rep, plantable[b], pick_param(r, plantable[b], floor), 2.0, c, 1);
        } else {
            c->kind = PV_SINGLE;
            const int e = plantable[(i - n_null - n_out - n_pair) % n_pl];
            plant(r, d, rep, e, pick_param(r, e, floor), 0.0, c, 0);
        }
    }
    /* shuffled, so that the case number tells nothing */
    gsl_ran_shuffle(r, cs, (size_t)n, sizeof *cs);
    for (int i = 0; i < n; i++) {
        cs[i].lab_seed = d->lab_casts_from_model
                             ? d->diagnose.first_seed + (unsigned long)(i % (d->diagnose.seeds > 0 ? d->diagnose.seeds : 1))
                             : d->lab_seed0 + (unsigned long)i;
        cs[i].sensor_seed = 1000003ul * d->seed + (unsigned long)i;
    }
    gsl_rng_free(r);
    return AD_OK;
}

/* ---- the lab: a full DEM run with the planted effects, read through the sensor ---- */
static ad_status lab_def(const ad_rig_proof_def *d, const ad_rig_def *model, const pv_case *c, ad_rig_def *lab,
                         ad_sensor_def *sn)
{
    *lab = *model;
    lab->bed.seed = c->lab_seed;
    lab->soil.bond.critical_normal_stress_Pa *= c->theta;
    lab->soil.bond.critical_shear_stress_Pa *= c->theta;
    *sn = d->sensor;
    sn->seed = c->sensor_seed;
    for (int s = 0; s < 2; s++)
        if (c->effect[s] >= 0)
            AD_TRY(ad_rig_set_effect(lab, sn, c->effect[s], c->value[s]));
    if (c->kind == PV_OUTSIDE) {
        if (c->outside == PV_CLIP)
            sn->clip_N = c->outside_value[0];
        else if (c->outside == PV_STICK_SLIP)
            sn->stick_slip_N = c->outside_value[0], sn->stick_slip_period_s = c->outside_value[1];
        else
            sn->creep_fraction = c->outside_value[0], sn->creep_time_s = c->outside_value[1];
    }
    return AD_OK;
}

static ad_status write_answers(const char *path, const pv_case *cs, int n, unsigned long long model_hash)
{
    char tmp[1400];
    snprintf(tmp, sizeof tmp, "%s.tmp", path);
    FILE *f = fopen(tmp, "w");
    if (!f)
        return ad_fail(NULL, AD_ERR_IO, "proof: cannot write '%s': %s", tmp, strerror(errno));
    fprintf(f, "# model_hash: %016llx\n", model_hash);
    fprintf(f, "case,kind,effect1,param1,value1a,value1b,strength1,effect2,param2,value2a,value2b,strength2,"
               "outside,outside_a,outside_b,theta,lab_seed,sensor_seed\n");
    static const char *const kind[4] = {"null", "single", "pair", "outside"};
    for (int i = 0; i < n; i++) {
        const pv_case *c = &cs[i];
        fprintf(f, "%d,%s", i, kind[c->kind]);
        for (int s = 0; s < 2; s++)
            fprintf(f, ",%s,%d,%.17g,%.17g,%.6g", ad_effect_name(c->effect[s]), c->param[s], c->value[s][0],
                    c->value[s][1], c->strength[s]);
        fprintf(f, ",%s,%.17g,%.17g,%.17g,%lu,%lu\n", c->kind == PV_OUTSIDE ? outside_name[c->outside] : "none",
                c->outside_value[0], c->outside_value[1], c->theta, c->lab_seed, c->sensor_seed);
    }
    if (fclose(f) != 0 || rename(tmp, path) != 0)
        return ad_fail(NULL, AD_ERR_IO, "proof: cannot write '%s': %s", path, strerror(errno));
    return AD_OK;
}

static void file_hash(const char *path, char *hex, size_t cap)
{
    uint64_t h = 1469598103934665603ull;
    FILE *f = fopen(path, "rb");
    int ch;
    while (f && (ch = fgetc(f)) != EOF)
        h = (h ^ (uint64_t)(unsigned char)ch) * 1099511628211ull;
    if (f)
        fclose(f);
    snprintf(hex, cap, "%016llx", (unsigned long long)h);
}

static int make_dir(const char *p)
{
    return mkdir(p, 0777) == 0 || errno == EEXIST;
}

static void say(const ad_rig_proof_def *d, const char *line)
{
    if (d->diagnose.log)
        d->diagnose.log(line, d->diagnose.user);
}

/* One lab: simulated, read through its sensor and written to cases/case_NNN.csv at once
   (atomically: ad_recording_write renames a complete file into place), so that a proof
   killed while its labs run keeps every lab that finished. */
typedef struct lab_jobs {
    const ad_rig_proof_def *d;
    const ad_rig_def *model;
    ad_rig_def *labs;
    const ad_sensor_def *sns;
    const char *const *what;
    const int *pending;
    const char *sub;
} lab_jobs;

/* A lab writes down the rig it believes it ran, not the one it ran: the model's rope and
   the sensor as calibrated. The simulated run's metadata holds the planted rope stiffness,
   slack and sensor settings (and a note of any disturbance outside the simulator); a case
   recording carrying them would not conceal its effect. */
static ad_status declare_nominal(ad_recording *rec, const ad_rig_def *model, const ad_sensor_def *sn)
{
    AD_TRY(ad_recording_set_meta_double(rec, "rope_stiffness_N_m", model->rope_stiffness_N_m));
    AD_TRY(ad_recording_set_meta_double(rec, "rope_slack_m", model->rope_slack_m));
    AD_TRY(ad_recording_set_meta_double(rec, "platform_gravity_m_s2", model->platform_gravity_m_s2));
    char line[160];
    snprintf(line, sizeof line, "as calibrated: gain 1, offset 0 N, delay 0 s; noise sd %.6g N (AR(1) %.3g)",
             sn->noise_sd_N, sn->noise_ar1);
    return ad_recording_set_meta(rec, "sensor", line);
}

static ad_status lab_job(int j, int inner, void *ctx)
{
    const lab_jobs *L = ctx;
    L->labs[j].threads = inner;
    if (L->d->diagnose.log) {
#pragma omp critical(ad_rig_log)
        L->d->diagnose.log(L->what[j], L->d->diagnose.user);
    }
    ad_recording *sim = NULL, *rec = NULL;
    AD_TRY(ad_rig_simulate(&L->labs[j], "libanchordem rig simulation", &sim, NULL));
    ad_status st = ad_sensor_read(&L->sns[j], sim, "diagnosis proof case; the truth is in answers.csv", &rec);
    if (st == AD_OK)
        st = declare_nominal(rec, L->model, &L->sns[j]);
    ad_recording_destroy(sim);
    if (st == AD_OK) {
        char path[1200];
        snprintf(path, sizeof path, "%s/case_%03d.csv", L->sub, L->pending[j]);
        st = ad_recording_write(rec, path);
    }
    ad_recording_destroy(rec);
    return st;
}

static ad_status diagnose_one(const ad_rig_diagnosis_def *dd, const ad_rig_def *model, const ad_rig_bank *bank,
                              const char *sub, int i, ad_diagnosis_summary *sum, ad_rescore *fin)
{
    char path[1200], cdir[1200], name[32];
    snprintf(path, sizeof path, "%s/case_%03d.csv", sub, i);
    ad_recording *rec;
    ad_read_error re;
    AD_TRY(ad_recording_read(path, &rec, &re));
    snprintf(cdir, sizeof cdir, "%s/case_%03d", sub, i);
    snprintf(name, sizeof name, "case_%03d", i);
    const char *names[1] = {name};
    const ad_recording *recs[1] = {rec};
    ad_diagnosis *g = NULL;
    ad_status st = ad_rig_diagnose(dd, model, bank, recs, names, 1, cdir, &g, fin);
    if (st == AD_OK)
        st = ad_diagnosis_summary_get(g, sum);
    ad_diagnosis_destroy(g);
    ad_recording_destroy(rec);
    return st;
}

typedef struct case_jobs {
    const ad_rig_proof_def *d;
    const ad_rig_def *model;
    const ad_rig_bank *bank;
    const char *sub;
    ad_diagnosis_summary *sum;
    ad_rescore *fin;
} case_jobs;

static ad_status case_job(int i, int inner, void *ctx)
{
    const case_jobs *j = ctx;
    ad_rig_diagnosis_def dd = j->d->diagnose;
    dd.threads = inner;
    if (dd.log) {
        char line[96];
        snprintf(line, sizeof line, "proof: diagnosing case %d of %d", i + 1, j->d->cases);
#pragma omp critical(ad_rig_log)
        dd.log(line, dd.user);
    }
    return diagnose_one(&dd, j->model, j->bank, j->sub, i, &j->sum[i], &j->fin[i]);
}

/* each case's diagnosis (and its final DEM run) on its own thread */
static ad_status diagnose_cases(const ad_rig_proof_def *d, const ad_rig_def *model, const ad_rig_bank *bank,
                                const char *sub, ad_diagnosis_summary *sum, ad_rescore *fin)
{
    case_jobs j = {d, model, bank, sub, sum, fin};
    return ad_run_jobs(d->cases, d->diagnose.threads, case_job, &j, "proof: case");
}

/* FNV-1a 64 over bytes */
static unsigned long long fnv(unsigned long long h, const void *p, size_t n)
{
    const unsigned char *b = p;
    for (size_t i = 0; i < n; i++)
        h = (h ^ b[i]) * 1099511628211ull;
    return h;
}

/* A caller's model def as bytes, its pointers and thread counts cleared (they do not change
   a run's result) */
static unsigned long long model_def_hash(unsigned long long h, const ad_rig_def *m)
{
    ad_rig_def c;
    memcpy(&c, m, sizeof c);
    c.threads = 0;
    c.bed.bond = NULL;
    c.bed.progress = NULL;
    c.bed.user = NULL;
    c.critical.on_trial = NULL;
    c.critical.on_trial_user = NULL;
    c.critical.journal_path = NULL;
    ad_scenario_def *t = &c.critical.trial;
    t->snapshot_dir = t->snapshot_prefix = NULL;
    t->threads = 0;
    t->progress = NULL;
    t->user = NULL;
    t->on_end = NULL;
    t->on_end_user = NULL;
    return fnv(h, &c, sizeof c);
}

/* Line `line` (0-based) of a file into buf; 0 if it has none. */
static int line_of(FILE *f, int line, char *buf, size_t cap)
{
    rewind(f);
    for (int i = 0; i <= line; i++)
        if (!fgets(buf, (int)cap, f))
            return 0;
    return 1;
}

/* Whether line `line` of files a and b is present and the same in both (as are their two
   header lines: the model's hash and the columns). */
static int same_line(const char *a, const char *b, int line)
{
    FILE *fa = fopen(a, "rb"), *fb = fopen(b, "rb");
    int same = fa && fb;
    char la[1024], lb[1024];
    for (int k = 0; same && k < 3; k++) {
        const int want = k < 2 ? k : line;
        same = line_of(fa, want, la, sizeof la) && line_of(fb, want, lb, sizeof lb) && !strcmp(la, lb);
    }
    if (fa)
        fclose(fa);
    if (fb)
        fclose(fb);
    return same;
}

static int readable(const char *path)
{
    ad_recording *r = NULL;
    ad_read_error re;
    const int ok = ad_recording_read(path, &r, &re) == AD_OK;
    ad_recording_destroy(r);
    return ok;
}

/* A bank's per-seed runs run[s][k] (s < seeds, k < k_runs) as bdir/<name>_<s>_<k>.csv: the
   strength's and the rope's. */
static ad_status write_seed_runs(const char *bdir, const char *name, ad_recording *run[16][8], int seeds,
                                 int k_runs)
{
    char path[1300];
    ad_status st = AD_OK;
    for (int s = 0; s < seeds && st == AD_OK; s++)
        for (int k = 0; k < k_runs && st == AD_OK; k++) {
            snprintf(path, sizeof path, "%s/%s_%d_%d.csv", bdir, name, s, k);
            st = ad_recording_write(run[s][k], path);
        }
    return st;
}

static ad_status write_key(const char *key, const char *l1, const char *l2, const char *l3)
{
    FILE *f = fopen(key, "w");
    if (!f)
        return ad_fail(NULL, AD_ERR_IO, "proof: cannot write '%s'", key);
    fputs(l1, f);
    fputs(l2, f);
    fputs(l3, f);
    if (fclose(f) != 0)
        return ad_fail(NULL, AD_ERR_IO, "proof: cannot write '%s'", key);
    return AD_OK;
}

/* After a bank was made (status st): keeps its strength and rope runs and the key that names
 * its settings in bdir; on any failure frees the bank. Returns the first failure. */
static ad_status keep_parts_and_key(ad_status st, ad_rig_bank *bank, const char *bdir, const char *key,
                                    const char *l1, const char *l2, const char *l3)
{
    if (st == AD_OK)
        st = write_seed_runs(bdir, "strength", bank->strength_run, bank->seeds, bank->strength_runs);
    if (st == AD_OK)
        st = write_seed_runs(bdir, "rope", bank->rope_run, bank->seeds, bank->rope_runs);
    if (st == AD_OK)
        st = write_key(key, l1, l2, l3);
    if (st != AD_OK)
        ad_rig_bank_free(bank);
    return st;
}

/* The model's bank, kept in dir/bank/ with a key (the model def's hash and the bank's
   settings; the strength bank's settings on a second line, the rope bank's on a third): a
   proof started again with the same arguments reads it back instead of running it again
   (nothing of value lost with a stopped run); a changed strength or rope bank alone is run
   again alone (a bank kept before the rope had one gets it). */
static ad_status bank_kept(const ad_rig_proof_def *d, const ad_rig_def *model, unsigned long long h,
                           const char *dir, ad_rig_bank *bank, int kept_only)
{
    char bdir[1100], key[1200], path[1300], want[256], want2[256], want3[256], have[256] = "", have2[256] = "",
        have3[256] = "";
    snprintf(bdir, sizeof bdir, "%s/bank", dir);
    snprintf(key, sizeof key, "%s/key.txt", bdir);
    /* "r per seed": the R effects' runs on every seed, at ad_rig_bank_values (geometric toward
       a null at zero) since 2026-12-24, session 17 */
    snprintf(want, sizeof want, "model %016llx seeds %d first %lu runs %d effects %u r per seed\n", h, d->diagnose.seeds,
             d->diagnose.first_seed, d->diagnose.bank_runs, d->diagnose.diagnosis.effects);
    snprintf(want2, sizeof want2, "strength runs %d sd %.17g\n", d->diagnose.strength_runs,
             d->diagnose.diagnosis.strength_prior_sd);
    const int n_rope = ad_rig_rope_bank_runs(&d->diagnose);
    /* the rope's runs: their count, the soft side in ln f, the pull lengthened by 1/f */
    snprintf(want3, sizeof want3, "rope runs %d soft ln-even pull/f\n", n_rope);
    FILE *f = fopen(key, "r");
    if (f) {
        if (!fgets(have, sizeof have, f))
            have[0] = 0;
        if (!fgets(have2, sizeof have2, f))
            have2[0] = 0;
        if (!fgets(have3, sizeof have3, f))
            have3[0] = 0;
        fclose(f);
    }
    if (!strcmp(want, have)) {
        /* read it back: the same layout ad_rig_bank_make fills */
        memset(bank, 0, sizeof *bank);
        ad_status st = AD_OK;
        ad_read_error re;
        for (int s = 0; s < d->diagnose.seeds && st == AD_OK; s++) {
            snprintf(path, sizeof path, "%s/baseline_%d.csv", bdir, s);
            st = ad_recording_read(path, &bank->baseline[s], &re);
            bank->seeds = s + 1;
        }
        for (int e = 0; e < AD_EFFECT_COUNT && st == AD_OK; e++) {
            if (ad_effect_kind_of(e) != AD_EFFECT_RERUN || !(d->diagnose.diagnosis.effects & (1u << e)))
                continue;
            st = ad_rig_bank_values(e, d->diagnose.bank_runs, bank->value[e]);
            for (int s = 0; s < bank->seeds && st == AD_OK; s++)
                for (int k = 0; k < d->diagnose.bank_runs && st == AD_OK; k++) {
                    snprintf(path, sizeof path, "%s/%s_%d_%d.csv", bdir, ad_effect_name(e), s, k);
                    st = ad_recording_read(path, &bank->run[e][s][k], &re);
                }
            bank->runs[e] = d->diagnose.bank_runs;
        }
        int rope_ok = st == AD_OK && !strcmp(want3, have3);
        if (rope_ok && n_rope > 0) {
            ad_status s3 = ad_rig_bank_values(AD_EFFECT_ROPE, n_rope, bank->rope_value);
            for (int s = 0; s < bank->seeds && s3 == AD_OK; s++)
                for (int k = 0; k < n_rope && s3 == AD_OK; k++) {
                    snprintf(path, sizeof path, "%s/rope_%d_%d.csv", bdir, s, k);
                    s3 = ad_recording_read(path, &bank->rope_run[s][k], &re);
                }
            bank->rope_runs = n_rope;
            rope_ok = s3 == AD_OK;
        }
        int strength_ok = st == AD_OK && !strcmp(want2, have2);
        if (strength_ok && d->diagnose.strength_runs > 0) {
            ad_status s2 = ad_rig_strength_values(d->diagnose.diagnosis.strength_prior_sd, d->diagnose.strength_runs,
                                                  bank->strength_value);
            for (int s = 0; s < bank->seeds && s2 == AD_OK; s++)
                for (int k = 0; k < d->diagnose.strength_runs && s2 == AD_OK; k++) {
                    snprintf(path, sizeof path, "%s/strength_%d_%d.csv", bdir, s, k);
                    s2 = ad_recording_read(path, &bank->strength_run[s][k], &re);
                }
            bank->strength_runs = d->diagnose.strength_runs;
            strength_ok = s2 == AD_OK;
        }
        if (st == AD_OK && (!strength_ok || !rope_ok)) {
            if (!strength_ok) {
                say(d, "proof: the model's bank read back from bank/; its strength bank is run again");
                st = ad_rig_strength_bank_make(&d->diagnose, model, bank);
            }
            if (st == AD_OK && !rope_ok) {
                say(d, "proof: the model's bank read back from bank/; its rope bank is run again");
                st = ad_rig_rope_bank_make(&d->diagnose, model, bank);
            }
            return keep_parts_and_key(st, bank, bdir, key, want, want2, want3);
        }
        if (st == AD_OK) {
            say(d, "proof: the model's bank read back from bank/ (same model and settings)");
            return AD_OK;
        }
        ad_rig_bank_free(bank);
    }
    if (kept_only)
        return ad_fail(NULL, AD_ERR_STATE, "proof: a share of the labs needs the model's bank kept in '%s' "
                       "(run the proof with stop_after_bank first)", bdir);
    AD_TRY(ad_rig_bank_make(&d->diagnose, model, bank));
    ad_status st = make_dir(bdir) ? AD_OK : ad_fail(NULL, AD_ERR_IO, "proof: cannot create '%s'", bdir);
    for (int s = 0; s < bank->seeds && st == AD_OK; s++) {
        snprintf(path, sizeof path, "%s/baseline_%d.csv", bdir, s);
        st = ad_recording_write(bank->baseline[s], path);
    }
    for (int e = 0; e < AD_EFFECT_COUNT && st == AD_OK; e++)
        for (int s = 0; s < bank->seeds && st == AD_OK; s++)
            for (int k = 0; k < bank->runs[e] && st == AD_OK; k++) {
                snprintf(path, sizeof path, "%s/%s_%d_%d.csv", bdir, ad_effect_name(e), s, k);
                st = ad_recording_write(bank->run[e][s][k], path);
            }
    return keep_parts_and_key(st, bank, bdir, key, want, want2, want3);
}

/* Pilot cast j's rig (j = 0 .. floor_pilots − 1): the model as a lab without effects, bond
   strength × exp(±θ_sd) (+ for even j, − for odd: the labs' factor is drawn on both sides),
   the model's seed first_seed + (j mod seeds) (lab_casts_from_model), else lab_seed0 − 1 − j,
   seeds no case uses (lab_seed0 + cases + j where those would be a model's or below 1).
   Pilot 0 is the single pilot of the proofs before 2026-12-23. */
static void pilot_cast_def(const ad_rig_proof_def *d, const ad_rig_def *model, int j, ad_rig_def *out)
{
    const double theta_sd = isfinite(d->theta_sd) ? d->theta_sd : d->diagnose.diagnosis.strength_prior_sd;
    const unsigned long m0 = d->diagnose.first_seed, m1 = m0 + (unsigned long)d->diagnose.seeds;
    const unsigned long uj = (unsigned long)j;
    unsigned long seed = d->lab_seed0 - 1 - uj;
    if (d->lab_seed0 < 1 + uj || seed < 1 || (seed >= m0 && seed < m1))
        seed = d->lab_seed0 + (unsigned long)d->cases + uj;
    const double f = exp(j % 2 ? -theta_sd : theta_sd);
    *out = *model;
    out->bed.seed = d->lab_casts_from_model ? m0 + uj % (unsigned long)d->diagnose.seeds : seed;
    out->soil.bond.critical_normal_stress_Pa *= f;
    out->soil.bond.critical_shear_stress_Pa *= f;
}

/* The floors' pilot cast j (prove_floor.c), of rig pc (pilot_cast_def), kept beside the bank
   as bank/pilot_cast.csv (j = 0) or bank/pilot_cast_<j>.csv under its own key (the model's
   hash, the cast's seed and strength factor): run once, read back by a proof started again
   and by the shares of the labs. */
static ad_status pilot_cast_kept(const ad_rig_proof_def *d, const ad_rig_def *model, ad_rig_def pc,
                                 unsigned long long h, const char *dir, int kept_only, int j, ad_recording **out)
{
    const double f = pc.soil.bond.critical_normal_stress_Pa / model->soil.bond.critical_normal_stress_Pa;
    char path[1300], want[200], name[40];
    if (j == 0)
        snprintf(name, sizeof name, "pilot_cast.csv");
    else
        snprintf(name, sizeof name, "pilot_cast_%d.csv", j);
    snprintf(path, sizeof path, "%s/bank/%s", dir, name);
    snprintf(want, sizeof want, "model %016llx seed %lu strength %.17g", h, pc.bed.seed, f);
    *out = NULL;
    ad_read_error re;
    if (readable(path) && ad_recording_read(path, out, &re) == AD_OK) {
        const char *have = ad_recording_meta(*out, "pilot_key");
        if (have && !strcmp(have, want)) {
            char line[200];
            snprintf(line, sizeof line, "proof: the floors' pilot cast %d read back from bank/%s", j, name);
            say(d, line);
            return AD_OK;
        }
        ad_recording_destroy(*out);
        *out = NULL;
    }
    if (kept_only)
        return ad_fail(NULL, AD_ERR_STATE, "proof: a share of the labs needs the floors' pilot cast kept in '%s' "
                       "(run the proof with stop_after_bank first)", path);
    char line[200];
    snprintf(line, sizeof line, "proof: the floors' pilot cast %d (packing seed %lu, bond strength x %.4g, no effect)",
             j, pc.bed.seed, f);
    say(d, line);
    pc.threads = d->diagnose.threads;
    AD_TRY(ad_rig_simulate(&pc, "libanchordem rig simulation (the proof's floor pilot)", out, NULL));
    ad_status st = ad_recording_set_meta(*out, "pilot_key", want);
    if (st == AD_OK)
        st = ad_recording_write(*out, path);
    if (st != AD_OK) {
        ad_recording_destroy(*out);
        *out = NULL;
    }
    return st;
}

/* The floors (pv_floors), kept as bank/floors.txt under a key of what they depend on: the
   model's hash h, the floor settings, the pilots (seed and strength) and the diagnosis
   settings with the bank's (their bytes, pointers and threads cleared).
   Read back when the key is the same (a proof started again, another case seed on a copy of
   the bank, a share of the labs); a share never writes the file. With DEM-planted floors
   (floor_dem) the search is a DEM run per step: an hour of CPU at test scale, once. */
static ad_status floors_kept(const ad_rig_proof_def *d, const ad_rig_def *model, const ad_rig_bank *bank,
                             const ad_recording *const *casts, const ad_rig_def *rigs, const pv_noise *nz,
                             unsigned long long h, const char *dir, int sharing, ad_rig_proof_report *rep)
{
    char txt[512], path[1300];
    /* the bank's settings are in the diagnosis def's bytes, hashed below */
    /* "r per seed": since 2026-12-24 (session 17) the R effects' bank is on every seed at
       values geometric toward a null at zero, and their floors are DEM-planted with floor_dem */
    snprintf(txt, sizeof txt, "floors: pilots %d dem %d calibrate %d theta_sd %.17g r per seed%s", d->floor_pilots,
             d->floor_dem, d->calibrate_emulator_noise, d->theta_sd, d->floor_named ? " named" : "");
    unsigned long long key = fnv(h, txt, strlen(txt));
    for (int j = 0; j < d->floor_pilots; j++) {
        snprintf(txt, sizeof txt, " pilot %lu %.17g", rep->pilot_seed[j], rep->pilot_strength[j]);
        key = fnv(key, txt, strlen(txt));
    }
    ad_rig_diagnosis_def dd;
    memcpy(&dd, &d->diagnose, sizeof dd);
    dd.threads = 0;
    dd.log = NULL;
    dd.user = NULL;
    /* the pilots make no final run: the null-run judge (the last field) is not hashed, so
       floors measured before it existed are read back */
    key = fnv(key, &dd, offsetof(ad_rig_diagnosis_def, null_run));
    snprintf(path, sizeof path, "%s/bank/floors.txt", dir);
    if (pv_floors_read(path, key, d->floor_pilots, rep)) {
        say(d, "proof: the floors read back from bank/floors.txt (same bank, pilots and settings)");
        for (int e = 0; e < AD_EFFECT_COUNT; e++)
            for (int k = 0; k < ad_effect_param_count(e); k++) {
                ad_effect_param p;
                if (!isfinite(rep->floor[e][k]) || ad_effect_param_info(e, k, &p) != AD_OK)
                    continue;
                snprintf(txt, sizeof txt, "proof: floor of %s.%s: %.4g%s (kept)", ad_effect_name(e), p.name,
                         rep->floor[e][k], p.log_scale ? " (log)" : "");
                say(d, txt);
            }
        return AD_OK;
    }
    AD_TRY(pv_floors(d, model, bank, casts, rigs, d->floor_pilots, nz, rep));
    return sharing ? AD_OK : pv_floors_write(path, key, rep);
}

ad_status ad_rig_prove(const ad_rig_proof_def *def, const ad_material_record *soil, const char *dir,
                       ad_rig_proof_report *rep)
{
    if (!def || (!soil && !def->model) || !dir || !rep)
        return ad_fail(NULL, AD_ERR_NULL, "ad_rig_prove: NULL argument");
    /* a model def given: its scale and depth are the proof's (the report names them) */
    ad_rig_proof_def dl = *def;
    if (def->model) {
        dl.scale = def->model->scale;
        dl.depth_m = def->model->probe.anchor_depth_m;
    }
    const ad_rig_proof_def *d = &dl;
    memset(rep, 0, sizeof *rep);
    if (d->cases < 4 || d->cases > 1000)
        return ad_fail(NULL, AD_ERR_INVALID, "proof: cases = %d; must be in 4..1000", d->cases);
    if (!(d->null_fraction >= 0 && d->pair_fraction >= 0 && d->outside_fraction >= 0 &&
          d->null_fraction + d->pair_fraction + d->outside_fraction <= 0.9))
        return ad_fail(NULL, AD_ERR_INVALID, "proof: null_fraction = %g, pair_fraction = %g, outside_fraction = %g; "
                       "each >= 0, summing to <= 0.9", d->null_fraction, d->pair_fraction, d->outside_fraction);
    if (!(d->strength_lo > 0 && d->strength_hi >= d->strength_lo))
        return ad_fail(NULL, AD_ERR_INVALID, "proof: strength_lo = %g, strength_hi = %g; need 0 < lo <= hi",
                       d->strength_lo, d->strength_hi);
    if (d->calibrate_emulator_noise != 0 && d->calibrate_emulator_noise != 1)
        return ad_fail(NULL, AD_ERR_INVALID, "proof: calibrate_emulator_noise = %d; must be 0 or 1",
                       d->calibrate_emulator_noise);
    if (d->floor_dem != 0 && d->floor_dem != 1)
        return ad_fail(NULL, AD_ERR_INVALID, "proof: floor_dem = %d; must be 0 or 1", d->floor_dem);
    if (d->floor_named != 0 && d->floor_named != 1)
        return ad_fail(NULL, AD_ERR_INVALID, "proof: floor_named = %d; must be 0 or 1", d->floor_named);
    if (d->floor_pilots < 1 || d->floor_pilots > AD_RIG_PROOF_MAX_PILOTS)
        return ad_fail(NULL, AD_ERR_INVALID, "proof: floor_pilots = %d; must be in 1..%d", d->floor_pilots,
                       AD_RIG_PROOF_MAX_PILOTS);
    const int sharing = d->lab_share_count > 1;
    if (d->lab_share_count < 0 || d->lab_share_index < 0 ||
        (sharing ? d->lab_share_index >= d->lab_share_count : d->lab_share_index != 0) ||
        (sharing && d->stop_after_bank))
        return ad_fail(NULL, AD_ERR_INVALID, "proof: lab_share_index = %d, lab_share_count = %d, stop_after_bank = %d; "
                       "need 0 <= index < count (or both 0), and no share with stop_after_bank",
                       d->lab_share_index, d->lab_share_count, d->stop_after_bank);
    const double t0 = (double)time(NULL);
    char path[1200], sub[1100];
    snprintf(sub, sizeof sub, "%s/cases", dir);
    if (!make_dir(dir) || !make_dir(sub))
        return ad_fail(NULL, AD_ERR_IO, "proof: cannot create '%s': %s", sub, strerror(errno));
    ad_rig_def model;
    if (d->model)
        model = *d->model;
    else
        AD_TRY(ad_rig_def_init(&model, d->scale, soil, d->depth_m));
    model.threads = d->diagnose.threads;
    /* what the labs and the bank depend on, in canonical text: the material as the materials
       file writes it, the scale, the depth, the sensor */
    unsigned long long h = 1469598103934665603ull;
    {
        char mpath[1200], txt[512];
        /* a share writes its own copy (the shares run at once; the text is the same) */
        if (sharing)
            snprintf(mpath, sizeof mpath, "%s/model_material.share%d.txt", dir, d->lab_share_index);
        else
            snprintf(mpath, sizeof mpath, "%s/model_material.txt", dir);
        AD_TRY(ad_materials_write(mpath, &model.soil, 1));
        FILE *mf = fopen(mpath, "rb");
        int ch;
        while (mf && (ch = fgetc(mf)) != EOF) {
            const unsigned char b = (unsigned char)ch;
            h = fnv(h, &b, 1);
        }
        if (mf)
            fclose(mf);
        if (sharing)
            remove(mpath);
        const ad_sensor_def *sn = &d->sensor;
        snprintf(txt, sizeof txt, "%s %.17g %s | %.17g %.17g %.17g %.17g %.17g %.17g %d %.17g %.17g %.17g %.17g %.17g",
                 ad_scale_name(d->scale), d->depth_m, ad_version_string(), sn->gain, sn->offset_N, sn->delay_s,
                 sn->noise_sd_N, sn->noise_ar1, sn->sample_rate_Hz, sn->anchor_channels, sn->clip_N, sn->stick_slip_N,
                 sn->stick_slip_period_s, sn->creep_fraction, sn->creep_time_s);
        h = fnv(h, txt, strlen(txt));
        if (d->model)
            h = model_def_hash(h, d->model);
    }
    ad_rig_bank bank;
    AD_TRY(bank_kept(d, &model, h, dir, &bank, sharing));
    pv_noise nz;
    ad_status st = pv_noise_make(&bank, d->sensor.noise_sd_N, !d->lab_casts_from_model, &nz);
    if (st != AD_OK) {
        ad_rig_bank_free(&bank);
        return st;
    }
    ad_recording *pilot_cast[AD_RIG_PROOF_MAX_PILOTS] = {NULL};
    ad_rig_def pilot_rig[AD_RIG_PROOF_MAX_PILOTS];
    for (int j = 0; j < d->floor_pilots && st == AD_OK; j++) {
        ad_rig_def pc;
        pilot_cast_def(d, &model, j, &pc);
        pilot_rig[j] = pc; /* its threads set per floor search (prove_floor.c) */
        rep->pilot_seed[j] = pc.bed.seed;
        rep->pilot_strength[j] = pc.soil.bond.critical_normal_stress_Pa / model.soil.bond.critical_normal_stress_Pa;
        st = pilot_cast_kept(d, &model, pc, h, dir, sharing, j, &pilot_cast[j]);
    }
    if (st == AD_OK)
        st = floors_kept(d, &model, &bank, (const ad_recording *const *)pilot_cast, pilot_rig, &nz, h, dir, sharing,
                         rep);
    for (int j = 0; j < d->floor_pilots; j++)
        ad_recording_destroy(pilot_cast[j]);
    /* every case is diagnosed with the noise term the pilot calibrated */
    if (st == AD_OK)
        dl.diagnose.diagnosis.emulator_noise_scale = rep->emulator_noise_scale;
    double peak = 0, tpk = 0;
    for (size_t i = 0; i < nz.n; i++)
        if (nz.mean[0][i] > peak)
            peak = nz.mean[0][i], tpk = nz.t[i];
    pv_noise_free(&nz);
    pv_case *cs = calloc((size_t)d->cases, sizeof *cs);
    ad_diagnosis_summary *sum = calloc((size_t)d->cases, sizeof *sum);
    ad_rescore *fin = calloc((size_t)d->cases, sizeof *fin);
    if (st == AD_OK && (!cs || !sum || !fin))
        st = ad_fail(NULL, AD_ERR_NOMEM, "proof: no memory for %d cases", d->cases);
    if (st == AD_OK)
        st = make_cases(d, rep, peak, tpk, cs);
    /* 0. the truth, before any lab is run: answers.csv. A proof started again with the same
       arguments finds the same answers, and keeps the case files already written. */
    char next[1300];
    snprintf(path, sizeof path, "%s/answers.csv", dir);
    if (sharing)
        snprintf(next, sizeof next, "%s/answers.next%d", dir, d->lab_share_index);
    else
        snprintf(next, sizeof next, "%s/answers.next", dir);
    if (st == AD_OK)
        st = write_answers(next, cs, d->cases, h);
    /* a case whose line of the answers is unchanged keeps its recording (the model's hash
       and the columns the same too) */
    char *keep = st == AD_OK ? calloc((size_t)d->cases, 1) : NULL;
    int n_keep = 0;
    if (st == AD_OK && !keep)
        st = ad_fail(NULL, AD_ERR_NOMEM, "proof: no memory for %d cases", d->cases);
    for (int i = 0; st == AD_OK && i < d->cases; i++) {
        char cpath[1300];
        snprintf(cpath, sizeof cpath, "%s/case_%03d.csv", sub, i);
        keep[i] = same_line(next, path, 2 + i) && readable(cpath);
        n_keep += keep[i];
    }
    if (st == AD_OK && rename(next, path) != 0)
        st = ad_fail(NULL, AD_ERR_IO, "proof: cannot write '%s': %s", path, strerror(errno));
    if (st == AD_OK) {
        file_hash(path, rep->answers_hash, sizeof rep->answers_hash);
        char line[200];
        snprintf(line, sizeof line, "proof: answers.csv hash %s (read only by the scoring, after every diagnosis); "
                 "%d case recording(s) of an earlier run kept (their truth unchanged)", rep->answers_hash, n_keep);
        say(d, line);
    }
    if (st == AD_OK && d->stop_after_bank) {
        free(keep);
        free(cs);
        free(sum);
        free(fin);
        ad_rig_bank_free(&bank);
        rep->seconds = (double)time(NULL) - t0;
        return AD_OK;
    }
    /* 1. the labs, all simulated and written before any is diagnosed */
    ad_rig_def *labs = st == AD_OK ? calloc((size_t)d->cases, sizeof *labs) : NULL;
    ad_sensor_def *sns = st == AD_OK ? calloc((size_t)d->cases, sizeof *sns) : NULL;
    char (*what)[96] = st == AD_OK ? calloc((size_t)d->cases, sizeof *what) : NULL;
    const char **wp = st == AD_OK ? calloc((size_t)d->cases, sizeof *wp) : NULL;
    if (st == AD_OK && (!labs || !sns || !what || !wp))
        st = ad_fail(NULL, AD_ERR_NOMEM, "proof: no memory for %d labs", d->cases);
    /* the labs still to run (all, unless resuming), compacted into jobs 0..n_run */
    int *pending = st == AD_OK ? calloc((size_t)d->cases, sizeof *pending) : NULL;
    int n_run = 0;
    if (st == AD_OK && !pending)
        st = ad_fail(NULL, AD_ERR_NOMEM, "proof: no memory for %d labs", d->cases);
    for (int i = 0; i < d->cases && st == AD_OK; i++) {
        snprintf(path, sizeof path, "%s/case_%03d.csv", sub, i);
        if (keep[i] || (sharing && i % d->lab_share_count != d->lab_share_index))
            continue;
        st = lab_def(d, &model, &cs[i], &labs[n_run], &sns[n_run]);
        snprintf(what[n_run], sizeof what[n_run], "proof: lab %d of %d (packing seed %lu)", i + 1, d->cases,
                 cs[i].lab_seed);
        wp[n_run] = what[n_run];
        pending[n_run++] = i;
    }
    if (st == AD_OK) {
        lab_jobs lj = {d, &model, labs, sns, wp, pending, sub};
        st = ad_run_jobs(n_run, d->diagnose.threads, lab_job, &lj, "proof: lab");
    }
    free(pending);
    free(keep);
    free(labs);
    free(sns);
    free(what);
    free(wp);
    if (st == AD_OK && sharing) { /* this share's labs are written: the rest is another call's */
        free(cs);
        free(sum);
        free(fin);
        ad_rig_bank_free(&bank);
        rep->seconds = (double)time(NULL) - t0;
        return AD_OK;
    }
    /* 2. blind: each case read back from its file and diagnosed, on min(threads, cases)
       threads (each case's final DEM run with the threads left over) */
    if (st == AD_OK)
        st = diagnose_cases(d, &model, &bank, sub, sum, fin);
    /* 3. the score, against the answers */
    ad_score *sc = NULL;
    if (st == AD_OK)
        st = ad_score_create(&sc);
    double before[1000], after[1000];
    size_t n_expl = 0;
    for (int i = 0; i < d->cases && st == AD_OK; i++) {
        const pv_case *c = &cs[i];
        const ad_diagnosis_summary *s = &sum[i];
        rep->confirmed_by_rerun += s->confirmed_by_rerun;
        rep->refuted_by_rerun += s->refuted_by_rerun;
        rep->refuted_by_null_run += s->refuted_by_null_run;
        rep->refuted_at_rest += s->refuted_at_rest;
        rep->null_refuted_at_rest += s->null_refuted_at_rest;
        if (s->verdict == AD_VERDICT_EXPLAINED) {
            before[n_expl] = s->rms_before_N;
            after[n_expl++] = fin[i].effect >= 0 ? fin[i].rms_rerun_N : s->rms_after_N;
        }
        if (c->kind == PV_PAIR) {
            rep->pair_cases++;
            rep->pair_one_named += s->verdict == AD_VERDICT_EXPLAINED &&
                                   (s->effect == c->effect[0] || s->effect == c->effect[1]);
            continue;
        }
        const int truth = c->kind == PV_NULL ? AD_EFFECT_NONE
                                             : (c->kind == PV_OUTSIDE ? AD_EFFECT_OUT_OF_CATALOGUE : c->effect[0]);
        double nul[AD_EFFECT_MAX_PARAMS] = {0, 0};
        if (truth >= 0)
            null_values(truth, nul);
        /* only the planted parameter is scored (the other sits at its null value) */
        const int k = c->param[0];
        const int np = truth >= 0 ? 1 : 0;
        const double tv = truth >= 0 ? c->value[0][k] : 0, nv = nul[k];
        const double est = s->params[k], lo = s->ci_lo[k], hi = s->ci_hi[k];
        st = ad_score_add(sc, truth, c->strength[0], s->verdict, s->effect, np, &tv, &nv, &est, &lo, &hi);
    }
    if (st == AD_OK)
        st = ad_score_result_get(sc, &rep->score);
    ad_score_destroy(sc);
    if (n_expl) {
        gsl_sort(before, 1, n_expl);
        gsl_sort(after, 1, n_expl);
        rep->rms_before_median_N = before[n_expl / 2];
        rep->rms_after_median_N = after[n_expl / 2];
    }
    rep->seconds = (double)time(NULL) - t0;
    if (st == AD_OK)
        st = pv_write_report(d, dir, rep, cs, sum, fin);
    free(cs);
    free(sum);
    free(fin);
    ad_rig_bank_free(&bank);
    return st;
}
