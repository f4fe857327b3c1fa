/* validation.md and its plots: overlays of simulated and recorded curves, the simulated range
 * against the recorded force per depth (the paper's Fig 7), the failure surfaces (Fig 8). */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "anchordem/record.h"
#include "anchordem/validate.h"
#include "common/error.h"

#define TERMINAL                                                                             \
    "if (strstrt(GPVAL_TERMINALS, 'pngcairo') > 0) { set terminal pngcairo size %s noenhanced } " \
    "else { set terminal png size %s noenhanced }\n"

static ad_status io_fail(const char *path)
{
    return ad_fail(NULL, AD_ERR_IO, "validation: cannot write '%s': %s", path, strerror(errno));
}

/* Writes a gnuplot script to dir/name and renders it (a missing gnuplot is not an error). */
static ad_status script(const char *dir, const char *name, const char *body, int *rendered)
{
    char path[1024];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "w");
    if (!f)
        return io_fail(path);
    const int ok = fputs(body, f) >= 0;
    if (fclose(f) != 0 || !ok)
        return io_fail(path);
    return ad_plot_script(path, rendered);
}

static ad_status test_plots(const char *dir, const char *tag, const ad_rig_validation *v, int *rendered)
{
    char body[4096], name[256];
    /* overlay on the aligned grid (the residual file: time since onset, sim, rec, residual) */
    snprintf(body, sizeof body,
             TERMINAL "set output '%s/%s_overlay.png'\nset datafile separator ','\nset grid\n"
             "set key top left\nset xlabel 'time since loading onset (s)'\nset ylabel 'force (N)'\n"
             "set title 'Depth %.0f mm: simulated rope force and the recording'\n"
             "plot '%s/%s_residual.csv' every ::1 using 1:3 with lines lw 2 title 'recorded', "
             "'' every ::1 using 1:2 with lines lw 2 title 'simulated', "
             "'' every ::1 using 1:4 with lines lt 0 title 'residual (sim - rec)', "
             "%.9g with lines dt 2 title 'simulated step range, held', "
             "%.9g with lines dt 3 title 'simulated step range, failed'\n",
             "1000,650", "1000,650", dir, tag, 1e3 * v->depth_m, dir, tag, v->bracket.stable_N,
             isfinite(v->bracket.failed_N) ? v->bracket.failed_N : v->bracket.stable_N);
    snprintf(name, sizeof name, "%s_overlay.gp", tag);
    AD_TRY(script(dir, name, body, rendered));
    /* broken bonds: the wall face (x, y) and the section through the legs (x, depth) */
    snprintf(body, sizeof body,
             TERMINAL "set output '%s/%s_surface.png'\nset datafile separator ','\nset grid\n"
             "set multiplot layout 1,2 title 'Depth %.0f mm: broken bonds (%zu; face area %.2f cm^2, "
             "damage depth %.1f mm)'\nset size ratio -1\nset xlabel 'x (mm)'\nset ylabel 'y (mm)'\n"
             "set title 'wall face'\nplot '%s/%s_broken.csv' every ::1 using ($2*1e3):($3*1e3) "
             "with points pt 7 ps 0.5 notitle\nset ylabel 'z (mm)'\nset title 'section y = 0'\n"
             "plot '%s/%s_broken.csv' every ::1 using ($2*1e3):($4*1e3) with points pt 7 ps 0.5 "
             "notitle\nunset multiplot\n",
             "1200,550", "1200,550", dir, tag, 1e3 * v->depth_m, v->surface.broken,
             1e4 * v->surface.face_area_m2, 1e3 * v->surface.depth_m, dir, tag, dir, tag);
    if (v->surface.broken == 0) /* gnuplot refuses an empty data file: plot nothing */
        snprintf(body, sizeof body,
                 TERMINAL "set output '%s/%s_surface.png'\nset title 'Depth %.0f mm: no bond broke'\n"
                 "unset border\nunset tics\nplot [0:1][0:1] -1 notitle\n",
                 "1200,550", "1200,550", dir, tag, 1e3 * v->depth_m);
    snprintf(name, sizeof name, "%s_surface.gp", tag);
    return script(dir, name, body, rendered);
}

