/* The strict recording reader: every line is read whole (or refused as too long), every
 * field checked, and the first problem reported with its line, column and field. */
#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "record/recording_internal.h"

typedef struct reader {
    const char *name;   /* path or name for messages */
    ad_read_error *err; /* may be NULL */
    char *buf;          /* the current line, NUL-terminated */
    size_t len;         /* its length */
    long line;          /* its number */
    ad_recording *rec;  /* being built; columns set at the column-name line */
    long *meta_line;    /* line of each metadata entry */
    int meta_line_cap;
    double *row;        /* one row of values */
    long prev_line;     /* line of the previous row */
} reader;

static void copy_path(char *dst, const char *path)
{
    size_t n = strlen(path);
    if (n < AD_READ_ERROR_PATH_LEN) {
        memcpy(dst, path, n + 1);
        return;
    }
    size_t keep = AD_READ_ERROR_PATH_LEN - 4;
    memcpy(dst, "...", 3);
    memcpy(dst + 3, path + n - keep, keep + 1);
}

void rec_set_read_error(ad_read_error *err, const char *path, ad_status st, long line,
                        long column, int field, const char *msg)
{
    if (!err)
        return;
    err->status = st;
    copy_path(err->path, path);
    err->line = line;
    err->column = column;
    err->field = field;
    snprintf(err->message, sizeof err->message, "%s", msg);
}

/* Fails at line, column, field (0 = none) with "<path>:<line>:<column>: <text>". */
#if defined(__GNUC__)
__attribute__((format(printf, 6, 7)))
#endif
static ad_status
fail_at(reader *rd, ad_status st, long line, long column, int field, const char *fmt, ...)
{
    char what[AD_READ_ERROR_MSG_LEN - 320]; /* the rest for the path and position */
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(what, sizeof what, fmt, ap);
    va_end(ap);
    char msg[AD_READ_ERROR_MSG_LEN];
    if (line > 0)
        snprintf(msg, sizeof msg, "%s:%ld:%ld: %s", rd->name, line, column, what);
    else
        snprintf(msg, sizeof msg, "%s: %s", rd->name, what);
    rec_set_read_error(rd->err, rd->name, st, line, column, field, msg);
    return ad_fail(NULL, st, "%s", msg);
}

static long col_of(const reader *rd, const char *p) { return (long)(p - rd->buf) + 1; }

static int is_blank(char c) { return c == ' ' || c == '\t'; }

static char *skip_blanks(char *p)
{
    while (is_blank(*p))
        p++;
    return p;
}

/* Cuts trailing blanks of [s, end) and returns s. */
static char *trim_end(char *s, char *end)
{
    while (end > s && is_blank(end[-1]))
        end--;
    *end = '\0';
    return s;
}

static ad_status nomem(reader *rd)
{
    return fail_at(rd, AD_ERR_NOMEM, rd->line, 1, 0, "out of memory");
}

