/* The proof's detection floors: how far each effect parameter must move from its null value
 * before the selection accepts it, measured in a pilot diagnosis (below), and the noise model
 * of the proof's data (the seeds' mean and scatter). The floors only set the planted
 * strengths; the data themselves are full DEM runs. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <stdio.h>

#include <gsl/gsl_sort.h>

#include "common/error.h"
#include "common/jobs.h"
#include "diagnose/diagnose_internal.h"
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
    ad_status st = ad_recording_create_like(r0, &o->mean_rec);
    double row[AD_RECORDING_MAX_COLUMNS];
    for (size_t i = 0; i < o->n && st == AD_OK; i++) {
        for (int c = 0; c < nc; c++) {
            row[c] = ad_recording_column(r0, c)[i];
            for (int k = 0; k < 3; k++)
                if (!strcmp(ad_recording_column_name(r0, c), chan[k]))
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

static void null_params(int e, double *v)
{
    for (int k = 0; k < ad_effect_param_count(e); k++) {
        ad_effect_param p;
        v[k] = ad_effect_param_info(e, k, &p) == AD_OK ? p.null_value : 0;
    }
}

int pv_plant_sign(int effect, int k)
{
    /* a softer rope (a stiffer one hardly shows), a weaker second site; otherwise upward */
    if ((effect == AD_EFFECT_ROPE && k == 0) || effect == AD_EFFECT_SITE_STRENGTH)
        return -1;
    return +1;
}

/* ---- the floors: what the selection can detect (a pilot) ----
 * The pilot recording of an effect at distance delta from its null value is the pilot cast
 * (below) with the effect and read through the proof's sensor (one fixed noise realisation,
 * so that the search is deterministic): the sensor effects through the sensor model; the
 * others, with floor_dem (the default), by running the pilot cast again in DEM with the
 * simulator option switched on, as a lab is made; without it the T effects through the
 * catalogue's transform and the R effects through an emulator over the bank runs of the
 * pilot's cast plus the pilot cast's difference from that cast's baseline (the floors only
 * choose the strengths; no case is made this way). It is diagnosed as a case would be
 * (ad_rig_diagnose, the same model, bank and strength bank), with that effect the only
 * candidate, the proof's threshold from a bootstrap on the null pilot, and no final run. The
 * floor is the smallest distance at which the diagnosis names the effect (floor_named, the
 * default): the verdict a case is scored on, explained as the effect, which needs its candidate
 * accepted and the residual it leaves unstructured. Without floor_named, the smallest
 * distance at which that candidate is accepted: its ΔBIC over the re-tuned null beyond the
 * threshold, its interval excluding the null value, in bounds, and a feature moved by
 * feature_sigma beyond the re-tuned baseline, whatever the verdict (on the test-scale rig that
 * took a cast's own response to a small clearance for a detection: docs/diagnosis.md §13).
 *
 * The pilot cast is a DEM run of a lab without effects as the cases' labs are made: bond
 * strength × exp(θ_sd) (one standard deviation of the labs' strength factor) and the cast a
 * case would have (the model's seed j mod seeds with lab_casts_from_model, else a seed no
 * case uses). A floor measured on the model's own run at the calibrated strength (the node of the
 * strength emulator: no realisation error at all) is the floor of a world without the
 * realisation error every case carries; the cases planted at "2x" such a floor were below
 * what the selection can see through it (session 7's proof: 0 of 8 single effects named). */

