/* ad_diagnosis_write: diagnosis.md, the curve files and their plots (ad_plot_csv). */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>

#include "anchordem/record.h"
#include "diagnose/diagnose_internal.h"

static ad_status write_curves(const ad_diagnosis *d, const dg_cond *c, const char *dir)
{
    char path[1024], png[1040];
    snprintf(path, sizeof path, "%s/%s_curves.csv", dir, c->name);
    static const char *const cols[] = {"time_s", "recorded_force_N", "baseline_force_N", "null_fit_force_N",
                                       "final_force_N", "residual_before_N", "residual_after_N"};
    ad_csv *csv;
    AD_TRY(ad_csv_create(path, cols, 7, &csv));
    ad_status st = ad_csv_meta(csv, "source", "libanchordem diagnosis");
    if (st == AD_OK)
        st = ad_csv_meta(csv, "final_model", ad_effect_name(d->summary.verdict == AD_VERDICT_NO_MISMATCH ||
                                                                    d->summary.effect < 0
                                                                ? AD_EFFECT_NONE
                                                                : d->summary.effect));
    for (size_t i = 0; st == AD_OK && i < c->n; i++) {
        const double row[7] = {c->tg[i], c->y[DG_F][i], c->base_g[DG_F][i], c->null_g[DG_F][i],
                               c->final_g[DG_F][i], c->y[DG_F][i] - c->base_g[DG_F][i],
                               c->y[DG_F][i] - c->final_g[DG_F][i]};
        st = ad_csv_row(csv, row);
    }
    ad_status cs = ad_csv_close(csv);
    AD_TRY(st);
    AD_TRY(cs);
    char title[160];
    snprintf(title, sizeof title, "%s: recorded, baseline and final model", c->name);
    snprintf(png, sizeof png, "%s/%s_overlay.png", dir, c->name);
    const int ov[4] = {1, 2, 3, 4};
    AD_TRY(ad_plot_csv(path, png, title, 0, ov, 4, NULL));
    snprintf(title, sizeof title, "%s: residual before and after", c->name);
    snprintf(png, sizeof png, "%s/%s_residual.png", dir, c->name);
    const int rs[2] = {5, 6};
    return ad_plot_csv(path, png, title, 0, rs, 2, NULL);
}

