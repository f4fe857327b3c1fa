/* libFuzzer harness: the strict recording reader must refuse any malformed input with a
 * status code and a consistent position — never crash, hang or read out of bounds — and any
 * recording it accepts must keep its promises (time_s first and strictly increasing, finite
 * values, known units), survive a write/read round trip bit for bit, and compare with
 * itself without a GSL abort. Reads from memory through ad_recording_parse. Build: make fuzz
 * (clang). */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <anchordem/anchordem.h>

static void check_accepted(const ad_recording *r)
{
    int nc = ad_recording_column_count(r);
    size_t n = ad_recording_row_count(r);
    if (nc < 2 || nc > AD_RECORDING_MAX_COLUMNS || n < 1)
        abort();
    if (strcmp(ad_recording_column_name(r, 0), "time_s") != 0)
        abort();
    for (int k = 0; k < nc; k++) {
        const char *name = ad_recording_column_name(r, k);
        const char *unit = ad_recording_column_unit(r, k);
        if (!unit || strcmp(unit, ad_recording_unit_of(name)) != 0)
            abort();
        if (ad_recording_column_index(r, name) != k) /* names unique */
            abort();
        const double *c = ad_recording_column(r, k);
        for (size_t i = 0; i < n; i++)
            if (!isfinite(c[i]) || (k == 0 && i > 0 && !(c[i] > c[i - 1])))
                abort();
    }
    for (int m = 0; m < ad_recording_meta_count(r); m++) {
        const char *key = ad_recording_meta_key(r, m);
        double d;
        long l;
        ad_status st = ad_recording_meta_double(r, key, &d);
        if (st == AD_OK && !isfinite(d))
            abort();
        (void)ad_recording_meta_int(r, key, &l);
    }
}

static int same(const ad_recording *a, const ad_recording *b)
{
    int nc = ad_recording_column_count(a);
    size_t n = ad_recording_row_count(a);
    if (nc != ad_recording_column_count(b) || n != ad_recording_row_count(b) ||
        ad_recording_meta_count(a) != ad_recording_meta_count(b))
        return 0;
    for (int k = 0; k < nc; k++)
        if (strcmp(ad_recording_column_name(a, k), ad_recording_column_name(b, k)) != 0 ||
            memcmp(ad_recording_column(a, k), ad_recording_column(b, k), n * sizeof(double)))
            return 0;
    for (int m = 0; m < ad_recording_meta_count(a); m++)
        if (strcmp(ad_recording_meta_key(a, m), ad_recording_meta_key(b, m)) != 0 ||
            strcmp(ad_recording_meta_value(a, m), ad_recording_meta_value(b, m)) != 0)
            return 0;
    return 1;
}

/* A recording compared with itself: either refused or all errors zero. */
static void check_self_compare(const ad_recording *r)
{
    size_t n = ad_recording_row_count(r);
    const double *t = ad_recording_column(r, 0);
    double min_dt = INFINITY;
    for (size_t i = 1; i < n; i++)
        min_dt = fmin(min_dt, t[i] - t[i - 1]);
    ad_compare_def def = ad_compare_def_default();
    def.channel = ad_recording_column_name(r, 1);
    def.interp = (n & 1) ? AD_INTERP_STEFFEN : AD_INTERP_LINEAR;
    if (n > 1 && !((t[n - 1] - t[0]) / min_dt < 1e5)) /* keep the grid small: fast runs */
        def.grid_dt_s = (t[n - 1] - t[0]) / 256;
    ad_compare_result res;
    ad_recording *resid = NULL;
    ad_status st = ad_compare_curves(r, r, &def, &res, &resid);
    if (st == AD_OK) {
        if (!resid || res.delay_s != 0 || res.peak_error != 0 || res.rms_residual != 0 ||
            res.stiffness_error != 0 || res.at_peak_error != 0 ||
            ad_recording_row_count(resid) != res.grid_points)
            abort();
    } else if (resid) {
        abort();
    }
    ad_recording_destroy(resid);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    ad_recording *r = NULL;
    ad_read_error e;
    ad_status st = ad_recording_parse("fuzz.csv", (const char *)data, size, &r, &e);
    if (st != AD_OK) {
        /* a refusal: no handle, a position that makes sense, a message */
        long lines = 1;
        for (size_t i = 0; i < size; i++)
            lines += data[i] == '\n';
        if (r || e.status != st || e.line < 0 || e.line > lines + 1 || e.column < 0 ||
            (e.line > 0 && e.column < 1) || e.field < 0 ||
            e.field > AD_RECORDING_MAX_COLUMNS + 1 || strncmp(e.message, "fuzz.csv", 8) != 0)
            abort();
        return 0;
    }
    if (!r || e.status != AD_OK)
        abort();
    check_accepted(r);
    check_self_compare(r);
    /* round trip through a file */
    char path[64];
    snprintf(path, sizeof path, "/tmp/ad_fuzz_recording_%d.csv", (int)getpid());
    if (ad_recording_write(r, path) == AD_OK) {
        ad_recording *b = NULL;
        if (ad_recording_read(path, &b, NULL) != AD_OK || !same(r, b))
            abort();
        ad_recording_destroy(b);
        remove(path);
    } else {
        abort(); /* an accepted recording has rows, checked keys and finite values */
    }
    ad_recording_destroy(r);
    return 0;
}
