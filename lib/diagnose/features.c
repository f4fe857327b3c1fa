/* Features of a pull-out curve (peak, its time and displacement, initial stiffness, onset,
 * offset before contact, anchor asymmetry) and its phases (mismatch.md B3). */
#include <math.h>
#include <string.h>

#include "diagnose/diagnose_internal.h"

/* least-squares slope of f against a over the rows of [i0, ip] whose force lies within
   10–50 % of f[ip] */
static double loading_slope(const double *a, const double *f, size_t i0, size_t ip)
{
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    size_t m = 0;
    for (size_t i = i0; i <= ip; i++)
        if (f[i] >= 0.1 * f[ip] && f[i] <= 0.5 * f[ip]) {
            sx += a[i];
            sy += f[i];
            sxx += a[i] * a[i];
            sxy += a[i] * f[i];
            m++;
        }
    const double den = m * sxx - sx * sx;
    return m >= 2 && den > 0 ? (m * sxy - sx * sy) / den : NAN;
}

void dg_features_of(const double *t, const double *const ch[DG_NCH], size_t n, double onset_frac,
                    dg_features *out)
{
    memset(out, 0, sizeof *out);
    const double *f = ch[DG_F], *x = ch[DG_X];
    size_t ip = 0;
    for (size_t i = 1; i < n; i++)
        if (f[i] > f[ip])
            ip = i;
    out->peak_N = f[ip];
    out->peak_time_s = t[ip];
    /* onset: first crossing of onset_frac·peak, interpolated */
    const double thr = onset_frac * f[ip];
    size_t i0 = 0;
    while (i0 < ip && f[i0] < thr)
        i0++;
    out->onset_s = i0 == 0 ? t[0]
                           : t[i0 - 1] + (thr - f[i0 - 1]) / (f[i0] - f[i0 - 1]) * (t[i0] - t[i0 - 1]);
    /* offset before contact: mean force of the rows before the onset that lie in its first
     * half in time (the rope is certainly slack there) */
    double sum = 0;
    size_t m = 0;
    for (size_t i = 0; i < i0 && t[i] < 0.5 * (t[0] + out->onset_s); i++) {
        sum += f[i];
        m++;
    }
    out->has_offset = m >= 3;
    out->offset_N = m ? sum / m : 0.0;
    out->has_x = x != NULL;
    if (x)
        out->peak_x_m = x[ip] - x[0];
    /* initial stiffness: slope of force against displacement (else time), 10–50 % of peak;
       with a displacement, the slope against time too (the loading rate, for the map): a
       rope or rig compliance outside the probe lowers the rate, k_r k_s/(k_r + k_s) v, and
       leaves the force against the probe's displacement as it was; a sensor gain scales both.
       The rate is not among the acceptance's features (dg_feature_shift_toward): there it
       gave a sensor gain of 0.93 fitted to a rope 0.905 as stiff the 2 σ move it lacked
       (docs/diagnosis.md §13, 2026-12-24) */
    out->k0 = loading_slope(x ? x : t, f, i0, ip);
    out->load_rate = x ? loading_slope(t, f, i0, ip) : NAN;
    if (ch[DG_A1] && ch[DG_A2]) {
        const double s = ch[DG_A1][ip] + ch[DG_A2][ip];
        out->has_asym = s > 0;
        out->asym = s > 0 ? (ch[DG_A2][ip] - ch[DG_A1][ip]) / s : 0.0;
    }
    const size_t tail = n / 10 ? n / 10 : 1;
    double fr = 0;
    for (size_t i = n - tail; i < n; i++)
        fr += f[i];
    out->residual_N = fr / (double)tail;
}

