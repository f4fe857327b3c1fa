/* Internal: independent jobs (trials, DEM runs, diagnoses) spread over threads. */
#ifndef AD_COMMON_JOBS_H
#define AD_COMMON_JOBS_H

#include "anchordem/base.h"

/* One job: i in [0, n), inner_threads the OpenMP threads it may use itself. */
typedef ad_status (*ad_job_fn)(int i, int inner_threads, void *ctx);

/* Runs job(i) for every i on min(threads, n) threads (threads <= 0: all), each job with the
 * threads left over (nested parallelism is enabled for it and restored after), the pattern of
 * ad_stable_region. Every job runs even if another fails; the first failing job in index
 * order is returned as "<what> <i>: <its message>". Results do not depend on the thread count
 * as long as each job's do not. */
ad_status ad_run_jobs(int n, int threads, ad_job_fn job, void *ctx, const char *what);

#endif
