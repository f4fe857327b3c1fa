/* Outputs of the fixed-funnel test: the side view of the heap with the fitted flank lines
 * (gnuplot) and the heap as VTK. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "anchordem/calib.h"
#include "anchordem/record.h"
#include "calib/calib_internal.h"
#include "common/error.h"
#include "common/vec3.h"
#include "record/plot_internal.h"

/* Writes the data blocks (gnuplot "index" 0..3: particles x z R, outline x h, left and right
 * flank lines x h) for the plane at azimuth 0 through the axis; *ang_l, *ang_r get the flank
 * angles (NAN if no fit). */
static ad_status write_side_data(FILE *f, const ad_particle_view *v, const ad_repose_measure_def *md,
                                 const ad_repose_measure *m, double *ang_l, double *ang_r)
{
    const double ax = m->axis_x_m, top = m->heap_height_m, floor_z = md->floor_z_m;
    double dsum = 0, smax = 0;
    size_t cnt = 0;
    for (size_t i = 0; i < v->n; i++)
        if (v->z[i] > floor_z) {
            dsum += 2 * v->radius[i];
            smax = fmax(smax, fabs(v->x[i] - ax) + v->radius[i]);
            cnt++;
        }
    if (cnt == 0)
        return ad_fail(NULL, AD_ERR_STATE, "repose plot: no particle above the floor");
    const double bin = md->bin_m > 0 ? md->bin_m : dsum / (double)cnt;
    const int nb = (int)ceil(smax / bin) + 1;
    double *pos = malloc((size_t)(2 * nb) * sizeof *pos), *hgt = malloc((size_t)(2 * nb) * sizeof *hgt);
    double *xs = malloc((size_t)(2 * nb) * sizeof *xs), *ys = malloc((size_t)(2 * nb) * sizeof *ys);
    if (!pos || !hgt || !xs || !ys) {
        free(pos), free(hgt), free(xs), free(ys);
        return ad_fail(NULL, AD_ERR_NOMEM, "repose plot: no memory");
    }
    for (int q = 0; q < 2 * nb; q++) {
        hgt[q] = -INFINITY;
        pos[q] = (q - nb + 0.5) * bin;
    }
    fprintf(f, "# particles: x_m z_m radius_m (projected on the plane y = axis)\n");
    for (size_t i = 0; i < v->n; i++) {
        if (v->z[i] <= floor_z)
            continue;
        const double s = v->x[i] - ax;
        fprintf(f, "%.6g %.6g %.6g\n", s, v->z[i] - floor_z, v->radius[i]);
        const int q = (int)floor(s / bin) + nb;
        if (q >= 0 && q < 2 * nb)
            hgt[q] = fmax(hgt[q], v->z[i] + v->radius[i] - floor_z);
    }
    fprintf(f, "\n\n# outline: x_m height_m\n");
    for (int q = 0; q < 2 * nb; q++)
        if (isfinite(hgt[q]))
            fprintf(f, "%.6g %.6g\n", pos[q], hgt[q]);
    const double lo = md->fit_lo * top, hi = md->fit_hi * top;
    for (int side = 0; side < 2; side++) {
        double a, c;
        double *ang = side ? ang_r : ang_l;
        *ang = NAN;
        fprintf(f, "\n\n# %s flank fit: x_m height_m\n", side ? "right" : "left");
        if (ad_repose_flank_fit(pos + side * nb, hgt + side * nb, nb, lo, hi, xs, ys, &a, &c) && c != 0) {
            *ang = fabs(atan(c)) * 180.0 / AD_PI;
            fprintf(f, "%.6g %.6g\n%.6g %.6g\n", (0 - a) / c, 0.0, (top - a) / c, top);
        } else {
            fprintf(f, "0 0\n");
        }
    }
    free(pos), free(hgt), free(xs), free(ys);
    return ferror(f) ? ad_fail(NULL, AD_ERR_IO, "repose plot: write failed: %s", strerror(errno)) : AD_OK;
}

