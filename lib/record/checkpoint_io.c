/* The checkpoint container: header, sections, section table, trailer, CRC-32 checksums,
 * atomic writes (temporary file, fflush, fsync, rename), strict reading, and the field
 * transfer the serialisers use. Layout: docs/checkpoints.md. */
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "record/checkpoint_io.h"

static const unsigned char MAGIC[8] = {0x89, 'A', 'D', 'C', 'K', '\r', '\n', 0x1a};
#define BYTE_ORDER_MARK 0x0A0B0C0Du
#define FLOAT_CHECK (-2.5) /* its bit pattern tells IEEE binary64 in this byte order */
#define TRAILER_MAGIC 0x21444E45u /* "END!" as little-endian bytes */
#define WRITE_BUF 65536

static _Thread_local long g_fail_after = -1;

void ad_ck_test_fail_after(long bytes) { g_fail_after = bytes; }

/* ---- CRC-32 ---- */
uint32_t ad_ck_crc32(uint32_t crc, const void *data, size_t n)
{
    uint32_t table[256];
    for (uint32_t i = 0; i < 256; i++) {
        uint32_t r = i;
        for (int k = 0; k < 8; k++)
            r = (r >> 1) ^ (0xEDB88320u & (0u - (r & 1u)));
        table[i] = r;
    }
    const unsigned char *p = data;
    crc = ~crc;
    for (size_t i = 0; i < n; i++)
        crc = table[(crc ^ p[i]) & 0xffu] ^ (crc >> 8);
    return ~crc;
}

/* ---- failures ---- */
static ad_status vfail(ad_ck *c, ad_status st, const char *prefix, const char *fmt, va_list ap)
{
    if (c->status != AD_OK)
        return c->status;
    char msg[AD_ERRMSG_LEN];
    vsnprintf(msg, sizeof msg, fmt, ap);
    c->status = ad_fail(&c->err, st, "checkpoint '%s': %s%s", c->path ? c->path : "(memory)", prefix,
                        msg);
    return c->status;
}

ad_status ad_ck_fail(ad_ck *c, ad_status st, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    ad_status r = vfail(c, st, "", fmt, ap);
    va_end(ap);
    return r;
}

int ad_ck_expect(ad_ck *c, int cond, const char *fmt, ...)
{
    if (c->writing)
        return 1;
    if (c->status != AD_OK)
        return 0;
    if (cond)
        return 1;
    char prefix[64];
    snprintf(prefix, sizeof prefix, "%s: ", c->what ? c->what : "header");
    va_list ap;
    va_start(ap, fmt);
    vfail(c, AD_ERR_FORMAT, prefix, fmt, ap);
    va_end(ap);
    return 0;
}

/* ---- writing ---- */
static void flush_buf(ad_ck *c)
{
    if (c->blen && c->status == AD_OK && fwrite(c->buf, 1, c->blen, c->f) != c->blen)
        ad_ck_fail(c, AD_ERR_IO, "write of '%s' failed: %s", c->tmp, strerror(errno));
    c->blen = 0;
}

/* Appends n bytes; with crc, they count in the body checksum. */
static void put(ad_ck *c, const void *p, size_t n, int crc)
{
    if (c->status != AD_OK)
        return;
    if (g_fail_after >= 0 && c->offset + n > (uint64_t)g_fail_after) {
        const size_t part = (size_t)((uint64_t)g_fail_after - c->offset);
        if (part <= WRITE_BUF - c->blen) {
            memcpy(c->buf + c->blen, p, part);
            c->blen += part;
        }
        flush_buf(c); /* what a full disk or a crash leaves: a partial temporary file */
        ad_ck_fail(c, AD_ERR_IO, "write failed after %ld bytes (injected test failure)", g_fail_after);
        return;
    }
    if (crc)
        c->crc = ad_ck_crc32(c->crc, p, n);
    const unsigned char *s = p;
    while (n > 0) {
        if (c->blen == WRITE_BUF)
            flush_buf(c);
        size_t k = WRITE_BUF - c->blen < n ? WRITE_BUF - c->blen : n;
        memcpy(c->buf + c->blen, s, k);
        c->blen += k;
        c->offset += k;
        s += k;
        n -= k;
    }
}

