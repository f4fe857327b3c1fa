/* Internal: the checkpoint container (docs/checkpoints.md) and the symmetric field I/O the
 * modules' serialisers use (lib/bed/bed_checkpoint.c, lib/bond/bond_checkpoint.c,
 * lib/probe/probe_checkpoint.c). This part of lib/record/ uses only lib/common/.
 *
 * A serialiser describes each struct once with ad_ck_* calls on field addresses: a writer
 * copies the fields out, a reader fills them in (bounds-checked against the section). Errors
 * are sticky: the first failure is kept in c->status and c->err, and every later transfer
 * is a no-op that zero-fills what it would have read, so a serialiser checks ad_ck_ok() only
 * where it allocates or validates. */
#ifndef AD_RECORD_CHECKPOINT_IO_H
#define AD_RECORD_CHECKPOINT_IO_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "anchordem/bed.h"
#include "anchordem/probe.h"
#include "anchordem/types.h"
#include "common/error.h"

#define AD_CK_FORMAT_VERSION 2u
#define AD_CK_HEADER_BYTES 48u
#define AD_CK_TRAILER_BYTES 16u
#define AD_CK_TABLE_ENTRY_BYTES 24u
#define AD_CK_MAX_SECTIONS 32

/* Section types (append-only). */
enum {
    AD_CK_META = 1,           /* record/checkpoint.c: summary (time, counts) */
    AD_CK_BED_CORE = 2,       /* bed: def, clock, settings, materials, contact parameters */
    AD_CK_BED_WALLS = 3,      /* bed: walls, shapes and their meshes, with motion state */
    AD_CK_BED_PARTICLES = 4,  /* bed: every per-particle array */
    AD_CK_BED_LIST = 5,       /* bed: the contact list with contact history, the Verlet list */
    AD_CK_BONDS = 6,          /* bond: bonds, state, constants, broken-bond log */
    AD_CK_PROBE = 7           /* probe: bodies, joints, rows, shapes, coupling */
};
/* Section flag: a reader that does not know the type must refuse the file. */
#define AD_CK_REQUIRED 1u

typedef struct ad_ck_section {
    uint32_t type, flags;
    uint64_t offset, size;
} ad_ck_section;

typedef struct ad_ck {
    int writing;
    ad_status status;          /* first failure, sticky */
    ad_errbuf err;             /* its message */
    const char *what;          /* name of the section being transferred (messages) */
    /* writing */
    FILE *f;
    char *path, *tmp;
    uint32_t crc;              /* running CRC-32 of the bytes after the header */
    uint64_t offset;           /* bytes written so far */
    unsigned char *buf;
    size_t blen;
    int in_section;
    /* both: the section table */
    int n_sec;
    ad_ck_section sec[AD_CK_MAX_SECTIONS];
    /* reading */
    unsigned char *owned;      /* file image read by ad_ck_read_file */
    const unsigned char *data;
    size_t size, pos, end;     /* end: end of the section being read */
    unsigned lib_version;
} ad_ck;

/* ---- failures ---- */
#if defined(__GNUC__)
__attribute__((format(printf, 3, 4)))
#endif
/* Records the first failure (later ones are ignored); returns c->status. */
ad_status ad_ck_fail(ad_ck *c, ad_status st, const char *fmt, ...);
static inline int ad_ck_ok(const ad_ck *c) { return c->status == AD_OK; }
/* Reading: unless cond holds, fails with AD_ERR_FORMAT "<section>: <message>". Returns 1
 * when the transfer may go on (cond held and no earlier failure). Writing: always 1. */
#if defined(__GNUC__)
__attribute__((format(printf, 3, 4)))
#endif
int ad_ck_expect(ad_ck *c, int cond, const char *fmt, ...);

