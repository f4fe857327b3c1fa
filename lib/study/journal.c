/* The journal of finished trials (see journal.h): read on open, a torn tail cut off, then
 * one durable line appended per finished trial. */
#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "common/error.h"
#include "study/journal.h"

#define HEADER_TAG "#anchordem-journal"
#define VERSION "v1"

typedef struct entry {
    char *key;    /* without the def hash */
    char *values; /* "name=value name=value" */
} entry;

struct ad_journal {
    char *path;
    char kind[32];
    uint64_t def_hash;
    FILE *f; /* append */
    entry *e;
    long n, cap;
    ad_journal_stats stats;
};

/* CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB88320). */
static uint32_t crc32_of(const char *s, size_t n)
{
    uint32_t c = 0xffffffffu;
    for (size_t i = 0; i < n; i++) {
        c ^= (unsigned char)s[i];
        for (int k = 0; k < 8; k++)
            c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
    }
    return ~c;
}

void ad_journal_fmt(char *buf, size_t len, double x)
{
    if (isnan(x))
        snprintf(buf, len, "%s", signbit(x) ? "-nan" : "nan");
    else if (isinf(x))
        snprintf(buf, len, "%s", x < 0 ? "-inf" : "inf");
    else
        snprintf(buf, len, "%.17g", x);
}

/* The line s[0..n) (no newline) if its checksum holds: *body_len gets the length before
 * " *". */
static int line_ok(const char *s, size_t n, size_t *body_len)
{
    if (n < 11)
        return 0;
    const char *star = s + n - 10; /* " *xxxxxxxx" */
    if (star[0] != ' ' || star[1] != '*')
        return 0;
    char hex[9];
    memcpy(hex, star + 2, 8);
    hex[8] = 0;
    char *end;
    errno = 0;
    const unsigned long want = strtoul(hex, &end, 16);
    if (errno || end != hex + 8)
        return 0;
    *body_len = (size_t)(star - s);
    return crc32_of(s, *body_len) == (uint32_t)want;
}

static ad_status add_entry(ad_journal *j, const char *key, size_t klen, const char *vals, size_t vlen)
{
    for (long i = 0; i < j->n; i++)
        if (strlen(j->e[i].key) == klen && memcmp(j->e[i].key, key, klen) == 0)
            return AD_OK; /* the first entry of a key wins */
    if (j->n == j->cap) {
        const long cap = j->cap ? 2 * j->cap : 64;
        entry *e = realloc(j->e, (size_t)cap * sizeof *e);
        if (!e)
            return ad_fail(NULL, AD_ERR_NOMEM, "journal: no memory");
        j->e = e;
        j->cap = cap;
    }
    char *k = malloc(klen + 1), *v = malloc(vlen + 1);
    if (!k || !v) {
        free(k);
        free(v);
        return ad_fail(NULL, AD_ERR_NOMEM, "journal: no memory");
    }
    memcpy(k, key, klen);
    k[klen] = 0;
    memcpy(v, vals, vlen);
    v[vlen] = 0;
    j->e[j->n].key = k;
    j->e[j->n++].values = v;
    j->stats.entries = j->n;
    return AD_OK;
}

