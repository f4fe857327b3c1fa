/* Critical anchoring force for one direction: an optional ramp estimate, then the step-load
 * bracket of ad_bracket_search, each trial a fresh copy of the prepared bed and probe. With a
 * journal, every finished trial is journaled and a journaled trial is not run again. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "anchordem/study.h"
#include "common/error.h"
#include "study/journal.h"
#include "study/study_internal.h"

ad_critical_def ad_critical_def_default(void)
{
    ad_critical_def d;
    memset(&d, 0, sizeof d);
    d.trial = ad_scenario_def_default();
    d.resolution_N = 10.0;
    d.max_N = 1e4;
    d.ramp_estimate = 1;
    d.ramp_rate_N_s = 200.0;
    d.step_amplification = 2.0;
    d.moving_fails = 1;
    return d;
}

/* ---- a trial's result in the journal: every field later code reads (not the trace) ---- */
_Static_assert(AD_MAX_LEGS == 3, "journal field names below are written for three legs");
#define RESULT_FIELDS 16
static const char *const result_names[RESULT_FIELDS] = {
    "outcome", "end_time_s", "failure_time_s", "anchors_out", "anchor_out_time_s_0", "anchor_out_time_s_1",
    "anchor_out_time_s_2", "pullout_order_0", "pullout_order_1", "pullout_order_2", "peak_anchoring_force_N",
    "peak_time_s", "max_displacement_m", "bonds_broken", "peak_rope_tension_N", "end_drift_speed_m_s"};

static void result_pack(const ad_scenario_result *r, double *v)
{
    v[0] = (double)r->outcome;
    v[1] = r->end_time_s;
    v[2] = r->failure_time_s;
    v[3] = r->anchors_out;
    for (int k = 0; k < 3; k++) {
        v[4 + k] = r->anchor_out_time_s[k];
        v[7 + k] = r->pullout_order[k];
    }
    v[10] = r->peak_anchoring_force_N;
    v[11] = r->peak_time_s;
    v[12] = r->max_displacement_m;
    v[13] = (double)r->bonds_broken;
    v[14] = r->peak_rope_tension_N;
    v[15] = r->end_drift_speed_m_s;
}

static void result_unpack(const double *v, ad_scenario_result *r)
{
    memset(r, 0, sizeof *r);
    r->outcome = (ad_outcome)(int)v[0];
    r->end_time_s = v[1];
    r->failure_time_s = v[2];
    r->anchors_out = (int)v[3];
    for (int k = 0; k < 3; k++) {
        r->anchor_out_time_s[k] = v[4 + k];
        r->pullout_order[k] = (int)v[7 + k];
    }
    r->peak_anchoring_force_N = v[10];
    r->peak_time_s = v[11];
    r->max_displacement_m = v[12];
    r->bonds_broken = (size_t)v[13];
    r->peak_rope_tension_N = v[14];
    r->end_drift_speed_m_s = v[15];
    r->trace = NULL;
}

/* One trial through the journal: the journaled result if key is in it, else a run (then
 * journaled). *ran is 1 for a run. */
typedef struct runner {
    ad_trial_runner fn; /* NULL: ad_scenario_run */
    void *user;
} runner;

static ad_status journaled_run(ad_journal *j, const char *key, const ad_scenario_def *sd, const ad_bed *bed,
                               const ad_probe *probe, const runner *run, ad_scenario_result *r, int *ran)
{
    double v[RESULT_FIELDS];
    *ran = 0;
    if (j && ad_journal_get(j, key, result_names, v, RESULT_FIELDS)) {
        result_unpack(v, r);
        return AD_OK;
    }
    AD_TRY(run->fn ? run->fn(sd, bed, probe, r, run->user) : ad_scenario_run(sd, bed, probe, r));
    *ran = 1;
    if (j) {
        result_pack(r, v);
        AD_TRY(ad_journal_put(j, key, result_names, v, RESULT_FIELDS));
    }
    return AD_OK;
}