/* a trace as a recording with base's metadata */
static ad_status trace_recording(const dg_trace *tr, const ad_recording *base, ad_recording **out)
{
    const char *names[1 + DG_NCH];
    int map[1 + DG_NCH], nc = 1;
    names[0] = "time_s";
    for (int c = 0; c < DG_NCH; c++)
        if (tr->ch[c] && ad_recording_column_index(base, dg_channel_names[c]) >= 0) {
            map[nc] = c;
            names[nc++] = dg_channel_names[c];
        }
    ad_recording *r;
    AD_TRY(ad_recording_create(names, nc, &r));
    ad_status st = AD_OK;
    for (int i = 0; i < ad_recording_meta_count(base) && st == AD_OK; i++)
        st = ad_recording_set_meta(r, ad_recording_meta_key(base, i), ad_recording_meta_value(base, i));
    double row[1 + DG_NCH];
    for (size_t i = 0; i < tr->n && st == AD_OK; i++) {
        row[0] = tr->t[i];
        for (int k = 1; k < nc; k++)
            row[k] = tr->ch[map[k]][i];
        st = ad_recording_append(r, row);
    }
    if (st != AD_OK) {
        ad_recording_destroy(r);
        return st;
    }
    *out = r;
    return AD_OK;
}

typedef struct pilot {
    const ad_rig_proof_def *d;
    const ad_rig_def *model;
    const ad_rig_bank *bank;
    const ad_recording *cast; /* the model's cast the pilot is of, else its first (the R
                                 effects' emulators, over that cast's bank runs) */
    int seed;                 /* that cast's index in the bank */
    const ad_recording *real; /* the pilot cast: a lab without effects (above) */
    const ad_rig_def *rig;    /* its rig (run again with a simulator option: floor_dem) */
    dg_trace cast_tr, real_tr; /* the two as traces (the R effects' pilot: emulated effect
                                  + pilot cast − model's cast) */
    dg_emulator *emu[AD_EFFECT_COUNT];
    double threshold;
    int threads;              /* for its DEM runs and diagnoses (the pilots run side by side) */
} pilot;

/* The pilot recording of effect e at parameter values val (NULL: the null pilot). */
static ad_status pilot_recording(const pilot *pl, int e, const double *val, ad_recording **out)
{
    ad_sensor_def sn = pl->d->sensor;
    sn.seed = 7777;
    ad_recording *sim = NULL;
    const ad_recording *src = pl->real;
    if (e >= 0 && ad_effect_kind_of(e) == AD_EFFECT_RERUN && !pl->d->floor_dem) {
        dg_trace tr, sum;
        int has[DG_NCH] = {1, 1, 1, 1};
        AD_TRY(dg_trace_alloc(&tr, DG_EMU_MAX_POINTS, has));
        ad_status st = dg_trace_alloc(&sum, DG_EMU_MAX_POINTS, has);
        if (st == AD_OK)
            st = dg_emulator_eval(pl->emu[e], val[0], &tr);
        if (st == AD_OK)
            st = dg_emulator_combine(&tr, &pl->real_tr, &pl->cast_tr, &sum);
        if (st == AD_OK)
            st = trace_recording(&sum, pl->real, &sim);
        dg_trace_free(&tr);
        dg_trace_free(&sum);
        AD_TRY(st);
        src = sim;
    } else if (e == AD_EFFECT_SENSOR || e == AD_EFFECT_DELAY) {
        ad_rig_def r = *pl->model;
        AD_TRY(ad_rig_set_effect(&r, &sn, e, val));
    } else if (e >= 0 && pl->d->floor_dem) {
        /* the simulator option in DEM, as a case's lab has it (not the fitter's transform) */
        ad_rig_def r = *pl->rig;
        r.threads = pl->threads;
        AD_TRY(ad_rig_set_effect(&r, NULL, e, val));
        AD_TRY(ad_rig_simulate(&r, "libanchordem rig simulation (the proof's floor pilot, DEM-planted)", &sim, NULL));
        src = sim;
    } else if (e >= 0) {
        ad_diag_rig rig = pl->d->diagnose.diagnosis.rig;
        AD_TRY(ad_effect_apply(e, val, &rig, pl->real, &sim));
        src = sim;
    }
    ad_status st = ad_sensor_read(&sn, src, "detection-floor pilot", out);
    ad_recording_destroy(sim);
    return st; /* the pilot cast's packing_seed: compared as a case with that cast is */
}