/* ---- "# key: value" ---- */
static ad_status read_meta(reader *rd, char *hash)
{
    char *p = skip_blanks(hash + 1);
    char *key = p;
    while (rec_is_key_char((unsigned char)*p))
        p++;
    if (p == key)
        return fail_at(rd, AD_ERR_FORMAT, rd->line, col_of(rd, p), 0,
                       "no metadata key after '#'; expected '# key: value' with a key of "
                       "[A-Za-z0-9_.-]");
    char *key_end = p;
    p = skip_blanks(p);
    if (*p != ':') {
        char q[48];
        rec_quote(q, sizeof q, p);
        return fail_at(rd, AD_ERR_FORMAT, rd->line, col_of(rd, p), 0,
                       "'%s' after the metadata key; expected ':' (a header line reads '# "
                       "key: value'; keys are of [A-Za-z0-9_.-])",
                       *p ? q : "end of line");
    }
    *key_end = '\0';
    if (key_end - key >= AD_RECORDING_NAME_MAX)
        return fail_at(rd, AD_ERR_FORMAT, rd->line, col_of(rd, key), 0,
                       "metadata key of %ld bytes; expected at most %d", (long)(key_end - key),
                       AD_RECORDING_NAME_MAX - 1);
    char *value = skip_blanks(p + 1);
    trim_end(value, rd->buf + rd->len);
    for (char *c = value; *c; c++) {
        unsigned char u = (unsigned char)*c;
        if (u < 0x20 || u == 0x7f)
            return fail_at(rd, AD_ERR_FORMAT, rd->line, col_of(rd, c), 0,
                           "control character 0x%02x in the value of '%s'; expected printable "
                           "text",
                           u, key);
    }
    int dup = rec_meta_find(rd->rec, key);
    if (dup >= 0)
        return fail_at(rd, AD_ERR_FORMAT, rd->line, col_of(rd, key), 0,
                       "metadata key '%s' appears again (first on line %ld); expected each key "
                       "once",
                       key, rd->meta_line[dup]);
    const char *expected = rec_meta_value_expected(key, value);
    if (expected) {
        char q[48];
        rec_quote(q, sizeof q, value);
        return fail_at(rd, AD_ERR_FORMAT, rd->line, col_of(rd, value), 0,
                       "%s = '%s'; expected %s", key, q, expected);
    }
    if (rd->rec->n_meta == rd->meta_line_cap) {
        int cap = rd->meta_line_cap ? 2 * rd->meta_line_cap : 8;
        long *nl = realloc(rd->meta_line, (size_t)cap * sizeof *nl);
        if (!nl)
            return nomem(rd);
        rd->meta_line = nl;
        rd->meta_line_cap = cap;
    }
    rd->meta_line[rd->rec->n_meta] = rd->line;
    if (rec_meta_put(rd->rec, key, value) != AD_OK)
        return nomem(rd);
    return AD_OK;
}

/* ---- the column-name line ---- */
static ad_status read_columns(reader *rd)
{
    const char *names[AD_RECORDING_MAX_COLUMNS];
    int n = 0;
    char *p = rd->buf;
    for (;;) {
        char *comma = strchr(p, ',');
        char *end = comma ? comma : rd->buf + rd->len;
        char *name = skip_blanks(p);
        trim_end(name, end);
        int field = n + 1;
        if (n == AD_RECORDING_MAX_COLUMNS)
            return fail_at(rd, AD_ERR_FORMAT, rd->line, col_of(rd, name), field,
                           "more than %d columns; expected at most %d",
                           AD_RECORDING_MAX_COLUMNS, AD_RECORDING_MAX_COLUMNS);
        char q[48];
        rec_quote(q, sizeof q, name);
        const char *why = rec_column_name_problem(name);
        double num;
        if (why && n == 0 && rec_parse_double(name, &num) == REC_NUM_OK)
            return fail_at(rd, AD_ERR_FORMAT, rd->line, col_of(rd, name), field,
                           "'%s' is a number; expected the column-name line (time_s,...) "
                           "before the rows",
                           q);
        if (why)
            return fail_at(rd, AD_ERR_FORMAT, rd->line, col_of(rd, name), field,
                           "column name '%s': %s", q, why);
        if (n == 0 && strcmp(name, "time_s") != 0)
            return fail_at(rd, AD_ERR_FORMAT, rd->line, col_of(rd, name), field,
                           "the first column is '%s'; expected 'time_s'", q);
        for (int j = 0; j < n; j++)
            if (!strcmp(names[j], name))
                return fail_at(rd, AD_ERR_FORMAT, rd->line, col_of(rd, name), field,
                               "column name '%s' appears again (first as field %d); expected "
                               "unique names",
                               q, j + 1);
        names[n++] = name;
        if (!comma)
            break;
        p = comma + 1;
    }
    if (n < 2)
        return fail_at(rd, AD_ERR_FORMAT, rd->line, (long)rd->len + 1, 2,
                       "only the column 'time_s'; expected at least one more column after it");
    if (rec_set_columns(rd->rec, names, n) != AD_OK)
        return nomem(rd);
    rd->row = malloc((size_t)n * sizeof *rd->row);
    if (!rd->row)
        return nomem(rd);
    return AD_OK;
}

