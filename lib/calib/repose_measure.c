/* Angle of repose of a heap from particle positions: outline projections on vertical planes
 * with a line fitted to each flank (the image method), and the surface-height-vs-radius fit
 * (physics.md §7.1). Least squares by gsl_fit_linear. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_fit.h>
#include <gsl/gsl_statistics_double.h>

#include "anchordem/calib.h"
#include "calib/calib_internal.h"
#include "common/error.h"
#include "common/vec3.h"

ad_repose_measure_def ad_repose_measure_def_default(void)
{
    ad_repose_measure_def d;
    memset(&d, 0, sizeof d);
    d.auto_axis = 1;
    d.n_azimuths = 12;
    d.fit_lo = 0.2;
    d.fit_hi = 0.8;
    return d;
}

int ad_repose_flank_fit(const double *x, const double *h, int n, double lo, double hi, double *xs, double *ys,
                        double *a, double *c)
{
    int m = 0;
    for (int k = 0; k < n; k++)
        if (isfinite(h[k]) && h[k] >= lo && h[k] <= hi) {
            xs[m] = x[k];
            ys[m] = h[k];
            m++;
        }
    if (m < 3)
        return 0;
    double c00, c01, c11, ss;
    gsl_fit_linear(xs, 1, ys, 1, (size_t)m, a, c, &c00, &c01, &c11, &ss);
    return 1;
}

/* Fits y = a + c x over the bins whose height lies in [lo, hi]; returns |atan c| in degrees,
 * or NAN with fewer than 3 bins. */
static double flank_angle(const double *x, const double *h, int n, double lo, double hi, double *xs, double *ys)
{
    double a, c;
    if (!ad_repose_flank_fit(x, h, n, lo, hi, xs, ys, &a, &c))
        return NAN;
    return fabs(atan(c)) * 180.0 / AD_PI;
}

