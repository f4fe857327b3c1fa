/* Recorded trial channels: a growing row-major table with named columns. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "anchordem/record.h"
#include "common/error.h"
#include "scenario/scenario_internal.h"

ad_status ad_trace_create(const char *const *names, int n_col, ad_trace **out)
{
    ad_trace *t = calloc(1, sizeof *t);
    if (!t)
        return ad_fail(NULL, AD_ERR_NOMEM, "trace: no memory");
    if (n_col > AD_TRACE_MAX_COLUMNS) {
        free(t);
        return ad_fail(NULL, AD_ERR_CAPACITY, "trace: %d columns; at most %d", n_col,
                       AD_TRACE_MAX_COLUMNS);
    }
    t->n_col = n_col;
    for (int c = 0; c < n_col; c++)
        snprintf(t->name[c], sizeof t->name[c], "%s", names[c]);
    *out = t;
    return AD_OK;
}

ad_status ad_trace_append(ad_trace *t, const double *row)
{
    if (t->rows == t->cap) {
        size_t cap = t->cap ? 2 * t->cap : 256;
        double *v = realloc(t->v, cap * (size_t)t->n_col * sizeof *v);
        if (!v)
            return ad_fail(NULL, AD_ERR_NOMEM, "trace: no memory for %zu rows", cap);
        t->v = v;
        t->cap = cap;
    }
    memcpy(t->v + t->rows * (size_t)t->n_col, row, (size_t)t->n_col * sizeof *row);
    t->rows++;
    return AD_OK;
}

void ad_trace_destroy(ad_trace *t)
{
    if (!t)
        return;
    free(t->v);
    free(t);
}

size_t ad_trace_rows(const ad_trace *t) { return t ? t->rows : 0; }
int ad_trace_columns(const ad_trace *t) { return t ? t->n_col : 0; }

const char *ad_trace_column_name(const ad_trace *t, int c)
{
    return t && c >= 0 && c < t->n_col ? t->name[c] : "";
}

int ad_trace_column(const ad_trace *t, const char *name)
{
    if (!t || !name)
        return -1;
    for (int c = 0; c < t->n_col; c++)
        if (strcmp(t->name[c], name) == 0)
            return c;
    return -1;
}

double ad_trace_value(const ad_trace *t, size_t r, int c)
{
    if (!t || r >= t->rows || c < 0 || c >= t->n_col)
        return NAN;
    return t->v[r * (size_t)t->n_col + (size_t)c];
}

ad_status ad_trace_write_csv(const ad_trace *t, const char *path, const char *title)
{
    if (!t || !path)
        return ad_fail(NULL, AD_ERR_NULL, "ad_trace_write_csv: NULL argument");
    const char *names[AD_TRACE_MAX_COLUMNS];
    for (int c = 0; c < t->n_col; c++)
        names[c] = t->name[c];
    ad_csv *csv;
    AD_TRY(ad_csv_create(path, names, t->n_col, &csv));
    ad_status st = title ? ad_csv_meta(csv, "title", title) : AD_OK;
    for (size_t r = 0; r < t->rows && st == AD_OK; r++)
        st = ad_csv_row(csv, t->v + r * (size_t)t->n_col);
    ad_status st2 = ad_csv_close(csv);
    return st != AD_OK ? st : st2;
}