/* One checked line: a header or an entry. *seen_header is set by a header. */
static ad_status parse_line(ad_journal *j, const char *s, size_t n, int *seen_header)
{
    char hash_hex[17];
    snprintf(hash_hex, sizeof hash_hex, "%016" PRIx64, j->def_hash);
    if (n >= strlen(HEADER_TAG) && memcmp(s, HEADER_TAG, strlen(HEADER_TAG)) == 0) {
        char buf[256], ver[16] = "", kind[64] = "", def[64] = "";
        snprintf(buf, sizeof buf, "%.*s", (int)(n < 255 ? n : 255), s);
        if (sscanf(buf, HEADER_TAG " %15s kind=%63s def=%63s", ver, kind, def) != 3 || strcmp(ver, VERSION))
            return ad_fail(NULL, AD_ERR_FORMAT, "journal '%s': unreadable header '%s' (expected %s %s)", j->path, buf,
                           HEADER_TAG, VERSION);
        if (strcmp(kind, j->kind))
            return ad_fail(NULL, AD_ERR_INVALID,
                           "journal '%s' belongs to a %s study, not a %s study; give another journal path", j->path,
                           kind, j->kind);
        if (strcmp(def, hash_hex))
            return ad_fail(NULL, AD_ERR_INVALID,
                           "journal '%s' was written by a different %s study (def hash %s, this study's %s): its "
                           "trials do not apply; give another journal path or delete it",
                           j->path, j->kind, def, hash_hex);
        *seen_header = 1;
        return AD_OK;
    }
    if (!*seen_header)
        return ad_fail(NULL, AD_ERR_FORMAT, "journal '%s': not a journal (no '%s' header line)", j->path, HEADER_TAG);
    if (s[0] == '#')
        return AD_OK; /* a comment */
    if (n < 18 || s[16] != ' ' || memcmp(s, hash_hex, 16) != 0)
        /* s is not terminated at n: both quotes are bounded by the line (valgrind saw the
           longer one read past it, into the rest of the read buffer) */
        return ad_fail(NULL, AD_ERR_INVALID,
                       "journal '%s': a line of a different study (def hash %.*s, this study's %s): '%.*s'", j->path,
                       (int)(n < 16 ? n : 16), s, hash_hex, (int)(n < 60 ? n : 60), s);
    const char *key = s + 17, *end = s + n;
    const char *bar = NULL;
    for (const char *p = key; p + 2 < end; p++)
        if (p[0] == ' ' && p[1] == '|' && p[2] == ' ') {
            bar = p;
            break;
        }
    if (!bar)
        return AD_OK; /* checksum right, layout wrong: not ours; ignore */
    return add_entry(j, key, (size_t)(bar - key), bar + 3, (size_t)(end - bar - 3));
}

static ad_status write_line(ad_journal *j, const char *body)
{
    const size_t n = strlen(body);
    char *line = malloc(n + 12);
    if (!line)
        return ad_fail(NULL, AD_ERR_NOMEM, "journal: no memory");
    memcpy(line, body, n);
    snprintf(line + n, 12, " *%08" PRIx32, crc32_of(body, n));
    line[n + 10] = '\n';
    const size_t len = n + 11;
    int ok = fwrite(line, 1, len, j->f) == len && fflush(j->f) == 0 && fsync(fileno(j->f)) == 0;
    free(line);
    if (!ok)
        return ad_fail(NULL, AD_ERR_IO, "journal '%s': cannot append: %s", j->path, strerror(errno));
    return AD_OK;
}

/* Makes a newly created file's directory entry durable. */
static void sync_dir(const char *path)
{
    char dir[4096];
    snprintf(dir, sizeof dir, "%s", path);
    char *slash = strrchr(dir, '/');
    if (slash == dir)
        slash[1] = 0;
    else if (slash)
        *slash = 0;
    else
        snprintf(dir, sizeof dir, ".");
    int fd = open(dir, O_RDONLY);
    if (fd >= 0) {
        (void)fsync(fd);
        close(fd);
    }
}

void ad_journal_close(ad_journal *j)
{
    if (!j)
        return;
    if (j->f)
        fclose(j->f);
    for (long i = 0; i < j->n; i++) {
        free(j->e[i].key);
        free(j->e[i].values);
    }
    free(j->e);
    free(j->path);
    free(j);
}

