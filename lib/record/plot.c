/* gnuplot plots of CSV columns: writes a .gp script and renders it if gnuplot is on PATH. */
#include <errno.h>
#include <fcntl.h>
#include <spawn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include "anchordem/record.h"
#include "common/error.h"
#include "record/plot_internal.h"

#define PLOT_MAX_Y 64
#define PLOT_MAX_COLUMN 255

extern char **environ;

/* Writes s as a gnuplot single-quoted string (literal; '' stands for '). */
static int put_quoted(FILE *f, const char *s)
{
    if (fputc('\'', f) == EOF)
        return -1;
    for (; *s; s++)
        if ((*s == '\'' && fputc('\'', f) == EOF) || fputc(*s, f) == EOF)
            return -1;
    return fputc('\'', f) == EOF ? -1 : 0;
}

/* Reads the column-name line (first line not starting with '#'): number of columns and the
 * name of column x (copied into xname). 0 columns if the file has no such line. */
static ad_status read_header(const char *csv_path, int x_column, int *n_cols, char *xname,
                             size_t xname_len)
{
    FILE *f = fopen(csv_path, "r");
    if (!f) {
        int err = errno;
        return ad_fail(NULL, AD_ERR_IO, "plot: cannot open csv_path '%s': %s", csv_path,
                       strerror(err));
    }
    char *line = NULL;
    size_t cap = 0;
    ssize_t len;
    *n_cols = 0;
    xname[0] = '\0';
    while ((len = getline(&line, &cap, f)) >= 0) {
        if (line[0] == '#')
            continue;
        while (len > 0 && (line[len - 1] == '\n' || line[len - 1] == '\r'))
            line[--len] = '\0';
        int col = 0;
        for (char *p = line;; col++) {
            char *comma = strchr(p, ',');
            size_t n = comma ? (size_t)(comma - p) : strlen(p);
            if (col == x_column && n < xname_len) {
                memcpy(xname, p, n);
                xname[n] = '\0';
            }
            if (!comma)
                break;
            p = comma + 1;
        }
        *n_cols = col + 1;
        break;
    }
    free(line);
    fclose(f);
    return AD_OK;
}

/* Full path of an executable name on PATH into buf, or 0 if none. */
static int find_on_path(const char *name, char *buf, size_t buflen)
{
    const char *path = getenv("PATH");
    if (!path || !*path)
        path = "/usr/bin:/bin";
    while (*path) {
        const char *colon = strchr(path, ':');
        size_t n = colon ? (size_t)(colon - path) : strlen(path);
        int w = n == 0 ? snprintf(buf, buflen, "./%s", name) /* empty entry: cwd */
                       : snprintf(buf, buflen, "%.*s/%s", (int)n, path, name);
        struct stat sb;
        if (w > 0 && (size_t)w < buflen && access(buf, X_OK) == 0 && stat(buf, &sb) == 0 &&
            S_ISREG(sb.st_mode))
            return 1;
        if (!colon)
            break;
        path = colon + 1;
    }
    return 0;
}

/* Runs "gnuplot script" with stdin/stdout/stderr on /dev/null; 1 if it exited with 0. */
static int run_gnuplot(const char *exe, const char *script)
{
    posix_spawn_file_actions_t fa;
    if (posix_spawn_file_actions_init(&fa) != 0)
        return 0;
    int ok = posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0) == 0 &&
             posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0) == 0 &&
             posix_spawn_file_actions_adddup2(&fa, 1, 2) == 0;
    pid_t pid;
    char *argv[] = {"gnuplot", (char *)script, NULL};
    if (ok && posix_spawn(&pid, exe, &fa, NULL, argv, environ) != 0)
        ok = 0;
    posix_spawn_file_actions_destroy(&fa);
    if (!ok)
        return 0;
    int status;
    pid_t r;
    do
        r = waitpid(pid, &status, 0);
    while (r < 0 && errno == EINTR);
    return r == pid && WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

