/* Writing a recording: the ad_csv writer (metadata lines, column line, %.17g rows, written to
 * a temporary name and renamed into place), so both produce the same format. */
#include <stdio.h>
#include <stdlib.h>

#include "anchordem/record.h"
#include "record/recording_internal.h"

ad_status ad_recording_write(const ad_recording *r, const char *path)
{
    if (!r || !path)
        return ad_fail(NULL, AD_ERR_NULL, "recording: %s is NULL", !r ? "recording" : "path");
    if (r->rows == 0)
        return ad_fail(NULL, AD_ERR_STATE,
                       "recording: no rows to write to '%s'; a recording file needs at least "
                       "one row",
                       path);
    double *row = malloc((size_t)r->n_columns * sizeof *row);
    if (!row)
        return ad_fail(NULL, AD_ERR_NOMEM, "recording: out of memory");
    ad_csv *c = NULL;
    ad_status st = ad_csv_create(path, (const char *const *)r->names, r->n_columns, &c);
    for (int k = 0; st == AD_OK && k < r->n_meta; k++)
        st = ad_csv_meta(c, r->keys[k], r->values[k]);
    /* every value is finite (append and the reader check), so no row is refused */
    for (size_t i = 0; st == AD_OK && i < r->rows; i++) {
        for (int k = 0; k < r->n_columns; k++)
            row[k] = r->cols[k][i];
        st = ad_csv_row(c, row);
    }
    free(row);
    if (!c)
        return st;
    ad_status cst = ad_csv_close(c); /* renames only when every write succeeded */
    if (st != AD_OK) {
        /* cannot happen with checked keys and finite rows; never leave a partial file */
        remove(path);
        return st;
    }
    return cst;
}