/* Reads the file (if any): entries in, *valid_len the length up to the last newline. */
static ad_status read_all(ad_journal *j, size_t *valid_len, int *seen_header)
{
    *valid_len = 0;
    FILE *f = fopen(j->path, "rb");
    if (!f) {
        if (errno == ENOENT)
            return AD_OK;
        return ad_fail(NULL, AD_ERR_IO, "journal '%s': cannot read: %s", j->path, strerror(errno));
    }
    char *buf = NULL;
    size_t len = 0, cap = 0;
    for (;;) {
        if (len + 65536 > cap) {
            cap = 2 * cap + 65536;
            char *b = realloc(buf, cap);
            if (!b) {
                free(buf);
                fclose(f);
                return ad_fail(NULL, AD_ERR_NOMEM, "journal: no memory");
            }
            buf = b;
        }
        const size_t got = fread(buf + len, 1, cap - len, f);
        len += got;
        if (got == 0)
            break;
    }
    const int err = ferror(f);
    fclose(f);
    if (err) {
        free(buf);
        return ad_fail(NULL, AD_ERR_IO, "journal '%s': read error", j->path);
    }
    ad_status st = AD_OK;
    size_t start = 0;
    for (size_t i = 0; i < len && st == AD_OK; i++) {
        if (buf[i] != '\n')
            continue;
        size_t body;
        if (line_ok(buf + start, i - start, &body))
            st = parse_line(j, buf + start, body, seen_header);
        else if (i > start)
            j->stats.ignored_lines++;
        start = i + 1;
    }
    if (st == AD_OK && start < len) { /* a last line without its newline: torn */
        const size_t tl = strlen(HEADER_TAG), rest = len - start;
        if (start == 0 && memcmp(buf, HEADER_TAG, rest < tl ? rest : tl) != 0)
            /* no line at all, and not the start of a header: someone else's file */
            st = ad_fail(NULL, AD_ERR_FORMAT, "journal '%s': not a journal (no '%s' header line)", j->path,
                         HEADER_TAG);
        j->stats.ignored_lines++;
        j->stats.torn_tail = 1;
    }
    if (st == AD_OK && !*seen_header && start > 0) {
        /* full lines but no valid header: not a journal (unless the header itself was the
           torn line: then the file holds nothing) */
        st = ad_fail(NULL, AD_ERR_FORMAT, "journal '%s': not a journal (no valid '%s' header line)", j->path,
                     HEADER_TAG);
    }
    free(buf);
    *valid_len = start;
    return st;
}

ad_status ad_journal_open(const char *path, const char *kind, uint64_t def_hash, ad_journal **out)
{
    if (!path || !kind || !out)
        return ad_fail(NULL, AD_ERR_NULL, "ad_journal_open: NULL argument");
    *out = NULL;
    if (!*path || strlen(kind) >= 32 || strpbrk(kind, " \t\n=*|"))
        return ad_fail(NULL, AD_ERR_INVALID, "journal: path '%s', kind '%s': need a path and a one-word kind", path,
                       kind);
    ad_journal *j = calloc(1, sizeof *j);
    if (!j || !(j->path = malloc(strlen(path) + 1))) {
        free(j);
        return ad_fail(NULL, AD_ERR_NOMEM, "journal: no memory");
    }
    strcpy(j->path, path);
    snprintf(j->kind, sizeof j->kind, "%s", kind);
    j->def_hash = def_hash;
    size_t valid = 0;
    int seen_header = 0;
    ad_status st = read_all(j, &valid, &seen_header);
    if (st != AD_OK) {
        ad_journal_close(j);
        return st;
    }
    if (j->stats.torn_tail && truncate(path, (off_t)valid) != 0) {
        st = ad_fail(NULL, AD_ERR_IO, "journal '%s': cannot cut off its torn last line: %s", path, strerror(errno));
        ad_journal_close(j);
        return st;
    }
    const int fresh = valid == 0;
    if (fresh && truncate(path, 0) != 0 && errno != ENOENT) {
        st = ad_fail(NULL, AD_ERR_IO, "journal '%s': cannot truncate: %s", path, strerror(errno));
        ad_journal_close(j);
        return st;
    }
    if (!(j->f = fopen(path, "ab"))) {
        st = ad_fail(NULL, AD_ERR_IO, "journal '%s': cannot open for appending: %s", path, strerror(errno));
        ad_journal_close(j);
        return st;
    }
    /* one writer at a time (an advisory POSIX lock; file systems without locks go without) */
    struct flock lk;
    memset(&lk, 0, sizeof lk);
    lk.l_type = F_WRLCK;
    lk.l_whence = SEEK_SET;
    if (fcntl(fileno(j->f), F_SETLK, &lk) != 0 && (errno == EACCES || errno == EAGAIN)) {
        st = ad_fail(NULL, AD_ERR_STATE, "journal '%s' is in use by another process", path);
        ad_journal_close(j);
        return st;
    }
    if (fresh) {
        char hdr[128];
        snprintf(hdr, sizeof hdr, HEADER_TAG " " VERSION " kind=%s def=%016" PRIx64, kind, def_hash);
        if ((st = write_line(j, hdr)) != AD_OK) {
            ad_journal_close(j);
            return st;
        }
        sync_dir(path);
    }
    *out = j;
    return AD_OK;
}

