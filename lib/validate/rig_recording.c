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
    return (ad_sensor_def){.gain = 1.0, .offset_N = 0.0, .delay_s = 0.0, .noise_sd_N = 0.2,
                           .sample_rate_Hz = 5000.0, .seed = 1};
}

ad_status ad_rig_record_synthetic(const ad_rig_def *lab, const ad_sensor_def *sn, const char *note,
                                  ad_recording **out)
{
    if (!lab || !sn || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_rig_record_synthetic: NULL argument");
    *out = NULL;
    if (!(sn->gain > 0) || !isfinite(sn->gain) || !isfinite(sn->offset_N) || !(sn->delay_s >= 0) ||
        !isfinite(sn->delay_s) || !(sn->noise_sd_N >= 0) || !isfinite(sn->noise_sd_N) ||
        !(sn->sample_rate_Hz > 0) || !isfinite(sn->sample_rate_Hz))
        return ad_fail(NULL, AD_ERR_INVALID,
                       "sensor: gain = %g (> 0), offset_N = %g (finite), delay_s = %g (>= 0), "
                       "noise_sd_N = %g (>= 0), sample_rate_Hz = %g (> 0)",
                       sn->gain, sn->offset_N, sn->delay_s, sn->noise_sd_N, sn->sample_rate_Hz);
    ad_bed *bed;
    ad_probe *probe;
    AD_TRY(ad_rig_prepare(lab, &bed, &probe, NULL));
    ad_rig_pull pull;
    ad_status st = ad_rig_pull_run(lab, bed, probe, NULL, &pull);
    ad_probe_destroy(probe);
    ad_bed_destroy(bed);
    if (st != AD_OK)
        return st;
    ad_recording *sim = NULL, *r = NULL;
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    if (!rng) {
        ad_rig_pull_free(&pull);
        return ad_fail(NULL, AD_ERR_NOMEM, "sensor: no memory for the random generator");
    }
    gsl_rng_set(rng, sn->seed);
    st = ad_rig_pull_recording(lab, &pull, "synthetic", &sim);
    ad_rig_pull_free(&pull);
    static const char *const cols[] = {"time_s", "force_N", "displacement_m"};
    if (st == AD_OK)
        st = ad_recording_create(cols, 3, &r);
    if (st == AD_OK) {
        char src[512];
        snprintf(src, sizeof src,
                 "synthetic: libanchordem rig simulation (%s scale) read through a sensor model, "
                 "not laboratory data", ad_scale_name(lab->scale));
        st = set_conditions(r, lab, src);
    }
    if (st == AD_OK)
        st = ad_recording_set_meta_double(r, "sample_rate_Hz", sn->sample_rate_Hz);
    if (st == AD_OK) {
        char s[256];
        snprintf(s, sizeof s, "gain %.6g, offset %.6g N, delay %.6g s, noise sd %.6g N, seed %lu",
                 sn->gain, sn->offset_N, sn->delay_s, sn->noise_sd_N, sn->seed);
        st = ad_recording_set_meta(r, "sensor", s);
    }
    if (st == AD_OK && note && *note)
        st = ad_recording_set_meta(r, "note", note);
    if (st == AD_OK) {
        const size_t n = ad_recording_row_count(sim);
        const double *t = ad_recording_column_named(sim, "time_s");
        const double *f = ad_recording_column_named(sim, "force_N");
        const double *x = ad_recording_column_named(sim, "displacement_m");
        const double dt = 1.0 / sn->sample_rate_Hz, t_end = t[n - 1];
        size_t j = 0;
        for (long k = 0; st == AD_OK; k++) {
            const double tk = k * dt;
            if (tk > t_end)
                break;
            /* the sensor reads the tension delay_s late: F(t − delay), 0 before the start */
            const double ts = tk - sn->delay_s;
            double fv = 0.0, xv = 0.0;
            if (ts >= 0) {
                while (j + 1 < n && t[j + 1] < ts)
                    j++;
                const double w = j + 1 < n ? (ts - t[j]) / (t[j + 1] - t[j]) : 0.0;
                fv = f[j] + w * ((j + 1 < n ? f[j + 1] : f[j]) - f[j]);
                xv = x[j] + w * ((j + 1 < n ? x[j + 1] : x[j]) - x[j]);
            }
            const double row[3] = {tk, sn->gain * fv + sn->offset_N + gsl_ran_gaussian(rng, sn->noise_sd_N), xv};
            st = ad_recording_append(r, row);
        }
    }
    gsl_rng_free(rng);
    ad_recording_destroy(sim);
    if (st != AD_OK) {
        ad_recording_destroy(r);
        return st;
    }
    *out = r;
    return AD_OK;
}