/* Diagnoses a pilot recording with effect e the only candidate (e < 0: all, with the
 * bootstrap); *accepted: e named (floor_named: the verdict explained as e), else e's
 * candidate accepted; *threshold: the threshold used; excess and
 * term (may be NULL): the null's residual beyond the sensor and the emulator term at its
 * strength, pooled RMS over the force channels (ad_diagnosis_null_excess). */
static ad_status pilot_diagnose(const pilot *pl, int e, const ad_recording *rec, int *accepted, double *threshold,
                                double *excess, double *term)
{
    ad_rig_diagnosis_def dd = pl->d->diagnose;
    dd.threads = pl->threads;
    dd.final_run = 0;
    dd.log = NULL;
    dd.diagnosis.second_effect = 0;
    if (e >= 0) {
        dd.diagnosis.effects = 1u << e;
        dd.diagnosis.threshold = pl->threshold;
    }
    const ad_recording *recs[1] = {rec};
    const char *names[1] = {"pilot"};
    ad_diagnosis *g = NULL;
    AD_TRY(ad_rig_diagnose(&dd, pl->model, pl->bank, recs, names, 1, NULL, &g, NULL));
    ad_diagnosis_summary s;
    ad_status st = ad_diagnosis_summary_get(g, &s);
    *accepted = 0;
    if (threshold)
        *threshold = s.threshold;
    if (excess && term) {
        static const char *const force_ch[3] = {"force_N", "anchor1_force_N", "anchor2_force_N"};
        double xx = 0, tt = 0;
        for (int c = 0; c < 3 && st == AD_OK; c++) {
            double x, t, sg, rh, ss;
            /* a channel the recording lacks is not used */
            if (ad_diagnosis_noise(g, 0, force_ch[c], &sg, &rh, &ss) != AD_OK)
                continue;
            st = ad_diagnosis_null_excess(g, 0, force_ch[c], &x, &t);
            xx += x * x;
            tt += t * t;
            if (st == AD_OK && pl->d->diagnose.log) {
                char line[200];
                snprintf(line, sizeof line, "proof: pilot null, %s: %.4g N beyond the sensor (σ %.4g N), emulator "
                         "term %.4g N", force_ch[c], x, sg, t);
                pl->d->diagnose.log(line, pl->d->diagnose.user);
            }
        }
        *excess = sqrt(xx);
        *term = sqrt(tt);
    }
    if (e >= 0 && pl->d->floor_named) /* named as a case is scored: explained as e */
        *accepted = st == AD_OK && s.verdict == AD_VERDICT_EXPLAINED && s.effect == e;
    else
        for (int k = 0; st == AD_OK && e >= 0 && k < ad_diagnosis_candidate_count(g); k++) {
            ad_candidate c;
            st = ad_diagnosis_candidate_get(g, k, &c);
            if (st == AD_OK && c.effect == e)
                *accepted = c.accepted;
        }
    ad_diagnosis_destroy(g);
    return st;
}

static void say_line(const ad_rig_proof_def *d, const char *line)
{
    if (d->diagnose.log) {
#pragma omp critical(ad_rig_log)
        d->diagnose.log(line, d->diagnose.user);
    }
}

static ad_status pilot_accepts(const pilot *pl, int e, const double *val, int *accepted)
{
    ad_recording *rec;
    AD_TRY(pilot_recording(pl, e, val, &rec));
    const ad_status st = pilot_diagnose(pl, e, rec, accepted, NULL, NULL, NULL);
    ad_recording_destroy(rec);
    return st;
}

