/* The stable anchoring region: the critical force for every direction of a study, the
 * directions spread over threads (each trial on its own copy of the prepared bed and probe;
 * threads beyond the number of directions go into the trials; results do not depend on the
 * thread count), then the force-closure prediction per direction. Journaled trials are read
 * back, not run. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "anchordem/study.h"
#include "common/error.h"
#include "common/parallel.h"
#include "common/vec3.h"
#include "study/journal.h"
#include "study/study_internal.h"

typedef struct progress_ctx {
    ad_progress_fn fn;
    void *user;
    long trials;
    double simulated_s;
    double expected_trials;   /* re-estimated as directions finish */
    int dirs_done, n_dirs;
    int cancelled;
} progress_ctx;

static void on_trial(double force, const ad_scenario_result *r, void *user)
{
    (void)force;
    progress_ctx *c = user;
#pragma omp critical(ad_region_progress)
    {
        c->trials++;
        c->simulated_s += r->end_time_s;
        if (c->fn) {
            char what[128];
            snprintf(what, sizeof what, "trial %ld, simulated %.2f s", c->trials, c->simulated_s);
            double f = c->trials / c->expected_trials;
            if (f > 0.99)
                f = 0.99;
            if (c->fn(f, what, c->user))
                c->cancelled = 1;
        }
    }
}

/* The single-anchor capacity pulls through the journal. */
static ad_status capacity(ad_journal *j, const ad_bed *bed, const ad_probe *probe, int anchor, double speed,
                          double travel, ad_anchor_capacity *cap, int *journaled)
{
    static const char *const names[4] = {"pullout_N", "lateral_N", "pullout_travel_at_peak_m",
                                         "lateral_travel_at_peak_m"};
    char key[160], sp[40], tr[40];
    ad_journal_fmt(sp, sizeof sp, speed);
    ad_journal_fmt(tr, sizeof tr, travel);
    snprintf(key, sizeof key, "capacity anchor=%d speed=%s travel=%s", anchor, sp, tr);
    double v[4];
    *journaled = 0;
    if (j && ad_journal_get(j, key, names, v, 4)) {
        *cap = (ad_anchor_capacity){v[0], v[1], v[2], v[3]};
        *journaled = 1;
        return AD_OK;
    }
    AD_TRY(ad_anchor_capacity_measure(bed, probe, anchor, speed, travel, cap));
    if (j) {
        const double w[4] = {cap->pullout_N, cap->lateral_N, cap->pullout_travel_at_peak_m,
                             cap->lateral_travel_at_peak_m};
        AD_TRY(ad_journal_put(j, key, names, w, 4));
    }
    return AD_OK;
}

/* Force-closure predictions from single-anchor DEM capacities (anchor 1; the others are alike
 * by symmetry). */
