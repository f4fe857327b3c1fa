/* Tests of recordings: the strict reader (a table of malformed files with their expected
 * status and position), bit-exact write/read round trips, recording sets, and the comparison
 * metrics on analytic curves with known delay, gain, stiffness and peak location. */
#include <dirent.h>
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "anchordem/recording.h"
#include "suites.h"

#define PI 3.14159265358979323846

/* Tolerances (units in the names). */
#define TOL_EXACT_PCT 1e-9     /* a percentage that is exact in real arithmetic, % */
#define TOL_REL_FIT 1e-9       /* a least-squares slope through exact points, relative */
#define TOL_TIME_S 1e-12       /* a time that is exact in real arithmetic, s */
#define TOL_DELAY_S 1e-5       /* an onset found by interpolating sampled curves, s (1 % of a row) */
#define TOL_RMS_REL 2e-4       /* RMS residual of aligned identical curves / peak */
#define TOL_PEAK_PCT 1e-2      /* peak error of identical curves sampled at other phases, % */

/* ---- fixture: one temporary directory per test case (made and removed in the parent) ---- */

static char tmpdir[64];

static void rm_tree(const char *path)
{
    struct stat sb;
    if (lstat(path, &sb) != 0)
        return;
    if (S_ISDIR(sb.st_mode)) {
        DIR *d = opendir(path);
        if (d) {
            struct dirent *e;
            while ((e = readdir(d))) {
                if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, ".."))
                    continue;
                char sub[1024];
                snprintf(sub, sizeof sub, "%s/%s", path, e->d_name);
                rm_tree(sub);
            }
            closedir(d);
        }
        rmdir(path);
    } else {
        unlink(path);
    }
}

static void setup_tmpdir(void)
{
    strcpy(tmpdir, "/tmp/ad_test_recording_XXXXXX");
    if (!mkdtemp(tmpdir))
        tmpdir[0] = '\0';
}

static void teardown_tmpdir(void)
{
    if (tmpdir[0])
        rm_tree(tmpdir);
}

static const char *tpath(char *buf, size_t n, const char *name)
{
    ck_assert_msg(tmpdir[0] != '\0', "mkdtemp failed");
    snprintf(buf, n, "%s/%s", tmpdir, name);
    return buf;
}

static void write_bytes(const char *path, const char *data, size_t len)
{
    FILE *f = fopen(path, "wb");
    ck_assert_ptr_nonnull(f);
    ck_assert_uint_eq(fwrite(data, 1, len, f), len);
    ck_assert_int_eq(fclose(f), 0);
}

static char *slurp(const char *path, size_t *len_out)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    size_t cap = 4096, len = 0, r;
    char *s = malloc(cap);
    while (s && (r = fread(s + len, 1, cap - len - 1, f)) > 0) {
        len += r;
        if (len + 1 == cap) {
            char *t = realloc(s, cap *= 2);
            if (!t)
                free(s);
            s = t;
        }
    }
    fclose(f);
    if (s)
        s[len] = '\0';
    if (len_out)
        *len_out = len;
    return s;
}

static int exists(const char *path)
{
    struct stat sb;
    return stat(path, &sb) == 0;
}

static int same_bits(double a, double b) { return memcmp(&a, &b, sizeof a) == 0; }

/* ---- the strict reader: malformed files ---- */

typedef struct bad_case {
    const char *what;
    const char *text;
    size_t len;         /* bytes of text; 0 = strlen(text) */
    ad_status status;
    long line, column;  /* expected position (1-based; 0 = none) */
    int field;          /* expected field (1-based; 0 = none) */
    const char *needle; /* a part of the message */
} bad_case;