/* The value of name in "a=1 b=2" (1 if present). */
static int value_of(const char *vals, const char *name, double *x)
{
    const size_t nl = strlen(name);
    for (const char *p = vals; *p;) {
        while (*p == ' ')
            p++;
        const char *eq = strchr(p, '=');
        if (!eq)
            return 0;
        const char *next = strchr(eq, ' ');
        if ((size_t)(eq - p) == nl && memcmp(p, name, nl) == 0) {
            char num[64];
            const size_t vl = (size_t)((next ? next : eq + strlen(eq)) - eq - 1);
            if (vl == 0 || vl >= sizeof num)
                return 0;
            memcpy(num, eq + 1, vl);
            num[vl] = 0;
            char *end;
            *x = strtod(num, &end);
            return *end == 0;
        }
        if (!next)
            return 0;
        p = next;
    }
    return 0;
}

int ad_journal_get(ad_journal *j, const char *key, const char *const *names, double *values, int n)
{
    if (!j || !key)
        return 0;
    int found = 0;
#pragma omp critical(ad_journal)
    {
        for (long i = 0; i < j->n && !found; i++)
            if (strcmp(j->e[i].key, key) == 0) {
                found = 1;
                for (int k = 0; k < n && found; k++)
                    found = value_of(j->e[i].values, names[k], &values[k]);
            }
        if (found)
            j->stats.hits++;
    }
    return found;
}

ad_status ad_journal_put(ad_journal *j, const char *key, const char *const *names, const double *values, int n)
{
    if (!j || !key || !names || !values)
        return ad_fail(NULL, AD_ERR_NULL, "ad_journal_put: NULL argument");
    if (n < 1)
        return ad_fail(NULL, AD_ERR_INVALID, "journal: an entry needs at least one value (n = %d)", n);
    if (strpbrk(key, "|*\n") || !*key)
        return ad_fail(NULL, AD_ERR_INVALID, "journal: key '%s' must be non-empty without '|', '*' or newline", key);
    size_t cap = 32 + strlen(key) + (size_t)n * 48;
    for (int k = 0; k < n; k++)
        cap += strlen(names[k]);
    char *body = malloc(cap);
    if (!body)
        return ad_fail(NULL, AD_ERR_NOMEM, "journal: no memory");
    size_t len = (size_t)snprintf(body, cap, "%016" PRIx64 " %s |", j->def_hash, key);
    const size_t vals_at = len + 1;
    for (int k = 0; k < n; k++) {
        char num[40];
        ad_journal_fmt(num, sizeof num, values[k]);
        len += (size_t)snprintf(body + len, cap - len, " %s=%s", names[k], num);
    }
    ad_status st = AD_OK;
#pragma omp critical(ad_journal)
    {
        st = write_line(j, body);
        if (st == AD_OK) {
            j->stats.appended++;
            st = add_entry(j, key, strlen(key), body + vals_at, len - vals_at);
        }
    }
    free(body);
    return st;
}

void ad_journal_stats_get(const ad_journal *j, ad_journal_stats *out)
{
    if (!out)
        return;
    memset(out, 0, sizeof *out);
    if (j) {
#pragma omp critical(ad_journal)
        *out = j->stats;
    }
}

const char *ad_journal_path(const ad_journal *j) { return j ? j->path : NULL; }