static void hash_vec(ad_hash *s, ad_vec3 a)
{
    ad_hash_double(s, a.x);
    ad_hash_double(s, a.y);
    ad_hash_double(s, a.z);
}

/* Every field of the scenario and load defs is either hashed below or named there as not
 * changing results: a new field fails this assertion until it is sorted into one or the
 * other (then update the sizes). */
#if defined(__x86_64__) || defined(__aarch64__) /* LP64 sizes */
_Static_assert(sizeof(ad_load_def) == 104, "ad_load_def changed: sort the new field below");
_Static_assert(sizeof(ad_stop_def) == 56, "ad_stop_def changed: sort the new field below");
_Static_assert(sizeof(ad_scenario_def) == 472, "ad_scenario_def changed: sort the new field below");
#endif
ad_status ad_critical_journal_hash(const ad_critical_def *d, const ad_bed *bed, const ad_probe *probe,
                                   uint64_t *out)
{
    ad_hash s = ad_hash_start("critical-v1");
    /* the prepared state every trial starts from */
    uint64_t bh;
    AD_TRY(ad_bed_state_hash(bed, &bh));
    ad_hash_u64(&s, bh);
    ad_bed_stats bs;
    AD_TRY(ad_bed_stats_get(bed, &bs));
    ad_hash_int(&s, (long long)bs.particles);
    ad_hash_double(&s, bs.time_step_s);
    /* the probe: its parts (a built probe) and the state of every body */
    ad_probe_parts pt;
    if (ad_probe_parts_get(probe, &pt) == AD_OK) {
        ad_hash_int(&s, pt.legs);
        ad_hash_double(&s, pt.total_mass_kg);
        ad_hash_double(&s, pt.anchor_depth_m);
        ad_hash_double(&s, pt.surface_z_m);
        for (int k = 0; k < pt.legs && k < AD_MAX_LEGS; k++) {
            hash_vec(&s, pt.anchor_entry_m[k]);
            hash_vec(&s, pt.anchor_axis[k]);
            hash_vec(&s, pt.leg_direction[k]);
        }
    }
    double mass;
    ad_vec3 com;
    AD_TRY(ad_probe_mass_centre(probe, &mass, &com));
    ad_hash_double(&s, mass);
    hash_vec(&s, com);
    ad_body_state b;
    for (int k = 0; ad_probe_body_state(probe, k, &b) == AD_OK; k++) {
        hash_vec(&s, b.position_m);
        ad_hash_double(&s, b.orientation.w);
        ad_hash_double(&s, b.orientation.x);
        ad_hash_double(&s, b.orientation.y);
        ad_hash_double(&s, b.orientation.z);
        hash_vec(&s, b.velocity_m_s);
        hash_vec(&s, b.angular_velocity_rad_s);
    }
    /* the trial template, but not what the key gives (load size, direction, profile) nor
       what does not change results (threads, snapshots, progress) */
    const ad_scenario_def *t = &d->trial;
    ad_hash_double(&s, t->load.start_s);
    ad_hash_double(&s, t->load.rise_s);
    const ad_stop_def *sp = &t->stop;
    ad_hash_double(&s, sp->max_time_s);
    ad_hash_double(&s, sp->fail_displacement_m);
    ad_hash_int(&s, sp->fail_anchors_out);
    ad_hash_double(&s, sp->anchor_out_fraction);
    ad_hash_double(&s, sp->stable_speed_m_s);
    ad_hash_double(&s, sp->stable_hold_s);
    ad_hash_double(&s, sp->stable_after_s);
    hash_vec(&s, t->gravity_m_s2);
    ad_hash_double(&s, t->sample_interval_s);
    /* the rope (a study may search the rope's pull), the probe's own gravity and the air
       bearings (the rig's trials) */
    ad_hash_double(&s, t->load.rope_stiffness_N_m);
    ad_hash_double(&s, t->load.rope_speed_m_s);
    hash_vec(&s, t->load.rope_attach_m);
    ad_hash_double(&s, t->load.rope_slack_m);
    ad_hash_int(&s, t->probe_gravity_own);
    hash_vec(&s, t->probe_gravity_m_s2);
    ad_hash_double(&s, t->bearing_coulomb);
    ad_hash_double(&s, t->bearing_viscous_N_s_m);
    ad_hash_double(&s, t->bearing_regularisation_m_s);
    hash_vec(&s, t->bearing_normal);
    /* a callback at the end of each trial (on_end) may change its status: whether one is set
       is hashed; what it does is the caller's to keep the same between runs */
    ad_hash_int(&s, t->on_end != NULL);
    *out = s.h;
    return AD_OK;
}