#define HDR "# source: lab\n"
#define COLS "time_s,force_N\n"
static const bad_case bad_cases[] = {
    {"empty file", "", 0, AD_ERR_FORMAT, 1, 1, 0, "the file is empty"},
    {"byte-order mark only", "\xEF\xBB\xBF", 0, AD_ERR_FORMAT, 1, 1, 0, "the file is empty"},
    {"header, no column line", HDR, 0, AD_ERR_FORMAT, 2, 1, 0, "no column-name line"},
    {"columns, no rows", HDR COLS, 0, AD_ERR_FORMAT, 3, 1, 1, "no data rows"},
    /* column names */
    {"unknown unit", "time_s,force_lbf\n0,1\n", 0, AD_ERR_FORMAT, 1, 8, 2, "no known unit"},
    {"no unit", "time_s,force\n0,1\n", 0, AD_ERR_FORMAT, 1, 8, 2, "no known unit"},
    {"unit without quantity", "time_s,_N\n0,1\n", 0, AD_ERR_FORMAT, 1, 8, 2, "no known unit"},
    {"first column not time", "force_N,time_s\n1,0\n", 0, AD_ERR_FORMAT, 1, 1, 1,
     "expected 'time_s'"},
    {"time in ms", "time_ms,force_N\n0,1\n", 0, AD_ERR_FORMAT, 1, 1, 1, "no known unit"},
    {"only time", "time_s\n0\n", 0, AD_ERR_FORMAT, 1, 7, 2, "at least one more column"},
    {"duplicate column", "time_s,force_N,force_N\n0,1,2\n", 0, AD_ERR_FORMAT, 1, 16, 3,
     "appears again (first as field 2)"},
    {"blank inside a name", "time_s,for ce_N\n0,1\n", 0, AD_ERR_FORMAT, 1, 8, 2,
     "outside [A-Za-z0-9_]"},
    {"quoted name", "time_s,\"force_N\"\n0,1\n", 0, AD_ERR_FORMAT, 1, 8, 2,
     "outside [A-Za-z0-9_]"},
    {"empty name", "time_s,,force_N\n0,1,2\n", 0, AD_ERR_FORMAT, 1, 8, 2, "name is empty"},
    {"trailing comma in names", "time_s,force_N,\n0,1\n", 0, AD_ERR_FORMAT, 1, 16, 3,
     "name is empty"},
    {"numbers instead of names", "0,1\n0.1,2\n", 0, AD_ERR_FORMAT, 1, 1, 1,
     "expected the column-name line"},
    /* rows: time */
    {"time decreasing", COLS "0,1\n0.2,2\n0.1,3\n", 0, AD_ERR_FORMAT, 4, 1, 1,
     "strictly increasing"},
    {"time repeated", COLS "0,1\n0,2\n", 0, AD_ERR_FORMAT, 3, 1, 1, "on line 2"},
    {"time NaN", COLS "nan,1\n", 0, AD_ERR_FORMAT, 2, 1, 1, "not finite"},
    /* rows: numbers */
    {"NaN", COLS "0,nan\n", 0, AD_ERR_FORMAT, 2, 3, 2, "not finite"},
    {"NaN with payload", COLS "0,NaN(123)\n", 0, AD_ERR_FORMAT, 2, 3, 2, "not finite"},
    {"negative infinity", COLS "0,-inf\n", 0, AD_ERR_FORMAT, 2, 3, 2, "not finite"},
    {"Infinity", COLS "0,+Infinity\n", 0, AD_ERR_FORMAT, 2, 3, 2, "not finite"},
    {"overflow", COLS "0,1e999\n", 0, AD_ERR_FORMAT, 2, 3, 2, "beyond the range"},
    {"negative overflow", COLS "0,-1.8e308\n", 0, AD_ERR_FORMAT, 2, 3, 2, "beyond the range"},
    {"word", COLS "0,abc\n", 0, AD_ERR_FORMAT, 2, 3, 2, "not a decimal number"},
    {"hex float", COLS "0,0x1p3\n", 0, AD_ERR_FORMAT, 2, 3, 2, "not a decimal number"},
    {"unit after number", COLS "0,1.5N\n", 0, AD_ERR_FORMAT, 2, 3, 2, "not a decimal number"},
    {"decimal comma", "time_s,force_N,displacement_m\n0,1,5\n0,5,1,2\n", 0, AD_ERR_FORMAT, 3,
     7, 4, "has 4 fields; expected 3"},
    {"lone dot", COLS "0,.\n", 0, AD_ERR_FORMAT, 2, 3, 2, "not a decimal number"},
    {"exponent without digits", COLS "0,1e\n", 0, AD_ERR_FORMAT, 2, 3, 2,
     "not a decimal number"},
    {"exponent sign without digits", COLS "0,1e+\n", 0, AD_ERR_FORMAT, 2, 3, 2,
     "not a decimal number"},
    {"exponent only", COLS "0,e5\n", 0, AD_ERR_FORMAT, 2, 3, 2, "not a decimal number"},
    {"double sign", COLS "0,--1\n", 0, AD_ERR_FORMAT, 2, 3, 2, "not a decimal number"},
    {"blank inside a number", COLS "0,1 5\n", 0, AD_ERR_FORMAT, 2, 3, 2,
     "not a decimal number"},
    {"empty field", COLS "0,\n", 0, AD_ERR_FORMAT, 2, 3, 2, "the field is empty"},
    {"blank field", COLS "0,  \n", 0, AD_ERR_FORMAT, 2, 5, 2, "the field is empty"},
    {"carriage return inside a row", COLS "0,1\r2\n", 0, AD_ERR_FORMAT, 2, 3, 2,
     "not a decimal number"},
    /* rows: ragged */
    {"too few fields", "time_s,force_N,displacement_m\n0,1\n", 0, AD_ERR_FORMAT, 2, 4, 3,
     "the first missing is 'displacement_m'"},
    {"one field only", "time_s,force_N,displacement_m\n0,1,2\n0.5\n", 0, AD_ERR_FORMAT, 3, 4,
     2, "has 1 field; expected 3"},
    {"too many fields", COLS "0,1,2\n", 0, AD_ERR_FORMAT, 2, 5, 3, "has 3 fields; expected 2"},
    {"trailing comma", COLS "0,1,\n", 0, AD_ERR_FORMAT, 2, 5, 3, "has 3 fields"},
    {"semicolon separator", COLS "0;1\n", 0, AD_ERR_FORMAT, 2, 4, 2, "the first missing is"},
    /* metadata */
    {"duplicate key", "# depth_m: 1\n# depth_m: 2\n" COLS "0,1\n", 0, AD_ERR_FORMAT, 2, 3, 0,
     "first on line 1"},
    {"depth not a number", "# depth_m: abc\n" COLS "0,1\n", 0, AD_ERR_FORMAT, 1, 12, 0,
     "expected a finite number >= 0 (m)"},
    {"depth negative", "# depth_m: -0.1\n" COLS "0,1\n", 0, AD_ERR_FORMAT, 1, 12, 0,
     "expected a finite number >= 0"},
    {"depth with unit", "# depth_m: 0.1 m\n" COLS "0,1\n", 0, AD_ERR_FORMAT, 1, 12, 0,
     "depth_m = '0.1 m'"},
    {"depth NaN", "# depth_m: nan\n" COLS "0,1\n", 0, AD_ERR_FORMAT, 1, 12, 0,
     "expected a finite number"},
    {"sample rate negative", "# sample_rate_Hz: -1\n" COLS "0,1\n", 0, AD_ERR_FORMAT, 1, 19, 0,
     "expected a finite number > 0 (Hz)"},
    {"sample rate zero", "# sample_rate_Hz: 0\n" COLS "0,1\n", 0, AD_ERR_FORMAT, 1, 19, 0,
     "> 0 (Hz)"},
    {"inclination out of range", "# inclination_deg: 200\n" COLS "0,1\n", 0, AD_ERR_FORMAT, 1,
     20, 0, "[-180, 180]"},
    {"anchor count not an integer", "# anchor_count: 2.5\n" COLS "0,1\n", 0, AD_ERR_FORMAT, 1,
     17, 0, "an integer"},
    {"anchor count negative", "# anchor_count: -1\n" COLS "0,1\n", 0, AD_ERR_FORMAT, 1, 17, 0,
     "an integer"},
    {"source empty", "# source:\n" COLS "0,1\n", 0, AD_ERR_FORMAT, 1, 10, 0, "non-empty"},
    {"no colon", "# depth_m 1\n" COLS "0,1\n", 0, AD_ERR_FORMAT, 1, 11, 0, "expected ':'"},
    {"blank in a key", "# dep th: 1\n" COLS "0,1\n", 0, AD_ERR_FORMAT, 1, 7, 0,
     "expected ':'"},
    {"key ends the line", "# depth_m\n" COLS "0,1\n", 0, AD_ERR_FORMAT, 1, 10, 0,
     "'end of line' after the metadata key"},
    {"no key", "#\n" COLS "0,1\n", 0, AD_ERR_FORMAT, 1, 2, 0, "no metadata key"},
    {"colon without key", "# : x\n" COLS "0,1\n", 0, AD_ERR_FORMAT, 1, 3, 0, "no metadata key"},
    {"plain comment", "# recorded by hand\n" COLS "0,1\n", 0, AD_ERR_FORMAT, 1, 12, 0,
     "expected ':'"},
    {"control character in a value", "# source: a\x01" "b\n" COLS "0,1\n", 0, AD_ERR_FORMAT, 1,
     12, 0, "control character 0x01"},
    {"tab inside a value", "# source: a\tb\n" COLS "0,1\n", 0, AD_ERR_FORMAT, 1, 12, 0,
     "control character 0x09"},
    {"metadata after the columns", COLS "# source: x\n0,1\n", 0, AD_ERR_FORMAT, 2, 1, 0,
     "metadata goes before the column names"},
    {"metadata between rows", COLS "0,1\n# source: x\n0.1,1\n", 0, AD_ERR_FORMAT, 3, 1, 0,
     "after the column-name line"},
    /* lines */
    {"blank line in the header", HDR "\n" COLS "0,1\n", 0, AD_ERR_FORMAT, 2, 1, 0,
     "an empty line; expected '# key: value'"},
    {"blank line between rows", COLS "0,1\n\n0.1,2\n", 0, AD_ERR_FORMAT, 3, 1, 0,
     "no blank lines between rows"},
    {"blank line at the end", COLS "0,1\n\n", 0, AD_ERR_FORMAT, 3, 1, 0, "an empty line"},
    {"line of blanks", COLS "0,1\n  \t\n", 0, AD_ERR_FORMAT, 3, 1, 0, "an empty line"},
    {"no final newline", COLS "0,1", 0, AD_ERR_FORMAT, 2, 4, 0, "does not end in a newline"},
    {"no final newline after the header", HDR "time_s,force_N", 0, AD_ERR_FORMAT, 2, 15, 0,
     "does not end in a newline"},
    {"NUL in a row", COLS "0,1\0\n", sizeof(COLS "0,1\0\n") - 1, AD_ERR_FORMAT, 2, 4, 0,
     "a NUL byte"},
    {"NUL in the header", "# sou\0rce: x\n" COLS "0,1\n", sizeof("# sou\0rce: x\n" COLS "0,1\n") - 1,
     AD_ERR_FORMAT, 1, 6, 0, "a NUL byte"},
    {"NUL without newline", COLS "\0", sizeof(COLS "\0") - 1, AD_ERR_FORMAT, 2, 1, 0,
     "a NUL byte"},
    {"bare carriage returns", "time_s,force_N\r0,1\r", 0, AD_ERR_FORMAT, 1, 20, 0,
     "does not end in a newline"},
    {"binary", "\x89PNG\r\n\x1a\n", 0, AD_ERR_FORMAT, 1, 1, 1, "outside [A-Za-z0-9_]"},
};
#undef HDR
#undef COLS

/* Asserts a failed read: status, position, message, NULL handle. */
static void check_bad(const char *what, const char *path, ad_status got, const ad_recording *r,
                      const ad_read_error *e, ad_status status, long line, long column,
                      int field, const char *needle)
{
    ck_assert_msg(got == status, "%s: status %s, expected %s (%s)", what, ad_status_name(got),
                  ad_status_name(status), e->message);
    ck_assert_msg(r == NULL, "%s: handle not NULL on failure", what);
    ck_assert_msg(e->status == status, "%s: err.status %d", what, (int)e->status);
    ck_assert_msg(e->line == line && e->column == column && e->field == field,
                  "%s: at line %ld column %ld field %d, expected %ld/%ld/%d (%s)", what, e->line,
                  e->column, e->field, line, column, field, e->message);
    ck_assert_msg(strstr(e->message, needle) != NULL, "%s: message '%s' lacks '%s'", what,
                  e->message, needle);
    ck_assert_str_eq(e->path, path);
    char prefix[700];
    if (line > 0)
        snprintf(prefix, sizeof prefix, "%s:%ld:%ld: ", path, line, column);
    else
        snprintf(prefix, sizeof prefix, "%s: ", path);
    ck_assert_msg(!strncmp(e->message, prefix, strlen(prefix)), "%s: message '%s' does not start "
                  "with '%s'", what, e->message, prefix);
    /* the thread's last error is the same text */
    ck_assert_msg(!strncmp(ad_last_error(), e->message, 300), "%s: ad_last_error differs",
                  what);
}

START_TEST(test_malformed_table)
{
    const size_t n = sizeof bad_cases / sizeof bad_cases[0];
    for (size_t i = 0; i < n; i++) {
        const bad_case *c = &bad_cases[i];
        size_t len = c->len ? c->len : strlen(c->text);
        char name[32], path[256];
        snprintf(name, sizeof name, "bad_%02zu.csv", i);
        tpath(path, sizeof path, name);
        write_bytes(path, c->text, len);
        ad_recording *r = (ad_recording *)&r; /* must be reset to NULL */
        ad_read_error e;
        memset(&e, 0x5a, sizeof e);
        ad_status st = ad_recording_read(path, &r, &e);
        check_bad(c->what, path, st, r, &e, c->status, c->line, c->column, c->field, c->needle);
        /* the in-memory reader says the same */
        r = (ad_recording *)&r;
        st = ad_recording_parse(path, c->text, len, &r, &e);
        check_bad(c->what, path, st, r, &e, c->status, c->line, c->column, c->field, c->needle);
        /* and err may be NULL */
        ck_assert_int_eq(ad_recording_parse(path, c->text, len, &r, NULL), c->status);
        ck_assert_ptr_null(r);
    }
}
END_TEST