/* ---- field transfer (write: copy out; read: fill in) ---- */
void ad_ck_bytes(ad_ck *c, void *p, size_t n);
static inline void ad_ck_f64(ad_ck *c, double *v) { ad_ck_bytes(c, v, sizeof *v); }
static inline void ad_ck_f64v(ad_ck *c, double *v, size_t n) { ad_ck_bytes(c, v, n * sizeof *v); }
static inline void ad_ck_u8v(ad_ck *c, uint8_t *v, size_t n) { ad_ck_bytes(c, v, n); }
static inline void ad_ck_u32v(ad_ck *c, uint32_t *v, size_t n) { ad_ck_bytes(c, v, n * sizeof *v); }
static inline void ad_ck_i32v(ad_ck *c, int32_t *v, size_t n) { ad_ck_bytes(c, v, n * sizeof *v); }
static inline void ad_ck_i64v(ad_ck *c, int64_t *v, size_t n) { ad_ck_bytes(c, v, n * sizeof *v); }
static inline void ad_ck_u32(ad_ck *c, uint32_t *v) { ad_ck_bytes(c, v, sizeof *v); }
static inline void ad_ck_i64(ad_ck *c, int64_t *v) { ad_ck_bytes(c, v, sizeof *v); }
static inline void ad_ck_vec3(ad_ck *c, ad_vec3 *v)
{
    ad_ck_f64(c, &v->x);
    ad_ck_f64(c, &v->y);
    ad_ck_f64(c, &v->z);
}
static inline void ad_ck_quat(ad_ck *c, ad_quat *q)
{
    ad_ck_f64(c, &q->w);
    ad_ck_f64(c, &q->x);
    ad_ck_f64(c, &q->y);
    ad_ck_f64(c, &q->z);
}
/* A shape def (lib/bed and lib/probe both hold them); its mesh pointer is not transferred. */
void ad_ck_shape_def(ad_ck *c, ad_shape_def *d);
/* int as 32 bits, long as 64 bits, size_t as 64 bits (read: refused beyond SIZE_MAX). */
void ad_ck_int(ad_ck *c, int *v);
void ad_ck_long(ad_ck *c, long *v);
void ad_ck_size(ad_ck *c, size_t *v);
/* An enum stored as a 32-bit int: ad_ck_enum(c, e) for an lvalue e of enum type. */
#define ad_ck_enum(c, e)                     \
    do {                                     \
        int ad_ck_e_ = (int)(e);             \
        ad_ck_int((c), &ad_ck_e_);           \
        (e) = ad_ck_e_;                      \
    } while (0)
/* A count of items that each take at least min_bytes of the section: read, it is refused
 * (AD_ERR_FORMAT naming what) above max or above what the rest of the section can hold, so
 * a corrupt count never leads to a large allocation. */
void ad_ck_count(ad_ck *c, size_t *n, size_t min_bytes, size_t max, const char *what);

/* ---- sections ---- */
/* Writing: starts / ends a section of the given type (flags: AD_CK_REQUIRED). */
void ad_ck_begin(ad_ck *c, uint32_t type, uint32_t flags, const char *name);
void ad_ck_end(ad_ck *c);
/* Reading: positions the reader at the section of this type. Returns 1 if present; 0 if
 * absent (then, if required, fails with AD_ERR_FORMAT) or after a failure. */
int ad_ck_enter(ad_ck *c, uint32_t type, int required, const char *name);
/* Reading: the section must have been read to its end (AD_ERR_FORMAT otherwise). */
void ad_ck_leave(ad_ck *c);
/* Reading: 1 if the file has a section of this type. */
int ad_ck_has(const ad_ck *c, uint32_t type);

/* ---- files ---- */
/* Opens a temporary file beside path and writes the header. */
ad_status ad_ck_write_begin(ad_ck *c, const char *path);
/* Writes the section table and trailer, patches the header (file size, header CRC), then
 * fflush, fsync, rename over path, fsync of the folder. On any failure (or after an earlier
 * one) the temporary file is removed and path is left as it was. Frees the writer. */
ad_status ad_ck_write_commit(ad_ck *c);
/* Reading flags. */
#define AD_CK_SKIP_CRC 1u /* fuzzing only: accept wrong checksums (everything else checked) */
/* Validates a file image (header, size, trailer, checksums, section table) and prepares the
 * reader; data must outlive the reader. */
ad_status ad_ck_read_mem(ad_ck *c, const void *data, size_t size, unsigned flags);
/* Reads the whole file, then as ad_ck_read_mem. AD_ERR_IO if it cannot be read. */
ad_status ad_ck_read_file(ad_ck *c, const char *path);
/* Frees what a reader or an unfinished writer holds (removes an uncommitted temp file). */
void ad_ck_free(ad_ck *c);

/* ---- checksums and test hooks ---- */
/* CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB88320), as zlib's crc32. */
uint32_t ad_ck_crc32(uint32_t crc, const void *data, size_t n);
/* Rewrites the header and body checksums of a file image in place (tests and fuzzing: a
 * deliberately malformed field behind valid checksums). Returns 0, or −1 if the image is
 * too short. */
int ad_ck_fix_checksums(unsigned char *data, size_t size);
/* Offset and size of the section of a type in a file image (tests); 0 if found, else −1. */
int ad_ck_find_section(const unsigned char *data, size_t size, uint32_t type, size_t *offset,
                       size_t *length);
/* Test only: the next checkpoint writes in this thread fail with AD_ERR_IO once this many
 * bytes have been written (< 0: never, the default). Simulates a full disk or a crash. */
void ad_ck_test_fail_after(long bytes);

/* ---- record/checkpoint.c ---- */
/* ad_checkpoint_read from a file image (the fuzz harness: flags AD_CK_SKIP_CRC). */
ad_status ad_checkpoint_read_mem(const void *data, size_t size, unsigned flags, ad_bed **bed, ad_probe **probe);

#endif
