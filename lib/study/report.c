/* The study report: force–time histories at the bracket of (horizontal 0°, vertical 60°),
 * the three-fold symmetry check, the paper's findings one by one, and report.md. */
#include <errno.h>
#include <stdarg.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "anchordem/record.h"
#include "anchordem/study.h"
#include "common/error.h"
#include "common/vec3.h"
#include "study/study_internal.h"

static const ad_region_point *point(const ad_stable_region *r, double h, double v)
{
    return ad_region_point_find(r, h, v);
}

static double mid(const ad_region_point *p) { return ad_region_point_mid(p); }

static void add(ad_study_report *r, const char *name, int ok, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
static void add(ad_study_report *r, const char *name, int ok, const char *fmt, ...)
{
    if (r->n_findings >= AD_MAX_FINDINGS)
        return;
    ad_finding *f = &r->finding[r->n_findings++];
    snprintf(f->name, sizeof f->name, "%s", name);
    f->reproduced = ok;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(f->detail, sizeof f->detail, fmt, ap);
    va_end(ap);
    r->reproduced += ok;
}

static ad_status trial(const ad_anchoring_study_def *d, const ad_bed *bed, const ad_probe *probe,
                       double h, double v, double F, const char *dir, const char *tag,
                       ad_scenario_result *res)
{
    ad_scenario_def sd = d->critical.trial;
    sd.load.profile = AD_LOAD_STEP;
    sd.load.magnitude_N = F;
    sd.load.horizontal_deg = h;
    sd.load.vertical_deg = v;
    sd.record_trace = 1;
    sd.snapshot_dir = dir;
    sd.snapshot_prefix = tag;
    sd.snapshot_events = 1;
    sd.n_snapshots = 3;
    sd.snapshot_times_s[0] = 0.0;
    sd.snapshot_times_s[1] = 0.06;
    sd.snapshot_times_s[2] = 0.2;
    sd.threads = d->threads;
    AD_TRY(ad_scenario_run(&sd, bed, probe, res));
    char path[4096], png[4096], title[256];
    snprintf(path, sizeof path, "%s/%s.csv", dir, tag);
    snprintf(title, sizeof title, "h %g deg, v %g deg, %g N step load", h, v, F);
    AD_TRY(ad_trace_write_csv(res->trace, path, title));
    const ad_trace *t = res->trace;
    const int probe_cols[4] = {ad_trace_column(t, "force_x_N"), ad_trace_column(t, "force_y_N"),
                               ad_trace_column(t, "force_z_N"), ad_trace_column(t, "force_N")};
    snprintf(png, sizeof png, "%s/%s_force.png", dir, tag);
    AD_TRY(ad_plot_csv(path, png, title, 0, probe_cols, 4, NULL));
    int anchor_cols[3 * AD_MAX_LEGS], na = 0;
    char name[64];
    for (int k = 0; k < AD_MAX_LEGS; k++)
        for (int c = 0; c < 3; c++) {
            snprintf(name, sizeof name, "anchor%d_%c_N", k + 1, "xyz"[c]);
            const int col = ad_trace_column(t, name);
            if (col >= 0)
                anchor_cols[na++] = col;
        }
    snprintf(png, sizeof png, "%s/%s_anchors.png", dir, tag);
    AD_TRY(ad_plot_csv(path, png, title, 0, anchor_cols, na, NULL));
    const int motion_cols[2] = {ad_trace_column(t, "speed_m_s"), ad_trace_column(t, "displacement_m")};
    snprintf(png, sizeof png, "%s/%s_motion.png", dir, tag);
    return ad_plot_csv(path, png, title, 0, motion_cols, 2, NULL);
}

/* Peaks of |F| with prominence above frac × load, and the median between the first and last. */
static void peaks(const ad_trace *t, double load, int *n_peaks, double *plateau)
{
    const int c = ad_trace_column(t, "force_N");
    const size_t n = ad_trace_rows(t);
    int np = 0;
    size_t first = 0, last = 0;
    double run_min = INFINITY, cand = -INFINITY;
    size_t cand_i = 0;
    for (size_t i = 0; i < n; i++) {
        const double f = ad_trace_value(t, i, c);
        if (f > cand) {
            cand = f;
            cand_i = i;
        }
        if (cand - f > 0.1 * load && cand - run_min > 0.1 * load) {
            if (np == 0)
                first = cand_i;
            last = cand_i;
            np++;
            run_min = f;
            cand = f;
        }
        run_min = fmin(run_min, f);
    }
    if (cand - run_min > 0.1 * load) { /* a last peak at the end of the record */
        if (np == 0)
            first = cand_i;
        last = cand_i;
        np++;
    }
    *n_peaks = np;
    *plateau = NAN;
    if (np >= 2 && last > first + 2) {
        size_t m = last - first - 1;
        double *v = malloc(m * sizeof *v);
        if (!v)
            return;
        for (size_t i = 0; i < m; i++)
            v[i] = ad_trace_value(t, first + 1 + i, c);
        /* median by partial insertion sort is enough for a few thousand samples */
        for (size_t i = 1; i < m; i++)
            for (size_t j = i; j > 0 && v[j - 1] > v[j]; j--) {
                const double x = v[j];
                v[j] = v[j - 1];
                v[j - 1] = x;
            }
        *plateau = v[m / 2];
        free(v);
    }
}

/* Largest mirror difference of anchors a and b (reflection y → −y about the plane of leg 1
 * and z), relative to the largest anchor force. */
static double mirror_gap(const ad_trace *t, int a, int b)
{
    char n[64];
    int ca[3], cb[3];
    for (int c = 0; c < 3; c++) {
        snprintf(n, sizeof n, "anchor%d_%c_N", a + 1, "xyz"[c]);
        ca[c] = ad_trace_column(t, n);
        snprintf(n, sizeof n, "anchor%d_%c_N", b + 1, "xyz"[c]);
        cb[c] = ad_trace_column(t, n);
    }
    double gap = 0.0, big = 0.0;
    for (size_t i = 0; i < ad_trace_rows(t); i++)
        for (int c = 0; c < 3; c++) {
            const double fa = ad_trace_value(t, i, ca[c]);
            const double fb = (c == 1 ? -1.0 : 1.0) * ad_trace_value(t, i, cb[c]);
            gap = fmax(gap, fabs(fa - fb));
            big = fmax(big, fmax(fabs(fa), fabs(fb)));
        }
    return big > 0 ? gap / big : 0.0;
}

/* "Where ours differs, and why we think so": the measured numbers behind the findings not
 * reproduced (docs/study.md §9 discusses them at length). */
static void write_why(FILE *f, const ad_anchoring_study_def *d, const ad_stable_region *r,
                      const ad_bed *bed, const ad_study_report *out)
{
    if (out->reproduced == out->n_findings)
        return;
    fprintf(f, "\n## Where ours differs, and why we think so\n\n");
    const ad_region_point *z = point(r, 0, 0);
    if (r->has_closure && r->pullout_N > 0 && z) {
        /* a load along z shares out over the anchors; along each anchor's axis (inclined θ below
           the horizontal) goes sin θ of its share, across it cos θ */
        const double th = d->probe.anchor_inclination_deg * AD_PI / 180.0;
        fprintf(f, "- **Axial grip against lateral bearing.** A load along z pulls each anchor "
                   "(%g° below the horizontal) along its axis with %.0f %% of its share. Our single "
                   "anchor resists %.1f N along its axis and %.1f N across it (%.0f×): the probe is "
                   "weakest where the paper finds it strongest (vertical 0°: %g–%g N). The paper's "
                   "media grip their anchors relatively harder (its z force, 120–130 N for three "
                   "anchors, is about 40 N each along the axis). The paper leaves open whether its "
                   "60° is measured from the horizontal or the vertical; from the vertical, a z load "
                   "would load the anchors mostly across.\n",
                d->probe.anchor_inclination_deg, 100.0 * sin(th), r->pullout_N, r->lateral_N,
                r->lateral_N / r->pullout_N, z->critical.bracket.stable_N, z->critical.bracket.failed_N);
    }
    double ratio_sum = 0.0;
    int n_ratio = 0;
    for (int i = 0; i < r->n; i++) {
        const ad_region_point *q = &r->point[i];
        if (isfinite(q->closure_N) && mid(q) > 0) {
            ratio_sum += q->closure_N / mid(q);
            n_ratio++;
        }
    }
    if (n_ratio)
        fprintf(f, "- **Static limit against sudden loads.** Force closure (a static limit of the "
                   "measured capacities) lies %.1f× above the DEM brackets on average: a step load "
                   "overshoots (about 2× for an elastic support), and the anchors do not reach their "
                   "capacities at the same moment.\n", ratio_sum / n_ratio);
    /* grains in the fine zone around one anchor, counted: the insertion packs anchor k's
       fine zone as zone k (lib/probe/insert.c), the coarse rest as zone legs */
    ad_particle_view pv;
    double grains = NAN;
    if (ad_bed_view(bed, &pv) == AD_OK && d->probe.legs > 0) {
        size_t fine = 0;
        for (size_t i = 0; i < pv.n; i++)
            fine += pv.zone[i] >= 0 && pv.zone[i] < d->probe.legs;
        grains = (double)fine / d->probe.legs;
    }
    /* how the bracketing trials ended: the time limit at rest, or still moving */
    int at_rest = 0, moving = 0;
    double drift_max = 0.0, disp_max = 0.0;
    for (int i = 0; i < r->n; i++) {
        const ad_critical_result *c = &r->point[i].critical;
        at_rest += c->stable.outcome == AD_OUTCOME_TIME_LIMIT;
        if (isfinite(c->bracket.failed_N) && c->failed.outcome == AD_OUTCOME_MOVING) {
            moving++;
            drift_max = fmax(drift_max, c->failed.end_drift_speed_m_s);
            disp_max = fmax(disp_max, c->failed.max_displacement_m);
        }
    }
    if (moving || at_rest)
        fprintf(f, "- **Failing slowly.** In %d of %d directions the smallest failing load did not "
                   "pull the anchors out within the %g s time limit: the probe was still moving "
                   "(mean speed over the last %g s up to %.0f mm/s, moved up to %.1f mm), which "
                   "counts as failing (`moving_fails`), not as held. %d of the largest held loads "
                   "ended on the time limit at rest rather than on the stability rule. The paper's "
                   "runs last about 1 s.\n",
                moving, r->n, d->critical.trial.stop.max_time_s, d->critical.trial.stop.stable_hold_s,
                1e3 * drift_max, 1e3 * disp_max, at_rest);
    fprintf(f, "- **One random bed.** Each anchor sits in its own grain packing; the fine zone "
               "around one holds about %.0f grains, so the anchors' capacities differ, and mirror "
               "and three-fold symmetry hold only to that scatter. Orderings between directions "
               "whose brackets lie within two bracket widths (%g N) of each other are within it "
               "too.\n", grains, 2 * d->critical.resolution_N);
}

ad_status ad_stable_region_report(const ad_anchoring_study_def *d, const ad_stable_region *r,
                                  const ad_bed *bed, const ad_probe *probe, const char *dir,
                                  ad_study_report *out)
{
    if (!d || !r || !bed || !probe || !dir || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_stable_region_report: NULL argument");
    memset(out, 0, sizeof *out);
    AD_TRY(ad_stable_region_write(r, dir));
    const double res = d->critical.resolution_N;
    const ad_region_point *z = point(r, 0, 0), *p060 = point(r, 0, 60);
    /* orderings need distinct brackets: when every direction has the same one, no ordering
     * finding is shown (they all count as not reproduced, "inconclusive") */
    int distinct = 0;
    for (int i = 1; i < r->n; i++)
        distinct |= fabs(mid(&r->point[i]) - mid(&r->point[0])) > 0.5 * res;
    if (!distinct)
        add(out, "distinct critical forces between directions", 0,
            "every direction has the same bracket %g–%g N: the orderings below are inconclusive",
            r->point[0].critical.bracket.stable_N, r->point[0].critical.bracket.failed_N);

    /* 1. largest along z */
    if (z) {
        double other = 0.0;
        for (int i = 0; i < r->n; i++)
            if (&r->point[i] != z)
                other = fmax(other, mid(&r->point[i]));
        add(out, "critical force largest along z", distinct && mid(z) >= other + 0.5 * res,
            "vertical 0°: %g–%g N; largest elsewhere (bracket middle) %g N", z->critical.bracket.stable_N,
            z->critical.bracket.failed_N, other);
    }
    /* 2. falls as the horizontal angle grows */
    {
        int ok = 1, seen = 0;
        char buf[256] = "";
        for (int vi = 30; vi <= 90; vi += 30) {
            const ad_region_point *a = point(r, 0, vi), *b = point(r, 30, vi), *c = point(r, 60, vi);
            if (!a || !b || !c)
                continue;
            seen = 1;
            /* never rising, and falling by at least one bracket from 0° to 60° (equal brackets
               show no trend) */
            ok &= mid(a) >= mid(b) - 0.5 * res && mid(b) >= mid(c) - 0.5 * res && mid(a) - mid(c) >= 0.5 * res;
            char s[80];
            snprintf(s, sizeof s, "v %d°: %g, %g, %g N; ", vi, mid(a), mid(b), mid(c));
            strncat(buf, s, sizeof buf - strlen(buf) - 1);
        }
        if (seen)
            add(out, "critical force falls as the horizontal angle grows", distinct && ok, "h 0/30/60 %s", buf);
    }
    /* 3. global minimum at (60, 60) */
    {
        const ad_region_point *m = NULL;
        for (int i = 0; i < r->n; i++)
            if (!m || mid(&r->point[i]) < mid(m))
                m = &r->point[i];
        const ad_region_point *q = point(r, 60, 60);
        /* the minimum, and alone there: a direction sharing the bracket of (60°, 60°) is a tie */
        int ties = 0;
        for (int i = 0; q && i < r->n; i++)
            ties += &r->point[i] != q && fabs(mid(&r->point[i]) - mid(q)) <= 0.5 * res;
        if (m && q)
            add(out, "smallest at horizontal 60°, vertical 60°", distinct && mid(q) <= mid(m) + 0.5 * res && !ties,
                "(60°, 60°): %g–%g N; minimum found at (%g°, %g°): %g N; %d other directions share "
                "the bracket of (60°, 60°)", q->critical.bracket.stable_N, q->critical.bracket.failed_N,
                m->horizontal_deg, m->vertical_deg, mid(m), ties);
    }
    /* 4. at horizontal 0°, smallest at vertical 30–60° */
    {
        const ad_region_point *m = NULL;
        for (int vi = 0; vi <= 90; vi += 30) {
            const ad_region_point *q = point(r, 0, vi);
            if (q && (!m || mid(q) < mid(m)))
                m = q;
        }
        if (m)
            add(out, "at horizontal 0°, smallest at vertical 30–60°",
                distinct && m->vertical_deg >= 30 && m->vertical_deg <= 60, "minimum at vertical %g°: %g N",
                m->vertical_deg, mid(m));
    }
    /* 5–7 need the histories at (0°, 60°) */
    char path[4096];
    if (p060 && isfinite(p060->critical.bracket.failed_N)) {
        /* the two histories, then the four symmetry trials, each pair or set in parallel
         * (each trial single-threaded on its own copy) */
        const double loads[2] = {p060->critical.bracket.stable_N, p060->critical.bracket.failed_N};
        ad_scenario_result hist[2];
        ad_status hst[2];
        ad_anchoring_study_def d1 = *d;
        d1.threads = 1;
#pragma omp parallel for num_threads(2) schedule(static, 1)
        for (int k = 0; k < 2; k++) {
            char tag[64];
            snprintf(tag, sizeof tag, "h0_v60_%gN", loads[k]);
            hst[k] = trial(&d1, bed, probe, 0, 60, loads[k], dir, tag, &hist[k]);
        }
        for (int k = 0; k < 2; k++)
            if (hst[k] != AD_OK) {
                if (hst[1 - k] == AD_OK)
                    ad_trace_destroy(hist[1 - k].trace);
                return ad_fail(NULL, hst[k], "report: history at %g N: %s", loads[k], ad_last_error());
            }
        ad_scenario_result *fail = &hist[1];
        int np;
        double plateau;
        peaks(fail->trace, loads[1], &np, &plateau);
        add(out, "force–time curve: two peaks with a plateau near the load between",
            np >= 2 && fabs(plateau / loads[1] - 1.0) < 0.3,
            "failing load %g N: %d peaks, plateau %g N; peak %g N at %g s", loads[1], np, plateau,
            fail->peak_anchoring_force_N, fail->peak_time_s);
        if (d->probe.legs == 3) {
            const double gap = mirror_gap(fail->trace, 1, 2);
            add(out, "anchors in mirror positions carry mirror forces (load in their mirror plane)",
                gap < 0.15, "h 0°: anchors 2 and 3 (the paper's 1 and 3) differ by %.1f %% of the "
                "largest anchor force", 100 * gap);
        }
        ad_trace_destroy(hist[0].trace);
        ad_trace_destroy(hist[1].trace);
        /* three-fold symmetry: the same loads turned by 120° and 240° */
        ad_scenario_def sd = d->critical.trial;
        sd.load.profile = AD_LOAD_STEP;
        sd.load.vertical_deg = 60;
        sd.threads = 1;
        int held[4];
        ad_status sst[4];
#pragma omp parallel for num_threads(2) schedule(static, 1)
        for (int k = 0; k < 4; k++) {
            ad_scenario_def s1 = sd;
            s1.load.magnitude_N = loads[k / 2];
            s1.load.horizontal_deg = k % 2 ? 240.0 : 120.0;
            ad_scenario_result res_k;
            sst[k] = ad_scenario_run(&s1, bed, probe, &res_k);
            held[k] = ad_critical_trial_held(&d->critical, &res_k);
        }
        int agree = 1;
        for (int k = 0; k < 4; k++) {
            if (sst[k] != AD_OK)
                return ad_fail(NULL, sst[k], "report: symmetry trial %d failed", k);
            agree &= !held[k] == (k / 2 == 1);
        }
        add(out, "three-fold symmetry: the bracket holds for loads turned by 120° and 240°",
            agree && loads[0] > 0,
            "at %g N held, at %g N failed, for h 120° and 240° as for 0°: %s", loads[0], loads[1],
            agree ? "yes" : "no");
    }
    /* pull-out order per horizontal angle (failing trials of vertical 60°) */
    {
        static const char *paper[3] = {"two-then-one", "one-by-one", "one-then-two"};
        for (int hi = 0; hi < 3; hi++) {
            const ad_region_point *q = point(r, 30.0 * hi, 60);
            if (!q || !isfinite(q->critical.bracket.failed_N))
                continue;
            const char *ours = ad_pullout_sequence(&q->critical.failed, d->probe.legs,
                                                   0.05 * d->critical.trial.stop.max_time_s);
            char name[96];
            snprintf(name, sizeof name, "pull-out order at horizontal %d°: %s", 30 * hi, paper[hi]);
            add(out, name, strcmp(ours, paper[hi]) == 0, "ours: %s", ours);
        }
    }

    snprintf(path, sizeof path, "%s/report.md", dir);
    FILE *f = fopen(path, "w");
    if (!f)
        return ad_fail(NULL, AD_ERR_IO, "report: cannot write '%s': %s", path, strerror(errno));
    fprintf(f, "# Stable anchoring region — %s scale\n\n", ad_scale_name(d->scale));
    fprintf(f, "Three-leg probe, anchors %g mm in diameter, %g mm deep along the axis at %g° below "
               "the horizontal, footprint radius %g mm; fine particles %g mm, coarse %g mm (radii); "
               "gravity %g m/s²; step loads, bracket resolution %g N.\n\n",
            1e3 * d->probe.anchor_diameter_m, 1e3 * d->probe.anchor_depth_m, d->probe.anchor_inclination_deg,
            1e3 * d->probe.footprint_radius_m, 1e3 * d->bed.fine.radius_m, 1e3 * d->bed.coarse.radius_m,
            -d->critical.trial.gravity_m_s2.z, res);
    fprintf(f, "## Critical anchoring force (the paper's Table 4)\n\n");
    char tpath[4096];
    snprintf(tpath, sizeof tpath, "%s/table4.md", dir);
    FILE *t4 = fopen(tpath, "r");
    if (t4) {
        char line[1024];
        while (fgets(line, sizeof line, t4))
            fputs(line, f);
        fclose(t4);
    }
    fprintf(f, "\n| direction (h, v) | DEM bracket (N) | ramp estimate (N) | force closure (N) | "
               "closure error vs bracket middle |\n|---|---|---|---|---|\n");
    for (int i = 0; i < r->n; i++) {
        const ad_region_point *q = &r->point[i];
        fprintf(f, "| (%g°, %g°) | %g–%g | %.1f | %.1f | %+.0f %% |\n", q->horizontal_deg, q->vertical_deg,
                q->critical.bracket.stable_N, q->critical.bracket.failed_N, q->critical.ramp_estimate_N,
                q->closure_N, 100.0 * (q->closure_N / mid(q) - 1.0));
    }
    if (r->has_closure)
        fprintf(f, "\nForce closure from single-anchor DEM pulls: pull-out %.1f N, lateral %.1f N; all "
                   "directions in %.2f ms.\n", r->pullout_N, r->lateral_N, r->closure_ms);
    fprintf(f, "\n![horizontal projection](region_horizontal.png) ![vertical section](region_vertical.png) "
               "![3-D](region_3d.png)\n\n## The paper's findings\n\n");
    for (int i = 0; i < out->n_findings; i++)
        fprintf(f, "- **%s** — %s. %s\n", out->finding[i].name,
                out->finding[i].reproduced ? "reproduced" : "NOT reproduced", out->finding[i].detail);
    fprintf(f, "\n%d of %d findings reproduced.\n", out->reproduced, out->n_findings);
    write_why(f, d, r, bed, out);
    if (p060 && isfinite(p060->critical.bracket.failed_N))
        fprintf(f, "\n## Histories at horizontal 0°, vertical 60°\n\n"
                   "![held](h0_v60_%gN_force.png) ![failed](h0_v60_%gN_force.png)\n"
                   "![anchors held](h0_v60_%gN_anchors.png) ![anchors failed](h0_v60_%gN_anchors.png)\n"
                   "![motion](h0_v60_%gN_motion.png)\n",
                p060->critical.bracket.stable_N, p060->critical.bracket.failed_N,
                p060->critical.bracket.stable_N, p060->critical.bracket.failed_N,
                p060->critical.bracket.stable_N);
    if (fclose(f) != 0)
        return ad_fail(NULL, AD_ERR_IO, "report: cannot write '%s'", path);
    return AD_OK;
}