static void write_md(const ad_diagnosis *d, FILE *f)
{
    const ad_diagnosis_summary *s = &d->summary;
    fprintf(f, "# Diagnosis\n\nVerdict: **%s**", ad_verdict_name(s->verdict));
    if (s->effect >= 0)
        fprintf(f, " — %s", ad_effect_name(s->effect));
    if (s->effect2 >= 0)
        fprintf(f, " + %s", ad_effect_name(s->effect2));
    fprintf(f, "\n\n%s.\n\n", s->message);
    if (s->advice[0])
        fprintf(f, "Advice: %s\n\n", s->advice);
    fprintf(f, "Threshold ΔBIC %.4g (bootstrap 95th percentile %.4g over %d null datasets, at least %.4g; NaN and 0: given in the def); "
               "n_eff %.1f; strength scale of the null fit %.4f.\n\n",
            s->threshold, s->bootstrap_q95, s->bootstrap_sets, d->def.min_threshold, d->n_eff, s->strength_scale);
    const double zs = (s->strength_scale - 1.0) / d->def.strength_prior_sd;
    if (fabs(zs) > 3)
        fprintf(f, "**Warning:** the re-tuned baseline needs a strength scale of %.4g, %.3g σ of the "
                   "calibration's uncertainty (%.3g): the calibration itself is off for these tests.\n\n",
                s->strength_scale, zs, d->def.strength_prior_sd);
    if (s->skipped) {
        fprintf(f, "Not fitted (no bank for every condition, no probe mass, or no bound):");
        for (int e = 0; e < AD_EFFECT_COUNT; e++)
            if (s->skipped & (1u << e))
                fprintf(f, " %s", ad_effect_name(e));
        fprintf(f, ".\n\n");
    }
    fprintf(f, "Force RMS: before %.4g N, re-tuned baseline %.4g N, final %.4g N. Final residual: Ljung-Box "
               "p %.3g, largest PELT segment %.3g σ (%s).\n\n",
            s->rms_before_N, s->rms_null_N, s->rms_after_N, s->ljung_box_p, s->max_segment_sigma,
            s->residual_structured ? "structured" : "unstructured");
    if (isfinite(s->residual_term_kappa))
        fprintf(f, "The term as estimated finds structure; read again with %.3g of the emulator's term at the "
                   "final model's strength (the amplitude the residual supports, maximum likelihood in [0, 1]) "
                   "it finds none.\n\n", s->residual_term_kappa);
    fprintf(f, "## Noise model\n\nσ and ρ of the noise from second differences of the residual (with the "
               "seeds' scatter); the emulator's realisation error (a second, smooth term: the RMS of the "
               "strength bank's leave-one-out error, and the term's RMS and ρ at the re-tuned strength; "
               "— without one); the last column is the lag-1 autocorrelation of the residual after the "
               "re-tuned baseline, near 1 where a mismatch is left.\n\n"
               "| condition | channel | σ | ρ (AR(1)) | seed σ | emulator: leave-one-out RMS | term RMS | "
               "term ρ | ρ of the null-fit residual |\n"
               "|---|---|---|---|---|---|---|---|---|\n");
    for (int i = 0; i < d->n_cond; i++)
        for (int ch = 0; ch < DG_NCH; ch++) {
            const dg_cond *c = &d->cond[i];
            if (!c->has[ch])
                continue;
            double rho_null = NAN;
            double *r = malloc(c->n * sizeof *r);
            if (r) {
                for (size_t k = 0; k < c->n; k++)
                    r[k] = c->y[ch][k] - c->null_g[ch][k];
                ad_ar1_estimate(r, c->n, &rho_null);
                free(r);
            }
            fprintf(f, "| %s | %s | %.4g | %.3f | %.4g | ", c->name, dg_channel_names[ch], c->sigma[ch],
                    c->rho[ch], c->seed_sigma[ch]);
            double loo, sd, rho_e;
            if (c->emu_on && ad_diagnosis_emulator_noise(d, i, dg_channel_names[ch], &loo, &sd, &rho_e) == AD_OK)
                fprintf(f, "%.4g | %.4g | %.3f | ", loo, sd, rho_e);
            else
                fprintf(f, "— | — | — | ");
            fprintf(f, "%.3f |\n", rho_null);
        }
    fprintf(f, "\n## Mismatch map (recorded − simulated)\n\n| condition | channel | phase | kind | Δ | σ | Δ/σ | "
               "t from, s | t to, s |\n|---|---|---|---|---|---|---|---|---|\n");
    for (size_t k = 0; k < d->map_n; k++) {
        const ad_mismatch *m = &d->map[k];
        fprintf(f, "| %s | %s | %s | %s | %.4g | %.3g | %.3g | %.4g | %.4g |\n",
                m->condition >= 0 ? d->cond[m->condition].name : "all (depth)", m->channel,
                ad_phase_name(m->phase), m->kind, m->delta, m->sigma, m->size_sigma, m->t_start_s, m->t_end_s);
    }
    fprintf(f, "\n## Candidates\n\n| effect | parameters ± 95 %% CI | s | ΔBIC | max |corr| with s | κ | CI "
               "excludes null | feature shift | accepted | force RMS, N |\n|---|---|---|---|---|---|---|---|---|---|\n");
    for (int k = 0; k < d->n_cand; k++) {
        const ad_candidate *c = &d->cand[k];
        fprintf(f, "| %s | ", ad_effect_name(c->effect));
        for (int j = 0; j < c->n_params; j++) {
            const ad_effect_param *p = &dg_effect(c->effect)->p[j];
            fprintf(f, "%s%s = %.4g [%.4g, %.4g] %s", j ? "; " : "", p->name, c->params[j], c->ci_lo[j],
                    c->ci_hi[j], p->unit);
        }
        fprintf(f, "%s | %.4f ± %.2g | %.4g | %.3f | %.3g | %s | %.3g σ %s | %s | %.4g |\n",
                c->n_params ? "" : "—", c->strength_scale, c->strength_scale_sd, c->delta_bic, c->max_corr,
                c->condition_number, c->ci_excludes_null ? "yes" : "no", c->feature_sigma, c->feature,
                c->accepted ? "**yes**" : "no", c->rms_after_N);
    }
    if (d->has_pair) {
        const ad_candidate *c = &d->pair_cand;
        fprintf(f, "\nForward step: %s on top of %s, ΔBIC %.4g against %s alone:", ad_effect_name(c->effect),
                ad_effect_name(d->pair.fixed_effect), c->delta_bic, ad_effect_name(d->pair.fixed_effect));
        for (int j = 0; j < c->n_params; j++) {
            const ad_effect_param *p = &dg_effect(c->effect)->p[j];
            fprintf(f, " %s = %.4g [%.4g, %.4g] %s;", p->name, c->params[j], c->ci_lo[j], c->ci_hi[j], p->unit);
        }
        const int e1 = d->pair.fixed_effect;
        fprintf(f, " %s refitted with it:", ad_effect_name(e1));
        for (int j = 0; j < ad_effect_param_count(e1); j++) {
            const ad_effect_param *p = &dg_effect(e1)->p[j];
            fprintf(f, " %s = %.4g %s;", p->name, d->pair.fixed_theta[j], p->unit);
        }
        fprintf(f, " force RMS %.4g N.\n", c->rms_after_N);
    }
    fprintf(f, "\n## Warnings\n\n");
    int nw = 0;
    for (int k = 0; k < d->n_cand; k++)
        if (d->cand[k].warning[0] && d->cand[k].delta_bic > s->threshold) {
            fprintf(f, "- %s\n", d->cand[k].warning);
            nw++;
        }
    if (!nw)
        fprintf(f, "None among the candidates above the threshold.\n");
    fprintf(f, "\n## Force RMS per phase, N\n\n| condition | phase | before | after |\n|---|---|---|---|\n");
    for (int i = 0; i < d->n_cond; i++)
        for (int p = 0; p < AD_PHASE_COUNT; p++) {
            double b, a;
            ad_diagnosis_phase_rms(d, i, p, &b, &a);
            if (isnan(b))
                fprintf(f, "| %s | %s | — | — |\n", d->cond[i].name, ad_phase_name(p));
            else
                fprintf(f, "| %s | %s | %.4g | %.4g |\n", d->cond[i].name, ad_phase_name(p), b, a);
        }
    fprintf(f, "\n## Leave one condition out\n\n");
    if (s->loco_conditions)
        fprintf(f, "Each of %d conditions predicted from a fit to the others: force RMS %.4g N with the "
                   "re-tuned baseline, %.4g N with %s%s.\n",
                s->loco_conditions, s->loco_rms_null_N, s->loco_rms_effect_N, ad_effect_name(s->effect),
                s->loco_rms_effect_N < s->loco_rms_null_N ? "" : " (the improvement is in-sample only)");
    else
        fprintf(f, "Not done (one condition, or no effect chosen).\n");
    if (d->rescored)
        fprintf(f, "\n## Re-score on DEM re-runs\n\n%s at its fitted value: force RMS %.4g N on the re-runs "
                   "(emulator %.4g N, re-tuned baseline %.4g N), ΔBIC %.4g, the strength re-tuned from them %.4f; "
                   "residual %s (Ljung-Box p %.3g, largest PELT segment %.3g σ)%s.\n",
                ad_effect_name(d->rescore.effect), d->rescore.rms_rerun_N, d->rescore.rms_emulator_N,
                d->rescore.rms_null_N, d->rescore.delta_bic, d->rescore.strength_scale,
                d->rescore.residual_structured ? "structured" : "unstructured", d->rescore.ljung_box_p,
                d->rescore.max_segment_sigma,
                s->confirmed_by_rerun ? ": the re-run confirms what the transform left structured, and its "
                                        "curves are the final ones"
                : s->refuted_by_rerun ? ": the re-run fits no better than the calibrated simulation (before), "
                                        "so the fit has not improved and the effect is not taken"
                                      : "");
    if (isfinite(s->null_run_margin_bic))
        fprintf(f, "\nThe model's DEM run without the effect, its bonds x %.5g (the effect's "
                   "strength, or the null's searched in DEM): force RMS %.4g N; the effect's margin over it ΔBIC %.4g (threshold %.4g)%s.\n",
                s->null_run_strength, s->rms_null_run_N, s->null_run_margin_bic, s->threshold,
                s->refuted_by_null_run ? ": re-tuning in DEM does as well, so the effect is not taken"
                : s->null_refuted_at_rest ? ": it fits as well, but where the model carries no load its reading is "
                                            "not the recording's, so it refutes nothing and the effect stands"
                                          : ": it stands");
    if (isfinite(s->null_at_rest_z))
        fprintf(f, "\nThat run at rest (the recording less its reading, where it and the final model carry no "
                   "load): the largest |z| of the level and the trend %.3g.\n", s->null_at_rest_z);
    if (isfinite(s->at_rest_z))
        fprintf(f, "\nThe final model at rest (where the model carries no load, the reading is the sensor's "
                   "offset and its noise alone): the largest |z| of the level and the trend there %.3g%s.\n",
                s->at_rest_z, s->refuted_at_rest ? ": beyond the limit, so the sensor is not taken" : "");
    fprintf(f, "\n## Curves\n\n");
    for (int i = 0; i < d->n_cond; i++)
        fprintf(f, "- `%s_curves.csv` (time_s, recorded, baseline, null fit, final, residuals of force_N); "
                   "`%s_overlay.png`, `%s_residual.png` when gnuplot is present\n",
                d->cond[i].name, d->cond[i].name, d->cond[i].name);
}