/* ---- one data row ---- */
static ad_status read_row(reader *rd)
{
    const ad_recording *r = rd->rec;
    const int n = r->n_columns;
    int fields = 1;
    const char *nth_comma = NULL; /* the comma that ends field n */
    for (const char *c = rd->buf; *c; c++)
        if (*c == ',' && ++fields == n + 1)
            nth_comma = c;
    if (fields > n)
        return fail_at(rd, AD_ERR_FORMAT, rd->line, col_of(rd, nth_comma + 1), n + 1,
                       "the row has %d fields; expected %d, one per column", fields, n);
    if (fields < n)
        return fail_at(rd, AD_ERR_FORMAT, rd->line, (long)rd->len + 1, fields + 1,
                       "the row has %d field%s; expected %d, one per column (the first missing "
                       "is '%s')",
                       fields, fields == 1 ? "" : "s", n, r->names[fields]);
    char *p = rd->buf;
    for (int k = 0; k < n; k++) {
        char *comma = strchr(p, ',');
        char *end = comma ? comma : rd->buf + rd->len;
        char *tok = skip_blanks(p);
        trim_end(tok, end);
        rec_num st = rec_parse_double(tok, &rd->row[k]);
        if (st != REC_NUM_OK) {
            if (st == REC_NUM_NOMEM)
                return nomem(rd);
            char why[512];
            rec_num_describe(why, sizeof why, st, tok);
            return fail_at(rd, AD_ERR_FORMAT, rd->line, col_of(rd, tok), k + 1, "%s: %s",
                           r->names[k], why);
        }
        p = comma ? comma + 1 : end;
    }
    if (r->rows > 0 && !(rd->row[0] > r->cols[0][r->rows - 1]))
        return fail_at(rd, AD_ERR_FORMAT, rd->line, col_of(rd, skip_blanks(rd->buf)), 1,
                       "time_s = %.17g is not greater than %.17g on line %ld; expected "
                       "strictly increasing time",
                       rd->row[0], r->cols[0][r->rows - 1], rd->prev_line);
    if (rec_push_row(rd->rec, rd->row) != AD_OK)
        return nomem(rd);
    rd->prev_line = rd->line;
    return AD_OK;
}

enum { PH_HEADER, PH_ROWS };

static ad_status parse(reader *rd, const char *data, size_t size)
{
    size_t pos = 0;
    if (size >= 3 && !memcmp(data, "\xEF\xBB\xBF", 3))
        pos = 3; /* a UTF-8 byte-order mark (spreadsheet export) */
    if (pos == size)
        return fail_at(rd, AD_ERR_FORMAT, 1, 1, 0,
                       "the file is empty; expected '# key: value' lines, a column-name line "
                       "and at least one row");
    int phase = PH_HEADER;
    while (pos < size) {
        rd->line++;
        const char *start = data + pos;
        const char *nl = memchr(start, '\n', size - pos);
        size_t len = nl ? (size_t)(nl - start) : size - pos;
        if (nl && len > 0 && start[len - 1] == '\r')
            len--;
        if (len > AD_RECORDING_LINE_MAX)
            return fail_at(rd, AD_ERR_FORMAT, rd->line, AD_RECORDING_LINE_MAX + 1, 0,
                           "the line is longer than %d bytes; expected at most %d",
                           AD_RECORDING_LINE_MAX, AD_RECORDING_LINE_MAX);
        const char *nul = memchr(start, '\0', len);
        if (nul)
            return fail_at(rd, AD_ERR_FORMAT, rd->line, (long)(nul - start) + 1, 0,
                           "a NUL byte; expected text");
        if (!nl)
            return fail_at(rd, AD_ERR_FORMAT, rd->line, (long)len + 1, 0,
                           "the last line does not end in a newline; expected '\\n' at the end "
                           "of every line (is the file truncated?)");
        memcpy(rd->buf, start, len);
        rd->buf[len] = '\0';
        rd->len = len;
        pos = (size_t)(nl - data) + 1;

        char *first = skip_blanks(rd->buf);
        ad_status st;
        if (!*first) {
            st = fail_at(rd, AD_ERR_FORMAT, rd->line, 1, 0, "an empty line; expected %s",
                         phase == PH_HEADER ? "'# key: value' or the column-name line"
                                            : "a data row (no blank lines between rows)");
        } else if (*first == '#') {
            st = phase == PH_HEADER
                     ? read_meta(rd, first)
                     : fail_at(rd, AD_ERR_FORMAT, rd->line, col_of(rd, first), 0,
                               "a '#' line after the column-name line; expected a data row "
                               "(metadata goes before the column names)");
        } else if (phase == PH_HEADER) {
            st = read_columns(rd);
            phase = PH_ROWS;
        } else {
            st = read_row(rd);
        }
        if (st != AD_OK)
            return st;
    }
    if (phase == PH_HEADER)
        return fail_at(rd, AD_ERR_FORMAT, rd->line + 1, 1, 0,
                       "no column-name line; expected a line of column names (time_s,...) "
                       "after the '# key: value' lines");
    if (rd->rec->rows == 0)
        return fail_at(rd, AD_ERR_FORMAT, rd->line + 1, 1, 1,
                       "no data rows; expected at least one row after the column-name line");
    return AD_OK;
}

