/* Internal: the journal of finished trials, which lets a study killed half-way start again
 * and skip what is done (docs/study.md, "Resuming").
 *
 * A journal is an append-only text file. Its first line names the kind of study and the
 * hash of everything a trial's result depends on (the "def hash"); every other line is one
 * finished trial:
 *
 *   #anchordem-journal v1 kind=critical def=89ab01cd23ef4567 *1f2e3d4c
 *   89ab01cd23ef4567 step h=0 v=30 F=120 | outcome=2 end_time_s=0.1234 … *5a6b7c8d
 *
 * a key that names the trial exactly (numbers printed with %.17g), then name=value pairs
 * (%.17g: they read back bit for bit), then a CRC-32 of everything before " *". Each line is
 * written with one fwrite, fflush and fsync. A last line without its newline (the process
 * was killed while writing it) is ignored and cut off when the journal is opened again; any
 * other line whose checksum fails is ignored too (journals may be concatenated: repeated
 * identical headers are accepted). A journal whose header or a line names another kind or def
 * hash is refused (AD_ERR_INVALID), never mixed. The first entry of a key wins.
 *
 * The handle may be shared by threads (lookups and appends are serialised). The module has
 * no DEM dependency; lib/calib uses it too. */
#ifndef AD_STUDY_JOURNAL_H
#define AD_STUDY_JOURNAL_H

#include <stddef.h>
#include <stdint.h>

#include "anchordem/base.h"

typedef struct ad_journal ad_journal;

/* Opens the journal at path (created with its header if absent or empty) for a study of
 * kind (one word) whose trials hash to def_hash, and reads its entries. AD_ERR_NULL;
 * AD_ERR_IO (cannot read, truncate or write); AD_ERR_FORMAT (not a journal);
 * AD_ERR_INVALID (another kind or def hash: the message gives both hashes); AD_ERR_STATE
 * (another process holds the journal open); AD_ERR_NOMEM. */
ad_status ad_journal_open(const char *path, const char *kind, uint64_t def_hash, ad_journal **out);
/* Closes the file (NULL accepted). */
void ad_journal_close(ad_journal *j);

/* Looks key up. Found: copies the n values named names[0..n-1] into values and returns 1
 * (0 if the entry lacks one of them: the caller runs the trial again). Not found: 0. */
int ad_journal_get(ad_journal *j, const char *key, const char *const *names, double *values, int n);
/* Appends a finished trial (key without '|', '*' or newline; names without '=' or spaces)
 * and makes it durable (fflush + fsync). AD_ERR_IO; AD_ERR_INVALID for a bad key. */
ad_status ad_journal_put(ad_journal *j, const char *key, const char *const *names, const double *values,
                         int n);

typedef struct ad_journal_stats {
    long entries;       /* distinct keys held */
    long hits;          /* successful ad_journal_get calls */
    long appended;      /* ad_journal_put calls since open */
    long ignored_lines; /* torn or corrupt lines skipped when reading */
    int torn_tail;      /* 1: the file ended in a partial line (cut off on open) */
} ad_journal_stats;
void ad_journal_stats_get(const ad_journal *j, ad_journal_stats *out);
const char *ad_journal_path(const ad_journal *j);

/* The def hash: 64-bit FNV-1a over the bit patterns of the values fed in. */
typedef struct ad_hash {
    uint64_t h;
} ad_hash;
static inline ad_hash ad_hash_start(const char *tag)
{
    ad_hash s = {14695981039346656037ULL};
    for (const unsigned char *p = (const unsigned char *)tag; p && *p; p++)
        s.h = (s.h ^ *p) * 1099511628211ULL;
    return s;
}
static inline void ad_hash_u64(ad_hash *s, uint64_t v)
{
    for (int k = 0; k < 8; k++)
        s->h = (s->h ^ ((v >> (8 * k)) & 0xffu)) * 1099511628211ULL;
}
static inline void ad_hash_double(ad_hash *s, double x)
{
    union {
        double d;
        uint64_t u;
    } b = {x};
    ad_hash_u64(s, b.u);
}
static inline void ad_hash_int(ad_hash *s, long long i) { ad_hash_u64(s, (uint64_t)i); }
static inline void ad_hash_doubles(ad_hash *s, const double *x, int n)
{
    for (int k = 0; k < n; k++)
        ad_hash_double(s, x[k]);
}

/* Hashing the defs that trials depend on (journal_hash.c): every field of these. */
struct ad_material_def;
struct ad_contact_def;
struct ad_bond_model_def;
struct ad_radius_dist;
void ad_hash_material(ad_hash *s, const struct ad_material_def *m);
void ad_hash_contact(ad_hash *s, const struct ad_contact_def *c);
void ad_hash_bond(ad_hash *s, const struct ad_bond_model_def *b);
void ad_hash_radius(ad_hash *s, const struct ad_radius_dist *r);

/* Formats a double as the journal writes it (%.17g; reads back bit for bit with strtod). */
void ad_journal_fmt(char *buf, size_t len, double x);

#endif