ad_status ad_repose_measure_heap(const ad_particle_view *v, const ad_repose_measure_def *d, ad_repose_measure *out)
{
    if (!v || !d || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_repose_measure_heap: NULL argument");
    memset(out, 0, sizeof *out);
    if (d->n_azimuths < 4 || d->n_azimuths > 72)
        return ad_fail(NULL, AD_ERR_INVALID, "repose: n_azimuths = %d; must be in 4..72", d->n_azimuths);
    if (!(d->fit_lo >= 0 && d->fit_lo < d->fit_hi && d->fit_hi <= 1))
        return ad_fail(NULL, AD_ERR_INVALID, "repose: flank band [%g, %g]; must satisfy 0 <= fit_lo < fit_hi <= 1",
                       d->fit_lo, d->fit_hi);
    if (!(d->bin_m >= 0) || !isfinite(d->bin_m) || !isfinite(d->floor_z_m))
        return ad_fail(NULL, AD_ERR_INVALID, "repose: bin_m = %g m, floor_z_m = %g m; bin must be >= 0", d->bin_m,
                       d->floor_z_m);
    /* particles above the floor, the axis, the bin width */
    double cx = 0, cy = 0, dsum = 0, top = 0;
    size_t m = 0;
    for (size_t i = 0; i < v->n; i++)
        if (v->z[i] > d->floor_z_m) {
            cx += v->x[i];
            cy += v->y[i];
            dsum += 2 * v->radius[i];
            top = fmax(top, v->z[i] + v->radius[i] - d->floor_z_m);
            m++;
        }
    if (m < 10)
        return ad_fail(NULL, AD_ERR_STATE, "repose: %zu particles above the floor; need at least 10", m);
    const double ax = d->auto_axis ? cx / (double)m : d->axis_x_m;
    const double ay = d->auto_axis ? cy / (double)m : d->axis_y_m;
    const double bin = d->bin_m > 0 ? d->bin_m : dsum / (double)m;
    double rmax = 0;
    for (size_t i = 0; i < v->n; i++)
        if (v->z[i] > d->floor_z_m)
            rmax = fmax(rmax, hypot(v->x[i] - ax, v->y[i] - ay) + v->radius[i]);
    const int nb = (int)ceil(rmax / bin) + 1; /* bins per side */
    const int na = d->n_azimuths;
    double *hgt = malloc((size_t)(2 * nb) * sizeof *hgt), *pos = malloc((size_t)(2 * nb) * sizeof *pos);
    double *xs = malloc((size_t)(2 * nb) * sizeof *xs), *ys = malloc((size_t)(2 * nb) * sizeof *ys);
    double *ang = malloc((size_t)(2 * na) * sizeof *ang), *ang2 = malloc((size_t)na * sizeof *ang2);
    if (!hgt || !pos || !xs || !ys || !ang || !ang2) {
        free(hgt), free(pos), free(xs), free(ys), free(ang), free(ang2);
        return ad_fail(NULL, AD_ERR_NOMEM, "repose: no memory");
    }
    const double lo = d->fit_lo * top, hi = d->fit_hi * top;
    int n_ang = 0, n_ang2 = 0;
    for (int k = 0; k < na; k++) {
        /* image method: the outline seen across the plane at azimuth φ (φ over 180°) */
        const double phi = AD_PI * k / na, ex = cos(phi), ey = sin(phi);
        for (int q = 0; q < 2 * nb; q++) {
            hgt[q] = -INFINITY;
            pos[q] = (q - nb + 0.5) * bin;
        }
        for (size_t i = 0; i < v->n; i++) {
            if (v->z[i] <= d->floor_z_m)
                continue;
            const double s = (v->x[i] - ax) * ex + (v->y[i] - ay) * ey;
            int q = (int)floor(s / bin) + nb;
            if (q >= 0 && q < 2 * nb)
                hgt[q] = fmax(hgt[q], v->z[i] + v->radius[i] - d->floor_z_m);
        }
        const double a_left = flank_angle(pos, hgt, nb, lo, hi, xs, ys);
        const double a_right = flank_angle(pos + nb, hgt + nb, nb, lo, hi, xs, ys);
        if (isfinite(a_left) && isfinite(a_right)) {
            ang[n_ang++] = 0.5 * (a_left + a_right);
            out->fits += 2;
        } else if (isfinite(a_left) || isfinite(a_right)) {
            ang[n_ang++] = isfinite(a_left) ? a_left : a_right;
            out->fits += 1;
        }
        /* height method: 120° sectors centred on 2φ (wide enough that every radial bin of the
         * flank holds surface particles), surface height per radial bin */
        const double th0 = 2 * AD_PI * k / na - AD_PI / 3, th1 = th0 + 2 * AD_PI / 3;
        for (int q = 0; q < nb; q++) {
            hgt[q] = -INFINITY;
            pos[q] = (q + 0.5) * bin;
        }
        for (size_t i = 0; i < v->n; i++) {
            if (v->z[i] <= d->floor_z_m)
                continue;
            double th = atan2(v->y[i] - ay, v->x[i] - ax);
            if (th < th0)
                th += 2 * AD_PI;
            if (th < th0 || th >= th1)
                continue;
            int q = (int)floor(hypot(v->x[i] - ax, v->y[i] - ay) / bin);
            if (q < nb)
                hgt[q] = fmax(hgt[q], v->z[i] + v->radius[i] - d->floor_z_m);
        }
        const double a2 = flank_angle(pos, hgt, nb, lo, hi, xs, ys);
        if (isfinite(a2))
            ang2[n_ang2++] = a2;
    }
    free(hgt), free(pos), free(xs), free(ys);
    if (n_ang == 0 || n_ang2 == 0) {
        free(ang), free(ang2);
        return ad_fail(NULL, AD_ERR_STATE, "repose: no flank had 3 outline bins between %g and %g m", lo, hi);
    }
    out->angle_deg = gsl_stats_mean(ang, 1, (size_t)n_ang);
    out->angle_spread_deg = n_ang > 1 ? gsl_stats_sd(ang, 1, (size_t)n_ang) : 0.0;
    out->height_fit_angle_deg = gsl_stats_mean(ang2, 1, (size_t)n_ang2);
    out->height_fit_spread_deg = n_ang2 > 1 ? gsl_stats_sd(ang2, 1, (size_t)n_ang2) : 0.0;
    out->heap_height_m = top;
    out->axis_x_m = ax;
    out->axis_y_m = ay;
    free(ang), free(ang2);
    return AD_OK;
}
