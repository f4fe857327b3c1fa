/* A rope pull-out on the rig and the step-force bracket along the rope (docs/validation.md). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_fit.h>

#include "anchordem/bond.h"
#include "anchordem/record.h"
#include "anchordem/validate.h"
#include "common/error.h"

typedef struct end_ctx {
    const ad_rig_def *def;
    double t0, surface_z;
    const char *broken_csv;
    ad_failure_surface *surface;
} end_ctx;

static ad_status write_broken(const ad_bed *bed, double since, const char *path)
{
    static const char *cols[] = {"time_s", "x_m", "y_m", "z_m", "mode"};
    const ad_broken_bond *log;
    size_t n;
    AD_TRY(ad_bed_broken_bonds(bed, &log, &n));
    ad_csv *c;
    AD_TRY(ad_csv_create(path, cols, 5, &c));
    ad_status st = ad_csv_meta(c, "source", "libanchordem broken-bond log of a rig test");
    if (st == AD_OK)
        st = ad_csv_meta(c, "mode", "1 tension/bending, 2 shear/twist");
    for (size_t i = 0; i < n && st == AD_OK; i++) {
        if (!(log[i].time_s > since))
            continue;
        const double row[5] = {log[i].time_s - since, log[i].position_m.x, log[i].position_m.y,
                               log[i].position_m.z, (double)log[i].mode};
        st = ad_csv_row(c, row);
    }
    const ad_status sc = ad_csv_close(c);
    return st != AD_OK ? st : sc;
}

static ad_status on_end(const ad_bed *bed, const ad_probe *probe, const ad_scenario_result *r,
                        void *user)
{
    (void)probe;
    (void)r;
    end_ctx *c = user;
    const ad_radius_dist *fd = &c->def->bed.fine;
    const double rf = fd->radius_m > 0 ? fd->radius_m : fd->max_m;
    AD_TRY(ad_failure_surface_measure(bed, c->t0, c->surface_z, rf, 0, 0, c->surface));
    if (c->broken_csv)
        AD_TRY(write_broken(bed, c->t0, c->broken_csv));
    return AD_OK;
}

void ad_rig_pull_free(ad_rig_pull *p)
{
    if (!p)
        return;
    ad_trace_destroy(p->result.trace);
    p->result.trace = NULL;
}

/* Slope of tension against displacement over the loading part between 10 % and 50 % of the
 * peak, before the peak (least squares); NaN with fewer than 3 samples. */
static double initial_stiffness(const ad_trace *tr, size_t peak_row, double peak)
{
    const int cf = ad_trace_column(tr, "rope_tension_N"), cd = ad_trace_column(tr, "displacement_z_m");
    double *x = malloc((peak_row + 1) * sizeof *x), *y = malloc((peak_row + 1) * sizeof *y);
    double k = NAN;
    if (x && y) {
        size_t n = 0;
        for (size_t i = 0; i <= peak_row; i++) {
            const double f = ad_trace_value(tr, i, cf);
            if (f >= 0.1 * peak && f <= 0.5 * peak) {
                x[n] = ad_trace_value(tr, i, cd);
                y[n++] = f;
            }
        }
        double c0, c1, cov00, cov01, cov11, ss;
        if (n >= 3 && gsl_fit_linear(x, 1, y, 1, n, &c0, &c1, &cov00, &cov01, &cov11, &ss) == 0)
            k = c1;
    }
    free(x);
    free(y);
    return k;
}

ad_status ad_rig_pull_run(const ad_rig_def *d, const ad_bed *bed, const ad_probe *probe,
                          const char *broken_csv, ad_rig_pull *out)
{
    if (!d || !bed || !probe || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_rig_pull_run: NULL argument");
    memset(out, 0, sizeof *out);
    ad_probe_parts pt;
    AD_TRY(ad_probe_parts_get(probe, &pt));
    ad_scenario_def s = ad_rig_scenario(d);
    s.load.profile = AD_LOAD_ROPE;
    s.load.rope_stiffness_N_m = d->rope_stiffness_N_m;
    s.load.rope_speed_m_s = d->rope_speed_m_s;
    s.load.rope_slack_m = d->rope_slack_m;
    s.record_trace = 1;
    end_ctx ec = {d, ad_bed_time(bed), pt.surface_z_m, broken_csv, &out->surface};
    s.on_end = on_end;
    s.on_end_user = &ec;
    AD_TRY(ad_scenario_run(&s, bed, probe, &out->result));
    const ad_trace *tr = out->result.trace;
    const int cf = ad_trace_column(tr, "rope_tension_N"), cd = ad_trace_column(tr, "displacement_z_m");
    size_t peak_row = 0;
    out->peak_N = 0.0;
    for (size_t i = 0; i < ad_trace_rows(tr); i++)
        if (ad_trace_value(tr, i, cf) > out->peak_N) {
            out->peak_N = ad_trace_value(tr, i, cf);
            peak_row = i;
        }
    out->peak_time_s = ad_trace_value(tr, peak_row, ad_trace_column(tr, "time_s"));
    out->displacement_at_peak_m = ad_trace_value(tr, peak_row, cd);
    out->initial_stiffness_N_m = initial_stiffness(tr, peak_row, out->peak_N);
    double mass;
    ad_vec3 com;
    AD_TRY(ad_probe_mass_centre(probe, &mass, &com));
    out->inertial_swing_N = d->rope_speed_m_s * sqrt(d->rope_stiffness_N_m * mass);
    out->probe_mass_kg = mass;
    return AD_OK;
}

ad_status ad_rig_bracket(const ad_rig_def *d, const ad_bed *bed, const ad_probe *probe,
                         ad_critical_result *out)
{
    if (!d || !bed || !probe || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_rig_bracket: NULL argument");
    ad_critical_def c = d->critical;
    c.trial = ad_rig_step_scenario(d, 0.0); /* the search sets the magnitude */
    return ad_critical_force(&c, bed, probe, 0.0, 0.0, out);
}

ad_scenario_def ad_rig_step_scenario(const ad_rig_def *d, double magnitude_N)
{
    ad_scenario_def s = ad_rig_scenario(d);
    s.load.profile = AD_LOAD_STEP;
    s.load.magnitude_N = magnitude_N;
    s.load.horizontal_deg = 0.0;
    s.load.vertical_deg = 0.0;
    /* the rig is stiff (the 1 kg body on its drill connections rings at ~15 ms, about
       critically damped): a held load is judged over milliseconds, not the study's 0.1 s */
    s.stop.stable_after_s = d->hold_after_s;
    s.stop.stable_hold_s = d->hold_s;
    s.stop.stable_speed_m_s = 1e-3;
    /* a sudden step on this stiff rig overshoots to twice its value and starts the rods
       sliding: at demo scale, 10 mm, a sudden 40 N fails where the rope's quasi-static pull
       peaks at 126 N; risen over 20 ms, 60 N holds (0 bonds broken) and 100 N fails */
    s.load.rise_s = d->step_rise_s;
    s.stop.max_time_s += d->step_rise_s;
    return s;
}
