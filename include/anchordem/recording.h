/* libanchordem — recordings: measured or simulated test curves in one CSV file per test, a
 * folder of them as a set, and the comparison of a simulated with a recorded curve.
 *
 * File format (docs/recordings.md has the full specification and an example):
 *
 *     # source: air-bearing platform, run 12
 *     # depth_m: 0.1
 *     # inclination_deg: 30
 *     # sample_rate_Hz: 1000
 *     time_s,force_N,displacement_m,anchor1_force_N
 *     0,0,0,0
 *     0.001,1.25,2.5e-05,0.61
 *
 * - a header block of `# key: value` lines (keys of [A-Za-z0-9_.-], at most
 *   AD_RECORDING_NAME_MAX - 1 bytes, each key once); keys listed in docs/recordings.md
 *   (depth_m, inclination_deg, sample_rate_Hz, anchor_count, source) are typed and checked;
 * - one line of comma-separated column names, each `<quantity>_<unit>` with a unit from the
 *   table below; the first is `time_s`, at least one more follows, no name twice;
 * - one or more rows of that many finite decimal numbers; time strictly increasing.
 * Lines end in "\n" (or "\r\n"), the last one too; a line holds at most AD_RECORDING_LINE_MAX
 * bytes. Blanks and tabs around names and numbers are ignored; nothing else is.
 *
 * Units (the suffix after the last '_' that makes a known unit; the longest match wins, so
 * `stiffness_N_m` is in N_m, not m):
 *     s  m  kg  N  Pa  J  W  Hz  rad  deg      SI base and derived units
 *     m_s  m_s2  rad_s  N_m  Nm  N_s  kg_m3    m/s, m/s², rad/s, N/m, N·m, N·s, kg/m³
 *     1  count                                  dimensionless ratio; a count (bonds_broken_count)
 *
 * Lifetimes: const pointers returned by getters (names, metadata values, column arrays) stay
 * valid until the next call that changes the recording, or its destruction.
 *
 * Copyright (C) 2026 the libanchordem authors. GPL-3.0-or-later. */
#ifndef ANCHORDEM_RECORDING_H
#define ANCHORDEM_RECORDING_H

#include <stddef.h>

#include "base.h"

