/* The proof's report: proof.md and the headline lines (diagnose_rig.h). */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "common/error.h"
#include "diagnose/prove_internal.h"

void ad_rig_proof_print(const ad_rig_proof_report *r, FILE *f)
{
    if (!r || !f)
        return;
    const ad_score_result *s = &r->score;
    fprintf(f, "cases: %zu\n", s->cases + (size_t)r->pair_cases);
    fprintf(f, "answers_hash: %s\n", r->answers_hash);
    fprintf(f, "attribution_at_2x_floor_pct: %.1f\n", s->attribution_at_2x_floor_pct);
    fprintf(f, "attribution_cases: %zu\n", s->attribution_cases);
    /* the parameters the attribution can cover: planted up to >= 2x their floor within the
       catalogue's bounds (a floor of 0.82 against a bound of 1.2, the site strength's, is never
       planted at 2x) */
    fprintf(f, "attribution_covers:");
    int any = 0;
    for (int e = 0; e < AD_EFFECT_COUNT; e++)
        for (int k = 0; k < ad_effect_param_count(e); k++) {
            ad_effect_param p;
            if (isfinite(r->floor[e][k]) && r->plant_max[e][k] >= 2.0 * r->floor[e][k] &&
                ad_effect_param_info(e, k, &p) == AD_OK) {
                fprintf(f, " %s.%s", ad_effect_name(e), p.name);
                any = 1;
            }
        }
    fprintf(f, "%s\n", any ? "" : " none");
    fprintf(f, "null_false_positive_pct: %.1f\n", s->null_false_positive_pct);
    fprintf(f, "null_false_positive_ci95_pct: %.1f %.1f\n", s->null_fp_ci_lo_pct, s->null_fp_ci_hi_pct);
    fprintf(f, "null_cases: %zu\n", s->null_cases);
    fprintf(f, "misattribution_pct: %.1f\n", s->misattribution_pct);
    fprintf(f, "out_of_catalogue_flagged_pct: %.1f\n", s->out_of_catalogue_flagged_pct);
    fprintf(f, "out_of_catalogue_cases: %zu\n", s->out_of_catalogue_cases);
    fprintf(f, "median_param_error_pct: %.1f\n", s->median_param_error_pct);
    fprintf(f, "ci_coverage_pct: %.1f\n", s->ci_coverage_pct);
    fprintf(f, "pair_one_named: %d of %d\n", r->pair_one_named, r->pair_cases);
    fprintf(f, "confirmed_by_rerun_cases: %d\n", r->confirmed_by_rerun);
    fprintf(f, "refuted_by_rerun_cases: %d\n", r->refuted_by_rerun);
    fprintf(f, "refuted_by_null_run_cases: %d\n", r->refuted_by_null_run);
    fprintf(f, "refuted_at_rest_cases: %d\n", r->refuted_at_rest);
    fprintf(f, "null_refuted_at_rest_cases: %d\n", r->null_refuted_at_rest);
    fprintf(f, "emulator_noise_scale: %.4g\n", r->emulator_noise_scale);
    fprintf(f, "rms_before_median_N: %.4g\n", r->rms_before_median_N);
    fprintf(f, "rms_after_median_N: %.4g\n", r->rms_after_median_N);
    fprintf(f, "proof_seconds: %.0f\n", r->seconds);
}

static const char *verdict_label(int v, int e)
{
    return v == AD_VERDICT_EXPLAINED ? ad_effect_name(e) : ad_verdict_name(v);
}

static const char *const kind_name[4] = {"null", "single", "pair", "outside"};
static const char *const outside_label[3] = {"clipping", "stick-slip", "creep"};

static void truth_label(const pv_case *c, char *buf, size_t n)
{
    if (c->kind == PV_NULL)
        snprintf(buf, n, "none");
    else if (c->kind == PV_OUTSIDE)
        snprintf(buf, n, "outside: %s", outside_label[c->outside]);
    else if (c->kind == PV_PAIR)
        snprintf(buf, n, "%s + %s", ad_effect_name(c->effect[0]), ad_effect_name(c->effect[1]));
    else
        snprintf(buf, n, "%s", ad_effect_name(c->effect[0]));
}