ad_status ad_plot_csv(const char *csv_path, const char *png_path, const char *title,
                      int x_column, const int *y_columns, int n_y, int *rendered)
{
    if (rendered)
        *rendered = 0;
    if (!csv_path || !png_path || !y_columns)
        return ad_fail(NULL, AD_ERR_NULL, "plot: %s is NULL",
                       !csv_path ? "csv_path" : !png_path ? "png_path" : "y_columns");
    if (!*csv_path || !*png_path)
        return ad_fail(NULL, AD_ERR_INVALID, "plot: %s is empty; must name a file",
                       !*csv_path ? "csv_path" : "png_path");
    const char *texts[3] = {csv_path, png_path, title ? title : ""};
    static const char *const text_names[3] = {"csv_path", "png_path", "title"};
    for (int k = 0; k < 3; k++)
        if (strpbrk(texts[k], "\n\r"))
            return ad_fail(NULL, AD_ERR_INVALID, "plot: %s contains a newline; must be one line",
                           text_names[k]);
    if (n_y < 1 || n_y > PLOT_MAX_Y)
        return ad_fail(NULL, AD_ERR_INVALID, "plot: n_y = %d; must be in 1..%d", n_y, PLOT_MAX_Y);
    if (x_column < 0 || x_column > PLOT_MAX_COLUMN)
        return ad_fail(NULL, AD_ERR_INVALID, "plot: x_column = %d; must be in 0..%d", x_column,
                       PLOT_MAX_COLUMN);
    for (int k = 0; k < n_y; k++)
        if (y_columns[k] < 0 || y_columns[k] > PLOT_MAX_COLUMN)
            return ad_fail(NULL, AD_ERR_INVALID, "plot: y_columns[%d] = %d; must be in 0..%d", k,
                           y_columns[k], PLOT_MAX_COLUMN);

    /* The header gives the x label and the real column range. */
    int n_cols = 0;
    char xname[256];
    AD_TRY(read_header(csv_path, x_column, &n_cols, xname, sizeof xname));
    if (n_cols > 0) {
        if (x_column >= n_cols)
            return ad_fail(NULL, AD_ERR_INVALID,
                           "plot: x_column = %d; must be in 0..%d (columns of '%s')", x_column,
                           n_cols - 1, csv_path);
        for (int k = 0; k < n_y; k++)
            if (y_columns[k] >= n_cols)
                return ad_fail(NULL, AD_ERR_INVALID,
                               "plot: y_columns[%d] = %d; must be in 0..%d (columns of '%s')", k,
                               y_columns[k], n_cols - 1, csv_path);
    }

    size_t plen = strlen(png_path);
    char *script = malloc(plen + 8);
    char *tmp = malloc(plen + 8);
    if (!script || !tmp) {
        free(script);
        free(tmp);
        return ad_fail(NULL, AD_ERR_NOMEM, "plot: out of memory for a path");
    }
    snprintf(script, plen + 8, "%s.gp", png_path);
    snprintf(tmp, plen + 8, "%s.gp.tmp", png_path);
    FILE *f = fopen(tmp, "w");
    if (!f) {
        int err = errno;
        ad_status st = ad_fail(NULL, AD_ERR_IO, "plot: cannot open '%s' for writing: %s", tmp,
                               strerror(err));
        free(script);
        free(tmp);
        return st;
    }
    int bad = 0;
    /* pngcairo where built in, else the libgd png terminal (gnuplot-nox). */
    bad |= fputs("# gnuplot script written by libanchordem\n"
                 "if (strstrt(GPVAL_TERMINALS, 'pngcairo') > 0) "
                 "{ set terminal pngcairo size 1000,700 noenhanced } "
                 "else { set terminal png size 1000,700 noenhanced }\n"
                 "set output ",
                 f) < 0;
    bad |= put_quoted(f, png_path) < 0;
    bad |= fputs("\nset datafile separator ','\nset key autotitle columnhead\nset grid\n", f) < 0;
    if (title && *title) {
        bad |= fputs("set title ", f) < 0;
        bad |= put_quoted(f, title) < 0;
        bad |= fputc('\n', f) == EOF;
    }
    if (xname[0]) {
        bad |= fputs("set xlabel ", f) < 0;
        bad |= put_quoted(f, xname) < 0;
        bad |= fputc('\n', f) == EOF;
    }
    bad |= fputs("plot ", f) < 0;
    for (int k = 0; k < n_y; k++) {
        if (k)
            bad |= fputs(", \\\n     ''", f) < 0;
        else
            bad |= put_quoted(f, csv_path) < 0;
        /* API columns are 0-based, gnuplot's 1-based. */
        bad |= fprintf(f, " using %d:%d with lines", x_column + 1, y_columns[k] + 1) < 0;
    }
    bad |= fputc('\n', f) == EOF;
    bad |= fflush(f) != 0 || ferror(f);
    int err = errno;
    if (fclose(f) != 0 && !bad) {
        bad = 1;
        err = errno;
    }
    if (!bad && rename(tmp, script) != 0) {
        bad = 1;
        err = errno;
    }
    if (bad) {
        remove(tmp);
        ad_status st =
            ad_fail(NULL, AD_ERR_IO, "plot: writing '%s' failed: %s", script, strerror(err));
        free(script);
        free(tmp);
        return st;
    }
    free(tmp);

    ad_plot_render(script, png_path, rendered);
    free(script);
    return AD_OK;
}

void ad_plot_render(const char *script, const char *png_path, int *rendered)
{
    if (rendered)
        *rendered = 0;
    char exe[4096];
    if (find_on_path("gnuplot", exe, sizeof exe)) {
        remove(png_path); /* a stale PNG must not count as rendered */
        int ok = run_gnuplot(exe, script);
        struct stat sb;
        if (ok && stat(png_path, &sb) == 0 && sb.st_size > 0) {
            if (rendered)
                *rendered = 1;
        } else {
            remove(png_path); /* no half-made PNG */
        }
    }
}

ad_status ad_plot_script(const char *script_path, int *rendered)
{
    if (!script_path)
        return ad_fail(NULL, AD_ERR_NULL, "ad_plot_script: script_path is NULL");
    char exe[4096];
    const int ok = find_on_path("gnuplot", exe, sizeof exe) && run_gnuplot(exe, script_path);
    if (rendered)
        *rendered = ok;
    return AD_OK;
}