ad_status ad_repose_plot(const ad_repose_result *r, const char *png_path, int *rendered)
{
    if (rendered)
        *rendered = 0;
    if (!r || !png_path)
        return ad_fail(NULL, AD_ERR_NULL, "ad_repose_plot: an argument is NULL");
    if (!r->heap)
        return ad_fail(NULL, AD_ERR_STATE, "ad_repose_plot: the result has no heap");
    if (!*png_path || strpbrk(png_path, "\n\r'"))
        return ad_fail(NULL, AD_ERR_INVALID, "ad_repose_plot: png_path '%s' must be one line without quotes",
                       png_path);
    const size_t plen = strlen(png_path) + 8;
    char *dat = malloc(plen), *gp = malloc(plen);
    if (!dat || !gp) {
        free(dat), free(gp);
        return ad_fail(NULL, AD_ERR_NOMEM, "ad_repose_plot: no memory");
    }
    snprintf(dat, plen, "%s.dat", png_path);
    snprintf(gp, plen, "%s.gp", png_path);
    ad_status st = AD_OK;
    FILE *f = fopen(dat, "w");
    double al = NAN, ar = NAN;
    if (!f) {
        st = ad_fail(NULL, AD_ERR_IO, "ad_repose_plot: cannot write '%s': %s", dat, strerror(errno));
    } else {
        ad_particle_view v;
        ad_bed_view(r->heap, &v);
        ad_repose_measure_def md = r->def.measure;
        md.floor_z_m = 0;
        st = write_side_data(f, &v, &md, &r->angle, &al, &ar);
        if (fclose(f) != 0 && st == AD_OK)
            st = ad_fail(NULL, AD_ERR_IO, "ad_repose_plot: closing '%s' failed", dat);
    }
    if (st == AD_OK) {
        f = fopen(gp, "w");
        if (!f) {
            st = ad_fail(NULL, AD_ERR_IO, "ad_repose_plot: cannot write '%s': %s", gp, strerror(errno));
        } else {
            fprintf(f,
                    "# gnuplot script written by libanchordem: side view of the heap\n"
                    "if (strstrt(GPVAL_TERMINALS, 'pngcairo') > 0) "
                    "{ set terminal pngcairo size 1200,600 noenhanced } "
                    "else { set terminal png size 1200,600 noenhanced }\n"
                    "set output '%s'\nset size ratio -1\nset grid\n"
                    "set xlabel 'x - axis (m)'\nset ylabel 'height above the plate (m)'\n"
                    "set title 'Angle of repose %.2f deg +- %.2f over %d azimuths (height fit %.2f); "
                    "this plane: left %.2f, right %.2f deg'\n"
                    "set style fill solid 0.5 noborder\n"
                    "plot '%s' index 0 using 1:2:3 with circles lc rgb '#9aa6b2' title 'particles (projected)', \\\n"
                    "     '' index 1 using 1:2 with linespoints lc rgb '#1f4e79' pt 7 ps 0.6 title 'outline', \\\n"
                    "     '' index 2 using 1:2 with lines lw 3 lc rgb '#c0392b' title 'left flank fit', \\\n"
                    "     '' index 3 using 1:2 with lines lw 3 lc rgb '#e67e22' title 'right flank fit'\n",
                    png_path, r->angle.angle_deg, r->angle.angle_spread_deg, r->def.measure.n_azimuths,
                    r->angle.height_fit_angle_deg, al, ar, dat);
            if ((ferror(f) | fclose(f)) != 0)
                st = ad_fail(NULL, AD_ERR_IO, "ad_repose_plot: writing '%s' failed", gp);
        }
    }
    if (st == AD_OK)
        ad_plot_render(gp, png_path, rendered);
    free(dat), free(gp);
    return st;
}

ad_status ad_repose_write_vtk(const ad_repose_result *r, const char *dir, const char *basename)
{
    if (!r || !dir || !basename)
        return ad_fail(NULL, AD_ERR_NULL, "ad_repose_write_vtk: an argument is NULL");
    if (!r->heap)
        return ad_fail(NULL, AD_ERR_STATE, "ad_repose_write_vtk: the result has no heap");
    ad_vtk_series *s = NULL;
    AD_TRY(ad_vtk_series_create(dir, basename, &s));
    ad_particle_view v;
    ad_status st = ad_bed_view(r->heap, &v);
    if (st == AD_OK)
        st = ad_vtk_series_write(s, &v);
    ad_vtk_series_destroy(s);
    return st;
}