static ad_status pilot_emulators(pilot *pl)
{
    dg_trace base;
    AD_TRY(dg_trace_from_recording(pl->cast, "the model's cast", &base));
    ad_status st = AD_OK;
    for (int e = 0; e < AD_EFFECT_COUNT && st == AD_OK; e++) {
        const int k = pl->bank->runs[e];
        if (k < 2 || !(pl->d->diagnose.diagnosis.effects & (1u << e)))
            continue;
        dg_trace tr[8];
        memset(tr, 0, sizeof tr);
        for (int i = 0; i < k && st == AD_OK; i++)
            st = dg_trace_from_recording(pl->bank->run[e][pl->seed][i], "a bank run", &tr[i]);
        ad_effect_param p;
        if (st == AD_OK)
            st = ad_effect_param_info(e, 0, &p);
        /* a bank the emulator cannot use leaves the effect without a floor (not planted) */
        if (st == AD_OK && dg_emulator_create(e, &base, p.null_value, tr, pl->bank->value[e], k, 0.05, 0,
                                              &pl->emu[e]) != AD_OK)
            pl->emu[e] = NULL;
        for (int i = 0; i < k; i++)
            dg_trace_free(&tr[i]);
    }
    dg_trace_free(&base);
    return st;
}

/* Pilot pl's floor of parameter k of effect e (search span dmax on side sg): the distance,
 * INFINITY when not accepted at dmax, NaN when already accepted at 1e-4 of it (the pilot's
 * null itself taken for the effect) or an R effect's floor below 0.1 of the bank's run
 * nearest the null (the emulator's straight line, not a measurement). */
static ad_status pilot_floor(const pilot *pl, int j, int e, int k, const ad_effect_param *p, double dmax, int sg,
                             double *out)
{
    const ad_rig_proof_def *d = pl->d;
    const int rerun = ad_effect_kind_of(e) == AD_EFFECT_RERUN;
    const char *found = d->floor_named ? "named" : "accepted";
    char line[240];
    double val[AD_EFFECT_MAX_PARAMS];
    null_params(e, val);
    val[k] = pv_param_at(e, k, dmax, sg);
    int acc = 0;
    AD_TRY(pilot_accepts(pl, e, val, &acc));
    if (!acc) {
        *out = INFINITY; /* not detectable within its bounds */
        snprintf(line, sizeof line, "proof: pilot %d: %s.%s not %s within its bounds", j, ad_effect_name(e),
                 p->name, found);
        say_line(d, line);
        return AD_OK;
    }
    double lo = log(1e-4 * dmax), hi = log(dmax);
    val[k] = pv_param_at(e, k, exp(lo), sg);
    AD_TRY(pilot_accepts(pl, e, val, &acc));
    if (acc) {
        *out = NAN;
        snprintf(line, sizeof line, "proof: pilot %d: %s.%s %s at 1e-4 of its bound (its null taken for it)", j,
                 ad_effect_name(e), p->name, found);
        say_line(d, line);
        return AD_OK;
    }
    for (int it = 0; it < 10; it++) {
        const double mid = 0.5 * (lo + hi);
        val[k] = pv_param_at(e, k, exp(mid), sg);
        AD_TRY(pilot_accepts(pl, e, val, &acc));
        if (acc)
            hi = mid;
        else
            lo = mid;
    }
    if (rerun) {
        double nearest = INFINITY;
        for (int i = 0; i < pl->bank->runs[e]; i++) {
            const double v = pl->bank->value[e][i];
            const double di = sg * (p->log_scale ? log(v / p->null_value) : v - p->null_value);
            if (di > 0)
                nearest = fmin(nearest, di);
        }
        if (exp(hi) < 0.1 * nearest) {
            *out = NAN;
            snprintf(line, sizeof line, "proof: pilot %d: %s.%s: floor %.3g below 0.1 of the bank's nearest run (%.3g): "
                     "not resolved by the bank", j, ad_effect_name(e), p->name, exp(hi), nearest);
            say_line(d, line);
            return AD_OK;
        }
    }
    *out = exp(hi);
    snprintf(line, sizeof line, "proof: pilot %d: floor of %s.%s: %.4g%s (threshold ΔBIC %.3g)", j, ad_effect_name(e),
             p->name, *out, p->log_scale ? " (log)" : "", pl->threshold);
    say_line(d, line);
    return AD_OK;
}