/* Generated malformed files: overlong lines, too many columns, overlong names and keys. */
START_TEST(test_malformed_generated)
{
    char path[256];
    tpath(path, sizeof path, "gen.csv");
    const size_t big = AD_RECORDING_LINE_MAX + 10;
    char *s = malloc(big + 200);
    ck_assert_ptr_nonnull(s);
    ad_recording *r = NULL;
    ad_read_error e;

    /* a metadata line one byte over the limit */
    size_t len = (size_t)snprintf(s, 200, "# note: ");
    memset(s + len, 'x', AD_RECORDING_LINE_MAX + 1 - len);
    len = AD_RECORDING_LINE_MAX + 1;
    len += (size_t)sprintf(s + len, "\ntime_s,force_N\n0,1\n");
    write_bytes(path, s, len);
    check_bad("overlong metadata", path, ad_recording_read(path, &r, &e), r, &e, AD_ERR_FORMAT,
              1, AD_RECORDING_LINE_MAX + 1, 0, "longer than 65536 bytes");

    /* a data row one byte over the limit (blanks after a valid row) */
    size_t start = (size_t)sprintf(s, "time_s,force_N\n");
    len = start + (size_t)sprintf(s + start, "0,1");
    memset(s + len, ' ', start + AD_RECORDING_LINE_MAX + 1 - len);
    len = start + AD_RECORDING_LINE_MAX + 1;
    len += (size_t)sprintf(s + len, "\n");
    write_bytes(path, s, len);
    check_bad("overlong row", path, ad_recording_read(path, &r, &e), r, &e, AD_ERR_FORMAT, 2,
              AD_RECORDING_LINE_MAX + 1, 0, "longer than");

    /* an overlong last line without newline: still too long first */
    memset(s + start, '1', AD_RECORDING_LINE_MAX + 1);
    write_bytes(path, s, start + AD_RECORDING_LINE_MAX + 1);
    check_bad("overlong unterminated", path, ad_recording_read(path, &r, &e), r, &e,
              AD_ERR_FORMAT, 2, AD_RECORDING_LINE_MAX + 1, 0, "longer than");

    /* 257 columns */
    len = (size_t)sprintf(s, "time_s");
    for (int k = 1; k <= AD_RECORDING_MAX_COLUMNS; k++)
        len += (size_t)sprintf(s + len, ",c%d_N", k);
    long col257 = (long)(strrchr(s, ',') - s) + 2;
    len += (size_t)sprintf(s + len, "\n");
    write_bytes(path, s, len);
    check_bad("257 columns", path, ad_recording_read(path, &r, &e), r, &e, AD_ERR_FORMAT, 1,
              col257, AD_RECORDING_MAX_COLUMNS + 1, "more than 256 columns");

    /* a column name of 128 bytes */
    len = (size_t)sprintf(s, "time_s,");
    memset(s + len, 'a', AD_RECORDING_NAME_MAX - 2);
    len += AD_RECORDING_NAME_MAX - 2;
    len += (size_t)sprintf(s + len, "_N\n0,1\n");
    write_bytes(path, s, len);
    check_bad("long column name", path, ad_recording_read(path, &r, &e), r, &e, AD_ERR_FORMAT, 1,
              8, 2, "too long");

    /* a metadata key of 128 bytes */
    len = (size_t)sprintf(s, "# ");
    memset(s + len, 'k', AD_RECORDING_NAME_MAX);
    len += AD_RECORDING_NAME_MAX;
    len += (size_t)sprintf(s + len, ": v\ntime_s,force_N\n0,1\n");
    write_bytes(path, s, len);
    check_bad("long key", path, ad_recording_read(path, &r, &e), r, &e, AD_ERR_FORMAT, 1, 3, 0,
              "at most 127");

    /* a file that does not exist, and a folder: I/O errors without a line */
    char missing[256];
    tpath(missing, sizeof missing, "missing.csv");
    check_bad("missing file", missing, ad_recording_read(missing, &r, &e), r, &e, AD_ERR_IO, 0,
              0, 0, "cannot open");
    check_bad("a folder", tmpdir, ad_recording_read(tmpdir, &r, &e), r, &e, AD_ERR_IO, 0, 0, 0,
              "read error");
    free(s);
    ck_assert_int_eq(ad_recording_read(NULL, &r, &e), AD_ERR_NULL);
    ck_assert_int_eq(ad_recording_read(path, NULL, &e), AD_ERR_NULL);
    ck_assert_int_eq(ad_recording_parse("x", NULL, 5, &r, &e), AD_ERR_NULL);
}
END_TEST

/* Lines of exactly the limit are read whole: nothing truncated. */
START_TEST(test_line_limit_exact)
{
    char path[256];
    tpath(path, sizeof path, "limit.csv");
    const size_t L = AD_RECORDING_LINE_MAX;
    char *s = malloc(2 * L + 200);
    ck_assert_ptr_nonnull(s);
    size_t len = (size_t)sprintf(s, "# note: ");
    size_t vlen = L - len;
    memset(s + len, 'v', vlen);
    s[L - 1] = 'w'; /* the last byte, to see it arrive */
    len = L;
    len += (size_t)sprintf(s + len, "\r\ntime_s,force_N\n0,");
    /* a number of exactly L bytes on its line: "0," then digits */
    size_t row_start = len - 2;
    memset(s + len, '0', L - 2 - 1);
    len += L - 3;
    s[len++] = '7';
    ck_assert_uint_eq(len - row_start, L);
    s[len++] = '\n';
    write_bytes(path, s, len);
    ad_recording *r = NULL;
    ad_read_error e;
    ck_assert_msg(ad_recording_read(path, &r, &e) == AD_OK, "%s", e.message);
    const char *note = ad_recording_meta(r, "note");
    ck_assert_ptr_nonnull(note);
    ck_assert_uint_eq(strlen(note), vlen);
    ck_assert_int_eq(note[vlen - 1], 'w');
    ck_assert_uint_eq(ad_recording_row_count(r), 1);
    ck_assert(ad_recording_column(r, 1)[0] == 7.0);
    ad_recording_destroy(r);
    free(s);
}
END_TEST

/* What the reader accepts beyond the writer's output: CRLF, a byte-order mark, blanks. */
START_TEST(test_reader_accepts)
{
    const char text[] = "\xEF\xBB\xBF# source:  platform A  \r\n#depth_m:0.1\r\n"
                        " time_s , force_N\t,displacement_m\r\n"
                        "  -1.5 ,\t+2 , .5\r\n0,5.,1e-400\r\n1E2,-0,4.9406564584124654e-324\r\n";
    ad_recording *r = NULL;
    ad_read_error e;
    ck_assert_msg(ad_recording_parse("mem", text, sizeof text - 1, &r, &e) == AD_OK, "%s",
                  e.message);
    ck_assert_int_eq(e.status, AD_OK);
    ck_assert_str_eq(e.message, "");
    ck_assert_str_eq(ad_recording_meta(r, "source"), "platform A");
    double depth = 0;
    ck_assert_int_eq(ad_recording_meta_double(r, "depth_m", &depth), AD_OK);
    ck_assert(depth == 0.1);
    ck_assert_int_eq(ad_recording_column_count(r), 3);
    ck_assert_str_eq(ad_recording_column_name(r, 1), "force_N");
    ck_assert_uint_eq(ad_recording_row_count(r), 3);
    const double *t = ad_recording_column(r, 0), *f = ad_recording_column(r, 1),
                 *u = ad_recording_column_named(r, "displacement_m");
    ck_assert(t[0] == -1.5 && t[1] == 0.0 && t[2] == 100.0);
    ck_assert(f[0] == 2.0 && f[1] == 5.0 && same_bits(f[2], -0.0));
    ck_assert(u[0] == 0.5 && u[1] == 0.0 && u[2] == 4.9406564584124654e-324);
    ad_recording_destroy(r);
}
END_TEST

/* ---- round trip ---- */

static uint64_t rng_state = 0x9E3779B97F4A7C15ull;
static uint64_t next_u64(void)
{
    /* xorshift64* */
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return rng_state * 2685821657736338717ull;
}

