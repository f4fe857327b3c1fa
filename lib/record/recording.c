/* The recording handle: named columns as contiguous arrays, `key: value` metadata. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "record/recording_internal.h"

/* ---- construction without checks ---- */

ad_recording *rec_new(void) { return calloc(1, sizeof(ad_recording)); }

ad_status rec_set_columns(ad_recording *r, const char *const *names, int n)
{
    r->names = calloc((size_t)n, sizeof *r->names);
    r->units = calloc((size_t)n, sizeof *r->units);
    r->cols = calloc((size_t)n, sizeof *r->cols);
    if (!r->names || !r->units || !r->cols)
        return ad_fail(&r->err, AD_ERR_NOMEM, "recording: out of memory");
    r->n_columns = n; /* from here on destroy frees what the loop made */
    for (int k = 0; k < n; k++) {
        if (!(r->names[k] = strdup(names[k])))
            return ad_fail(&r->err, AD_ERR_NOMEM, "recording: out of memory");
        r->units[k] = ad_recording_unit_of(names[k]);
    }
    return AD_OK;
}

int rec_meta_find(const ad_recording *r, const char *key)
{
    for (int k = 0; k < r->n_meta; k++)
        if (!strcmp(r->keys[k], key))
            return k;
    return -1;
}

ad_status rec_meta_put(ad_recording *r, const char *key, const char *value)
{
    char *v = strdup(value);
    if (!v)
        return ad_fail(&r->err, AD_ERR_NOMEM, "recording: out of memory");
    int k = rec_meta_find(r, key);
    if (k >= 0) {
        free(r->values[k]);
        r->values[k] = v;
        return AD_OK;
    }
    if (r->n_meta == r->meta_cap) {
        int cap = r->meta_cap ? 2 * r->meta_cap : 8;
        char **nk = realloc(r->keys, (size_t)cap * sizeof *nk);
        if (nk)
            r->keys = nk;
        char **nv = nk ? realloc(r->values, (size_t)cap * sizeof *nv) : NULL;
        if (nv)
            r->values = nv;
        if (!nk || !nv) {
            free(v);
            return ad_fail(&r->err, AD_ERR_NOMEM, "recording: out of memory");
        }
        r->meta_cap = cap;
    }
    char *kc = strdup(key);
    if (!kc) {
        free(v);
        return ad_fail(&r->err, AD_ERR_NOMEM, "recording: out of memory");
    }
    r->keys[r->n_meta] = kc;
    r->values[r->n_meta] = v;
    r->n_meta++;
    return AD_OK;
}

ad_status rec_push_row(ad_recording *r, const double *row)
{
    if (r->rows == r->cap) {
        size_t cap = r->cap ? 2 * r->cap : 64;
        for (int k = 0; k < r->n_columns; k++) {
            /* each column grows on its own: a failure leaves the grown ones larger, which
             * is harmless (cap is the smallest capacity) */
            double *c = realloc(r->cols[k], cap * sizeof *c);
            if (!c)
                return ad_fail(&r->err, AD_ERR_NOMEM, "recording: out of memory for %zu rows",
                               cap);
            r->cols[k] = c;
        }
        r->cap = cap;
    }
    for (int k = 0; k < r->n_columns; k++)
        r->cols[k][r->rows] = row[k];
    r->rows++;
    return AD_OK;
}

/* ---- public ---- */

ad_status ad_recording_create(const char *const *columns, int n_columns, ad_recording **out)
{
    if (out)
        *out = NULL;
    if (!columns || !out)
        return ad_fail(NULL, AD_ERR_NULL, "recording: %s is NULL", !columns ? "columns" : "out");
    if (n_columns < 2 || n_columns > AD_RECORDING_MAX_COLUMNS)
        return ad_fail(NULL, AD_ERR_INVALID,
                       "recording: n_columns = %d; must be in 2..%d (time_s and at least one "
                       "channel)",
                       n_columns, AD_RECORDING_MAX_COLUMNS);
    for (int k = 0; k < n_columns; k++) {
        if (!columns[k])
            return ad_fail(NULL, AD_ERR_NULL, "recording: column %d name is NULL", k);
        char q[48];
        rec_quote(q, sizeof q, columns[k]);
        const char *why = rec_column_name_problem(columns[k]);
        if (why)
            return ad_fail(NULL, AD_ERR_INVALID, "recording: column %d '%s': %s", k, q, why);
        if (k == 0 && strcmp(columns[0], "time_s") != 0)
            return ad_fail(NULL, AD_ERR_INVALID,
                           "recording: column 0 is '%s'; must be 'time_s'", q);
        for (int j = 0; j < k; j++)
            if (!strcmp(columns[j], columns[k]))
                return ad_fail(NULL, AD_ERR_INVALID,
                               "recording: column %d '%s' repeats column %d; names must be "
                               "unique",
                               k, q, j);
    }
    ad_recording *r = rec_new();
    if (!r)
        return ad_fail(NULL, AD_ERR_NOMEM, "recording: out of memory");
    ad_status st = rec_set_columns(r, columns, n_columns);
    if (st != AD_OK) {
        ad_recording_destroy(r);
        return st;
    }
    *out = r;
    return AD_OK;
}