void dg_phases_find(const double *f, size_t n, double onset_frac, dg_phases *out)
{
    size_t ip = 0;
    for (size_t i = 1; i < n; i++)
        if (f[i] > f[ip])
            ip = i;
    const double pk = f[ip];
    size_t i0 = 0;
    while (i0 < ip && f[i0] < onset_frac * pk)
        i0++;
    size_t i90 = i0;
    while (i90 < ip && f[i90] < 0.9 * pk)
        i90++;
    size_t i90b = ip;
    while (i90b + 1 < n && f[i90b + 1] >= 0.9 * pk)
        i90b++;
    /* the final level: the mean of the last 10 % of the rows; the residual phase starts where
     * the force first comes within 10 % of the peak of it after the peak */
    size_t tail = n / 10 ? n / 10 : 1;
    double fin = 0;
    for (size_t i = n - tail; i < n; i++)
        fin += f[i];
    fin /= (double)tail;
    size_t ir = i90b + 1;
    while (ir < n && fabs(f[ir] - fin) > 0.1 * pk)
        ir++;
    if (ir > n)
        ir = n;
    const size_t b[AD_PHASE_COUNT + 1] = {0, i0, i90, i90b + 1 < n ? i90b + 1 : n, ir, n};
    for (int p = 0; p < AD_PHASE_COUNT; p++) {
        out->start[p] = b[p];
        out->end[p] = b[p + 1] > b[p] ? b[p + 1] : b[p];
    }
}

/* Noise sd of channel ch at grid point i (σ, or with the emulator's term σ² + a_i²), and the
 * long-run sd over the grid points [a, b) (σ times the AR(1) inflation infl, or the mean of
 * the two components' long-run variance). */
static double sd_at(const dg_cond *c, int ch, size_t i)
{
    return c->emu_on ? sqrt(dg_noise_var(c, ch, i)) : c->sigma[ch];
}

static double lr_sd(const dg_cond *c, int ch, size_t a, size_t b, double infl)
{
    if (!c->emu_on || b <= a)
        return infl * c->sigma[ch];
    double s = 0;
    for (size_t i = a; i < b; i++)
        s += dg_noise_lrv(c, ch, i);
    return sqrt(s / (double)(b - a));
}

void dg_feature_sigma(const dg_cond *c, double onset_frac, dg_features *sig)
{
    memset(sig, 0, sizeof *sig);
    const double *t = c->tg, *f = c->y[DG_F];
    const size_t n = c->n;
    const double rho = c->rho[DG_F];
    const double dt = (t[n - 1] - t[0]) / (double)(n - 1);
    size_t ip = 0;
    for (size_t i = 1; i < n; i++)
        if (f[i] > f[ip])
            ip = i;
    /* peak: one reading's noise plus the seeds' scatter */
    const double sp = sd_at(c, DG_F, ip);
    sig->peak_N = sqrt(sp * sp + c->seed_peak_sd_N * c->seed_peak_sd_N);
    /* peak time: half the width of the top within 2σ of the peak */
    size_t a = ip, b = ip;
    while (a > 0 && f[a - 1] >= f[ip] - 2 * sp)
        a--;
    while (b + 1 < n && f[b + 1] >= f[ip] - 2 * sp)
        b++;
    sig->peak_time_s = fmax(dt, 0.5 * (t[b] - t[a]));
    if (c->has[DG_X]) {
        const double *x = c->y[DG_X], sx = sd_at(c, DG_X, ip);
        sig->peak_x_m = sqrt(sx * sx + 0.25 * (x[b] - x[a]) * (x[b] - x[a]));
        sig->has_x = 1;
    }
    /* stiffness: the least-squares slope's standard error σ/√Σ(a − ā)² over 10–50 %; the
       loading rate's (with a displacement) the same over the rows' times */
    const double *ab = c->has[DG_X] ? c->y[DG_X] : t;
    double s1 = 0, s2 = 0, t1 = 0, t2 = 0;
    size_t m = 0, i50 = ip, i10 = ip;
    for (size_t i = 0; i <= ip; i++)
        if (f[i] >= 0.1 * f[ip] && f[i] <= 0.5 * f[ip]) {
            s1 += ab[i];
            s2 += ab[i] * ab[i];
            t1 += t[i];
            t2 += t[i] * t[i];
            m++;
            i50 = i;
            i10 = i < i10 ? i : i10;
        }
    const double sxx = m ? s2 - s1 * s1 / m : 0, stt = m ? t2 - t1 * t1 / m : 0;
    const double infl = sqrt((1 + rho) / (1 - rho)); /* AR(1): fewer independent points */
    const double sd_load = lr_sd(c, DG_F, i10, i50 + 1, infl);
    sig->k0 = sxx > 0 ? sd_load / sqrt(sxx) : INFINITY;
    sig->load_rate = !c->has[DG_X] ? NAN : stt > 0 ? sd_load / sqrt(stt) : INFINITY;
    /* onset: σ over the loading rate between the onset and 50 % of the peak, with the
       sampling's own share: the crossing is interpolated between two rows (dg_features_of),
       so it is not quantised to the row spacing dt, but where the curve bends within a row
       the straight line between them misplaces it by up to a fraction of dt; dt/√12 (the sd
       of a uniform phase in a row) stands for that. Until 2026-12-23 the σ was at least dt,
       the crossing's resolution without interpolation: at 5 kHz 0.2 ms, so a delay of 0.31 ms
       moved the onset by 1.6 σ and failed the feature test where its ΔBIC was 1572 (§13) */
    size_t i0 = 0;
    while (i0 < ip && f[i0] < onset_frac * f[ip])
        i0++;
    const double rate = i50 > i0 ? (f[i50] - f[i0]) / (t[i50] - t[i0]) : 0;
    sig->onset_s = rate > 0 ? hypot(sd_at(c, DG_F, i0) / rate, dt / sqrt(12.0)) : INFINITY;
    /* offset: the mean of the readings before contact */
    size_t np = 0;
    for (size_t i = 0; i < i0 && t[i] < 0.5 * (t[0] + t[i0]); i++)
        np++;
    sig->has_offset = np >= 3;
    sig->offset_N = np ? lr_sd(c, DG_F, 0, np, infl) / sqrt((double)np) : INFINITY;
    const size_t tail = n / 10 ? n / 10 : 1;
    sig->residual_N = lr_sd(c, DG_F, n - tail, n, infl) / sqrt((double)tail);
    if (c->has[DG_A1] && c->has[DG_A2]) {
        const double s = c->y[DG_A1][ip] + c->y[DG_A2][ip];
        sig->has_asym = s > 0;
        sig->asym = s > 0 ? hypot(sd_at(c, DG_A1, ip), sd_at(c, DG_A2, ip)) / s : INFINITY;
    }
}