/* A random finite double from random bits; every fourth one subnormal, some extremes. */
static double random_double(void)
{
    static const double special[] = {0.0, -0.0, DBL_MAX, -DBL_MAX, DBL_MIN, -DBL_MIN,
                                     4.9406564584124654e-324, -4.9406564584124654e-324,
                                     2.2250738585072009e-308, 1.0, 0.1, 1.0 / 3.0};
    uint64_t b = next_u64();
    double v;
    switch (b & 7) {
    case 0:
        return special[(b >> 3) % (sizeof special / sizeof special[0])];
    case 1:
    case 2:
        b &= 0x800FFFFFFFFFFFFFull; /* exponent 0: subnormal */
        break;
    default:
        break;
    }
    memcpy(&v, &b, sizeof v);
    return isfinite(v) ? v : 1.5;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

START_TEST(test_round_trip_bit_exact)
{
    enum { ROWS = 400, COLS = 5 };
    const char *cols[COLS] = {"time_s", "force_N", "displacement_m", "anchor1_force_N",
                              "bonds_broken_count"};
    ad_recording *w = NULL;
    ck_assert_int_eq(ad_recording_create(cols, COLS, &w), AD_OK);
    ck_assert_int_eq(ad_recording_set_meta(w, "source", "random doubles: round trip"), AD_OK);
    ck_assert_int_eq(ad_recording_set_meta(w, "units", "SI"), AD_OK);
    ck_assert_int_eq(ad_recording_set_meta_double(w, "depth_m", 0.1), AD_OK);
    ck_assert_int_eq(ad_recording_set_meta_double(w, "inclination_deg", -1.0 / 3.0), AD_OK);
    ck_assert_int_eq(ad_recording_set_meta(w, "anchor_count", "2"), AD_OK);
    ck_assert_int_eq(ad_recording_set_meta(w, "note", ""), AD_OK);
    ck_assert_int_eq(ad_recording_set_meta(w, "notes", "a: b, c; ümlaut"), AD_OK);
    /* strictly increasing random times, over the whole range of doubles */
    double times[ROWS + 64];
    int nt = 0;
    while (nt < ROWS + 64)
        times[nt++] = random_double();
    qsort(times, (size_t)nt, sizeof times[0], cmp_double);
    double rows[ROWS][COLS];
    int n = 0;
    for (int i = 0; i < nt && n < ROWS; i++) {
        if (n > 0 && !(times[i] > rows[n - 1][0]))
            continue;
        rows[n][0] = times[i];
        for (int k = 1; k < COLS; k++)
            rows[n][k] = random_double();
        ck_assert_int_eq(ad_recording_append(w, rows[n]), AD_OK);
        n++;
    }
    ck_assert_int_ge(n, ROWS / 2);
    char path[256], path2[256], tmp[300];
    tpath(path, sizeof path, "rt.csv");
    tpath(path2, sizeof path2, "rt2.csv");
    snprintf(tmp, sizeof tmp, "%s.tmp", path);
    ck_assert_int_eq(ad_recording_write(w, path), AD_OK);
    ck_assert(!exists(tmp));
    ad_recording *r = NULL;
    ad_read_error e;
    ck_assert_msg(ad_recording_read(path, &r, &e) == AD_OK, "%s", e.message);
    ck_assert_int_eq(ad_recording_column_count(r), COLS);
    ck_assert_uint_eq(ad_recording_row_count(r), (size_t)n);
    for (int k = 0; k < COLS; k++) {
        ck_assert_str_eq(ad_recording_column_name(r, k), cols[k]);
        const double *c = ad_recording_column(r, k);
        for (int i = 0; i < n; i++)
            ck_assert_msg(same_bits(c[i], rows[i][k]), "row %d column %d: read %.17g, wrote %.17g",
                          i, k, c[i], rows[i][k]);
    }
    ck_assert_int_eq(ad_recording_meta_count(r), ad_recording_meta_count(w));
    for (int k = 0; k < ad_recording_meta_count(w); k++) {
        ck_assert_str_eq(ad_recording_meta_key(r, k), ad_recording_meta_key(w, k));
        ck_assert_str_eq(ad_recording_meta_value(r, k), ad_recording_meta_value(w, k));
    }
    double incl = 0;
    ck_assert_int_eq(ad_recording_meta_double(r, "inclination_deg", &incl), AD_OK);
    ck_assert(same_bits(incl, -1.0 / 3.0));
    long anchors = 0;
    ck_assert_int_eq(ad_recording_meta_int(r, "anchor_count", &anchors), AD_OK);
    ck_assert_int_eq(anchors, 2);
    /* writing what was read gives the same bytes */
    ck_assert_int_eq(ad_recording_write(r, path2), AD_OK);
    size_t l1, l2;
    char *a = slurp(path, &l1), *b = slurp(path2, &l2);
    ck_assert_ptr_nonnull(a);
    ck_assert_ptr_nonnull(b);
    ck_assert_uint_eq(l1, l2);
    ck_assert_int_eq(memcmp(a, b, l1), 0);
    ck_assert_ptr_nonnull(strstr(a, "# depth_m: 0.10000000000000001\n"));
    free(a);
    free(b);
    ad_recording_destroy(r);
    ad_recording_destroy(w);
}
END_TEST

/* The handle's own rules: names, rows, metadata types, writer states. */
START_TEST(test_handle_rules)
{
    ad_recording *r = (ad_recording *)&r;
    const char *bad_unit[2] = {"time_s", "force_lbf"};
    ck_assert_int_eq(ad_recording_create(bad_unit, 2, &r), AD_ERR_INVALID);
    ck_assert_ptr_null(r);
    ck_assert_ptr_nonnull(strstr(ad_last_error(), "column 1 'force_lbf'"));
    const char *not_time[2] = {"t_s", "force_N"};
    ck_assert_int_eq(ad_recording_create(not_time, 2, &r), AD_ERR_INVALID);
    const char *dup[3] = {"time_s", "force_N", "force_N"};
    ck_assert_int_eq(ad_recording_create(dup, 3, &r), AD_ERR_INVALID);
    const char *one[1] = {"time_s"};
    ck_assert_int_eq(ad_recording_create(one, 1, &r), AD_ERR_INVALID);
    ck_assert_int_eq(ad_recording_create(NULL, 2, &r), AD_ERR_NULL);

    /* unit table: the longest suffix wins; unknown ones are refused */
    ck_assert_str_eq(ad_recording_unit_of("stiffness_N_m"), "N_m");
    ck_assert_str_eq(ad_recording_unit_of("velocity_m_s"), "m_s");
    ck_assert_str_eq(ad_recording_unit_of("accel_m_s2"), "m_s2");
    ck_assert_str_eq(ad_recording_unit_of("moment_Nm"), "Nm");
    ck_assert_str_eq(ad_recording_unit_of("bonds_broken_count"), "count");
    ck_assert_str_eq(ad_recording_unit_of("ratio_1"), "1");
    ck_assert_str_eq(ad_recording_unit_of("anchor1_force_N"), "N");
    ck_assert_ptr_null(ad_recording_unit_of("force"));
    ck_assert_ptr_null(ad_recording_unit_of("force_kN"));
    ck_assert_ptr_null(ad_recording_unit_of("_N"));
    ck_assert_ptr_null(ad_recording_unit_of("N"));

    const char *cols[3] = {"time_s", "force_N", "displacement_m"};
    ck_assert_int_eq(ad_recording_create(cols, 3, &r), AD_OK);
    ck_assert_str_eq(ad_recording_column_unit(r, 2), "m");
    ck_assert_int_eq(ad_recording_column_index(r, "force_N"), 1);
    ck_assert_int_eq(ad_recording_column_index(r, "force"), -1);
    ck_assert_ptr_null(ad_recording_column(r, 0)); /* no rows yet */
    ck_assert_ptr_null(ad_recording_column(r, 3));
    char path[256];
    tpath(path, sizeof path, "empty.csv");
    ck_assert_int_eq(ad_recording_write(r, path), AD_ERR_STATE);
    ck_assert(!exists(path));
    const double r0[3] = {0.0, 1.0, 0.0}, r1[3] = {0.0, 2.0, 0.0}, r2[3] = {0.1, NAN, 0.0};
    ck_assert_int_eq(ad_recording_append(r, r0), AD_OK);
    ck_assert_int_eq(ad_recording_append(r, r1), AD_ERR_INVALID); /* time not increasing */
    ck_assert_ptr_nonnull(strstr(ad_recording_errmsg(r), "must be greater"));
    ck_assert_int_eq(ad_recording_append(r, r2), AD_ERR_DIVERGED);
    ck_assert_uint_eq(ad_recording_row_count(r), 1);

    /* metadata: key syntax, value rules, typed keys, replacement in place */
    ck_assert_int_eq(ad_recording_set_meta(r, "bad key", "x"), AD_ERR_INVALID);
    ck_assert_int_eq(ad_recording_set_meta(r, "", "x"), AD_ERR_INVALID);
    ck_assert_int_eq(ad_recording_set_meta(r, "k", "two\nlines"), AD_ERR_INVALID);
    ck_assert_int_eq(ad_recording_set_meta(r, "k", " padded"), AD_ERR_INVALID);
    ck_assert_int_eq(ad_recording_set_meta(r, "depth_m", "abc"), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_recording_errmsg(r), "a finite number >= 0 (m)"));
    ck_assert_int_eq(ad_recording_set_meta(r, "sample_rate_Hz", "-1"), AD_ERR_INVALID);
    ck_assert_int_eq(ad_recording_set_meta(r, "source", ""), AD_ERR_INVALID);
    ck_assert_int_eq(ad_recording_set_meta(r, "anchor_count", "1.0"), AD_ERR_INVALID);
    ck_assert_int_eq(ad_recording_set_meta_double(r, "depth", 1.0), AD_ERR_INVALID);
    ck_assert_int_eq(ad_recording_set_meta_double(r, "load_N", INFINITY), AD_ERR_INVALID);
    ck_assert_int_eq(ad_recording_meta_count(r), 0);
    ck_assert_int_eq(ad_recording_set_meta(r, "source", "first"), AD_OK);
    ck_assert_int_eq(ad_recording_set_meta(r, "depth_m", "0.05"), AD_OK);
    ck_assert_int_eq(ad_recording_set_meta(r, "source", "second"), AD_OK);
    ck_assert_int_eq(ad_recording_meta_count(r), 2);
    ck_assert_str_eq(ad_recording_meta_key(r, 0), "source");
    ck_assert_str_eq(ad_recording_meta_value(r, 0), "second");
    ck_assert_int_eq(ad_recording_set_meta(r, "operator", "abc"), AD_OK);
    ck_assert_int_eq(ad_recording_set_meta(r, "preload_N", "12.5"), AD_OK);
    double v = -7;
    ck_assert_int_eq(ad_recording_meta_double(r, "operator", &v), AD_ERR_INVALID); /* no unit */
    ck_assert_int_eq(ad_recording_meta_double(r, "missing_m", &v), AD_ERR_INVALID);
    ck_assert_int_eq(ad_recording_set_meta(r, "speed_m_s", "fast"), AD_OK);
    ck_assert_int_eq(ad_recording_meta_double(r, "speed_m_s", &v), AD_ERR_FORMAT);
    ck_assert(v == -7); /* unchanged on failure */
    ck_assert_int_eq(ad_recording_meta_double(r, "preload_N", &v), AD_OK);
    ck_assert(v == 12.5);
    long l = -7;
    ck_assert_int_eq(ad_recording_meta_int(r, "preload_N", &l), AD_ERR_FORMAT);
    ck_assert_int_eq(ad_recording_set_meta(r, "run", "99999999999999999999"), AD_OK);
    ck_assert_int_eq(ad_recording_meta_int(r, "run", &l), AD_ERR_FORMAT);
    ck_assert_int_eq(l, -7);
    ck_assert_ptr_null(ad_recording_meta(r, "nothing"));

    /* writing into a folder that does not exist: I/O error, no file */
    char bad[300];
    snprintf(bad, sizeof bad, "%s/no/such/dir/x.csv", tmpdir);
    ck_assert_int_eq(ad_recording_write(r, bad), AD_ERR_IO);
    ad_recording_destroy(r);
    ad_recording_destroy(NULL);
}
END_TEST

