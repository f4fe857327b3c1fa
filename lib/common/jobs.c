/* Independent jobs over threads (lib/common/jobs.h). */
#include <stdio.h>
#include <stdlib.h>

#include "common/error.h"
#include "common/jobs.h"
#include "common/parallel.h"

ad_status ad_run_jobs(int n, int threads, ad_job_fn job, void *ctx, const char *what)
{
    if (n <= 0)
        return AD_OK;
    ad_status *sts = calloc((size_t)n, sizeof *sts);
    char (*msgs)[AD_ERRMSG_LEN] = calloc((size_t)n, sizeof *msgs);
    if (!sts || !msgs) {
        free(sts);
        free(msgs);
        return ad_fail(NULL, AD_ERR_NOMEM, "%s: no memory for %d jobs", what, n);
    }
    const int nth = ad_threads(threads), outer = nth < n ? nth : n, inner = nth / outer;
#ifdef _OPENMP
    const int levels = omp_get_max_active_levels();
    if (inner > 1 && levels < 2)
        omp_set_max_active_levels(2);
#endif
#pragma omp parallel for schedule(dynamic, 1) num_threads(outer)
    for (int i = 0; i < n; i++) {
        sts[i] = job(i, inner, ctx);
        if (sts[i] != AD_OK)
            snprintf(msgs[i], AD_ERRMSG_LEN, "%s", ad_last_error());
    }
#ifdef _OPENMP
    if (omp_get_max_active_levels() != levels)
        omp_set_max_active_levels(levels);
#endif
    ad_status st = AD_OK;
    for (int i = 0; i < n && st == AD_OK; i++)
        if (sts[i] != AD_OK)
            st = ad_fail(NULL, sts[i], "%s %d: %s", what, i, msgs[i]);
    free(sts);
    free(msgs);
    return st;
}
