/* Critical anchoring force for one direction: an optional ramp estimate, then the step-load
 * bracket of ad_bracket_search, each trial a fresh copy of the prepared bed and probe. */
#include <math.h>
#include <string.h>

#include "anchordem/study.h"
#include "common/error.h"

ad_critical_def ad_critical_def_default(void)
{
    ad_critical_def d;
    memset(&d, 0, sizeof d);
    d.trial = ad_scenario_def_default();
    d.resolution_N = 10.0;
    d.max_N = 1e4;
    d.ramp_estimate = 1;
    d.ramp_rate_N_s = 200.0;
    return d;
}

typedef struct trial_ctx {
    const ad_critical_def *def;
    const ad_bed *bed;
    const ad_probe *probe;
    double h, v;
    ad_critical_result *out;
    ad_status err;
} trial_ctx;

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
    ad_status st = ad_scenario_run(&sd, c->bed, c->probe, &r);
    if (st != AD_OK) {
        c->err = st;
        return st;
    }
    if (c->def->on_trial)
        c->def->on_trial(force, &r, c->def->on_trial_user);
    /* a trial that neither failed nor settled within its time has held the load so far */
    const int held = r.outcome != AD_OUTCOME_FAILED;
    /* keep the trials of the largest held and the smallest failing load */
    if (held && force >= c->out->bracket.stable_N)
        c->out->stable = r;
    if (!held && force <= c->out->bracket.failed_N)
        c->out->failed = r;
    return held;
}

ad_status ad_critical_force(const ad_critical_def *d, const ad_bed *bed, const ad_probe *probe,
                            double h, double v, ad_critical_result *out)
{
    if (!d || !bed || !probe || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_critical_force: NULL argument");
    if (!(d->resolution_N > 0))
        return ad_fail(NULL, AD_ERR_INVALID, "critical force: resolution_N = %g; must be > 0",
                       d->resolution_N);
    if (d->ramp_estimate && !(d->ramp_rate_N_s > 0))
        return ad_fail(NULL, AD_ERR_INVALID, "critical force: ramp_rate_N_s = %g; must be > 0",
                       d->ramp_rate_N_s);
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
        AD_TRY(ad_scenario_run(&sd, bed, probe, &r));
        if (d->on_trial)
            d->on_trial(NAN, &r, d->on_trial_user);
        if (r.outcome == AD_OUTCOME_FAILED)
            out->ramp_estimate_N = ad_load_magnitude_at(&sd.load, r.failure_time_s);
        if (initial <= 0 && isfinite(out->ramp_estimate_N))
            initial = out->ramp_estimate_N;
    }
    if (initial <= 0)
        initial = 5 * d->resolution_N;
    trial_ctx c = {d, bed, probe, h, v, out, AD_OK};
    ad_status st = ad_bracket_search(step_trial, &c, initial, d->resolution_N, d->max_N, &out->bracket);
    if (c.err != AD_OK)
        return c.err;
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