void ad_recording_destroy(ad_recording *r)
{
    if (!r)
        return;
    for (int k = 0; k < r->n_columns; k++) {
        if (r->names)
            free(r->names[k]);
        if (r->cols)
            free(r->cols[k]);
    }
    free(r->names);
    free(r->units);
    free(r->cols);
    for (int k = 0; k < r->n_meta; k++) {
        free(r->keys[k]);
        free(r->values[k]);
    }
    free(r->keys);
    free(r->values);
    free(r);
}

const char *ad_recording_errmsg(const ad_recording *r) { return r ? r->err.msg : ""; }

ad_status ad_recording_append(ad_recording *r, const double *row)
{
    if (!r || !row)
        return ad_fail(r ? &r->err : NULL, AD_ERR_NULL, "recording: %s is NULL",
                       !r ? "recording" : "row");
    for (int k = 0; k < r->n_columns; k++)
        if (!isfinite(row[k]))
            return ad_fail(&r->err, AD_ERR_DIVERGED,
                           "recording: row %zu column %d '%s' = %g; must be finite (row not "
                           "added)",
                           r->rows, k, r->names[k], row[k]);
    if (r->rows > 0 && !(row[0] > r->cols[0][r->rows - 1]))
        return ad_fail(&r->err, AD_ERR_INVALID,
                       "recording: row %zu time_s = %.17g; must be greater than the previous "
                       "row's %.17g (row not added)",
                       r->rows, row[0], r->cols[0][r->rows - 1]);
    return rec_push_row(r, row);
}

int ad_recording_column_count(const ad_recording *r) { return r ? r->n_columns : 0; }

size_t ad_recording_row_count(const ad_recording *r) { return r ? r->rows : 0; }

const char *ad_recording_column_name(const ad_recording *r, int index)
{
    return r && index >= 0 && index < r->n_columns ? r->names[index] : NULL;
}

const char *ad_recording_column_unit(const ad_recording *r, int index)
{
    return r && index >= 0 && index < r->n_columns ? r->units[index] : NULL;
}

int ad_recording_column_index(const ad_recording *r, const char *name)
{
    if (!r || !name)
        return -1;
    for (int k = 0; k < r->n_columns; k++)
        if (!strcmp(r->names[k], name))
            return k;
    return -1;
}

const double *ad_recording_column(const ad_recording *r, int index)
{
    if (!r || index < 0 || index >= r->n_columns || r->rows == 0)
        return NULL;
    return r->cols[index];
}

const double *ad_recording_column_named(const ad_recording *r, const char *name)
{
    return ad_recording_column(r, ad_recording_column_index(r, name));
}

/* ---- metadata ---- */

static int is_blank(char c) { return c == ' ' || c == '\t'; }

ad_status ad_recording_set_meta(ad_recording *r, const char *key, const char *value)
{
    if (!r || !key || !value)
        return ad_fail(r ? &r->err : NULL, AD_ERR_NULL, "recording: %s is NULL",
                       !r ? "recording" : !key ? "key" : "value");
    char qk[48], qv[48];
    rec_quote(qk, sizeof qk, key);
    rec_quote(qv, sizeof qv, value);
    const char *why = rec_meta_key_problem(key);
    if (why)
        return ad_fail(&r->err, AD_ERR_INVALID, "recording: meta key '%s': %s", qk, why);
    size_t vl = strlen(value);
    if (vl + strlen(key) + 4 > AD_RECORDING_LINE_MAX)
        return ad_fail(&r->err, AD_ERR_INVALID,
                       "recording: meta '%s' value of %zu bytes; the line '# key: value' must "
                       "fit in %d bytes",
                       qk, vl, AD_RECORDING_LINE_MAX);
    for (size_t i = 0; i < vl; i++) {
        unsigned char c = (unsigned char)value[i];
        if (c < 0x20 || c == 0x7f)
            return ad_fail(&r->err, AD_ERR_INVALID,
                           "recording: meta '%s' value holds control character 0x%02x at "
                           "byte %zu; must be one line of printable text",
                           qk, c, i);
    }
    if (vl && (is_blank(value[0]) || is_blank(value[vl - 1])))
        return ad_fail(&r->err, AD_ERR_INVALID,
                       "recording: meta '%s' value '%s' starts or ends with a blank; the "
                       "reader would trim it",
                       qk, qv);
    const char *expected = rec_meta_value_expected(key, value);
    if (expected)
        return ad_fail(&r->err, AD_ERR_INVALID, "recording: meta %s = '%s'; must be %s", qk, qv,
                       expected);
    return rec_meta_put(r, key, value);
}