#ifdef __cplusplus
extern "C" {
#endif

#define AD_RECORDING_MAX_COLUMNS 256  /* columns per recording, time_s included */
#define AD_RECORDING_NAME_MAX 128     /* bytes of a column name or metadata key, NUL included */
#define AD_RECORDING_LINE_MAX 65536   /* bytes of one line, its "\n" / "\r\n" not counted */
#define AD_READ_ERROR_PATH_LEN 512    /* bytes of ad_read_error.path, NUL included */
#define AD_READ_ERROR_MSG_LEN 1024    /* bytes of ad_read_error.message, NUL included */

/* Where and why a read failed. Positions count from 1:
 *   line    the line of the file (1 = first); for something missing at the end of the file
 *           (no column line, no rows) the line after the last one; 0 when no line is
 *           concerned (the file or folder cannot be opened, a set holds no *.csv file);
 *   column  the byte within that line where the offending text starts (a UTF-8 byte-order
 *           mark at the start of the file is not counted); 0 when no line is concerned;
 *   field   the comma-separated field (1 = first) on the column-name line and on data rows
 *           (1 for "no data rows": the first field of the row expected); 0 on metadata
 *           lines, for whole-line problems (too long, NUL, blank, no newline) and when no
 *           line is concerned.
 * message is the complete text, "<path>:<line>:<column>: <what is wrong>; expected <what>",
 * and is also what ad_last_error() returns. path is the file's path (for a long path, its
 * last AD_READ_ERROR_PATH_LEN - 4 bytes after "..."). */
typedef struct ad_read_error {
    ad_status status;                    /* AD_OK, or the status the reader returned */
    char path[AD_READ_ERROR_PATH_LEN];   /* the file (or folder) concerned */
    long line;                           /* 1-based line, 0 = none (see above) */
    long column;                         /* 1-based byte column, 0 = none */
    int field;                           /* 1-based field index, 0 = none */
    char message[AD_READ_ERROR_MSG_LEN]; /* full message, names what was expected */
} ad_read_error;

/* ---- units ---- */
/* The unit of a column name or metadata key by its suffix ("N_m" for "stiffness_N_m"), or
 * NULL if the name ends in no unit of the table (or the quantity before it is empty). The
 * pointer is to a static string. */
const char *ad_recording_unit_of(const char *name);

/* ---- the recording handle ---- */
typedef struct ad_recording ad_recording;

/* An empty recording (no rows, no metadata) with n_columns columns named as in the file
 * format: columns[0] must be "time_s", 2 <= n_columns <= AD_RECORDING_MAX_COLUMNS, every name
 * `<quantity>_<unit>` with a known unit, of [A-Za-z0-9_], shorter than AD_RECORDING_NAME_MAX,
 * no name twice. The names are copied. AD_ERR_NULL, AD_ERR_INVALID (the message names the
 * column and the rule), AD_ERR_NOMEM. *out is NULL on failure. */
ad_status ad_recording_create(const char *const *columns, int n_columns, ad_recording **out);
/* An empty recording with src's columns and metadata (no rows): the frame of a curve derived
 * from src row by row. AD_ERR_NULL, AD_ERR_NOMEM; *out is NULL on failure. */
ad_status ad_recording_create_like(const ad_recording *src, ad_recording **out);
/* Accepts NULL. */
void ad_recording_destroy(ad_recording *rec);
/* The message of the last failing non-const call on this handle ("" if none); const calls
 * (getters, write, compare) leave theirs in ad_last_error() only. */
const char *ad_recording_errmsg(const ad_recording *rec);

/* Appends one row of n_columns values (row[0] the time in s). Every value must be finite
 * (AD_ERR_DIVERGED otherwise) and the time must be greater than the previous row's
 * (AD_ERR_INVALID otherwise); a refused row changes nothing. AD_ERR_NOMEM. */
ad_status ad_recording_append(ad_recording *rec, const double *row);

int ad_recording_column_count(const ad_recording *rec);
size_t ad_recording_row_count(const ad_recording *rec);
/* Column name / unit (ad_recording_unit_of of the name) of column index; NULL if out of
 * range. */
const char *ad_recording_column_name(const ad_recording *rec, int index);
const char *ad_recording_column_unit(const ad_recording *rec, int index);
/* Index of the column with that exact name, or -1. */
int ad_recording_column_index(const ad_recording *rec, const char *name);
/* The row_count values of a column as one contiguous array (a view, valid until the next
 * append or destroy); NULL if the index or name does not exist or there are no rows. */
const double *ad_recording_column(const ad_recording *rec, int index);
const double *ad_recording_column_named(const ad_recording *rec, const char *name);

/* ---- metadata ---- */
/* Sets key to value (a copy), replacing an earlier value of the same key in place; keys keep
 * the order of their first setting, which is the order written. key: [A-Za-z0-9_.-], 1 to
 * AD_RECORDING_NAME_MAX - 1 bytes. value: at most AD_RECORDING_LINE_MAX - 4 - strlen(key)
 * bytes, no control characters, no leading or trailing blank or tab (the reader would trim
 * them); it may be empty except for typed keys. Typed keys must hold their type and range
 * (depth_m >= 0, -180 <= inclination_deg <= 180, sample_rate_Hz > 0, anchor_count an integer
 * >= 0, source non-empty). AD_ERR_NULL, AD_ERR_INVALID, AD_ERR_NOMEM. */
ad_status ad_recording_set_meta(ad_recording *rec, const char *key, const char *value);
/* Sets key to a number, written with 17 significant digits so that it reads back exactly.
 * key must end in a unit of the table (AD_ERR_INVALID otherwise); value must be finite
 * (AD_ERR_INVALID). */
ad_status ad_recording_set_meta_double(ad_recording *rec, const char *key, double value);

/* The value of key, or NULL if the key is not set. */
const char *ad_recording_meta(const ad_recording *rec, const char *key);
int ad_recording_meta_count(const ad_recording *rec);
/* The key / value of metadata entry index (0 .. count-1, in file order); NULL if out of
 * range. */
const char *ad_recording_meta_key(const ad_recording *rec, int index);
const char *ad_recording_meta_value(const ad_recording *rec, int index);
/* Typed getters. _double: key must end in a unit of the table (AD_ERR_INVALID: the caller
 * asked for a number of unknown unit) and the value must be one finite decimal number
 * (AD_ERR_FORMAT). _int: the value must be a decimal integer within long (AD_ERR_FORMAT).
 * A key that is not set: AD_ERR_INVALID. *out is unchanged on failure. Messages:
 * ad_last_error(). */
ad_status ad_recording_meta_double(const ad_recording *rec, const char *key, double *out);
ad_status ad_recording_meta_int(const ad_recording *rec, const char *key, long *out);

/* ---- files ---- */
/* Writes the recording to path in the file format: metadata lines in order, the column line,
 * the rows with 17 significant digits (so that ad_recording_read gives the same doubles
 * back, bit for bit). Written to "<path>.tmp" and renamed into place, so a failure never
 * leaves a partial file under path. AD_ERR_STATE if the recording has no rows (the reader
 * refuses such a file), AD_ERR_IO, AD_ERR_NULL. */
ad_status ad_recording_write(const ad_recording *rec, const char *path);

/* Reads a recording file with the strict reader: anything that is not exactly the format
 * above is refused with AD_ERR_FORMAT and a position (see ad_read_error); AD_ERR_IO if the
 * file cannot be read, AD_ERR_NOMEM, AD_ERR_NULL. err may be NULL; when given it is filled
 * on success too (status AD_OK, empty message). *out is NULL on failure. */
ad_status ad_recording_read(const char *path, ad_recording **out, ad_read_error *err);
/* The same reader on size bytes in memory (which need not be NUL-terminated); name stands
 * for the path in messages. */
ad_status ad_recording_parse(const char *name, const char *data, size_t size,
                             ad_recording **out, ad_read_error *err);

/* ---- recording sets: a folder of recording files ---- */
typedef struct ad_recording_set ad_recording_set;
/* Reads every entry of dir whose name ends in ".csv" and does not start with '.', in
 * strcmp order of the names (byte order, independent of the locale). Each must be a regular
 * file (a directory called x.csv is an error) and a valid recording: the first that is not
 * fails the whole read with its error in err. A folder with no such file is AD_ERR_FORMAT
 * (line 0). AD_ERR_IO if dir cannot be opened. *out is NULL on failure. */
ad_status ad_recording_set_read(const char *dir, ad_recording_set **out, ad_read_error *err);
/* Accepts NULL. */
void ad_recording_set_destroy(ad_recording_set *set);
size_t ad_recording_set_count(const ad_recording_set *set);
/* Recording / file name (without the folder) number index; NULL if out of range. Owned by
 * the set. */
const ad_recording *ad_recording_set_get(const ad_recording_set *set, size_t index);
const char *ad_recording_set_name(const ad_recording_set *set, size_t index);

/* ---- comparison of a simulated with a recorded curve ---- */
typedef enum ad_interp_kind {
    AD_INTERP_LINEAR = 0,  /* piecewise linear (gsl_interp_linear) */
    AD_INTERP_STEFFEN = 1  /* monotone cubic (gsl_interp_steffen); needs >= 3 rows */
} ad_interp_kind;

typedef struct ad_compare_def {
    const char *channel;   /* column compared; default "force_N"; both recordings need it */
    const char *abscissa;  /* column the stiffness and the peak location are measured against:
                              "time_s" (time since loading onset) or another column such as
                              "displacement_m"; default NULL = "displacement_m" when both
                              recordings have it, else "time_s" */
    double onset_fraction;      /* loading starts where the channel first reaches this fraction
                                   of its peak (linear interpolation between rows); default 0.05;
                                   0 < onset_fraction < 1 */
    double stiffness_lo_fraction; /* initial stiffness: least-squares slope of the rows up to the
                                     first reaching stiffness_hi_fraction of the peak whose value
                                     lies in [lo, hi] of the peak; defaults 0.10 and 0.50;
                                     0 <= lo < hi <= 1 */
    double stiffness_hi_fraction;
    double grid_dt_s;      /* step of the common time grid, s; default 0 = the larger of the
                              two recordings' median row intervals */
    ad_interp_kind interp; /* resampling; default AD_INTERP_LINEAR */
} ad_compare_def;
ad_compare_def ad_compare_def_default(void);

/* All quantities in the channel's unit (C), the abscissa's unit (A) or s. Errors are
 * simulated minus recorded; _pct errors are 100·(sim − rec)/rec. */
typedef struct ad_compare_result {
    char channel[AD_RECORDING_NAME_MAX];  /* the channel compared */
    char abscissa[AD_RECORDING_NAME_MAX]; /* the abscissa used */
    double onset_sim_s, onset_rec_s;  /* loading onset of each, s (in its own time) */
    double delay_s;                   /* onset_rec_s − onset_sim_s, s */
    double peak_sim, peak_rec;        /* maximum of the channel over the rows, C */
    double peak_error, peak_error_pct;
    double rms_residual;              /* sqrt(mean (sim − rec)²) over the common grid, C */
    double rms_residual_pct;          /* 100·rms_residual/peak_rec */
    double stiffness_sim, stiffness_rec; /* initial slope of the channel against the
                                            abscissa, C/A (C/s against time) */
    double stiffness_error, stiffness_error_pct;
    double at_peak_sim, at_peak_rec;  /* abscissa at the (first) peak row, A; against time:
                                         time since onset, s */
    double at_peak_error, at_peak_error_pct;
    size_t stiffness_rows_sim, stiffness_rows_rec; /* rows in each stiffness fit */
    size_t grid_points;               /* points of the common grid */
    double grid_dt_s;                 /* its step, s */
    double grid_start_s, grid_end_s;  /* its range in time since onset, s */
} ad_compare_result;

/* Compares the curve channel(time) of sim with that of rec: finds the loading onset of each,
 * aligns the two at their onsets, resamples both onto the common uniform grid over the time
 * span both cover, and fills *out (definitions: docs/recordings.md). def may be NULL for the
 * defaults. residual (may be NULL) receives a new recording with columns time_s (time since
 * onset), sim_<channel>, rec_<channel> and residual_<channel> (sim − rec) on the grid; the
 * caller destroys it. A percentage whose recorded value is 0 (a flat recorded stiffness, a
 * peak at the onset) is NaN; everything else is finite. AD_ERR_INVALID: a column missing, a
 * def field out of range, a peak <= 0, fewer than 2 rows (3 for Steffen), no overlap after
 * alignment, fewer than 2 distinct abscissa values in a stiffness window, a grid of more
 * than 10^7 points. AD_ERR_NULL, AD_ERR_NOMEM, AD_ERR_NUMERIC. *out is zeroed on failure
 * and *residual is NULL. */
ad_status ad_compare_curves(const ad_recording *sim, const ad_recording *rec,
                            const ad_compare_def *def, ad_compare_result *out,
                            ad_recording **residual);

/* ---- the trend of an error across test conditions ---- */
typedef enum ad_compare_metric {
    AD_METRIC_PEAK_ERROR = 0,
    AD_METRIC_PEAK_ERROR_PCT,
    AD_METRIC_RMS_RESIDUAL,
    AD_METRIC_RMS_RESIDUAL_PCT,
    AD_METRIC_STIFFNESS_ERROR,
    AD_METRIC_STIFFNESS_ERROR_PCT,
    AD_METRIC_AT_PEAK_ERROR,
    AD_METRIC_AT_PEAK_ERROR_PCT,
    AD_METRIC_DELAY
} ad_compare_metric;
/* The metric's value in a result (NaN for an unknown metric). */
double ad_compare_metric_value(const ad_compare_result *r, ad_compare_metric metric);

typedef struct ad_trend {
    size_t n;              /* tests fitted */
    double slope;          /* d(error)/d(condition), error unit per condition unit */
    double intercept;      /* error at condition 0 */
    double slope_stderr;   /* standard error of the slope */
    double t_statistic;    /* slope / slope_stderr (±inf for a perfect non-flat fit) */
    double p_value;        /* two-sided, Student t with n − 2 degrees of freedom */
    int significant;       /* p_value < alpha */
} ad_trend;

/* Least-squares line error = intercept + slope·condition over n >= 3 tests (gsl_fit_linear),
 * with the slope's standard error and a two-sided t test of slope = 0 at level alpha
 * (0 < alpha < 1, e.g. 0.05). condition and error must be finite and the conditions not all
 * equal. AD_ERR_NULL, AD_ERR_INVALID. */
ad_status ad_trend_fit(const double *condition, const double *error, size_t n, double alpha,
                       ad_trend *out);
/* The same on one metric of n comparison results, condition[i] belonging to results[i] (for
 * example each recording's depth_m from ad_recording_meta_double). */
ad_status ad_compare_trend(const ad_compare_result *results, const double *condition,
                           size_t n, ad_compare_metric metric, double alpha, ad_trend *out);

#ifdef __cplusplus
}
#endif
#endif