static void put_u32(ad_ck *c, uint32_t v) { put(c, &v, 4, 1); }
static void put_u64(ad_ck *c, uint64_t v) { put(c, &v, 8, 1); }

static char *dup_str(const char *s, const char *suffix)
{
    size_t a = strlen(s), b = strlen(suffix);
    char *d = malloc(a + b + 1);
    if (d) {
        memcpy(d, s, a);
        memcpy(d + a, suffix, b + 1);
    }
    return d;
}

/* The header with the file size and its checksum (patched in at the end). */
static void make_header(unsigned char h[AD_CK_HEADER_BYTES], uint64_t file_size, unsigned lib_version)
{
    memset(h, 0, AD_CK_HEADER_BYTES);
    const uint32_t version = AD_CK_FORMAT_VERSION, bom = BYTE_ORDER_MARK;
    const uint32_t lib = lib_version, hb = AD_CK_HEADER_BYTES;
    const double fc = FLOAT_CHECK;
    memcpy(h, MAGIC, 8);
    memcpy(h + 8, &version, 4);
    memcpy(h + 12, &bom, 4);
    memcpy(h + 16, &fc, 8);
    memcpy(h + 24, &lib, 4);
    memcpy(h + 28, &hb, 4);
    memcpy(h + 32, &file_size, 8);
    const uint32_t crc = ad_ck_crc32(0, h, 44);
    memcpy(h + 44, &crc, 4);
}

ad_status ad_ck_write_begin(ad_ck *c, const char *path)
{
    memset(c, 0, sizeof *c);
    c->writing = 1;
    c->lib_version = AD_VERSION_NUMBER;
    c->path = dup_str(path, "");
    c->tmp = dup_str(path, ".tmpXXXXXX");
    c->buf = malloc(WRITE_BUF);
    if (!c->path || !c->tmp || !c->buf)
        return ad_ck_fail(c, AD_ERR_NOMEM, "no memory for the writer");
    /* in the same folder as path, so that rename() replaces it atomically */
    int fd = mkstemp(c->tmp);
    if (fd < 0) {
        ad_status st = ad_ck_fail(c, AD_ERR_IO, "cannot create a temporary file '%s': %s", c->tmp,
                                  strerror(errno));
        free(c->tmp);
        c->tmp = NULL; /* nothing to remove */
        return st;
    }
    (void)fchmod(fd, 0644); /* mkstemp's 0600 would hide the checkpoint from a group */
    c->f = fdopen(fd, "wb");
    if (!c->f) {
        close(fd);
        return ad_ck_fail(c, AD_ERR_IO, "cannot open '%s': %s", c->tmp, strerror(errno));
    }
    unsigned char h[AD_CK_HEADER_BYTES];
    make_header(h, 0, 0);
    put(c, h, sizeof h, 0);
    return c->status;
}

void ad_ck_begin(ad_ck *c, uint32_t type, uint32_t flags, const char *name)
{
    c->what = name;
    if (c->status != AD_OK)
        return;
    if (c->n_sec >= AD_CK_MAX_SECTIONS) {
        ad_ck_fail(c, AD_ERR_CAPACITY, "more than %d sections", AD_CK_MAX_SECTIONS);
        return;
    }
    ad_ck_section *s = &c->sec[c->n_sec++];
    s->type = type;
    s->flags = flags;
    s->offset = c->offset;
    s->size = 0;
    c->in_section = 1;
}

void ad_ck_end(ad_ck *c)
{
    if (c->status == AD_OK && c->in_section)
        c->sec[c->n_sec - 1].size = c->offset - c->sec[c->n_sec - 1].offset;
    c->in_section = 0;
    c->what = NULL;
}