/* The floor searches, one per parameter and pilot, side by side (each search deterministic
   and its own, so the floors do not depend on the thread count): job i is parameter i / n_pilots
   on pilot i mod n_pilots */
typedef struct floor_param {
    int e, k, sg;
    ad_effect_param p;
    double dmax;
} floor_param;

typedef struct floor_jobs {
    const pilot *pl;
    int npil;
    const floor_param *fp;
    double *v;
} floor_jobs;

static ad_status floor_job(int i, int inner, void *ctx)
{
    const floor_jobs *fj = ctx;
    const int j = i % fj->npil;
    const floor_param *q = &fj->fp[i / fj->npil];
    pilot one = fj->pl[j];
    one.threads = inner;
    return pilot_floor(&one, j, q->e, q->k, &q->p, q->dmax, q->sg, &fj->v[i]);
}

/* The median of the pilots' floors that are not NaN (INFINITY the largest; the upper median
 * of an even count), NaN when fewer than half of the pilots have one or it is infinite. */
static double floor_median(const double *v, int n)
{
    double w[AD_RIG_PROOF_MAX_PILOTS];
    size_t m = 0;
    for (int j = 0; j < n; j++)
        if (!isnan(v[j]))
            w[m++] = v[j];
    if (m == 0 || 2 * (int)m < n)
        return NAN;
    gsl_sort(w, 1, m);
    const double med = w[m / 2];
    return isfinite(med) ? med : NAN;
}