/* ---- sets ---- */

static void write_curve_file(const char *dir, const char *name, double value)
{
    char path[512];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    char text[256];
    snprintf(text, sizeof text, "# source: %s\ntime_s,force_N\n0,%.17g\n", name, value);
    write_bytes(path, text, strlen(text));
}

START_TEST(test_set_order)
{
    char dir[256];
    tpath(dir, sizeof dir, "set");
    ck_assert_int_eq(mkdir(dir, 0700), 0);
    ad_recording_set *s = (ad_recording_set *)&s;
    ad_read_error e;
    /* empty folder */
    ck_assert_int_eq(ad_recording_set_read(dir, &s, &e), AD_ERR_FORMAT);
    ck_assert_ptr_null(s);
    ck_assert_int_eq(e.line, 0);
    ck_assert_ptr_nonnull(strstr(e.message, "no recording file"));
    write_curve_file(dir, "b.csv", 2);
    write_curve_file(dir, "a.csv", 1);
    write_curve_file(dir, "B.csv", 3);
    write_curve_file(dir, "10.csv", 4);
    write_curve_file(dir, "a_2.csv", 5);
    write_curve_file(dir, "notes.txt", 6);     /* not *.csv */
    write_curve_file(dir, ".hidden.csv", 7);   /* hidden */
    write_curve_file(dir, "old.csv.tmp", 8);   /* a writer's temporary */
    write_curve_file(dir, "x.CSV", 9);         /* the suffix is case-sensitive */
    ck_assert_msg(ad_recording_set_read(dir, &s, &e) == AD_OK, "%s", e.message);
    const char *order[] = {"10.csv", "B.csv", "a.csv", "a_2.csv", "b.csv"};
    const double value[] = {4, 3, 1, 5, 2};
    ck_assert_uint_eq(ad_recording_set_count(s), 5);
    for (size_t i = 0; i < 5; i++) {
        ck_assert_str_eq(ad_recording_set_name(s, i), order[i]);
        const ad_recording *r = ad_recording_set_get(s, i);
        ck_assert_ptr_nonnull(r);
        ck_assert_str_eq(ad_recording_meta(r, "source"), order[i]);
        ck_assert(ad_recording_column(r, 1)[0] == value[i]);
    }
    ck_assert_ptr_null(ad_recording_set_get(s, 5));
    ck_assert_ptr_null(ad_recording_set_name(s, 5));
    ad_recording_set_destroy(s);

    /* one bad file fails the set, naming that file and its line */
    char bad[512];
    snprintf(bad, sizeof bad, "%s/c.csv", dir);
    write_bytes(bad, "time_s,force_N\n0,1\n0,2\n", 23);
    ck_assert_int_eq(ad_recording_set_read(dir, &s, &e), AD_ERR_FORMAT);
    ck_assert_ptr_null(s);
    ck_assert_str_eq(e.path, bad);
    ck_assert_int_eq(e.line, 3);
    ck_assert_int_eq(e.field, 1);
    unlink(bad);
    /* a folder named *.csv is not a recording */
    snprintf(bad, sizeof bad, "%s/d.csv", dir);
    ck_assert_int_eq(mkdir(bad, 0700), 0);
    ck_assert_int_eq(ad_recording_set_read(dir, &s, &e), AD_ERR_FORMAT);
    ck_assert_str_eq(e.path, bad);
    ck_assert_ptr_nonnull(strstr(e.message, "not a regular file"));
    rmdir(bad);
    /* a folder that does not exist */
    snprintf(bad, sizeof bad, "%s/none", dir);
    ck_assert_int_eq(ad_recording_set_read(bad, &s, &e), AD_ERR_IO);
    ck_assert_int_eq(e.line, 0);
    ck_assert_int_eq(ad_recording_set_read(NULL, &s, &e), AD_ERR_NULL);
    ad_recording_set_destroy(NULL);
}
END_TEST

/* ---- comparison ---- */

/* Curve shapes: value of the channel at time t (s). */
typedef double (*shape_fn)(double t, const double *p);

/* p = {t0, T, P}: 0 before t0, then P·sin²(π(t − t0)/(2T)) up to t0 + 2T (peak P at t0 + T),
 * 0 after. */
static double pulse(double t, const double *p)
{
    double s = t - p[0];
    if (s <= 0 || s >= 2 * p[1])
        return 0.0;
    double x = sin(PI * s / (2 * p[1]));
    return p[2] * x * x;
}

/* p = {t0, k, P}: 0 before t0, k·(t − t0) up to P, then P. */
static double ramp_hold(double t, const double *p)
{
    double v = p[1] * (t - p[0]);
    return v <= 0 ? 0.0 : v >= p[2] ? p[2] : v;
}

/* A recording of n rows t_i = t_start + i·dt with force_N = gain·shape(t) and, when
 * velocity_m_s > 0, displacement_m = velocity_m_s·t. */
static ad_recording *make_curve(size_t n, double dt, double t_start, shape_fn fn,
                                const double *p, double gain, double velocity_m_s)
{
    const char *cols[3] = {"time_s", "force_N", "displacement_m"};
    ad_recording *r = NULL;
    ck_assert_int_eq(ad_recording_create(cols, velocity_m_s > 0 ? 3 : 2, &r), AD_OK);
    for (size_t i = 0; i < n; i++) {
        double t = t_start + (double)i * dt;
        double row[3] = {t, gain * fn(t, p), velocity_m_s * t};
        ck_assert_int_eq(ad_recording_append(r, row), AD_OK);
    }
    return r;
}