typedef struct trial_ctx {
    const ad_critical_def *def;
    const ad_bed *bed;
    const ad_probe *probe;
    double h, v;
    ad_journal *journal;
    runner run;
    ad_critical_result *out;
    ad_status err;
} trial_ctx;

static void key_of(char *key, size_t len, const char *kind, double h, double v, const char *extra_name,
                   double extra, const char *extra2_name, double extra2)
{
    char hs[40], vs[40], es[40], e2[40];
    ad_journal_fmt(hs, sizeof hs, h);
    ad_journal_fmt(vs, sizeof vs, v);
    ad_journal_fmt(es, sizeof es, extra);
    ad_journal_fmt(e2, sizeof e2, extra2);
    if (extra2_name)
        snprintf(key, len, "%s h=%s v=%s %s=%s %s=%s", kind, hs, vs, extra_name, es, extra2_name, e2);
    else
        snprintf(key, len, "%s h=%s v=%s %s=%s", kind, hs, vs, extra_name, es);
}

static int step_trial(double force, void *user)
{
    trial_ctx *c = user;
    ad_scenario_def sd = c->def->trial;
    sd.load.profile = AD_LOAD_STEP;
    sd.load.magnitude_N = force;
    sd.load.horizontal_deg = c->h;
    sd.load.vertical_deg = c->v;
    sd.record_trace = 0;
    ad_scenario_result r;
    char key[256];
    key_of(key, sizeof key, "step", c->h, c->v, "F", force, NULL, 0);
    int ran;
    ad_status st = journaled_run(c->journal, key, &sd, c->bed, c->probe, &c->run, &r, &ran);
    if (st != AD_OK) {
        c->err = st;
        return st;
    }
    if (!ran)
        c->out->journaled++;
    else if (c->def->on_trial)
        c->def->on_trial(force, &r, c->def->on_trial_user);
    const int held = ad_critical_trial_held(c->def, &r);
    /* keep the trials of the largest held and the smallest failing load */
    if (held && force >= c->out->bracket.stable_N)
        c->out->stable = r;
    if (!held && force <= c->out->bracket.failed_N)
        c->out->failed = r;
    return held;
}

int ad_critical_trial_held(const ad_critical_def *d, const ad_scenario_result *r)
{
    if (!d || !r)
        return 0;
    switch (r->outcome) {
    case AD_OUTCOME_STABLE:
    case AD_OUTCOME_TIME_LIMIT: /* at rest when time ran out: held so far */
        return 1;
    case AD_OUTCOME_MOVING:
        return !d->moving_fails;
    default:
        return 0;
    }
}