ad_status ad_recording_set_meta_double(ad_recording *r, const char *key, double value)
{
    if (!r || !key)
        return ad_fail(r ? &r->err : NULL, AD_ERR_NULL, "recording: %s is NULL",
                       !r ? "recording" : "key");
    char qk[48];
    rec_quote(qk, sizeof qk, key);
    if (!ad_recording_unit_of(key))
        return ad_fail(&r->err, AD_ERR_INVALID,
                       "recording: meta key '%s' ends in no known unit; a number's key must "
                       "be `<quantity>_<unit>`",
                       qk);
    if (!isfinite(value))
        return ad_fail(&r->err, AD_ERR_INVALID, "recording: meta %s = %g; must be finite", qk,
                       value);
    char buf[40];
    snprintf(buf, sizeof buf, "%.17g", value);
    for (char *p = buf; *p; p++)
        if (*p == ',') /* decimal comma of a foreign locale */
            *p = '.';
    return ad_recording_set_meta(r, key, buf);
}

const char *ad_recording_meta(const ad_recording *r, const char *key)
{
    if (!r || !key)
        return NULL;
    int k = rec_meta_find(r, key);
    return k >= 0 ? r->values[k] : NULL;
}

int ad_recording_meta_count(const ad_recording *r) { return r ? r->n_meta : 0; }

const char *ad_recording_meta_key(const ad_recording *r, int index)
{
    return r && index >= 0 && index < r->n_meta ? r->keys[index] : NULL;
}

const char *ad_recording_meta_value(const ad_recording *r, int index)
{
    return r && index >= 0 && index < r->n_meta ? r->values[index] : NULL;
}

ad_status ad_recording_meta_double(const ad_recording *r, const char *key, double *out)
{
    if (!r || !key || !out)
        return ad_fail(NULL, AD_ERR_NULL, "recording: %s is NULL",
                       !r ? "recording" : !key ? "key" : "out");
    char qk[48];
    rec_quote(qk, sizeof qk, key);
    if (!ad_recording_unit_of(key))
        return ad_fail(NULL, AD_ERR_INVALID,
                       "recording: meta key '%s' ends in no known unit; ask for a number by "
                       "a `<quantity>_<unit>` key",
                       qk);
    const char *v = ad_recording_meta(r, key);
    if (!v)
        return ad_fail(NULL, AD_ERR_INVALID, "recording: no meta key '%s'", qk);
    double d;
    rec_num st = rec_parse_double(v, &d);
    if (st != REC_NUM_OK) {
        char why[256];
        rec_num_describe(why, sizeof why, st, v);
        return ad_fail(NULL, st == REC_NUM_NOMEM ? AD_ERR_NOMEM : AD_ERR_FORMAT,
                       "recording: meta %s: %s", qk, why);
    }
    *out = d;
    return AD_OK;
}

ad_status ad_recording_meta_int(const ad_recording *r, const char *key, long *out)
{
    if (!r || !key || !out)
        return ad_fail(NULL, AD_ERR_NULL, "recording: %s is NULL",
                       !r ? "recording" : !key ? "key" : "out");
    char qk[48];
    rec_quote(qk, sizeof qk, key);
    const char *v = ad_recording_meta(r, key);
    if (!v)
        return ad_fail(NULL, AD_ERR_INVALID, "recording: no meta key '%s'", qk);
    long l;
    rec_num st = rec_parse_long(v, &l);
    if (st != REC_NUM_OK) {
        char q[48];
        rec_quote(q, sizeof q, v);
        return ad_fail(NULL, AD_ERR_FORMAT,
                       "recording: meta %s = '%s'; expected a decimal integer within long", qk,
                       q);
    }
    *out = l;
    return AD_OK;
}

ad_status ad_recording_create_like(const ad_recording *src, ad_recording **out)
{
    if (out)
        *out = NULL;
    if (!src || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_recording_create_like: %s is NULL", !src ? "src" : "out");
    const int nc = ad_recording_column_count(src);
    const char *names[AD_RECORDING_MAX_COLUMNS];
    for (int c = 0; c < nc; c++)
        names[c] = ad_recording_column_name(src, c);
    ad_recording *r;
    AD_TRY(ad_recording_create(names, nc, &r));
    ad_status st = AD_OK;
    for (int i = 0; i < ad_recording_meta_count(src) && st == AD_OK; i++)
        st = ad_recording_set_meta(r, ad_recording_meta_key(src, i), ad_recording_meta_value(src, i));
    if (st != AD_OK) {
        ad_recording_destroy(r);
        return st;
    }
    *out = r;
    return AD_OK;
}