/* A time delay d shifts the onset by d and nothing else. */
START_TEST(test_compare_delay)
{
    const double d = 0.0123; /* s, not a multiple of the row interval */
    const double ps[3] = {0.1, 0.2, 500.0}, pr[3] = {0.1 + d, 0.2, 500.0};
    ad_recording *sim = make_curve(1001, 1e-3, 0.0, pulse, ps, 1.0, 0.0);
    ad_recording *rec = make_curve(1001, 1e-3, 0.0, pulse, pr, 1.0, 0.0);
    ad_compare_result res;
    ad_recording *resid = NULL;
    ck_assert_msg(ad_compare_curves(sim, rec, NULL, &res, &resid) == AD_OK, "%s",
                  ad_last_error());
    ck_assert_str_eq(res.abscissa, "time_s");
    ck_assert_str_eq(res.channel, "force_N");
    ck_assert_close(res.delay_s, d, TOL_DELAY_S, "delay_s");
    /* onset of P sin²(π s/2T) at 5 %: s = (2T/π) asin(sqrt(0.05)) */
    double onset = 0.1 + 2 * 0.2 / PI * asin(sqrt(0.05));
    ck_assert_close(res.onset_sim_s, onset, TOL_DELAY_S, "onset_sim_s");
    ck_assert_close(res.onset_rec_s, onset + d, TOL_DELAY_S, "onset_rec_s");
    ck_assert_close(res.peak_error_pct, 0.0, TOL_PEAK_PCT, "peak_error_pct");
    ck_assert_close(res.rms_residual / 500.0, 0.0, TOL_RMS_REL, "rms_residual / peak");
    /* the sampling phase moves the 10 % and 50 % window ends by up to a row (of ~60) */
    ck_assert_close(res.stiffness_error_pct, 0.0, 0.5, "stiffness_error_pct (%)");
    ck_assert_close(res.at_peak_error, 0.0, 1e-3, "at_peak_error (s, one row)");
    ck_assert_close(res.at_peak_sim, 0.2 - (onset - 0.1), 1e-3, "at_peak_sim (s since onset)");
    /* the grid: the median row interval, over the span both cover after alignment */
    ck_assert_close(res.grid_dt_s, 1e-3, 1e-15, "grid_dt_s");
    ck_assert_close(res.grid_start_s, -(onset), TOL_DELAY_S, "grid_start_s");
    ck_assert_close(res.grid_end_s, 1.0 - onset - d, 1e-3, "grid_end_s");
    /* the residual series */
    ck_assert_ptr_nonnull(resid);
    ck_assert_uint_eq(ad_recording_row_count(resid), res.grid_points);
    ck_assert_str_eq(ad_recording_column_name(resid, 1), "sim_force_N");
    ck_assert_str_eq(ad_recording_column_name(resid, 2), "rec_force_N");
    ck_assert_str_eq(ad_recording_column_name(resid, 3), "residual_force_N");
    const double *rs = ad_recording_column(resid, 1), *rr = ad_recording_column(resid, 2),
                 *rd = ad_recording_column(resid, 3);
    double ss = 0;
    for (size_t k = 0; k < res.grid_points; k++) {
        ck_assert(rd[k] == rs[k] - rr[k]);
        ss += rd[k] * rd[k];
    }
    ck_assert_close(sqrt(ss / (double)res.grid_points), res.rms_residual, 1e-12,
                    "rms from the residual series (N)");
    double delay = 0;
    ck_assert_int_eq(ad_recording_meta_double(resid, "delay_s", &delay), AD_OK);
    ck_assert(delay == res.delay_s);
    /* without alignment the residual would be large: the aligned one is far below it */
    ck_assert(res.rms_residual < 1e-2 * 500.0 * (d / 0.2));
    ad_recording_destroy(resid);
    ad_recording_destroy(sim);
    ad_recording_destroy(rec);
}
END_TEST

/* A gain g: peak error (g − 1)·100 %, stiffness error the same, same onset and peak time. */
START_TEST(test_compare_gain)
{
    const double p[3] = {0.05, 0.1, 200.0};
    const double gains[] = {1.1, 0.8, 1.0, 2.5};
    for (size_t gi = 0; gi < sizeof gains / sizeof gains[0]; gi++) {
        for (int kind = 0; kind < 2; kind++) {
            double g = gains[gi];
            ad_recording *rec = make_curve(401, 1e-3, 0.0, pulse, p, 1.0, 0.0);
            ad_recording *sim = make_curve(401, 1e-3, 0.0, pulse, p, g, 0.0);
            ad_compare_def def = ad_compare_def_default();
            def.interp = kind ? AD_INTERP_STEFFEN : AD_INTERP_LINEAR;
            ad_compare_result res;
            ck_assert_msg(ad_compare_curves(sim, rec, &def, &res, NULL) == AD_OK, "%s",
                          ad_last_error());
            ck_assert_close(res.peak_error_pct, (g - 1) * 100, TOL_EXACT_PCT, "peak_error_pct");
            ck_assert_close(res.peak_error, (g - 1) * 200.0, 1e-9, "peak_error (N)");
            ck_assert_close(res.stiffness_error_pct, (g - 1) * 100, 1e-6, "stiffness_error_pct");
            ck_assert_close(res.delay_s, 0.0, TOL_TIME_S, "delay_s");
            ck_assert_close(res.at_peak_error, 0.0, TOL_TIME_S, "at_peak_error (s)");
            /* on a shared grid of the rows' own times, the residual is (g − 1)·rec */
            double ss = 0;
            size_t m = 0;
            for (double t = 0; t <= 0.4 + 1e-12; t += 1e-3, m++) {
                double v = (g - 1) * pulse(t, p);
                ss += v * v;
            }
            double rms = sqrt(ss / (double)m);
            ck_assert_close(res.rms_residual, rms, 1e-3 * 200 * fabs(g - 1) + 1e-12,
                            "rms_residual (N)");
            ck_assert_close(res.rms_residual_pct, 100 * res.rms_residual / 200.0, 1e-12,
                            "rms_residual_pct");
            ad_recording_destroy(rec);
            ad_recording_destroy(sim);
        }
    }
}
END_TEST

/* Linear ramps of known slope: the initial stiffness against displacement and time. The
 * 5, 10, 50 and 100 % levels fall between rows, so the row counts are exact. */
START_TEST(test_compare_stiffness)
{
    const double v = 1e-3;                          /* m/s */
    const double ps[3] = {0.0205, 1000.0, 150.0};   /* 1000 N/s from 20.5 ms to 150 N */
    const double pr[3] = {0.0303, 800.0, 150.0};    /* 800 N/s from 30.3 ms */
    ad_recording *sim = make_curve(501, 1e-3, 0.0, ramp_hold, ps, 1.0, v);
    ad_recording *rec = make_curve(501, 1e-3, 0.0, ramp_hold, pr, 1.0, v);
    ad_compare_result res;
    ck_assert_int_eq(ad_compare_curves(sim, rec, NULL, &res, NULL), AD_OK);
    ck_assert_str_eq(res.abscissa, "displacement_m"); /* chosen: both have it */
    ck_assert_rel(res.stiffness_sim, 1000.0 / v, TOL_REL_FIT, "stiffness_sim (N/m)");
    ck_assert_rel(res.stiffness_rec, 800.0 / v, TOL_REL_FIT, "stiffness_rec (N/m)");
    ck_assert_rel(res.stiffness_error, 200.0 / v, TOL_REL_FIT, "stiffness_error (N/m)");
    ck_assert_close(res.stiffness_error_pct, 25.0, 1e-6, "stiffness_error_pct");
    /* rows with 15..75 N: sim t in [35.5, 95.5] ms → 36..95 ms, 60 rows; rec t in
     * [49.05, 124.05] ms → 50..124 ms, 75 rows */
    ck_assert_uint_eq(res.stiffness_rows_sim, 60);
    ck_assert_uint_eq(res.stiffness_rows_rec, 75);
    /* the first row at 150 N: 171 ms (150 N reached at 170.5 ms) and 218 ms (217.8 ms) */
    ck_assert_close(res.at_peak_sim, v * 0.171, 1e-12, "at_peak_sim (m)");
    ck_assert_close(res.at_peak_rec, v * 0.218, 1e-12, "at_peak_rec (m)");
    ck_assert_close(res.at_peak_error_pct, 100.0 * (0.171 - 0.218) / 0.218, 1e-8,
                    "at_peak_error_pct");
    ck_assert_close(res.peak_error_pct, 0.0, TOL_EXACT_PCT, "peak_error_pct");
    /* onset at 5 % = 7.5 N: 7.5 ms and 9.375 ms after the ramps start */
    ck_assert_close(res.onset_sim_s, 0.028, 1e-12, "onset_sim_s");
    ck_assert_close(res.onset_rec_s, 0.039675, 1e-12, "onset_rec_s");
    ck_assert_close(res.delay_s, 0.011675, 1e-12, "delay_s");

    /* against time: the slopes in N/s; the peak location as time since onset */
    ad_compare_def def = ad_compare_def_default();
    def.abscissa = "time_s";
    ck_assert_int_eq(ad_compare_curves(sim, rec, &def, &res, NULL), AD_OK);
    ck_assert_str_eq(res.abscissa, "time_s");
    ck_assert_rel(res.stiffness_sim, 1000.0, TOL_REL_FIT, "stiffness_sim (N/s)");
    ck_assert_rel(res.stiffness_rec, 800.0, TOL_REL_FIT, "stiffness_rec (N/s)");
    ck_assert_close(res.at_peak_sim, 0.171 - 0.028, 1e-12, "at_peak_sim (s)");
    ck_assert_close(res.at_peak_rec, 0.218 - 0.039675, 1e-12, "at_peak_rec (s)");

    /* a window narrower than a row interval leaves one row: refused, not guessed
     * (sim: 45..45.75 N is t in [65.5, 66.25] ms, only the row at 66 ms) */
    def.stiffness_lo_fraction = 0.30;
    def.stiffness_hi_fraction = 0.305;
    ck_assert_int_eq(ad_compare_curves(sim, rec, &def, &res, NULL), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_last_error(), "the stiffness fit needs >= 2"));
    ad_recording_destroy(sim);
    ad_recording_destroy(rec);
}
END_TEST