ad_status pv_write_report(const ad_rig_proof_def *d, const char *dir, const ad_rig_proof_report *rep,
                          const pv_case *cs, const ad_diagnosis_summary *sum, const ad_rescore *fin)
{
    char path[1200], tmp[1210];
    snprintf(path, sizeof path, "%s/proof.md", dir);
    snprintf(tmp, sizeof tmp, "%s.tmp", path);
    FILE *f = fopen(tmp, "w");
    if (!f)
        return ad_fail(NULL, AD_ERR_IO, "proof: cannot write '%s': %s", tmp, strerror(errno));
    fprintf(f, "# Diagnosis proof on the validation rig\n\n");
    fprintf(f, "%d cases at %s scale, depth %.0f mm, case seed %lu: every recording is a full DEM run of "
               "a lab (%s, bond strength × exp(N(0, %.3g))) with the planted effects "
               "switched on as simulator options, read through a sensor (noise %.3g N, AR(1) %.2g, "
               "%.0f Hz). The truth went to `answers.csv` (hash %s) before any case was diagnosed; "
               "each case was diagnosed from its file alone (`cases/case_NNN/diagnosis.md`).\n\n",
            d->cases, ad_scale_name(d->scale), 1e3 * d->depth_m, d->seed,
            d->lab_casts_from_model ? "its cast drawn in turn from the model's packing seeds"
                                    : "its own cast: a packing seed none of the model's runs has",
            isfinite(d->theta_sd) ? d->theta_sd : d->diagnose.diagnosis.strength_prior_sd, d->sensor.noise_sd_N,
            d->sensor.noise_ar1, d->sensor.sample_rate_Hz, rep->answers_hash);
    fprintf(f, "## Headline\n\n```\n");
    ad_rig_proof_print(rep, f);
    fprintf(f, "```\n\nTargets (issue, fixed before the run): attribution ≥ 90 %% at ≥ 2× floor; null "
               "false positives ≤ 5 %%; out-of-catalogue flagged (unexplained or ambiguous) ≥ 80 %%; median "
               "parameter error ≤ 15 %%.\n\n");
    const char *what = d->floor_named ? "named" : "accepted";
    fprintf(f, "## Detection floors\n\nDistance from the null value (a factor: |ln(p/null)|) at which "
               "the selection %s the effect in a pilot: a pilot cast (a DEM lab without effects, its "
               "bonds exp(±θ_sd) off the model's: the realisation error a case carries) with the effect, read "
               "through the proof's sensor, diagnosed as a case is with that effect the only candidate "
               "against the re-tuned null, at that pilot's bootstrap threshold (accepted: ΔBIC beyond it, "
               "interval excluding the null, in bounds, a feature moved by %.3g σ%s). The floor is the median "
               "over the pilots whose null is not already taken for the effect (∞: not %s within the "
               "bounds; ×: %s at 1e-4 of them, or an R effect's floor not resolved by its bank), if they "
               "are at least half; a parameter without one (—) is not planted. A case's strength is capped at "
               "the largest distance planted, 0.8 of the catalogue's bound (an R effect: its bank's end), "
               "given as a multiple of the floor.\n\nPilots:", d->floor_named ? "names" : "accepts",
            d->diagnose.diagnosis.feature_sigma,
            d->floor_named ? "; named: the verdict explained as the effect, accepted and its residual unstructured" : "",
            what, what);
    for (int j = 0; j < rep->floor_pilots; j++)
        fprintf(f, "%s %d: packing seed %lu, bonds × %.4g, threshold ΔBIC %.3g", j ? ";" : "", j, rep->pilot_seed[j],
                rep->pilot_strength[j], rep->pilot_threshold[j]);
    fprintf(f, " (median threshold %.3g).\n\n| effect | parameter | floor | planted at most | each pilot |\n"
               "|---|---|---|---|---|\n", rep->floor_threshold);
    for (int e = 0; e < AD_EFFECT_COUNT; e++)
        for (int k = 0; k < ad_effect_param_count(e); k++) {
            ad_effect_param p;
            if (ad_effect_param_info(e, k, &p) != AD_OK)
                continue;
            if (isfinite(rep->floor[e][k]))
                fprintf(f, "| %s | %s | %.4g%s | %.3g× |", ad_effect_name(e), p.name, rep->floor[e][k],
                        p.log_scale ? " (log)" : "", rep->plant_max[e][k] / rep->floor[e][k]);
            else
                fprintf(f, "| %s | %s | — | — |", ad_effect_name(e), p.name);
            for (int j = 0; j < rep->floor_pilots; j++) {
                const double v = rep->floor_pilot[j][e][k];
                if (isnan(v))
                    fprintf(f, " ×");
                else if (isinf(v))
                    fprintf(f, " ∞");
                else
                    fprintf(f, " %.3g", v);
            }
            fprintf(f, " |\n");
        }
    fprintf(f, "\nThe strength emulator's noise term (docs/diagnosis.md §2) was %s. What each pilot's null "
               "residual leaves beyond the sensor's noise (pooled RMS over the force channels) against the term at "
               "its re-tuned strength:", d->calibrate_emulator_noise ? "calibrated on the pilots (the median of "
               "their ratios, raised only)" : "not calibrated");
    for (int j = 0; j < rep->floor_pilots; j++)
        fprintf(f, "%s pilot %d %.4g N against %.4g N", j ? ";" : "", j, rep->pilot_excess_each_N[j],
                rep->pilot_term_each_N[j]);
    fprintf(f, ". The floors and every case were diagnosed with the term's scale %.4g.\n", rep->emulator_noise_scale);
    /* confusion matrix: truth rows, verdict columns */
    fprintf(f, "\n## Confusion matrix\n\nRows: the truth (pairs are listed separately below); columns: "
               "the verdict (an effect name: explained as that effect).\n\n| truth \\ verdict | no_mismatch |");
    for (int e = 0; e < AD_EFFECT_COUNT; e++)
        fprintf(f, " %s |", ad_effect_name(e));
    fprintf(f, " ambiguous | unexplained |\n|---|---|");
    for (int e = 0; e < AD_EFFECT_COUNT + 2; e++)
        fprintf(f, "---|");
    fprintf(f, "\n");
    for (int row = 0; row < AD_EFFECT_COUNT + 2; row++) {
        const int truth = row == 0 ? AD_EFFECT_NONE : (row == AD_EFFECT_COUNT + 1 ? AD_EFFECT_OUT_OF_CATALOGUE : row - 1);
        int cnt[AD_EFFECT_COUNT + 3] = {0}, any = 0;
        for (int i = 0; i < d->cases; i++) {
            const pv_case *c = &cs[i];
            if (c->kind == PV_PAIR)
                continue;
            const int t = c->kind == PV_NULL ? AD_EFFECT_NONE
                                             : (c->kind == PV_OUTSIDE ? AD_EFFECT_OUT_OF_CATALOGUE : c->effect[0]);
            if (t != truth)
                continue;
            any = 1;
            const ad_diagnosis_summary *s = &sum[i];
            if (s->verdict == AD_VERDICT_EXPLAINED && s->effect >= 0)
                cnt[1 + s->effect]++;
            else if (s->verdict == AD_VERDICT_AMBIGUOUS)
                cnt[AD_EFFECT_COUNT + 1]++;
            else if (s->verdict == AD_VERDICT_UNEXPLAINED)
                cnt[AD_EFFECT_COUNT + 2]++;
            else
                cnt[0]++;
        }
        if (!any)
            continue;
        fprintf(f, "| %s |", ad_effect_name(truth));
        for (int c = 0; c < AD_EFFECT_COUNT + 3; c++)
            fprintf(f, " %d |", cnt[c]);
        fprintf(f, "\n");
    }
    /* power against strength */
    static const double edge[4] = {0, 1, 2, INFINITY};
    fprintf(f, "\n## Power against strength\n\nSingle planted effects: the share explained as the "
               "planted effect, by planted strength / floor.\n\n| strength | cases | explained as the truth |"
               "\n|---|---|---|\n");
    for (int b = 0; b < 3; b++) {
        int n = 0, ok = 0;
        for (int i = 0; i < d->cases; i++)
            if (cs[i].kind == PV_SINGLE && cs[i].strength[0] >= edge[b] && cs[i].strength[0] < edge[b + 1]) {
                n++;
                ok += sum[i].verdict == AD_VERDICT_EXPLAINED && sum[i].effect == cs[i].effect[0];
            }
        fprintf(f, "| [%g, %g) | %d | %s%.0f %% |\n", edge[b], edge[b + 1], n, "", n ? 100.0 * ok / n : NAN);
    }
    fprintf(f, "\nPairs (two effects at 2× floor each): %d of %d explained by one of the two.\n",
            rep->pair_one_named, rep->pair_cases);
    /* the cases */
    fprintf(f, "\n## Cases\n\n| case | kind | truth | planted | strength | θ | verdict | estimate [95 %% CI] | "
               "RMS before | after (fit) | after (DEM re-run) | null's DEM run |\n"
               "|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for (int i = 0; i < d->cases; i++) {
        const pv_case *c = &cs[i];
        const ad_diagnosis_summary *s = &sum[i];
        char truth[96], planted[96] = "", est[128] = "";
        truth_label(c, truth, sizeof truth);
        if (c->kind == PV_SINGLE || c->kind == PV_PAIR) {
            ad_effect_param p;
            if (ad_effect_param_info(c->effect[0], c->param[0], &p) == AD_OK)
                snprintf(planted, sizeof planted, "%s = %.4g", p.name, c->value[0][c->param[0]]);
        }
        if (s->verdict == AD_VERDICT_EXPLAINED || s->verdict == AD_VERDICT_AMBIGUOUS)
            for (int k = 0; k < s->n_params; k++) {
                char one[64];
                snprintf(one, sizeof one, "%s%.4g [%.4g, %.4g]", k ? "; " : "", s->params[k], s->ci_lo[k], s->ci_hi[k]);
                strncat(est, one, sizeof est - strlen(est) - 1);
            }
        char rerun[32] = "—";
        if (fin[i].effect >= 0)
            snprintf(rerun, sizeof rerun, "%.4g", fin[i].rms_rerun_N);
        /* the null's judge: its run's RMS, and whether it refuted the effect */
        char null_run[64] = "—";
        if (isfinite(s->rms_null_run_N))
            snprintf(null_run, sizeof null_run, "%.4g at x %.4g%s", s->rms_null_run_N, s->null_run_strength,
                     s->refuted_by_null_run ? " (refutes)" : s->null_refuted_at_rest ? " (overruled at rest)" : "");
        fprintf(f, "| %d | %s | %s | %s | %.2g | %.3f | %s | %s | %.4g | %.4g | %s | %s |\n", i, kind_name[c->kind],
                truth, planted, c->kind == PV_SINGLE || c->kind == PV_PAIR ? c->strength[0] : 0.0, c->theta,
                verdict_label(s->verdict, s->effect), est, s->rms_before_N, s->rms_after_N, rerun, null_run);
    }
    fprintf(f, "\nWall time: %.0f s.\n", rep->seconds);
    if (fclose(f) != 0 || rename(tmp, path) != 0)
        return ad_fail(NULL, AD_ERR_IO, "proof: cannot write '%s': %s", path, strerror(errno));
    return AD_OK;
}
