/* Bracket search for the critical load on a grid of resolution_N: grow or shrink from the
 * first guess (in doubling steps) until one load holds and one fails, then bisect on the grid. */
#include <math.h>

#include "anchordem/study.h"
#include "common/error.h"

static double snap(double f, double res) { return res * fmax(1.0, floor(f / res + 0.5)); }

ad_status ad_bracket_search(ad_trial_fn trial, void *user, double initial, double res, double max_N,
                            ad_bracket *out)
{
    if (!trial || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_bracket_search: NULL argument");
    if (!(res > 0) || !isfinite(res))
        return ad_fail(NULL, AD_ERR_INVALID, "bracket: resolution_N = %g; must be > 0", res);
    if (!(max_N >= res) || !isfinite(max_N))
        return ad_fail(NULL, AD_ERR_INVALID, "bracket: max_N = %g; must be >= resolution_N = %g",
                       max_N, res);
    if (!(initial >= 0) || !isfinite(initial))
        return ad_fail(NULL, AD_ERR_INVALID, "bracket: initial_N = %g; must be >= 0", initial);
    out->stable_N = 0.0;
    out->failed_N = INFINITY;
    out->trials = 0;
    double f = snap(initial > 0 ? initial : res, res);
    if (f > max_N)
        f = snap(max_N, res);
    /* grow or shrink until bracketed, in steps of res, 2 res, 4 res …: a first guess within
       a step or two of the threshold (the ramp estimate) brackets in two or three trials,
       a far one still in O(log) trials */
    double step = res;
    for (;;) {
        const int r = trial(f, user);
        out->trials++;
        if (r < 0)
            return (ad_status)r;
        if (r) {
            out->stable_N = f;
            if (out->failed_N < INFINITY)
                break;
            if (f >= max_N)
                return ad_fail(NULL, AD_ERR_NOT_CONVERGED,
                               "bracket: the load %g N (max_N) still holds", f);
            f = fmin(snap(f + step, res), snap(max_N, res));
            if (f <= out->stable_N)
                f = out->stable_N + res;
        } else {
            out->failed_N = f;
            if (out->stable_N > 0 || f <= res)
                break;
            f = f - step > res ? snap(f - step, res) : res;
        }
        step *= 2.0;
    }
    /* bisect on the grid */
    while (out->failed_N - out->stable_N > res * (1.0 + 1e-9)) {
        const double mid = res * floor(0.5 * (out->stable_N + out->failed_N) / res + 0.5);
        const double m = mid <= out->stable_N ? out->stable_N + res
                                              : (mid >= out->failed_N ? out->failed_N - res : mid);
        const int r = trial(m, user);
        out->trials++;
        if (r < 0)
            return (ad_status)r;
        if (r)
            out->stable_N = m;
        else
            out->failed_N = m;
    }
    return AD_OK;
}