/* p = {u_peak, P}: force as a function of displacement u: P sin(π u / (2 u_peak)) up to
 * 2 u_peak. With displacement = velocity·t the curve is in time as well. */
static double arch(double t, const double *p)
{
    double u = t * 1e-2; /* the velocity of the test below, m/s */
    return u >= 2 * p[0] ? 0.0 : p[1] * sin(PI * u / (2 * p[0]));
}

START_TEST(test_compare_peak_displacement)
{
    const double ps[2] = {0.004, 80.0}, pr[2] = {0.005, 100.0};
    /* rows every 0.01 s: displacement every 1e-4 m, so both peaks fall on a row */
    ad_recording *sim = make_curve(121, 0.01, 0.0, arch, ps, 1.0, 1e-2);
    ad_recording *rec = make_curve(121, 0.01, 0.0, arch, pr, 1.0, 1e-2);
    ad_compare_result res;
    ck_assert_int_eq(ad_compare_curves(sim, rec, NULL, &res, NULL), AD_OK);
    ck_assert_close(res.at_peak_sim, 0.004, 1e-12, "at_peak_sim (m)");
    ck_assert_close(res.at_peak_rec, 0.005, 1e-12, "at_peak_rec (m)");
    ck_assert_close(res.at_peak_error, -0.001, 1e-12, "at_peak_error (m)");
    ck_assert_close(res.at_peak_error_pct, -20.0, 1e-8, "at_peak_error_pct");
    ck_assert_close(res.peak_error_pct, -20.0, 1e-8, "peak_error_pct");
    ck_assert_close(res.peak_sim, 80.0, 1e-9, "peak_sim (N)");
    /* initial stiffness: the chord of the sine between 10 % and 50 % of the peak,
     * P (0.5 − 0.1) / (u_peak (2/π)(asin 0.5 − asin 0.1)); the least-squares slope through
     * the ~11 rows in that window is within 1 % of it */
    double chord = 80.0 * 0.4 / (0.004 * (2 / PI) * (asin(0.5) - asin(0.1)));
    ck_assert_rel(res.stiffness_sim, chord, 0.01, "stiffness_sim (N/m)");
    ck_assert_close(res.stiffness_error_pct, 0.0, 1.0, "stiffness_error_pct (%, same shape)");
    ad_recording_destroy(sim);
    ad_recording_destroy(rec);
}
END_TEST

START_TEST(test_compare_refusals)
{
    const double p[3] = {0.05, 0.1, 200.0};
    ad_recording *a = make_curve(201, 1e-3, 0.0, pulse, p, 1.0, 0.0);
    ad_recording *neg = make_curve(201, 1e-3, 0.0, pulse, p, -1.0, 0.0);
    const double p_late[3] = {10.05, 0.1, 200.0};
    ad_recording *late = make_curve(201, 1e-3, 10.0, pulse, p_late, 1.0, 0.0);
    ad_compare_result res;
    ad_recording *resid = (ad_recording *)&resid;
    ad_compare_def def = ad_compare_def_default();
    def.channel = "anchor1_force_N";
    ck_assert_int_eq(ad_compare_curves(a, a, &def, &res, &resid), AD_ERR_INVALID);
    ck_assert_ptr_null(resid);
    ck_assert_ptr_nonnull(strstr(ad_last_error(), "no column 'anchor1_force_N'"));
    def = ad_compare_def_default();
    def.abscissa = "displacement_m";
    ck_assert_int_eq(ad_compare_curves(a, a, &def, &res, NULL), AD_ERR_INVALID);
    def = ad_compare_def_default();
    def.onset_fraction = 1.0;
    ck_assert_int_eq(ad_compare_curves(a, a, &def, &res, NULL), AD_ERR_INVALID);
    def = ad_compare_def_default();
    def.stiffness_lo_fraction = 0.6;
    ck_assert_int_eq(ad_compare_curves(a, a, &def, &res, NULL), AD_ERR_INVALID);
    def = ad_compare_def_default();
    def.grid_dt_s = -1;
    ck_assert_int_eq(ad_compare_curves(a, a, &def, &res, NULL), AD_ERR_INVALID);
    def.grid_dt_s = 1e-12; /* 2·10^11 points */
    ck_assert_int_eq(ad_compare_curves(a, a, &def, &res, NULL), AD_ERR_INVALID);
    def = ad_compare_def_default();
    def.channel = "time_s";
    ck_assert_int_eq(ad_compare_curves(a, a, &def, &res, NULL), AD_ERR_INVALID);
    ck_assert_int_eq(ad_compare_curves(neg, a, NULL, &res, NULL), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_last_error(), "must be > 0"));
    ck_assert(res.peak_sim == 0 && res.grid_points == 0); /* zeroed on failure */
    /* a recording that starts 10 s later still aligns at its onset */
    ck_assert_int_eq(ad_compare_curves(late, a, NULL, &res, NULL), AD_OK);
    ck_assert_close(res.delay_s, -10.0, 1e-9, "delay_s");
    ck_assert_close(res.rms_residual, 0.0, 1e-9, "rms_residual (N)");
    ck_assert_int_eq(ad_compare_curves(NULL, a, NULL, &res, NULL), AD_ERR_NULL);
    ck_assert_int_eq(ad_compare_curves(a, a, NULL, NULL, NULL), AD_ERR_NULL);
    /* Steffen needs 3 rows */
    const char *cols[2] = {"time_s", "force_N"};
    ad_recording *two = NULL;
    ck_assert_int_eq(ad_recording_create(cols, 2, &two), AD_OK);
    const double r0[2] = {0, 0}, r1[2] = {1, 1};
    ck_assert_int_eq(ad_recording_append(two, r0), AD_OK);
    ck_assert_int_eq(ad_recording_append(two, r1), AD_OK);
    def = ad_compare_def_default();
    def.interp = AD_INTERP_STEFFEN;
    ck_assert_int_eq(ad_compare_curves(two, two, &def, &res, NULL), AD_ERR_INVALID);
    /* rows near the limits of double: refused cleanly (no GSL abort, no infinite result) */
    ad_recording *ext = NULL;
    ck_assert_int_eq(ad_recording_create(cols, 2, &ext), AD_OK);
    const double ext_rows[5][2] = {{-1e308, 0}, {-0.5e308, 0.2}, {0, 0.4}, {0.5e308, 1},
                                   {1e308, 0.5}};
    for (int i = 0; i < 5; i++) /* time since onset reaches 1.875e308: beyond double */
        ck_assert_int_eq(ad_recording_append(ext, ext_rows[i]), AD_OK);
    ck_assert_int_eq(ad_compare_curves(ext, ext, NULL, &res, NULL), AD_ERR_NUMERIC);
    ck_assert_ptr_nonnull(strstr(ad_last_error(), "near the range of double"));
    ck_assert(res.peak_sim == 0); /* zeroed */
    /* the stiffness against a column of moderate values fits; the grid then overflows */
    ad_recording *ext2 = NULL;
    const char *cols3[3] = {"time_s", "force_N", "displacement_m"};
    ck_assert_int_eq(ad_recording_create(cols3, 3, &ext2), AD_OK);
    for (int i = 0; i < 5; i++) {
        double row[3] = {ext_rows[i][0], ext_rows[i][1], (double)i};
        ck_assert_int_eq(ad_recording_append(ext2, row), AD_OK);
    }
    ck_assert_int_eq(ad_compare_curves(ext2, ext2, NULL, &res, NULL), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_last_error(), "points"));
    ad_recording_destroy(ext2);
    ad_recording_destroy(ext);
    ad_recording_destroy(two);
    ad_recording_destroy(a);
    ad_recording_destroy(neg);
    ad_recording_destroy(late);
}
END_TEST

/* ---- trends across conditions ---- */