ad_status ad_diagnosis_write(const ad_diagnosis *d, const char *dir)
{
    if (!d || !dir)
        return ad_fail(NULL, AD_ERR_NULL, "ad_diagnosis_write: %s is NULL", !d ? "d" : "dir");
    if (!d->ran)
        return ad_fail(NULL, AD_ERR_STATE, "ad_diagnosis_write: call ad_diagnosis_run first");
    if (mkdir(dir, 0777) != 0 && errno != EEXIST)
        return ad_fail(NULL, AD_ERR_IO, "ad_diagnosis_write: cannot create '%s': %s", dir, strerror(errno));
    for (int i = 0; i < d->n_cond; i++)
        AD_TRY(write_curves(d, &d->cond[i], dir));
    char path[1024], tmp[1040];
    snprintf(path, sizeof path, "%s/diagnosis.md", dir);
    snprintf(tmp, sizeof tmp, "%s.tmp", path);
    FILE *f = fopen(tmp, "w");
    if (!f)
        return ad_fail(NULL, AD_ERR_IO, "ad_diagnosis_write: cannot open '%s': %s", tmp, strerror(errno));
    write_md(d, f);
    const int bad = ferror(f);
    if (fclose(f) != 0 || bad || rename(tmp, path) != 0) {
        remove(tmp);
        return ad_fail(NULL, AD_ERR_IO, "ad_diagnosis_write: writing '%s' failed", path);
    }
    return AD_OK;
}