/* fsync of the folder holding path, so that the rename itself is durable (best effort: some
 * file systems refuse fsync on a folder). */
static void sync_folder(const char *path)
{
    char *dir = dup_str(path, "");
    if (!dir)
        return;
    char *slash = strrchr(dir, '/');
    if (slash == dir)
        slash[1] = '\0';
    else if (slash)
        *slash = '\0';
    int fd = open(slash ? dir : ".", O_RDONLY);
    if (fd >= 0) {
        (void)fsync(fd);
        close(fd);
    }
    free(dir);
}

ad_status ad_ck_write_commit(ad_ck *c)
{
    if (c->status == AD_OK) {
        const uint64_t table_offset = c->offset;
        put_u32(c, (uint32_t)c->n_sec);
        put_u32(c, 0);
        for (int k = 0; k < c->n_sec; k++) {
            put_u32(c, c->sec[k].type);
            put_u32(c, c->sec[k].flags);
            put_u64(c, c->sec[k].offset);
            put_u64(c, c->sec[k].size);
        }
        put_u64(c, table_offset);
        put_u32(c, TRAILER_MAGIC);
        const uint32_t crc = c->crc;
        put(c, &crc, 4, 0);
        flush_buf(c);
    }
    if (c->status == AD_OK) {
        unsigned char h[AD_CK_HEADER_BYTES];
        make_header(h, c->offset, c->lib_version);
        if (fflush(c->f) != 0 || fseek(c->f, 0, SEEK_SET) != 0 || fwrite(h, 1, sizeof h, c->f) != sizeof h ||
            fflush(c->f) != 0)
            ad_ck_fail(c, AD_ERR_IO, "write of '%s' failed: %s", c->tmp, strerror(errno));
    }
    if (c->status == AD_OK && fsync(fileno(c->f)) != 0)
        ad_ck_fail(c, AD_ERR_IO, "fsync of '%s' failed: %s", c->tmp, strerror(errno));
    if (c->f) {
        if (fclose(c->f) != 0)
            ad_ck_fail(c, AD_ERR_IO, "close of '%s' failed: %s", c->tmp, strerror(errno));
        c->f = NULL;
    }
    if (c->status == AD_OK) {
        if (rename(c->tmp, c->path) != 0)
            ad_ck_fail(c, AD_ERR_IO, "cannot rename '%s' to '%s': %s", c->tmp, c->path, strerror(errno));
        else {
            free(c->tmp);
            c->tmp = NULL; /* in place: nothing to remove */
            sync_folder(c->path);
        }
    }
    const ad_status st = c->status;
    ad_ck_free(c);
    return st;
}

/* ---- reading ---- */
static uint32_t get_u32(const unsigned char *p)
{
    uint32_t v;
    memcpy(&v, p, 4);
    return v;
}

static uint64_t get_u64(const unsigned char *p)
{
    uint64_t v;
    memcpy(&v, p, 8);
    return v;
}

static int known_type(uint32_t t) { return t >= AD_CK_META && t <= AD_CK_PROBE; }

