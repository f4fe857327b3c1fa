/* Internal: the recording handle and the checks shared by its setters, writer and reader. */
#ifndef AD_RECORD_RECORDING_INTERNAL_H
#define AD_RECORD_RECORDING_INTERNAL_H

#include <stddef.h>

#include "anchordem/recording.h"
#include "common/error.h"

struct ad_recording {
    ad_errbuf err;
    int n_columns;
    char **names;       /* n_columns names */
    const char **units; /* n_columns static unit strings (ad_recording_unit_of) */
    double **cols;      /* n_columns arrays of cap values, rows used */
    size_t rows, cap;
    int n_meta, meta_cap;
    char **keys, **values; /* n_meta entries in file order */
};

/* ---- construction without checks (the caller has checked) ---- */
/* An empty handle: no columns, no rows, no metadata. NULL when out of memory. */
ad_recording *rec_new(void);
/* Copies the n names as the columns of a handle that has none. AD_ERR_NOMEM. */
ad_status rec_set_columns(ad_recording *r, const char *const *names, int n);
/* Adds key = value at the end or replaces an existing value in place. AD_ERR_NOMEM. */
ad_status rec_meta_put(ad_recording *r, const char *key, const char *value);
/* Index of key in the metadata, or -1. */
int rec_meta_find(const ad_recording *r, const char *key);
/* Appends n_columns values. AD_ERR_NOMEM. */
ad_status rec_push_row(ad_recording *r, const double *row);

/* ---- checks: NULL when valid, otherwise what is wrong (a static string) ---- */
/* A column name: [A-Za-z0-9_], 1 .. AD_RECORDING_NAME_MAX-1 bytes, a known unit suffix. */
const char *rec_column_name_problem(const char *name);
/* A metadata key: [A-Za-z0-9_.-], 1 .. AD_RECORDING_NAME_MAX-1 bytes. */
const char *rec_meta_key_problem(const char *key);
int rec_is_key_char(int c);
int rec_is_name_char(int c);
/* A typed key's value: NULL if key is untyped or value is of its type and range; otherwise
 * what was expected ("a finite number >= 0 (m)"). */
const char *rec_meta_value_expected(const char *key, const char *value);

/* Fills err (may be NULL): path (its tail if too long), position, message. */
void rec_set_read_error(ad_read_error *err, const char *path, ad_status st, long line,
                        long column, int field, const char *msg);

/* ---- numbers ---- */
typedef enum rec_num {
    REC_NUM_OK = 0,
    REC_NUM_EMPTY,     /* no characters */
    REC_NUM_NONFINITE, /* nan, inf, infinity (any case, any sign) */
    REC_NUM_SYNTAX,    /* not [+-]digits[.digits][(e|E)[+-]digits] */
    REC_NUM_RANGE,     /* beyond the range of the type */
    REC_NUM_NOMEM
} rec_num;
/* Strict, locale-independent decimal reading of the whole NUL-terminated token s (no
 * surrounding blanks): the correctly rounded double, subnormals and underflow to zero
 * included. */
rec_num rec_parse_double(const char *s, double *out);
/* A decimal integer [+-]digits within long. */
rec_num rec_parse_long(const char *s, long *out);
/* What a rec_num failure means, as "<problem>; expected <what>" with the token quoted. */
void rec_num_describe(char *buf, size_t cap, rec_num st, const char *token);
/* s quoted for a message: at most 40 bytes, non-printable bytes as '?', "..." if cut. */
void rec_quote(char *buf, size_t cap, const char *s);

#endif