ad_status ad_rig_validation_write(const ad_rig_validation *v, const char *const *tags, int n,
                                  const char *scale_name, const char *dir)
{
    if (!v || !tags || !dir || n < 1)
        return ad_fail(NULL, AD_ERR_NULL, "ad_rig_validation_write: NULL argument or no test");
    int rendered = 0, all = 1;
    for (int i = 0; i < n; i++) {
        AD_TRY(test_plots(dir, tags[i], &v[i], &rendered));
        all &= rendered;
    }
    /* Fig 7: range against recorded force per depth */
    char path[1024];
    snprintf(path, sizeof path, "%s/validation_fig7.dat", dir);
    FILE *f = fopen(path, "w");
    if (!f)
        return io_fail(path);
    fprintf(f, "# depth_mm stable_N failed_N recorded_N rope_peak_N\n");
    for (int i = 0; i < n; i++)
        fprintf(f, "%.9g %.9g %.9g %.9g %.9g\n", 1e3 * v[i].depth_m, v[i].bracket.stable_N,
                isfinite(v[i].bracket.failed_N) ? v[i].bracket.failed_N : v[i].bracket.stable_N,
                v[i].recorded_N, v[i].rope_peak_N);
    if (fclose(f) != 0)
        return io_fail(path);
    char body[2048];
    snprintf(body, sizeof body,
             TERMINAL "set output '%s/validation_fig7.png'\nset grid\nset key top left\n"
             "set xlabel 'anchoring depth (mm)'\nset ylabel 'critical anchoring force (N)'\n"
             "set title 'Simulated step-force range and recorded critical force'\nset offsets 3,3,0,0\n"
             "plot '%s/validation_fig7.dat' using 1:(($2+$3)/2):2:3 with yerrorbars lw 2 title "
             "'simulated range', '' using 1:4 with points pt 7 ps 1.5 title 'recorded', "
             "'' using 1:5 with points pt 4 ps 1.2 title 'simulated rope peak'\n",
             "900,650", "900,650", dir, dir);
    AD_TRY(script(dir, "validation_fig7.gp", body, &rendered));
    all &= rendered;
    /* the report */
    snprintf(path, sizeof path, "%s/validation.md", dir);
    if (!(f = fopen(path, "w")))
        return io_fail(path);
    fprintf(f, "# Validation: two-leg probe on the air-floating platform (%s scale)\n\n", scale_name ? scale_name : "?");
    fprintf(f, "Each recorded test is simulated at its depth: a rope pull (the recorded curve's "
               "counterpart) and the paper's step-force bracket (the simulated range). The error is "
               "100 (simulated - recorded)/recorded with the bracket's midpoint as the simulated "
               "value. Definitions: docs/validation.md and docs/recordings.md.\n\n");
    fprintf(f, "![range against recorded](validation_fig7.png)\n\n");
    fprintf(f, "| recording | depth (mm) | particles | simulated range (N) | rope peak (N) | inertial swing (N) | "
               "recorded (N) | error (%%) | inside | RMS residual (N) | stiffness error (%%) |\n"
               "|---|---|---|---|---|---|---|---|---|---|---|\n");
    double maxerr = 0, depth[64], err[64];
    int inside = 0;
    for (int i = 0; i < n; i++) {
        const ad_rig_validation *t = &v[i];
        fprintf(f, "| %s | %.0f | %zu | %.0f–%.0f | %.1f | %.1f | %.1f | %+.1f | %s | %.2f | %+.1f |\n", t->name,
                1e3 * t->depth_m, t->particles, t->bracket.stable_N, t->bracket.failed_N, t->rope_peak_N,
                t->inertial_swing_N, t->recorded_N, t->error_pct, t->inside ? "yes" : "no",
                t->compare.rms_residual, t->compare.stiffness_error_pct);
        maxerr = fmax(maxerr, fabs(t->error_pct));
        inside += t->inside;
        if (i < 64) {
            depth[i] = t->depth_m;
            err[i] = t->error_pct;
        }
    }
    fprintf(f, "\nRecorded forces inside the simulated range: %d of %d; largest error %.1f %%.\n", inside, n, maxerr);
    ad_trend tr;
    if (n >= 3 && n <= 64 && ad_trend_fit(depth, err, (size_t)n, 0.05, &tr) == AD_OK)
        fprintf(f, "Error trend with depth: %+.3g %% per mm (standard error %.3g, p = %.3g: %s).\n",
                1e-3 * tr.slope, 1e-3 * tr.slope_stderr, tr.p_value,
                tr.significant ? "significant at 5 %" : "not significant at 5 %");
    fprintf(f, "\n## Failure surfaces (the paper's Fig 8)\n\nBroken bonds during each pull: the damaged "
               "area on the wall face (4-fine-radius cells holding a bond broken within 4 fine radii of "
               "the surface) and the damage depth (95th percentile of the broken bonds' depths).\n\n"
               "| depth (mm) | bonds in the bed | broken | face area (cm²) | damage depth (mm) | deepest (mm) |\n"
               "|---|---|---|---|---|---|\n");
    for (int i = 0; i < n; i++)
        fprintf(f, "| %.0f | %zu | %zu | %.2f | %.1f | %.1f |\n", 1e3 * v[i].depth_m, v[i].bonds,
                v[i].surface.broken, 1e4 * v[i].surface.face_area_m2, 1e3 * v[i].surface.depth_m,
                1e3 * v[i].surface.max_depth_m);
    fprintf(f, "\n");
    for (int i = 0; i < n; i++)
        fprintf(f, "### %s\n\n![overlay](%s_overlay.png)\n\n![failure surface](%s_surface.png)\n\n", v[i].name,
                tags[i], tags[i]);
    if (!all)
        fprintf(f, "(gnuplot was not available for some plots: their .gp scripts are beside this file.)\n");
    if (fclose(f) != 0)
        return io_fail(path);
    return AD_OK;
}