ad_status ad_ck_read_mem(ad_ck *c, const void *data, size_t size, unsigned flags)
{
    const unsigned char *d = data;
    c->data = d;
    c->size = size;
    c->pos = c->end = 0;
    if (size == 0)
        return ad_ck_fail(c, AD_ERR_FORMAT, "truncated: the file is empty");
    if (size < 8 || memcmp(d, MAGIC, 8) != 0) {
        if (size < 8 && memcmp(d, MAGIC, size) == 0)
            return ad_ck_fail(c, AD_ERR_FORMAT, "truncated: %zu bytes, shorter than the %u-byte header",
                              size, AD_CK_HEADER_BYTES);
        return ad_ck_fail(c, AD_ERR_FORMAT, "not a libanchordem checkpoint (wrong magic bytes)");
    }
    if (size < AD_CK_HEADER_BYTES)
        return ad_ck_fail(c, AD_ERR_FORMAT, "truncated: %zu bytes, shorter than the %u-byte header", size,
                          AD_CK_HEADER_BYTES);
    const uint32_t bom = get_u32(d + 12);
    if (bom != BYTE_ORDER_MARK)
        return ad_ck_fail(c, AD_ERR_FORMAT, "%s (byte-order mark 0x%08x)",
                          bom == 0x0D0C0B0Au ? "written on a machine of the other byte order"
                                             : "byte-order mark unknown",
                          (unsigned)bom);
    const uint32_t version = get_u32(d + 8);
    if (version != AD_CK_FORMAT_VERSION)
        return ad_ck_fail(c, AD_ERR_FORMAT, "format version %u; this library reads version %u",
                          (unsigned)version, AD_CK_FORMAT_VERSION);
    const double fc = FLOAT_CHECK;
    if (memcmp(d + 16, &fc, 8) != 0)
        return ad_ck_fail(c, AD_ERR_FORMAT, "floating-point format differs from this machine's");
    if (get_u32(d + 28) != AD_CK_HEADER_BYTES)
        return ad_ck_fail(c, AD_ERR_FORMAT, "header size %u; must be %u", (unsigned)get_u32(d + 28),
                          AD_CK_HEADER_BYTES);
    if (!(flags & AD_CK_SKIP_CRC) && ad_ck_crc32(0, d, 44) != get_u32(d + 44))
        return ad_ck_fail(c, AD_ERR_FORMAT, "header checksum mismatch: the file is corrupt");
    c->lib_version = get_u32(d + 24);
    const uint64_t fsize = get_u64(d + 32);
    if ((uint64_t)size < fsize)
        return ad_ck_fail(c, AD_ERR_FORMAT, "truncated: %zu bytes of %llu", size, (unsigned long long)fsize);
    if ((uint64_t)size > fsize)
        return ad_ck_fail(c, AD_ERR_FORMAT, "%zu bytes, but the header says %llu (data after the end)", size,
                          (unsigned long long)fsize);
    const size_t min_size = AD_CK_HEADER_BYTES + 8 + AD_CK_TRAILER_BYTES;
    if (size < min_size)
        return ad_ck_fail(c, AD_ERR_FORMAT, "truncated: %zu bytes; an empty checkpoint has %zu", size,
                          min_size);
    const unsigned char *tr = d + size - AD_CK_TRAILER_BYTES;
    if (get_u32(tr + 8) != TRAILER_MAGIC)
        return ad_ck_fail(c, AD_ERR_FORMAT, "trailer missing: the file is truncated or corrupt");
    if (!(flags & AD_CK_SKIP_CRC)) {
        const uint32_t want = get_u32(tr + 12);
        const uint32_t got = ad_ck_crc32(0, d + AD_CK_HEADER_BYTES, size - AD_CK_HEADER_BYTES - 4);
        if (want != got)
            return ad_ck_fail(c, AD_ERR_FORMAT, "checksum mismatch (stored 0x%08x, computed 0x%08x): "
                              "the file is corrupt", (unsigned)want, (unsigned)got);
    }
    /* the section table */
    const uint64_t table = get_u64(tr);
    const uint64_t table_end = size - AD_CK_TRAILER_BYTES;
    if (table < AD_CK_HEADER_BYTES || table > table_end || table_end - table < 8)
        return ad_ck_fail(c, AD_ERR_FORMAT, "section table offset %llu outside the file",
                          (unsigned long long)table);
    const uint32_t n = get_u32(d + table);
    if (n > AD_CK_MAX_SECTIONS)
        return ad_ck_fail(c, AD_ERR_FORMAT, "%u sections; at most %d", (unsigned)n, AD_CK_MAX_SECTIONS);
    if (table_end - table != 8 + (uint64_t)n * AD_CK_TABLE_ENTRY_BYTES)
        return ad_ck_fail(c, AD_ERR_FORMAT, "section table of %u entries does not fit its %llu bytes",
                          (unsigned)n, (unsigned long long)(table_end - table - 8));
    uint64_t prev_end = AD_CK_HEADER_BYTES;
    c->n_sec = 0;
    for (uint32_t k = 0; k < n; k++) {
        const unsigned char *e = d + table + 8 + (size_t)k * AD_CK_TABLE_ENTRY_BYTES;
        ad_ck_section s = {get_u32(e), get_u32(e + 4), get_u64(e + 8), get_u64(e + 16)};
        if (s.offset < prev_end || s.offset > table || s.size > table - s.offset)
            return ad_ck_fail(c, AD_ERR_FORMAT, "section %u (type %u) at %llu, %llu bytes: outside the "
                              "body or overlapping", (unsigned)k, (unsigned)s.type,
                              (unsigned long long)s.offset, (unsigned long long)s.size);
        prev_end = s.offset + s.size;
        for (int q = 0; q < c->n_sec; q++)
            if (c->sec[q].type == s.type)
                return ad_ck_fail(c, AD_ERR_FORMAT, "section type %u appears twice", (unsigned)s.type);
        if (!known_type(s.type) && (s.flags & AD_CK_REQUIRED))
            return ad_ck_fail(c, AD_ERR_FORMAT, "required section type %u is unknown to this library "
                              "(written by a newer one?)", (unsigned)s.type);
        c->sec[c->n_sec++] = s;
    }
    return AD_OK;
}

