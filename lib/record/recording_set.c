/* A recording set: every "*.csv" file of a folder, read in byte order of the names. */
#include <dirent.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "record/recording_internal.h"

struct ad_recording_set {
    size_t n;
    char **names;         /* file names without the folder */
    ad_recording **recs;
};

void ad_recording_set_destroy(ad_recording_set *s)
{
    if (!s)
        return;
    for (size_t i = 0; i < s->n; i++) {
        free(s->names[i]);
        ad_recording_destroy(s->recs[i]);
    }
    free(s->names);
    free(s->recs);
    free(s);
}

size_t ad_recording_set_count(const ad_recording_set *s) { return s ? s->n : 0; }

const ad_recording *ad_recording_set_get(const ad_recording_set *s, size_t index)
{
    return s && index < s->n ? s->recs[index] : NULL;
}

const char *ad_recording_set_name(const ad_recording_set *s, size_t index)
{
    return s && index < s->n ? s->names[index] : NULL;
}

static int wanted(const char *name)
{
    size_t l = strlen(name);
    return name[0] != '.' && l > 4 && !strcmp(name + l - 4, ".csv");
}

static int by_name(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

/* A failure that concerns the folder or a file as a whole (line 0). */
static ad_status set_fail(ad_read_error *err, ad_status st, const char *path, const char *what)
{
    char msg[AD_READ_ERROR_MSG_LEN];
    snprintf(msg, sizeof msg, "%s: %s", path, what);
    rec_set_read_error(err, path, st, 0, 0, 0, msg);
    return ad_fail(NULL, st, "%s", msg);
}

ad_status ad_recording_set_read(const char *dir, ad_recording_set **out, ad_read_error *err)
{
    if (out)
        *out = NULL;
    if (!dir || !out)
        return set_fail(err, AD_ERR_NULL, dir ? dir : "(null)",
                        !dir ? "dir is NULL" : "out is NULL");
    if (err)
        rec_set_read_error(err, dir, AD_OK, 0, 0, 0, "");
    DIR *d = opendir(dir);
    if (!d) {
        char what[300];
        snprintf(what, sizeof what, "cannot open the folder: %s", strerror(errno));
        return set_fail(err, AD_ERR_IO, dir, what);
    }
    ad_recording_set *s = calloc(1, sizeof *s);
    size_t cap = 0;
    ad_status st = s ? AD_OK : set_fail(err, AD_ERR_NOMEM, dir, "out of memory");
    struct dirent *e;
    while (st == AD_OK && (e = readdir(d))) {
        if (!wanted(e->d_name))
            continue;
        if (s->n == cap) {
            size_t nc = cap ? 2 * cap : 16;
            char **nn = realloc(s->names, nc * sizeof *nn);
            if (!nn) {
                st = set_fail(err, AD_ERR_NOMEM, dir, "out of memory");
                break;
            }
            s->names = nn;
            cap = nc;
        }
        if (!(s->names[s->n] = strdup(e->d_name))) {
            st = set_fail(err, AD_ERR_NOMEM, dir, "out of memory");
            break;
        }
        s->n++;
    }
    closedir(d);
    if (st == AD_OK && s->n == 0)
        st = set_fail(err, AD_ERR_FORMAT, dir,
                      "no recording file; expected at least one '*.csv' file in the folder");
    if (st == AD_OK) {
        qsort(s->names, s->n, sizeof *s->names, by_name);
        s->recs = calloc(s->n, sizeof *s->recs);
        if (!s->recs)
            st = set_fail(err, AD_ERR_NOMEM, dir, "out of memory");
    }
    size_t dl = dir ? strlen(dir) : 0;
    for (size_t i = 0; st == AD_OK && i < s->n; i++) {
        size_t nl = strlen(s->names[i]);
        char *path = malloc(dl + nl + 2);
        if (!path) {
            st = set_fail(err, AD_ERR_NOMEM, dir, "out of memory");
            break;
        }
        memcpy(path, dir, dl);
        path[dl] = '/';
        memcpy(path + dl + 1, s->names[i], nl + 1);
        struct stat sb;
        if (stat(path, &sb) != 0) {
            char what[300];
            snprintf(what, sizeof what, "cannot stat: %s", strerror(errno));
            st = set_fail(err, AD_ERR_IO, path, what);
        } else if (!S_ISREG(sb.st_mode)) {
            st = set_fail(err, AD_ERR_FORMAT, path,
                          "not a regular file; expected every '*.csv' entry of a recording "
                          "set to be a recording file");
        } else {
            st = ad_recording_read(path, &s->recs[i], err);
        }
        free(path);
    }
    if (st != AD_OK) {
        /* names without a recording yet are freed with the rest */
        if (s && !s->recs) {
            for (size_t i = 0; i < s->n; i++)
                free(s->names[i]);
            free(s->names);
            free(s);
        } else {
            ad_recording_set_destroy(s);
        }
        return st;
    }
    *out = s;
    return AD_OK;
}
