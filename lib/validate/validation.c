/* Validation of one recorded rig test: simulate the recorded condition, compare the rope
 * curve, bracket the critical force, measure the failure surface (docs/validation.md). */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "anchordem/validate.h"
#include "common/error.h"

static double column_max(const ad_recording *r, const char *name)
{
    const double *v = ad_recording_column_named(r, name);
    double m = -INFINITY;
    for (size_t i = 0; v && i < ad_recording_row_count(r); i++)
        m = fmax(m, v[i]);
    return m;
}

static void join(char *buf, size_t n, const char *dir, const char *tag, const char *suffix)
{
    snprintf(buf, n, "%s/%s%s", dir, tag, suffix);
}

ad_status ad_rig_validate(const ad_rig_def *d, const ad_recording *rec, const char *name,
                          const char *out_dir, const char *tag, ad_rig_validation *out)
{
    if (!d || !rec || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_rig_validate: NULL argument");
    memset(out, 0, sizeof *out);
    snprintf(out->name, sizeof out->name, "%s", name ? name : "recording");
    if (!tag)
        tag = "test";
    if (ad_recording_column_index(rec, "force_N") < 0)
        return ad_fail(NULL, AD_ERR_INVALID, "validate: recording '%s' has no force_N column", out->name);
    out->recorded_N = column_max(rec, "force_N");
    if (!(out->recorded_N > 0))
        return ad_fail(NULL, AD_ERR_INVALID, "validate: recording '%s': peak force %g N; must be > 0",
                       out->name, out->recorded_N);
    out->depth_m = d->probe.anchor_depth_m;
    ad_bed *bed;
    ad_probe *probe;
    ad_insert_report rep;
    AD_TRY(ad_rig_prepare(d, &bed, &probe, &rep));
    out->particles = rep.particles;
    out->bonds = rep.bonds;
    char path[1024] = "";
    if (out_dir)
        join(path, sizeof path, out_dir, tag, "_broken.csv");
    ad_rig_pull pull;
    ad_status st = ad_rig_pull_run(d, bed, probe, out_dir ? path : NULL, &pull);
    if (st != AD_OK)
        goto done_bed;
    out->rope_peak_N = pull.peak_N;
    out->inertial_swing_N = pull.inertial_swing_N;
    out->surface = pull.surface;
    /* the step-force bracket, started from the rope's peak (the ramp run is not needed) */
    ad_rig_def db = *d;
    db.critical.ramp_estimate = 0;
    db.critical.initial_N = fmax(db.critical.resolution_N, pull.peak_N);
    ad_critical_result cr;
    if ((st = ad_rig_bracket(&db, bed, probe, &cr)) != AD_OK)
        goto done_pull;
    out->bracket = cr.bracket;
    const double mid = isfinite(cr.bracket.failed_N) ? 0.5 * (cr.bracket.stable_N + cr.bracket.failed_N)
                                                     : cr.bracket.stable_N;
    out->error_pct = 100.0 * (mid - out->recorded_N) / out->recorded_N;
    out->inside = out->recorded_N >= cr.bracket.stable_N && out->recorded_N <= cr.bracket.failed_N;
    ad_recording *sim = NULL, *residual = NULL;
    if ((st = ad_rig_pull_recording(d, &pull, "libanchordem rig simulation", &sim)) != AD_OK)
        goto done_pull;
    ad_compare_def cd = ad_compare_def_default();
    cd.channel = "force_N";
    st = ad_compare_curves(sim, rec, &cd, &out->compare, &residual);
    if (st == AD_ERR_INVALID) {
        /* a fast rise leaves too few samples between 10 % and 50 % of the peak: fit the
           stiffness over 0–90 % instead (still a comparison of like with like) */
        cd.stiffness_lo_fraction = 0.0;
        cd.stiffness_hi_fraction = 0.9;
        st = ad_compare_curves(sim, rec, &cd, &out->compare, &residual);
    }
    if (st == AD_OK && out_dir) {
        join(path, sizeof path, out_dir, tag, "_sim.csv");
        st = ad_recording_write(sim, path);
        if (st == AD_OK) {
            join(path, sizeof path, out_dir, tag, "_rec.csv");
            st = ad_recording_write(rec, path);
        }
        if (st == AD_OK) {
            join(path, sizeof path, out_dir, tag, "_residual.csv");
            st = ad_recording_write(residual, path);
        }
    }
    ad_recording_destroy(residual);
    ad_recording_destroy(sim);
done_pull:
    ad_rig_pull_free(&pull);
done_bed:
    ad_probe_destroy(probe);
    ad_bed_destroy(bed);
    return st;
}
