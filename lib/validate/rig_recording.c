/* A rig test as a recording, and synthetic recordings read through a sensor model
 * (docs/validation.md). */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>

#include "anchordem/validate.h"
#include "common/error.h"

static ad_status set_conditions(ad_recording *r, const ad_rig_def *d, const char *source)
{
    AD_TRY(ad_recording_set_meta(r, "source", source));
    AD_TRY(ad_recording_set_meta_double(r, "depth_m", d->probe.anchor_depth_m));
    AD_TRY(ad_recording_set_meta_double(r, "inclination_deg", d->probe.anchor_inclination_deg));
    AD_TRY(ad_recording_set_meta_double(r, "anchor_diameter_m", d->probe.anchor_diameter_m));
    AD_TRY(ad_recording_set_meta_double(r, "rope_stiffness_N_m", d->rope_stiffness_N_m));
    AD_TRY(ad_recording_set_meta_double(r, "rope_speed_m_s", d->rope_speed_m_s));
    AD_TRY(ad_recording_set_meta_double(r, "rope_slack_m", d->rope_slack_m));
    AD_TRY(ad_recording_set_meta_double(r, "platform_gravity_m_s2", d->platform_gravity_m_s2));
    char seed[32];
    snprintf(seed, sizeof seed, "%lu", d->bed.seed);
    AD_TRY(ad_recording_set_meta(r, "packing_seed", seed));
    return ad_recording_set_meta(r, "scale", ad_scale_name(d->scale));
}

static const char *const columns[] = {"time_s", "force_N", "displacement_m", "anchor1_force_N",
                                      "anchor2_force_N"};