ad_status ad_ck_read_file(ad_ck *c, const char *path)
{
    memset(c, 0, sizeof *c);
    c->path = dup_str(path, "");
    if (!c->path)
        return ad_ck_fail(c, AD_ERR_NOMEM, "no memory");
    FILE *f = fopen(path, "rb");
    if (!f)
        return ad_ck_fail(c, AD_ERR_IO, "cannot open: %s", strerror(errno));
    struct stat sb;
    if (fstat(fileno(f), &sb) != 0 || !S_ISREG(sb.st_mode)) {
        fclose(f);
        return ad_ck_fail(c, AD_ERR_IO, "not a regular file");
    }
    const size_t size = (size_t)sb.st_size;
    c->owned = malloc(size ? size : 1);
    if (!c->owned) {
        fclose(f);
        return ad_ck_fail(c, AD_ERR_NOMEM, "no memory to read %zu bytes", size);
    }
    const size_t got = fread(c->owned, 1, size, f);
    const int err = ferror(f);
    fclose(f);
    if (err || got != size)
        return ad_ck_fail(c, AD_ERR_IO, "read failed after %zu of %zu bytes", got, size);
    return ad_ck_read_mem(c, c->owned, size, 0);
}

void ad_ck_free(ad_ck *c)
{
    if (c->f) {
        fclose(c->f);
        c->f = NULL;
    }
    if (c->tmp)
        remove(c->tmp); /* an uncommitted write: the old checkpoint stays */
    free(c->tmp);
    free(c->path);
    free(c->buf);
    free(c->owned);
    c->tmp = c->path = NULL;
    c->buf = c->owned = NULL;
}

int ad_ck_has(const ad_ck *c, uint32_t type)
{
    for (int k = 0; k < c->n_sec; k++)
        if (c->sec[k].type == type)
            return 1;
    return 0;
}

int ad_ck_enter(ad_ck *c, uint32_t type, int required, const char *name)
{
    c->what = name;
    if (c->status != AD_OK)
        return 0;
    for (int k = 0; k < c->n_sec; k++)
        if (c->sec[k].type == type) {
            c->pos = (size_t)c->sec[k].offset;
            c->end = (size_t)(c->sec[k].offset + c->sec[k].size);
            return 1;
        }
    if (required)
        ad_ck_fail(c, AD_ERR_FORMAT, "the %s section is missing", name);
    return 0;
}

void ad_ck_leave(ad_ck *c)
{
    if (c->status == AD_OK && c->pos != c->end)
        ad_ck_fail(c, AD_ERR_FORMAT, "%s: %zu bytes left unread at the end of the section", c->what,
                   c->end - c->pos);
    c->what = NULL;
}