ad_status ad_critical_force_journaled(const ad_critical_def *d, const ad_bed *bed, const ad_probe *probe,
                                      double h, double v, ad_journal *journal, ad_trial_runner run_fn,
                                      void *run_user, ad_critical_result *out)
{
    const runner run = {run_fn, run_user};
    if (!d || !out || (!run_fn && (!bed || !probe)))
        return ad_fail(NULL, AD_ERR_NULL, "ad_critical_force: NULL argument");
    if (!(d->resolution_N > 0))
        return ad_fail(NULL, AD_ERR_INVALID, "critical force: resolution_N = %g; must be > 0",
                       d->resolution_N);
    if (d->ramp_estimate && !(d->ramp_rate_N_s > 0))
        return ad_fail(NULL, AD_ERR_INVALID, "critical force: ramp_rate_N_s = %g; must be > 0",
                       d->ramp_rate_N_s);
    if (d->ramp_estimate && !(d->step_amplification >= 1 && d->step_amplification <= 10))
        return ad_fail(NULL, AD_ERR_INVALID, "critical force: step_amplification = %g; must be in "
                       "[1, 10] (2: the step response of an elastic system)", d->step_amplification);
    memset(out, 0, sizeof *out);
    out->horizontal_deg = h;
    out->vertical_deg = v;
    out->ramp_estimate_N = NAN;
    out->bracket.failed_N = INFINITY;
    double initial = d->initial_N;
    if (d->ramp_estimate) {
        ad_scenario_def sd = d->trial;
        sd.load.profile = AD_LOAD_RAMP;
        sd.load.rate_N_s = d->ramp_rate_N_s;
        sd.load.magnitude_N = 0.0;
        sd.load.horizontal_deg = h;
        sd.load.vertical_deg = v;
        sd.record_trace = 0;
        /* long enough to reach max_N, but no longer than the trial template allows × 4 */
        sd.stop.max_time_s = fmin(d->max_N / d->ramp_rate_N_s, 4.0 * d->trial.stop.max_time_s);
        ad_scenario_result r;
        char key[256];
        key_of(key, sizeof key, "ramp", h, v, "rate", d->ramp_rate_N_s, "tmax", sd.stop.max_time_s);
        int ran;
        AD_TRY(journaled_run(journal, key, &sd, bed, probe, &run, &r, &ran));
        if (!ran)
            out->journaled++;
        else if (d->on_trial)
            d->on_trial(NAN, &r, d->on_trial_user);
        if (r.outcome == AD_OUTCOME_FAILED)
            out->ramp_estimate_N = ad_load_magnitude_at(&sd.load, r.failure_time_s);
        if (initial <= 0 && isfinite(out->ramp_estimate_N))
            initial = out->ramp_estimate_N / d->step_amplification;
    }
    if (initial <= 0)
        initial = 5 * d->resolution_N;
    trial_ctx c = {d, bed, probe, h, v, journal, run, out, AD_OK};
    ad_status st = ad_bracket_search(step_trial, &c, initial, d->resolution_N, d->max_N, &out->bracket);
    if (c.err != AD_OK)
        return c.err;
    return st;
}

ad_status ad_critical_force(const ad_critical_def *d, const ad_bed *bed, const ad_probe *probe,
                            double h, double v, ad_critical_result *out)
{
    if (!d || !bed || !probe || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_critical_force: NULL argument");
    if (!d->journal_path)
        return ad_critical_force_journaled(d, bed, probe, h, v, NULL, NULL, NULL, out);
    uint64_t hash;
    AD_TRY(ad_critical_journal_hash(d, bed, probe, &hash));
    ad_journal *j;
    AD_TRY(ad_journal_open(d->journal_path, "critical", hash, &j));
    ad_status st = ad_critical_force_journaled(d, bed, probe, h, v, j, NULL, NULL, out);
    ad_journal_close(j);
    return st;
}

const char *ad_pullout_sequence(const ad_scenario_result *r, int legs, double window)
{
    if (!r || r->anchors_out == 0)
        return "none";
    double t[AD_MAX_LEGS];
    int n = 0;
    for (int i = 0; i < r->anchors_out && i < AD_MAX_LEGS; i++)
        t[n++] = r->anchor_out_time_s[r->pullout_order[i]];
    if (legs == 2 || n < 3) {
        if (n < legs)
            return n == 1 ? "one" : "partial";
        return t[1] - t[0] <= window ? "together" : "one-by-one";
    }
    const int first_two = t[1] - t[0] <= window, last_two = t[2] - t[1] <= window;
    if (first_two && last_two)
        return "all-together";
    if (first_two)
        return "two-then-one";
    if (last_two)
        return "one-then-two";
    return "one-by-one";
}