double dg_feature_shift(const dg_features *a, const dg_features *b, const dg_features *sig,
                        const char **name)
{
    return dg_feature_shift_toward(a, b, NULL, sig, name);
}

double dg_feature_shift_toward(const dg_features *a, const dg_features *b, const dg_features *rec,
                               const dg_features *sig, const char **name)
{
    double best = 0;
    const char *which = "none";
    /* with rec: only a feature the recording supports, nearer to a than to b */
#define DG_SHIFT(field, label, cond)                                                          \
    do {                                                                                      \
        if ((cond) && sig->field > 0 && isfinite(a->field) && isfinite(b->field) &&          \
            (!rec || (isfinite(rec->field) && fabs(rec->field - a->field) < fabs(rec->field - b->field)))) { \
            const double z = fabs(a->field - b->field) / sig->field;                          \
            if (z > best) {                                                                   \
                best = z;                                                                     \
                which = label;                                                                \
            }                                                                                 \
        }                                                                                     \
    } while (0)
    DG_SHIFT(peak_N, "peak_N", 1);
    DG_SHIFT(peak_time_s, "peak_time_s", 1);
    DG_SHIFT(peak_x_m, "peak_displacement_m", a->has_x && b->has_x && sig->has_x && (!rec || rec->has_x));
    DG_SHIFT(k0, "stiffness", 1);
    DG_SHIFT(onset_s, "onset_s", 1);
    DG_SHIFT(residual_N, "residual_N", 1);
    DG_SHIFT(offset_N, "offset_before_contact_N",
             a->has_offset && b->has_offset && sig->has_offset && (!rec || rec->has_offset));
    DG_SHIFT(asym, "anchor_asymmetry", a->has_asym && b->has_asym && sig->has_asym && (!rec || rec->has_asym));
#undef DG_SHIFT
    if (name)
        *name = which;
    return best;
}
