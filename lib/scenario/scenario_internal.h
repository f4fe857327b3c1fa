/* Internal: the trace table shared by the scenario's files. */
#ifndef AD_SCENARIO_INTERNAL_H
#define AD_SCENARIO_INTERNAL_H

#include "anchordem/scenario.h"

#define AD_TRACE_MAX_COLUMNS 64
struct ad_trace {
    int n_col;
    char name[AD_TRACE_MAX_COLUMNS][40];
    size_t rows, cap;
    double *v; /* rows × n_col */
};
ad_status ad_trace_create(const char *const *names, int n_col, ad_trace **out);
ad_status ad_trace_append(ad_trace *t, const double *row);

#endif