START_TEST(test_trend)
{
    const double x[5] = {1, 2, 3, 4, 5};
    ad_trend t;
    /* exact line: slope 2, no scatter → significant with p = 0 */
    const double y_line[5] = {3, 5, 7, 9, 11};
    ck_assert_int_eq(ad_trend_fit(x, y_line, 5, 0.05, &t), AD_OK);
    ck_assert_close(t.slope, 2.0, 1e-12, "slope");
    ck_assert_close(t.intercept, 1.0, 1e-12, "intercept");
    ck_assert_close(t.slope_stderr, 0.0, 1e-12, "slope_stderr");
    ck_assert(t.significant);
    ck_assert_uint_eq(t.n, 5);
    /* no trend: slope exactly 0, p = 1 */
    const double y_flat[5] = {1, -1, 1, -1, 1};
    ck_assert_int_eq(ad_trend_fit(x, y_flat, 5, 0.05, &t), AD_OK);
    ck_assert_close(t.slope, 0.0, 1e-12, "slope");
    ck_assert_close(t.p_value, 1.0, 1e-12, "p_value");
    ck_assert(!t.significant);
    /* y = x + a·(+1,−1,+1,−1,+1): slope 1, residuals a·(0.8,−1.2,0.8,−1.2,0.8), SSR = 4.8 a²,
     * s² = 1.6 a², se = sqrt(s²/Sxx) = 0.4 a with Sxx = 10. With a = 1/(0.4·t₀) where
     * t₀ = 3.182446305284263 (Student t, 3 dof, two-sided 5 %), t = t₀ and p = 0.05. */
    const double t0 = 3.182446305284263, a = 1.0 / (0.4 * t0);
    double y[5];
    for (int i = 0; i < 5; i++)
        y[i] = x[i] + a * (i % 2 ? -1.0 : 1.0);
    ck_assert_int_eq(ad_trend_fit(x, y, 5, 0.05, &t), AD_OK);
    ck_assert_close(t.slope, 1.0, 1e-12, "slope");
    ck_assert_close(t.slope_stderr, 0.4 * a, 1e-12, "slope_stderr");
    ck_assert_close(t.t_statistic, t0, 1e-9, "t_statistic");
    ck_assert_close(t.p_value, 0.05, 1e-9, "p_value");
    ck_assert_int_eq(ad_trend_fit(x, y, 5, 0.051, &t), AD_OK);
    ck_assert(t.significant);
    ck_assert_int_eq(ad_trend_fit(x, y, 5, 0.049, &t), AD_OK);
    ck_assert(!t.significant);
    /* refusals */
    const double same[3] = {2, 2, 2};
    ck_assert_int_eq(ad_trend_fit(same, y, 3, 0.05, &t), AD_ERR_INVALID);
    ck_assert_int_eq(ad_trend_fit(x, y, 2, 0.05, &t), AD_ERR_INVALID);
    ck_assert_int_eq(ad_trend_fit(x, y, 5, 0.0, &t), AD_ERR_INVALID);
    const double with_nan[3] = {1, NAN, 3};
    ck_assert_int_eq(ad_trend_fit(x, with_nan, 3, 0.05, &t), AD_ERR_INVALID);
    ck_assert_int_eq(ad_trend_fit(NULL, y, 5, 0.05, &t), AD_ERR_NULL);

    /* on comparison results: the peak error grows by 50 %/m of depth */
    ad_compare_result res[4];
    const double depth[4] = {0.02, 0.05, 0.08, 0.1};
    memset(res, 0, sizeof res);
    for (int i = 0; i < 4; i++)
        res[i].peak_error_pct = 3.0 + 50.0 * depth[i];
    ck_assert_int_eq(ad_compare_trend(res, depth, 4, AD_METRIC_PEAK_ERROR_PCT, 0.05, &t), AD_OK);
    ck_assert_close(t.slope, 50.0, 1e-9, "slope (%/m)");
    ck_assert_close(t.intercept, 3.0, 1e-9, "intercept (%)");
    ck_assert(t.significant);
    ck_assert_int_eq(ad_compare_trend(res, depth, 4, AD_METRIC_DELAY, 0.05, &t), AD_OK);
    ck_assert_close(t.slope, 0.0, 1e-12, "slope of a zero metric");
    ck_assert(!t.significant);
    ck_assert_int_eq(ad_compare_trend(res, depth, 4, (ad_compare_metric)99, 0.05, &t),
                     AD_ERR_INVALID);
}
END_TEST

/* Comparisons of curves read from a set, trend against each file's depth_m. */
START_TEST(test_set_compare_trend)
{
    char dir[256];
    tpath(dir, sizeof dir, "runs");
    ck_assert_int_eq(mkdir(dir, 0700), 0);
    const double p[3] = {0.05, 0.1, 200.0};
    const double depth[4] = {0.04, 0.06, 0.08, 0.10};
    for (int i = 0; i < 4; i++) {
        /* recorded peak grows with depth, the simulation's does not: error falls with depth */
        ad_recording *r = make_curve(301, 1e-3, 0.0, pulse, p, 1.0 + 5.0 * depth[i], 0.0);
        ck_assert_int_eq(ad_recording_set_meta(r, "source", "synthetic"), AD_OK);
        ck_assert_int_eq(ad_recording_set_meta_double(r, "depth_m", depth[i]), AD_OK);
        char path[512];
        snprintf(path, sizeof path, "%s/test_%d.csv", dir, i);
        ck_assert_int_eq(ad_recording_write(r, path), AD_OK);
        ad_recording_destroy(r);
    }
    ad_recording_set *set = NULL;
    ad_read_error e;
    ck_assert_msg(ad_recording_set_read(dir, &set, &e) == AD_OK, "%s", e.message);
    ad_recording *sim = make_curve(301, 1e-3, 0.0, pulse, p, 1.0, 0.0);
    ad_compare_result res[4];
    double cond[4];
    for (size_t i = 0; i < 4; i++) {
        const ad_recording *rec = ad_recording_set_get(set, i);
        ck_assert_int_eq(ad_recording_meta_double(rec, "depth_m", &cond[i]), AD_OK);
        ck_assert(cond[i] == depth[i]);
        ck_assert_int_eq(ad_compare_curves(sim, rec, NULL, &res[i], NULL), AD_OK);
        ck_assert_close(res[i].peak_error_pct, 100.0 * (1.0 / (1.0 + 5.0 * depth[i]) - 1.0),
                        TOL_EXACT_PCT, "peak_error_pct");
    }
    ad_trend t;
    ck_assert_int_eq(ad_compare_trend(res, cond, 4, AD_METRIC_PEAK_ERROR_PCT, 0.05, &t), AD_OK);
    ck_assert(t.slope < 0);
    ck_assert(t.significant);
    ad_recording_destroy(sim);
    ad_recording_set_destroy(set);
}
END_TEST

/* The frame of a derived curve: src's columns (names and order) and metadata, no rows. */
START_TEST(test_create_like)
{
    static const char *const cols[] = {"time_s", "force_N", "displacement_m"};
    ad_recording *src, *r;
    ck_assert_int_eq(ad_recording_create(cols, 3, &src), AD_OK);
    ck_assert_int_eq(ad_recording_set_meta(src, "packing_seed", "2"), AD_OK);
    ck_assert_int_eq(ad_recording_set_meta(src, "depth_m", "0.01"), AD_OK);
    const double row[3] = {0.0, 1.5, 2e-6};
    ck_assert_int_eq(ad_recording_append(src, row), AD_OK);
    ck_assert_int_eq(ad_recording_create_like(src, &r), AD_OK);
    ck_assert_uint_eq(ad_recording_row_count(r), 0);
    ck_assert_int_eq(ad_recording_column_count(r), 3);
    for (int c = 0; c < 3; c++)
        ck_assert_str_eq(ad_recording_column_name(r, c), cols[c]);
    ck_assert_int_eq(ad_recording_meta_count(r), 2);
    ck_assert_str_eq(ad_recording_meta(r, "packing_seed"), "2");
    ck_assert_str_eq(ad_recording_meta(r, "depth_m"), "0.01");
    ad_recording_destroy(r);
    r = src;
    ck_assert_int_eq(ad_recording_create_like(NULL, &r), AD_ERR_NULL);
    ck_assert_ptr_null(r);
    ck_assert_int_eq(ad_recording_create_like(src, NULL), AD_ERR_NULL);
    ad_recording_destroy(src);
}
END_TEST

Suite *suite_recording(void)
{
    Suite *s = suite_create("recording");
    TCase *rd = tcase_create("reader");
    tcase_add_unchecked_fixture(rd, setup_tmpdir, teardown_tmpdir);
    tcase_set_timeout(rd, AD_TEST_TIMEOUT_S);
    tcase_add_test(rd, test_malformed_table);
    tcase_add_test(rd, test_malformed_generated);
    tcase_add_test(rd, test_line_limit_exact);
    tcase_add_test(rd, test_create_like);
    tcase_add_test(rd, test_reader_accepts);
    tcase_add_test(rd, test_round_trip_bit_exact);
    tcase_add_test(rd, test_handle_rules);
    tcase_add_test(rd, test_set_order);
    suite_add_tcase(s, rd);

    TCase *cmp = tcase_create("compare");
    tcase_add_unchecked_fixture(cmp, setup_tmpdir, teardown_tmpdir);
    tcase_set_timeout(cmp, AD_TEST_TIMEOUT_S);
    tcase_add_test(cmp, test_compare_delay);
    tcase_add_test(cmp, test_compare_gain);
    tcase_add_test(cmp, test_compare_stiffness);
    tcase_add_test(cmp, test_compare_peak_displacement);
    tcase_add_test(cmp, test_compare_refusals);
    tcase_add_test(cmp, test_trend);
    tcase_add_test(cmp, test_set_compare_trend);
    suite_add_tcase(s, cmp);
    return s;
}