ad_status ad_rig_pull_recording(const ad_rig_def *d, const ad_rig_pull *pull, const char *source,
                                ad_recording **out)
{
    if (!d || !pull || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_rig_pull_recording: NULL argument");
    *out = NULL;
    const ad_trace *tr = pull->result.trace;
    if (!tr || ad_trace_rows(tr) == 0)
        return ad_fail(NULL, AD_ERR_STATE, "rig recording: the pull has no trace");
    const int ct = ad_trace_column(tr, "time_s"), cf = ad_trace_column(tr, "rope_tension_N");
    const int cz = ad_trace_column(tr, "displacement_z_m");
    int ca[2][3];
    for (int k = 0; k < 2; k++)
        for (int c = 0; c < 3; c++) {
            char name[32];
            snprintf(name, sizeof name, "anchor%d_%c_N", k + 1, "xyz"[c]);
            ca[k][c] = ad_trace_column(tr, name);
        }
    ad_recording *r;
    AD_TRY(ad_recording_create(columns, 5, &r));
    ad_status st = set_conditions(r, d, source ? source : "libanchordem rig simulation");
    if (st == AD_OK)
        st = ad_recording_set_meta_double(r, "sample_rate_Hz", d->sample_rate_Hz);
    if (st == AD_OK)
        st = ad_recording_set_meta_double(r, "probe_mass_kg", pull->probe_mass_kg);
    /* the trace starts one sample in; a recording starts at rest at t = 0 */
    const double zero[5] = {0, 0, 0, 0, 0};
    if (st == AD_OK && ad_trace_value(tr, 0, ct) > 0)
        st = ad_recording_append(r, zero);
    for (size_t i = 0; i < ad_trace_rows(tr) && st == AD_OK; i++) {
        double row[5] = {ad_trace_value(tr, i, ct), ad_trace_value(tr, i, cf), ad_trace_value(tr, i, cz), 0, 0};
        for (int k = 0; k < 2; k++) {
            const double x = ad_trace_value(tr, i, ca[k][0]), y = ad_trace_value(tr, i, ca[k][1]),
                         z = ad_trace_value(tr, i, ca[k][2]);
            row[3 + k] = sqrt(x * x + y * y + z * z);
        }
        st = ad_recording_append(r, row);
    }
    if (st != AD_OK) {
        ad_recording_destroy(r);
        return st;
    }
    *out = r;
    return AD_OK;
}

ad_sensor_def ad_sensor_def_default(void)
{
    return (ad_sensor_def){.gain = 1.0, .noise_sd_N = 0.2, .sample_rate_Hz = 5000.0, .seed = 1};
}

static ad_status check_sensor(const ad_sensor_def *sn)
{
    if (!(sn->gain > 0) || !isfinite(sn->gain) || !isfinite(sn->offset_N) || !(sn->delay_s >= 0) ||
        !isfinite(sn->delay_s) || !(sn->noise_sd_N >= 0) || !isfinite(sn->noise_sd_N) ||
        !(sn->sample_rate_Hz > 0) || !isfinite(sn->sample_rate_Hz))
        return ad_fail(NULL, AD_ERR_INVALID,
                       "sensor: gain = %g (> 0), offset_N = %g (finite), delay_s = %g (>= 0), "
                       "noise_sd_N = %g (>= 0), sample_rate_Hz = %g (> 0)",
                       sn->gain, sn->offset_N, sn->delay_s, sn->noise_sd_N, sn->sample_rate_Hz);
    if (!(sn->noise_ar1 >= 0 && sn->noise_ar1 < 1))
        return ad_fail(NULL, AD_ERR_INVALID, "sensor: noise_ar1 = %g; must be in [0, 1)", sn->noise_ar1);
    if (!(sn->clip_N >= 0) || !isfinite(sn->clip_N))
        return ad_fail(NULL, AD_ERR_INVALID, "sensor: clip_N = %g; must be >= 0 (0: none)", sn->clip_N);
    if (!(sn->stick_slip_N >= 0) || !isfinite(sn->stick_slip_N) ||
        (sn->stick_slip_N > 0 && !(sn->stick_slip_period_s > 0 && isfinite(sn->stick_slip_period_s))))
        return ad_fail(NULL, AD_ERR_INVALID, "sensor: stick_slip_N = %g (>= 0), stick_slip_period_s = %g "
                       "(> 0 when the amplitude is)", sn->stick_slip_N, sn->stick_slip_period_s);
    if (!(sn->creep_fraction >= 0 && sn->creep_fraction < 1) ||
        (sn->creep_fraction > 0 && !(sn->creep_time_s > 0 && isfinite(sn->creep_time_s))))
        return ad_fail(NULL, AD_ERR_INVALID, "sensor: creep_fraction = %g ([0, 1)), creep_time_s = %g "
                       "(> 0 when the fraction is)", sn->creep_fraction, sn->creep_time_s);
    return AD_OK;
}

/* value of column y at time ts by linear interpolation (j: the search position, advanced);
   0 before the first row */
static double at_time(const double *t, const double *y, size_t n, double ts, size_t *j)
{
    if (ts < t[0])
        return 0.0;
    while (*j + 1 < n && t[*j + 1] < ts)
        (*j)++;
    const size_t a = *j, b = a + 1 < n ? a + 1 : a;
    const double w = b > a ? fmin(1.0, (ts - t[a]) / (t[b] - t[a])) : 0.0;
    return y[a] + w * (y[b] - y[a]);
}

ad_status ad_sensor_apply(const ad_sensor_def *sn, const ad_recording *sim, ad_recording **out)
{
    if (!sn || !sim || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_sensor_apply: NULL argument");
    *out = NULL;
    AD_TRY(check_sensor(sn));
    const char *bad = sn->noise_sd_N != 0 ? "noise_sd_N" : sn->clip_N != 0 ? "clip_N"
                      : sn->stick_slip_N != 0 ? "stick_slip_N" : sn->creep_fraction != 0 ? "creep_fraction" : NULL;
    if (bad)
        return ad_fail(NULL, AD_ERR_INVALID, "ad_sensor_apply: %s must be 0 (a model curve has no noise and no "
                       "disturbance outside the catalogue)", bad);
    const size_t n = ad_recording_row_count(sim);
    const double *t = ad_recording_column_named(sim, "time_s"), *f = ad_recording_column_named(sim, "force_N");
    if (!t || !f || n < 1)
        return ad_fail(NULL, AD_ERR_INVALID, "ad_sensor_apply: the simulated recording has no %s",
                       !t ? "column time_s" : !f ? "column force_N" : "rows");
    const int nc = ad_recording_column_count(sim);
    ad_recording *r;
    AD_TRY(ad_recording_create_like(sim, &r));
    ad_status st = AD_OK;
    const int fc = ad_recording_column_index(sim, "force_N");
    double row[AD_RECORDING_MAX_COLUMNS];
    size_t j = 0;
    for (size_t i = 0; i < n && st == AD_OK; i++) {
        for (int c = 0; c < nc; c++)
            row[c] = ad_recording_column(sim, c)[i];
        row[fc] = sn->gain * at_time(t, f, n, t[i] - sn->delay_s, &j) + sn->offset_N;
        st = ad_recording_append(r, row);
    }
    if (st != AD_OK) {
        ad_recording_destroy(r);
        return st;
    }
    *out = r;
    return AD_OK;
}

ad_status ad_sensor_read(const ad_sensor_def *sn, const ad_recording *sim, const char *note,
                         ad_recording **out)
{
    if (!sn || !sim || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_sensor_read: NULL argument");
    *out = NULL;
    AD_TRY(check_sensor(sn));
    const size_t n = ad_recording_row_count(sim);
    const double *t = ad_recording_column_named(sim, "time_s");
    const double *src[4] = {ad_recording_column_named(sim, "force_N"),
                            ad_recording_column_named(sim, "displacement_m"),
                            ad_recording_column_named(sim, "anchor1_force_N"),
                            ad_recording_column_named(sim, "anchor2_force_N")};
    const int nc = sn->anchor_channels ? 5 : 3;
    for (int c = 0; c < nc - 1; c++)
        if (!t || !src[c])
            return ad_fail(NULL, AD_ERR_INVALID, "sensor: the simulated recording has no column %s",
                           !t ? "time_s" : columns[c + 1]);
    ad_recording *r;
    AD_TRY(ad_recording_create(columns, nc, &r));
    ad_status st = AD_OK;
    for (int i = 0; i < ad_recording_meta_count(sim) && st == AD_OK; i++)
        st = ad_recording_set_meta(r, ad_recording_meta_key(sim, i), ad_recording_meta_value(sim, i));
    if (st == AD_OK)
        st = ad_recording_set_meta_double(r, "sample_rate_Hz", sn->sample_rate_Hz);
    if (st == AD_OK) {
        char s[384];
        snprintf(s, sizeof s, "gain %.6g, offset %.6g N, delay %.6g s, noise sd %.6g N (AR(1) %.3g), seed %lu%s",
                 sn->gain, sn->offset_N, sn->delay_s, sn->noise_sd_N, sn->noise_ar1, sn->seed,
                 sn->clip_N > 0 || sn->stick_slip_N > 0 || sn->creep_fraction > 0
                     ? "; with disturbances outside the simulator (clip, stick-slip or creep)" : "");
        st = ad_recording_set_meta(r, "sensor", s);
    }
    if (st == AD_OK && note && *note)
        st = ad_recording_set_meta(r, "note", note);
    gsl_rng *rng = st == AD_OK ? gsl_rng_alloc(gsl_rng_mt19937) : NULL;
    if (st == AD_OK && !rng)
        st = ad_fail(NULL, AD_ERR_NOMEM, "sensor: no memory for the random generator");
    if (rng)
        gsl_rng_set(rng, sn->seed);
    /* AR(1) noise e_k = ρ e_{k−1} + sqrt(1 − ρ²) σ w_k keeps the marginal sd at σ */
    const double rho = sn->noise_ar1, innov = sqrt(1 - rho * rho) * sn->noise_sd_N;
    double noise[3] = {0, 0, 0}, peak = 0.0, creep = 0.0, loaded_since = -1.0;
    for (size_t i = 0; i < n; i++)
        peak = fmax(peak, src[0][i]);
    size_t j[4] = {0, 0, 0, 0};
    const double dt = 1.0 / sn->sample_rate_Hz, t_end = t[n - 1];
    for (long k = 0; st == AD_OK; k++) {
        const double tk = k * dt;
        if (tk > t_end)
            break;
        /* the force sensor reads the rope tension delay_s late: F(t − delay), 0 before the
           start; the anchor gauges are read on time */
        double row[5] = {tk, 0, at_time(t, src[1], n, tk, &j[1]), 0, 0};
        for (int c = 0; c < nc - 2; c++) {
            const int sc = c == 0 ? 0 : c + 1;
            const double ts = c == 0 ? tk - sn->delay_s : tk;
            const double f = ts >= t[0] ? at_time(t, src[sc], n, ts, &j[sc]) : 0.0;
            noise[c] = k == 0 ? gsl_ran_gaussian(rng, sn->noise_sd_N)
                              : rho * noise[c] + gsl_ran_gaussian(rng, innov);
            row[c == 0 ? 1 : c + 2] = f;
        }
        /* disturbances of the rope channel outside every simulator option */
        double f = row[1];
        if (f > 0.05 * peak && loaded_since < 0)
            loaded_since = tk;
        if (sn->creep_fraction > 0) {
            /* d(creep)/dt = (fraction·F − creep)/τ, first order, explicit at the sample step */
            creep += dt / sn->creep_time_s * (sn->creep_fraction * f - creep);
            f -= creep;
        }
        if (sn->stick_slip_N > 0 && loaded_since >= 0) {
            const double ph = fmod(tk - loaded_since, sn->stick_slip_period_s) / sn->stick_slip_period_s;
            f += sn->stick_slip_N * (ph - 0.5);
        }
        row[1] = sn->gain * f + sn->offset_N + noise[0];
        for (int c = 1; c < nc - 2; c++)
            row[c + 2] += noise[c];
        for (int c = 1; c < nc; c++)
            if (c != 2 && sn->clip_N > 0)
                row[c] = fmax(-sn->clip_N, fmin(sn->clip_N, row[c]));
        st = ad_recording_append(r, row);
    }
    gsl_rng_free(rng);
    if (st != AD_OK) {
        ad_recording_destroy(r);
        return st;
    }
    *out = r;
    return AD_OK;
}

ad_status ad_rig_simulate(const ad_rig_def *def, const char *source, ad_recording **out,
                          ad_rig_pull *pull_out)
{
    if (!def || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_rig_simulate: NULL argument");
    *out = NULL;
    ad_bed *bed;
    ad_probe *probe;
    AD_TRY(ad_rig_prepare(def, &bed, &probe, NULL));
    ad_rig_pull pull;
    ad_status st = ad_rig_pull_run(def, bed, probe, NULL, &pull);
    ad_probe_destroy(probe);
    ad_bed_destroy(bed);
    if (st != AD_OK)
        return st;
    st = ad_rig_pull_recording(def, &pull, source, out);
    ad_rig_pull_free(&pull);
    if (pull_out) {
        *pull_out = pull;
        pull_out->result.trace = NULL;
    }
    return st;
}

ad_status ad_rig_record_synthetic(const ad_rig_def *lab, const ad_sensor_def *sn, const char *note,
                                  ad_recording **out)
{
    if (!lab || !sn || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_rig_record_synthetic: NULL argument");
    *out = NULL;
    AD_TRY(check_sensor(sn));
    char src[512];
    snprintf(src, sizeof src,
             "synthetic: libanchordem rig simulation (%s scale) read through a sensor model, "
             "not laboratory data", ad_scale_name(lab->scale));
    ad_recording *sim;
    AD_TRY(ad_rig_simulate(lab, src, &sim, NULL));
    const ad_status st = ad_sensor_read(sn, sim, note, out);
    ad_recording_destroy(sim);
    return st;
}
