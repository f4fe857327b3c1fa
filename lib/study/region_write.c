/* Writing the stable anchoring region: CSV, the paper's Table 4 as Markdown, a VTK surface
 * of the critical-force vectors over all azimuths (three-fold symmetry and the mirror planes
 * of a three-leg probe), and gnuplot PNGs of its projections. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "anchordem/record.h"
#include "anchordem/study.h"
#include "common/error.h"
#include "common/vec3.h"
#include "study/study_internal.h"

void ad_stable_region_free(ad_stable_region *r)
{
    if (!r)
        return;
    free(r->point);
    r->point = NULL;
    r->n = 0;
}

static FILE *open_out(const char *dir, const char *name, char *path, size_t len)
{
    snprintf(path, len, "%s/%s", dir, name);
    return fopen(path, "w");
}

static ad_status io_fail(const char *path)
{
    return ad_fail(NULL, AD_ERR_IO, "stable region: cannot write '%s': %s", path, strerror(errno));
}

double ad_region_point_mid(const ad_region_point *p)
{
    const ad_bracket *b = &p->critical.bracket;
    return isfinite(b->failed_N) ? 0.5 * (b->stable_N + b->failed_N) : b->stable_N;
}

static int cmp_d(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static int uniq(double *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, cmp_d);
    int m = 0;
    for (int i = 0; i < n; i++)
        if (m == 0 || fabs(v[i] - v[m - 1]) > 1e-9)
            v[m++] = v[i];
    return m;
}

const ad_region_point *ad_region_point_find(const ad_stable_region *r, double h, double v)
{
    for (int i = 0; i < r->n; i++)
        if (fabs(r->point[i].horizontal_deg - h) < 1e-9 && fabs(r->point[i].vertical_deg - v) < 1e-9)
            return &r->point[i];
    /* a vertical load (v = 0) is the same for every h */
    if (fabs(v) < 1e-9)
        for (int i = 0; i < r->n; i++)
            if (fabs(r->point[i].vertical_deg) < 1e-9)
                return &r->point[i];
    return NULL;
}

/* Fundamental-domain angle of azimuth φ (deg from leg 1) for a three-leg probe: [0, 60]. */
static double fold(double phi)
{
    double a = fmod(phi, 120.0);
    if (a < 0)
        a += 120.0;
    return a > 60.0 ? 120.0 - a : a;
}