ad_status ad_recording_parse(const char *name, const char *data, size_t size,
                             ad_recording **out, ad_read_error *err)
{
    if (out)
        *out = NULL;
    if (err)
        rec_set_read_error(err, name ? name : "", AD_OK, 0, 0, 0, "");
    reader rd = {.name = name ? name : "(memory)", .err = err};
    if (!name || (!data && size) || !out)
        return fail_at(&rd, AD_ERR_NULL, 0, 0, 0, "%s is NULL",
                       !name ? "name" : !out ? "out" : "data");
    rd.buf = malloc(AD_RECORDING_LINE_MAX + 1);
    rd.rec = rec_new();
    ad_status st;
    if (!rd.buf || !rd.rec)
        st = fail_at(&rd, AD_ERR_NOMEM, 0, 0, 0, "out of memory");
    else
        st = parse(&rd, data ? data : "", size);
    free(rd.buf);
    free(rd.meta_line);
    free(rd.row);
    if (st != AD_OK) {
        ad_recording_destroy(rd.rec);
        return st;
    }
    *out = rd.rec;
    return AD_OK;
}

/* Whole file into memory; AD_ERR_IO with the reason. */
static ad_status slurp(const char *path, char **data, size_t *size, ad_read_error *err)
{
    reader rd = {.name = path, .err = err};
    *data = NULL;
    *size = 0;
    FILE *f = fopen(path, "rb");
    if (!f)
        return fail_at(&rd, AD_ERR_IO, 0, 0, 0, "cannot open for reading: %s", strerror(errno));
    size_t cap = 1 << 16, len = 0;
    char *s = malloc(cap);
    ad_status st = AD_OK;
    while (s) {
        if (len == cap) {
            char *t = cap <= ((size_t)-1) / 2 ? realloc(s, cap * 2) : NULL;
            if (!t) {
                free(s);
                s = NULL;
                break;
            }
            s = t;
            cap *= 2;
        }
        size_t got = fread(s + len, 1, cap - len, f);
        len += got;
        if (got == 0) {
            if (ferror(f)) {
                int e = errno;
                st = fail_at(&rd, AD_ERR_IO, 0, 0, 0, "read error: %s",
                             e ? strerror(e) : "unknown");
            }
            break;
        }
    }
    fclose(f);
    if (!s)
        return fail_at(&rd, AD_ERR_NOMEM, 0, 0, 0, "out of memory reading the file");
    if (st != AD_OK) {
        free(s);
        return st;
    }
    *data = s;
    *size = len;
    return AD_OK;
}

ad_status ad_recording_read(const char *path, ad_recording **out, ad_read_error *err)
{
    if (out)
        *out = NULL;
    if (!path || !out) {
        reader rd = {.name = path ? path : "(null)", .err = err};
        return fail_at(&rd, AD_ERR_NULL, 0, 0, 0, "%s is NULL", !path ? "path" : "out");
    }
    if (err)
        rec_set_read_error(err, path, AD_OK, 0, 0, 0, "");
    char *data;
    size_t size;
    AD_TRY(slurp(path, &data, &size, err));
    ad_status st = ad_recording_parse(path, data, size, out, err);
    free(data);
    return st;
}