/* ---- field transfer ---- */
void ad_ck_bytes(ad_ck *c, void *p, size_t n)
{
    if (n == 0)
        return;
    if (c->writing) {
        put(c, p, n, 1);
        return;
    }
    if (c->status == AD_OK && n > c->end - c->pos)
        ad_ck_fail(c, AD_ERR_FORMAT, "%s: truncated section (%zu bytes wanted, %zu left)",
                   c->what ? c->what : "?", n, c->end - c->pos);
    if (c->status != AD_OK) {
        memset(p, 0, n);
        return;
    }
    memcpy(p, c->data + c->pos, n);
    c->pos += n;
}

void ad_ck_int(ad_ck *c, int *v)
{
    int32_t x = (int32_t)*v;
    ad_ck_bytes(c, &x, 4);
    *v = x;
}

void ad_ck_long(ad_ck *c, long *v)
{
    int64_t x = (int64_t)*v;
    ad_ck_bytes(c, &x, 8);
    if (!c->writing && (x > (int64_t)LONG_MAX || x < (int64_t)LONG_MIN)) {
        ad_ck_expect(c, 0, "a count of %lld does not fit a long", (long long)x);
        x = 0;
    }
    *v = (long)x;
}

void ad_ck_size(ad_ck *c, size_t *v)
{
    uint64_t x = (uint64_t)*v;
    ad_ck_bytes(c, &x, 8);
    if (!c->writing && x > (uint64_t)SIZE_MAX) {
        ad_ck_expect(c, 0, "a size of %llu does not fit size_t", (unsigned long long)x);
        x = 0;
    }
    *v = (size_t)x;
}

void ad_ck_shape_def(ad_ck *c, ad_shape_def *d)
{
    ad_ck_enum(c, d->type);
    ad_ck_int(c, &d->material);
    ad_ck_f64(c, &d->radius_m);
    ad_ck_f64(c, &d->length_m);
    ad_ck_enum(c, d->tip);
    ad_ck_f64(c, &d->tip_length_m);
    ad_ck_f64(c, &d->sphere_radius_m);
    ad_ck_f64(c, &d->cap_height_m);
    ad_ck_vec3(c, &d->half_extent_m);
}

void ad_ck_count(ad_ck *c, size_t *n, size_t min_bytes, size_t max, const char *what)
{
    ad_ck_size(c, n);
    if (c->writing || c->status != AD_OK)
        return;
    if (*n > max) {
        ad_ck_expect(c, 0, "%s = %zu; at most %zu", what, *n, max);
        *n = 0;
    } else if (min_bytes && *n > (c->end - c->pos) / min_bytes) {
        ad_ck_expect(c, 0, "%s = %zu, more than the section's remaining %zu bytes can hold", what, *n,
                     c->end - c->pos);
        *n = 0;
    }
}

/* ---- tests ---- */
int ad_ck_fix_checksums(unsigned char *d, size_t size)
{
    if (size < AD_CK_HEADER_BYTES + AD_CK_TRAILER_BYTES)
        return -1;
    const uint32_t hc = ad_ck_crc32(0, d, 44);
    memcpy(d + 44, &hc, 4);
    const uint32_t bc = ad_ck_crc32(0, d + AD_CK_HEADER_BYTES, size - AD_CK_HEADER_BYTES - 4);
    memcpy(d + size - 4, &bc, 4);
    return 0;
}

int ad_ck_find_section(const unsigned char *d, size_t size, uint32_t type, size_t *offset, size_t *length)
{
    ad_ck c;
    memset(&c, 0, sizeof c);
    if (ad_ck_read_mem(&c, d, size, AD_CK_SKIP_CRC) != AD_OK)
        return -1;
    for (int k = 0; k < c.n_sec; k++)
        if (c.sec[k].type == type) {
            *offset = (size_t)c.sec[k].offset;
            *length = (size_t)c.sec[k].size;
            return 0;
        }
    return -1;
}