ad_status ad_stable_region_write(const ad_stable_region *r, const char *dir)
{
    if (!r || !dir)
        return ad_fail(NULL, AD_ERR_NULL, "ad_stable_region_write: NULL argument");
    if (r->n <= 0)
        return ad_fail(NULL, AD_ERR_STATE, "stable region: no points to write");
    char path[4096];
    FILE *f = open_out(dir, "stable_region.csv", path, sizeof path);
    if (!f)
        return io_fail(path);
    fprintf(f, "# title: stable anchoring region (critical anchoring force per direction)\n"
               "# units: angles in degrees, forces in N\n"
               "horizontal_deg,vertical_deg,direction_x,direction_y,direction_z,stable_N,failed_N,"
               "ramp_estimate_N,closure_N,trials,pullout_order\n");
    for (int i = 0; i < r->n; i++) {
        const ad_region_point *p = &r->point[i];
        const ad_critical_result *c = &p->critical;
        fprintf(f, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%d,%s\n",
                p->horizontal_deg, p->vertical_deg, p->direction.x, p->direction.y, p->direction.z,
                c->bracket.stable_N, c->bracket.failed_N, c->ramp_estimate_N, p->closure_N,
                c->bracket.trials, ad_pullout_sequence(&c->failed, 3, 0.02));
    }
    if (fclose(f) != 0)
        return io_fail(path);

    /* Table 4 layout */
    double hs[256], vs[256];
    int nh = 0, nv = 0;
    for (int i = 0; i < r->n && i < 256; i++) {
        hs[nh++] = r->point[i].horizontal_deg;
        vs[nv++] = r->point[i].vertical_deg;
    }
    nh = uniq(hs, nh);
    nv = uniq(vs, nv);
    if (!(f = open_out(dir, "table4.md", path, sizeof path)))
        return io_fail(path);
    fprintf(f, "| vertical \\ horizontal |");
    for (int j = 0; j < nh; j++)
        fprintf(f, " %g° |", hs[j]);
    fprintf(f, "\n|---|");
    for (int j = 0; j < nh; j++)
        fprintf(f, "---|");
    fprintf(f, "\n");
    for (int i = 0; i < nv; i++) {
        fprintf(f, "| %g° |", vs[i]);
        for (int j = 0; j < nh; j++) {
            const ad_region_point *p = ad_region_point_find(r, hs[j], vs[i]);
            if (p && isfinite(p->critical.bracket.failed_N))
                fprintf(f, " %g–%g N |", p->critical.bracket.stable_N, p->critical.bracket.failed_N);
            else if (p)
                fprintf(f, " > %g N |", p->critical.bracket.stable_N);
            else
                fprintf(f, " – |");
        }
        fprintf(f, "\n");
    }
    if (fclose(f) != 0)
        return io_fail(path);

    /* surface over all azimuths: the fundamental-domain angles unfolded by symmetry */
    double phis[512];
    int np = 0;
    for (int k = 0; k < 3; k++)
        for (int j = 0; j < nh; j++) {
            if (np < 510) phis[np++] = fmod(120.0 * k + hs[j] + 360.0, 360.0);
            if (np < 510) phis[np++] = fmod(120.0 * k - hs[j] + 720.0, 360.0);
        }
    np = uniq(phis, np);
    if (!(f = open_out(dir, "stable_region.vtk", path, sizeof path)))
        return io_fail(path);
    fprintf(f, "# vtk DataFile Version 3.0\nstable anchoring region (critical force vectors, N)\n"
               "ASCII\nDATASET POLYDATA\nPOINTS %d double\n", nv * np + 1);
    fprintf(f, "0 0 0\n");
    for (int i = 0; i < nv; i++)
        for (int j = 0; j < np; j++) {
            const ad_region_point *p = ad_region_point_find(r, fold(phis[j]), vs[i]);
            const double F = p ? ad_region_point_mid(p) : 0.0;
            const ad_vec3 d = ad_load_direction(phis[j], vs[i], 0.0);
            fprintf(f, "%.9g %.9g %.9g\n", F * d.x, F * d.y, F * d.z);
        }
    const int nq = (nv - 1) * np;
    fprintf(f, "POLYGONS %d %d\n", nq, 5 * nq);
    for (int i = 0; i + 1 < nv; i++)
        for (int j = 0; j < np; j++) {
            const int a = 1 + i * np + j, b = 1 + i * np + (j + 1) % np;
            fprintf(f, "4 %d %d %d %d\n", a, b, b + np, a + np);
        }
    fprintf(f, "POINT_DATA %d\nSCALARS critical_force_N double 1\nLOOKUP_TABLE default\n0\n", nv * np + 1);
    for (int i = 0; i < nv; i++)
        for (int j = 0; j < np; j++) {
            const ad_region_point *p = ad_region_point_find(r, fold(phis[j]), vs[i]);
            fprintf(f, "%.9g\n", p ? ad_region_point_mid(p) : 0.0);
        }
    if (fclose(f) != 0)
        return io_fail(path);

    /* plot data: horizontal projection per vertical angle, vertical section through leg 1 */
    if (!(f = open_out(dir, "region_horizontal.dat", path, sizeof path)))
        return io_fail(path);
    for (int i = 0; i < nv; i++) {
        if (vs[i] < 1e-9)
            continue;
        fprintf(f, "# vertical_deg %g\n", vs[i]);
        for (int j = 0; j <= np; j++) {
            const double phi = phis[j % np];
            const ad_region_point *p = ad_region_point_find(r, fold(phi), vs[i]);
            const double F = p ? ad_region_point_mid(p) : 0.0;
            const ad_vec3 d = ad_load_direction(phi, vs[i], 0.0);
            fprintf(f, "%.9g %.9g\n", F * d.x, F * d.y);
        }
        fprintf(f, "\n\n");
    }
    if (fclose(f) != 0)
        return io_fail(path);
    if (!(f = open_out(dir, "region_vertical.dat", path, sizeof path)))
        return io_fail(path);
    /* the plane through leg 1: azimuth 0 (h = 0) on +x, azimuth 180 (h = 60) on −x */
    for (int side = 0; side < 2; side++)
        for (int i = 0; i < nv; i++) {
            const int ii = side == 0 ? i : nv - 1 - i;
            const double phi = side == 0 ? 180.0 : 0.0;
            const ad_region_point *p = ad_region_point_find(r, fold(phi), vs[ii]);
            const double F = p ? ad_region_point_mid(p) : 0.0;
            const ad_vec3 d = ad_load_direction(phi, vs[ii], 0.0);
            fprintf(f, "%.9g %.9g\n", F * d.x, F * d.z);
        }
    if (fclose(f) != 0)
        return io_fail(path);
    if (!(f = open_out(dir, "region_3d.dat", path, sizeof path)))
        return io_fail(path);
    for (int i = 0; i < nv; i++) {
        for (int j = 0; j <= np; j++) {
            const double phi = phis[j % np];
            const ad_region_point *p = ad_region_point_find(r, fold(phi), vs[i]);
            const double F = p ? ad_region_point_mid(p) : 0.0;
            const ad_vec3 d = ad_load_direction(phi, vs[i], 0.0);
            fprintf(f, "%.9g %.9g %.9g\n", F * d.x, F * d.y, F * d.z);
        }
        fprintf(f, "\n");
    }
    if (fclose(f) != 0)
        return io_fail(path);
    if (!(f = open_out(dir, "region_plots.gp", path, sizeof path)))
        return io_fail(path);
    /* paths in the script are dir-relative names joined to dir (no chdir: threads) */
    fprintf(f, "set terminal pngcairo size 800,700\nset size ratio -1\nset grid\n"
               "set xlabel 'F_x (N)'\nset ylabel 'F_y (N)'\nset output '%s/region_horizontal.png'\n"
               "set title 'Stable anchoring region: horizontal projection (leg 1 along +x)'\nplot ",
            dir);
    int block = 0;
    for (int i = 0; i < nv; i++) {
        if (vs[i] < 1e-9)
            continue;
        fprintf(f, "%s'%s/region_horizontal.dat' index %d with linespoints title 'vertical %g deg'",
                block ? ", " : "", dir, block, vs[i]);
        block++;
    }
    if (!block)
        fprintf(f, "0 notitle");
    fprintf(f, "\nset output '%s/region_vertical.png'\nset xlabel 'F_x (N)'\nset ylabel 'F_z (N)'\n"
               "set title 'Stable anchoring region: vertical section through leg 1'\n"
               "plot '%s/region_vertical.dat' with linespoints title 'critical force'\n", dir, dir);
    fprintf(f, "set output '%s/region_3d.png'\nset size noratio\nset view 60,30\nset xlabel 'F_x'\n"
               "set ylabel 'F_y'\nset zlabel 'F_z'\nset title 'Stable anchoring region (N)'\n"
               "splot '%s/region_3d.dat' with lines title ''\n", dir, dir);
    if (fclose(f) != 0)
        return io_fail(path);
    return ad_plot_script(path, NULL);
}