static ad_status closure(const ad_anchoring_study_def *d, const ad_bed *bed, const ad_probe *probe,
                         ad_journal *j, ad_stable_region *out)
{
    ad_probe_parts pt;
    AD_TRY(ad_probe_parts_get(probe, &pt));
    ad_anchor_capacity cap;
    int journaled;
    AD_TRY(capacity(j, bed, probe, 0, 0.1, 0.2 * pt.anchor_depth_m, &cap, &journaled));
    out->trials_journaled += journaled;
    ad_closure_def cd;
    AD_TRY(ad_closure_def_from_probe(probe, &cd));
    for (int k = 0; k < pt.legs; k++) {
        cd.pullout_N[k] = cap.pullout_N;
        cd.lateral_N[k] = cap.lateral_N;
        cd.push_N[k] = 10.0 * cap.pullout_N; /* end bearing: much stiffer than pull-out */
    }
    cd.footpad_friction = d->soil.contact_wall.sliding_friction;
    cd.weight_N = v3_scale(d->critical.trial.gravity_m_s2, pt.total_mass_kg);
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (int i = 0; i < out->n; i++) {
        ad_region_point *p = &out->point[i];
        /* directions count from leg 1 */
        const double az1 = atan2(pt.leg_direction[0].y, pt.leg_direction[0].x) * 180.0 / AD_PI;
        AD_TRY(ad_closure_critical(&cd, ad_load_direction(p->horizontal_deg, p->vertical_deg, az1),
                                   &p->closure_N));
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    out->closure_ms = 1e3 * (double)(t1.tv_sec - t0.tv_sec) + 1e-6 * (double)(t1.tv_nsec - t0.tv_nsec);
    out->has_closure = 1;
    out->pullout_N = cap.pullout_N;
    out->lateral_N = cap.lateral_N;
    return AD_OK;
}

/* The sweep journal's def hash: the critical-force hash and the soil and probe materials
 * (the directions are not in it: any subset of them shares the journal). */
static ad_status study_hash(const ad_anchoring_study_def *d, const ad_critical_def *cd, const ad_bed *bed,
                            const ad_probe *probe, uint64_t *out)
{
    uint64_t ch;
    AD_TRY(ad_critical_journal_hash(cd, bed, probe, &ch));
    ad_hash s = ad_hash_start("stable-region-v1");
    ad_hash_u64(&s, ch);
    ad_hash_material(&s, &d->soil.material);
    ad_hash_contact(&s, &d->soil.contact);
    ad_hash_contact(&s, &d->soil.contact_wall);
    ad_hash_bond(&s, &d->soil.bond);
    ad_hash_material(&s, &d->steel);
    *out = s.h;
    return AD_OK;
}

ad_status ad_stable_region_run(const ad_anchoring_study_def *d, const ad_bed *bed,
                               const ad_probe *probe, ad_progress_fn progress, void *user,
                               ad_stable_region *out)
{
    if (!d || !bed || !probe || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_stable_region_run: NULL argument");
    if (d->n_directions < 1 || d->n_directions > AD_MAX_DIRECTIONS)
        return ad_fail(NULL, AD_ERR_INVALID, "stable region: n_directions = %d; must be in 1..%d",
                       d->n_directions, AD_MAX_DIRECTIONS);
    out->n = 0;
    out->has_closure = 0;
    out->closure_ms = 0.0;
    out->trials_run = out->trials_journaled = 0;
    out->point = NULL;
    ad_critical_def cd = d->critical;
    cd.trial.threads = 1; /* set below */
    cd.journal_path = NULL;
    ad_journal *journal = NULL;
    const char *jpath = d->journal_path ? d->journal_path : d->critical.journal_path;
    if (jpath) {
        uint64_t hash;
        AD_TRY(study_hash(d, &cd, bed, probe, &hash));
        AD_TRY(ad_journal_open(jpath, "stable-region", hash, &journal));
    }
    out->point = calloc((size_t)d->n_directions, sizeof *out->point);
    if (!out->point) {
        ad_journal_close(journal);
        return ad_fail(NULL, AD_ERR_NOMEM, "stable region: no memory");
    }
    out->n = d->n_directions;
    progress_ctx pc = {progress, user, 0, 0.0, 5.0 * d->n_directions, 0, d->n_directions, 0};
    cd.on_trial = on_trial;
    cd.on_trial_user = &pc;
    ad_status *sts = calloc((size_t)d->n_directions, sizeof *sts);
    char (*msgs)[AD_ERRMSG_LEN] = calloc((size_t)d->n_directions, sizeof *msgs);
    if (!sts || !msgs) {
        free(sts);
        free(msgs);
        ad_stable_region_free(out);
        ad_journal_close(journal);
        return ad_fail(NULL, AD_ERR_NOMEM, "stable region: no memory");
    }
    /* directions on min(threads, directions) threads; the threads left over go into each trial
       (particle-parallel, nested): a rank with few directions and many cores uses them all */
    const int nth = ad_threads(d->threads);
    const int outer = nth < d->n_directions ? nth : d->n_directions;
    cd.trial.threads = nth / outer;
#ifdef _OPENMP
    const int levels = omp_get_max_active_levels();
    if (cd.trial.threads > 1 && levels < 2)
        omp_set_max_active_levels(2);
#endif
#pragma omp parallel for schedule(dynamic, 1) num_threads(outer)
    for (int i = 0; i < d->n_directions; i++) {
        ad_region_point *p = &out->point[i];
        p->horizontal_deg = d->horizontal_deg[i];
        p->vertical_deg = d->vertical_deg[i];
        p->direction = ad_load_direction(p->horizontal_deg, p->vertical_deg, 0.0);
        p->closure_N = NAN;
        if (pc.cancelled) {
            sts[i] = AD_ERR_CANCELLED;
            continue;
        }
        sts[i] = ad_critical_force_journaled(&cd, bed, probe, p->horizontal_deg, p->vertical_deg, journal, NULL,
                                             NULL, &p->critical);
#pragma omp critical(ad_region_progress)
        {
            /* trials per finished direction so far, times all directions */
            pc.dirs_done++;
            pc.expected_trials = fmax((double)pc.trials * pc.n_dirs / pc.dirs_done,
                                      (double)pc.trials + (pc.n_dirs - pc.dirs_done));
        }
        if (sts[i] != AD_OK)
            snprintf(msgs[i], AD_ERRMSG_LEN, "%s", ad_last_error());
    }
#ifdef _OPENMP
    if (omp_get_max_active_levels() != levels)
        omp_set_max_active_levels(levels);
#endif
    ad_status st = AD_OK;
    for (int i = 0; i < d->n_directions && st == AD_OK; i++)
        if (sts[i] != AD_OK && sts[i] != AD_ERR_NOT_CONVERGED)
            st = ad_fail(NULL, sts[i], "stable region: direction (h %g, v %g): %s",
                         d->horizontal_deg[i], d->vertical_deg[i], msgs[i]);
    free(sts);
    free(msgs);
    out->trials_run = pc.trials;
    for (int i = 0; i < out->n; i++)
        out->trials_journaled += out->point[i].critical.journaled;
    if (st == AD_OK && d->closure)
        st = closure(d, bed, probe, journal, out);
    ad_journal_close(journal);
    if (st != AD_OK) {
        ad_stable_region_free(out);
        return st;
    }
    if (progress && progress(1.0, "directions done", user)) {
        ad_stable_region_free(out);
        return ad_fail(NULL, AD_ERR_CANCELLED, "stable region: cancelled");
    }
    return AD_OK;
}