ad_status pv_floors(const ad_rig_proof_def *def, const ad_rig_def *model, const ad_rig_bank *bank,
                    const ad_recording *const *casts, const ad_rig_def *rigs, int npil, const pv_noise *nz,
                    ad_rig_proof_report *rep)
{
    double (*floor)[AD_EFFECT_MAX_PARAMS] = rep->floor;
    ad_rig_proof_def dc = *def; /* the pilots' def: its noise term's scale calibrated below */
    const ad_rig_proof_def *d = &dc;
    if (npil < 1 || npil > AD_RIG_PROOF_MAX_PILOTS)
        return ad_fail(NULL, AD_ERR_INVALID, "proof: %d pilot casts; must be in 1..%d", npil, AD_RIG_PROOF_MAX_PILOTS);
    if (!rigs)
        return ad_fail(NULL, AD_ERR_NULL, "proof: no pilot rigs for the floors");
    for (int j = 0; j < npil; j++)
        if (!casts || !casts[j])
            return ad_fail(NULL, AD_ERR_NULL, "proof: no pilot cast %d for the floors", j);
    refs rf;
    AD_TRY(baseline_refs(nz, &rf));
    rep->floor_pilots = npil;
    for (int e = 0; e < AD_EFFECT_COUNT; e++)
        for (int k = 0; k < AD_EFFECT_MAX_PARAMS; k++) {
            floor[e][k] = rep->plant_max[e][k] = NAN;
            for (int j = 0; j < AD_RIG_PROOF_MAX_PILOTS; j++)
                rep->floor_pilot[j][e][k] = NAN;
        }
    /* each pilot's R effects' emulators over its own cast's bank runs (a pilot of a model's
       cast; the first cast's otherwise) */
    pilot pl[AD_RIG_PROOF_MAX_PILOTS];
    memset(pl, 0, sizeof pl);
    ad_status st = AD_OK;
    for (int j = 0; j < npil && st == AD_OK; j++) {
        const long s = (long)rigs[j].bed.seed - (long)d->diagnose.first_seed;
        const int seed = s >= 0 && s < bank->seeds ? (int)s : 0;
        pl[j] = (pilot){.d = d, .model = model, .bank = bank, .cast = bank->baseline[seed], .seed = seed,
                        .real = casts[j], .rig = &rigs[j], .threads = d->diagnose.threads};
        st = dg_trace_from_recording(pl[j].cast, "the model's cast", &pl[j].cast_tr);
        if (st == AD_OK)
            st = dg_trace_from_recording(pl[j].real, "a pilot cast", &pl[j].real_tr);
        if (st == AD_OK)
            st = pilot_emulators(&pl[j]);
    }
    ad_recording *null_rec[AD_RIG_PROOF_MAX_PILOTS] = {NULL};
    for (int j = 0; j < npil && st == AD_OK; j++)
        st = pilot_recording(&pl[j], AD_EFFECT_NONE, NULL, &null_rec[j]);
    int dummy;
    rep->emulator_noise_scale = d->diagnose.diagnosis.emulator_noise_scale;
    rep->pilot_excess_N = rep->pilot_term_N = 0;
    /* the thresholds: the def's, or the bootstrap of each null pilot's diagnosis; and what
       each null pilot leaves beyond the sensor's noise against the emulator's term */
    double ratio[AD_RIG_PROOF_MAX_PILOTS];
    size_t who[AD_RIG_PROOF_MAX_PILOTS], nr = 0;
    for (int j = 0; j < npil && st == AD_OK; j++) {
        st = pilot_diagnose(&pl[j], AD_EFFECT_NONE, null_rec[j], &dummy, &pl[j].threshold, &rep->pilot_excess_each_N[j],
                            &rep->pilot_term_each_N[j]);
        if (st == AD_OK && rep->pilot_term_each_N[j] > 0) {
            ratio[nr] = rep->pilot_excess_each_N[j] / rep->pilot_term_each_N[j];
            who[nr++] = (size_t)j;
        }
    }
    /* the median pilot's figures, by their ratio (pilot 0's with one) */
    if (st == AD_OK && nr > 0) {
        size_t order[AD_RIG_PROOF_MAX_PILOTS];
        gsl_sort_index(order, ratio, 1, nr);
        const size_t m = who[order[nr / 2]];
        rep->pilot_excess_N = rep->pilot_excess_each_N[m];
        rep->pilot_term_N = rep->pilot_term_each_N[m];
    }
    /* the noise term's size, measured on the pilots: held-out DEM labs without effects, whose
       null residual beyond the sensor's noise is the emulator's realisation error itself; the
       median of their ratios to the term (one pilot is one realisation of an error that varies
       between casts by an order of magnitude). Raised only: the re-tuned strength has already
       soaked up part of that error, so the measured excess is a lower bound (0.46–0.77 of the
       known error on the synthetic banks, docs/diagnosis.md §13) */
    if (st == AD_OK && d->calibrate_emulator_noise && d->diagnose.diagnosis.emulator_noise &&
        rep->pilot_term_N > 0 && rep->pilot_excess_N > rep->pilot_term_N) {
        const double k = fmin(100.0, d->diagnose.diagnosis.emulator_noise_scale * rep->pilot_excess_N / rep->pilot_term_N);
        dc.diagnose.diagnosis.emulator_noise_scale = k;
        rep->emulator_noise_scale = k;
        for (int j = 0; j < npil && st == AD_OK && isnan(d->diagnose.diagnosis.threshold); j++)
            st = pilot_diagnose(&pl[j], AD_EFFECT_NONE, null_rec[j], &dummy, &pl[j].threshold, NULL, NULL);
    }
    double thr[AD_RIG_PROOF_MAX_PILOTS];
    for (int j = 0; j < npil; j++)
        thr[j] = rep->pilot_threshold[j] = pl[j].threshold;
    if (st == AD_OK) {
        gsl_sort(thr, 1, (size_t)npil);
        rep->floor_threshold = thr[npil / 2];
    }
    if (st == AD_OK && d->diagnose.log) {
        char line[320];
        snprintf(line, sizeof line, "proof: the median pilot's null leaves %.4g N beyond the sensor against an emulator "
                 "term of %.4g N: the term's scale %.4g; %d pilot(s), median threshold ΔBIC %.4g", rep->pilot_excess_N,
                 rep->pilot_term_N, rep->emulator_noise_scale, npil, rep->floor_threshold);
        d->diagnose.log(line, d->diagnose.user);
    }
    for (int j = 0; j < npil; j++)
        ad_recording_destroy(null_rec[j]);
    /* the parameters searched, and each one's span */
    floor_param fp[AD_EFFECT_COUNT * AD_EFFECT_MAX_PARAMS];
    int nfp = 0;
    for (int e = 0; e < AD_EFFECT_COUNT && st == AD_OK; e++) {
        if (!(d->diagnose.diagnosis.effects & (1u << e)))
            continue;
        const int rerun = ad_effect_kind_of(e) == AD_EFFECT_RERUN;
        int usable = 1; /* every pilot's bank usable by the emulator */
        for (int j = 0; j < npil; j++)
            usable &= pl[j].emu[e] != NULL;
        if (rerun && !usable)
            continue;
        if (e == AD_EFFECT_BEARING || e == AD_EFFECT_TILT) {
            double m = d->diagnose.diagnosis.rig.probe_mass_kg;
            if (!(m > 0) && ad_recording_meta(bank->baseline[0], "probe_mass_kg"))
                ad_recording_meta_double(bank->baseline[0], "probe_mass_kg", &m);
            if (!(m > 0))
                continue; /* not fitted without the mass */
        }
        for (int k = 0; k < ad_effect_param_count(e) && st == AD_OK; k++) {
            floor_param *q = &fp[nfp];
            st = ad_effect_param_info(e, k, &q->p);
            q->e = e;
            q->k = k;
            q->sg = pv_plant_sign(e, k);
            if (rerun) {
                /* within the bank, the side planted on */
                double lo, hi;
                dg_emulator_span(pl[0].emu[e], &lo, &hi);
                const double end = q->sg > 0 ? hi : lo;
                q->dmax = q->p.log_scale ? q->sg * log(end / q->p.null_value) : q->sg * (end - q->p.null_value);
            } else /* inside the bound: an estimate on the bound is pegged, never accepted */
                q->dmax = 0.8 * bound_distance(&q->p, q->sg, &rf);
            if (st == AD_OK && q->dmax > 0 && isfinite(q->dmax))
                nfp++;
        }
    }
    double v[AD_EFFECT_COUNT * AD_EFFECT_MAX_PARAMS * AD_RIG_PROOF_MAX_PILOTS];
    if (st == AD_OK) {
        floor_jobs fj = {pl, npil, fp, v};
        st = ad_run_jobs(nfp * npil, d->diagnose.threads, floor_job, &fj, "proof: floor search");
    }
    for (int i = 0; i < nfp && st == AD_OK; i++) {
        const floor_param *q = &fp[i];
        for (int j = 0; j < npil; j++)
            rep->floor_pilot[j][q->e][q->k] = v[i * npil + j];
        /* the median over the pilots: one pilot is one realisation of the emulator's error,
           which varies between casts by an order of magnitude (the three casts' leave-one-outs
           18.6, 4.0 and 0.2 N on the test-scale rig) */
        const double med = floor_median(&v[i * npil], npil);
        char line[200];
        if (isfinite(med)) {
            floor[q->e][q->k] = med;
            rep->plant_max[q->e][q->k] = q->dmax;
            snprintf(line, sizeof line, "proof: floor of %s.%s: %.4g%s (the median over %d pilot(s))",
                     ad_effect_name(q->e), q->p.name, med, q->p.log_scale ? " (log)" : "", npil);
        } else
            snprintf(line, sizeof line, "proof: %s.%s: no floor over the %d pilot(s): not planted",
                     ad_effect_name(q->e), q->p.name, npil);
        say_line(d, line);
    }
    for (int j = 0; j < npil; j++) {
        for (int e = 0; e < AD_EFFECT_COUNT; e++)
            dg_emulator_destroy(pl[j].emu[e]);
        dg_trace_free(&pl[j].cast_tr);
        dg_trace_free(&pl[j].real_tr);
    }
    return st;
}
