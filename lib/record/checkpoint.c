/* Checkpoints (include/anchordem/checkpoint.h, docs/checkpoints.md): the public calls. The
 * container is checkpoint_io.c; each module writes and reads its own sections (bed and
 * bonds: lib/bed/bed_checkpoint.c, lib/bond/bond_checkpoint.c; probe:
 * lib/probe/probe_checkpoint.c), so this file only orders them and adds a summary. */
#include <string.h>

#include "anchordem/bond.h"
#include "anchordem/checkpoint.h"
#include "bed/bed_internal.h"
#include "probe/probe_internal.h"
#include "record/checkpoint_io.h"

/* The summary section (what ad_checkpoint_inspect reports). */
typedef struct meta {
    double time_s;
    long steps;
    size_t particles, bonds;
    int has_probe, probe_bodies;
} meta;

static void io_meta(ad_ck *c, meta *m)
{
    ad_ck_f64(c, &m->time_s);
    ad_ck_long(c, &m->steps);
    ad_ck_size(c, &m->particles);
    ad_ck_size(c, &m->bonds);
    ad_ck_int(c, &m->has_probe);
    ad_ck_int(c, &m->probe_bodies);
}

ad_status ad_checkpoint_write(const char *path, const ad_bed *bed, const ad_probe *probe)
{
    if (!path || !bed)
        return ad_fail(NULL, AD_ERR_NULL, "ad_checkpoint_write: path or bed is NULL");
    if (probe && ad_probe_bed(probe) != bed) {
        ad_status st = ad_fail(NULL, AD_ERR_INVALID,
                               "ad_checkpoint_write: the probe is not attached to this bed "
                               "(a checkpoint holds a bed and the probe attached to it)");
        ad_bed_set_errmsg(bed, ad_last_error());
        return st;
    }
    meta m;
    memset(&m, 0, sizeof m);
    ad_bed_stats s;
    ad_bond_counts bc;
    ad_bed_stats_get(bed, &s);
    ad_bed_bond_counts(bed, &bc);
    m.time_s = ad_bed_time(bed);
    m.steps = s.steps;
    m.particles = s.particles;
    m.bonds = bc.formed;
    m.has_probe = probe != NULL;
    m.probe_bodies = probe ? ad_probe_body_count(probe) : 0;
    ad_ck c;
    ad_ck_write_begin(&c, path);
    ad_ck_begin(&c, AD_CK_META, 0, "summary");
    io_meta(&c, &m);
    ad_ck_end(&c);
    ad_bed_ck_write(&c, bed);
    if (probe)
        ad_probe_ck_write(&c, probe);
    const ad_status st = ad_ck_write_commit(&c);
    if (st != AD_OK)
        ad_bed_set_errmsg(bed, c.err.msg);
    return st;
}

/* Reads from a prepared reader. */
static ad_status read_all(ad_ck *c, ad_bed **bed, ad_probe **probe)
{
    if (!ad_ck_ok(c))
        return c->status;
    if (ad_ck_has(c, AD_CK_PROBE) && !probe)
        return ad_ck_fail(c, AD_ERR_INVALID, "the checkpoint holds a probe: pass a probe out-pointer");
    meta m;
    memset(&m, 0, sizeof m);
    if (ad_ck_enter(c, AD_CK_META, 1, "summary")) {
        io_meta(c, &m);
        ad_ck_leave(c);
    }
    ad_bed *b = NULL;
    ad_probe *p = NULL;
    if (ad_ck_ok(c))
        ad_bed_ck_read(c, &b);
    if (ad_ck_ok(c))
        ad_ck_expect(c, m.has_probe == ad_ck_has(c, AD_CK_PROBE) && m.particles == ad_bed_count(b) &&
                            m.time_s == ad_bed_time(b),
                     "the summary does not match the sections");
    if (ad_ck_ok(c) && ad_ck_has(c, AD_CK_PROBE))
        ad_probe_ck_read(c, b, &p);
    if (!ad_ck_ok(c)) {
        ad_probe_destroy(p);
        ad_bed_destroy(b);
        return c->status;
    }
    *bed = b;
    if (probe)
        *probe = p;
    return AD_OK;
}

ad_status ad_checkpoint_read(const char *path, ad_bed **bed, ad_probe **probe)
{
    if (probe)
        *probe = NULL;
    if (!bed)
        return ad_fail(NULL, AD_ERR_NULL, "ad_checkpoint_read: bed out-pointer is NULL");
    *bed = NULL;
    if (!path)
        return ad_fail(NULL, AD_ERR_NULL, "ad_checkpoint_read: path is NULL");
    ad_ck c;
    ad_ck_read_file(&c, path);
    const ad_status st = read_all(&c, bed, probe);
    ad_ck_free(&c);
    return st;
}

ad_status ad_checkpoint_read_mem(const void *data, size_t size, unsigned flags, ad_bed **bed, ad_probe **probe)
{
    if (probe)
        *probe = NULL;
    *bed = NULL;
    ad_ck c;
    memset(&c, 0, sizeof c);
    ad_ck_read_mem(&c, data, size, flags);
    const ad_status st = read_all(&c, bed, probe);
    ad_ck_free(&c);
    return st;
}

ad_status ad_checkpoint_inspect(const char *path, ad_checkpoint_info *info)
{
    if (!path || !info)
        return ad_fail(NULL, AD_ERR_NULL, "ad_checkpoint_inspect: NULL argument");
    memset(info, 0, sizeof *info);
    ad_ck c;
    ad_ck_read_file(&c, path);
    meta m;
    memset(&m, 0, sizeof m);
    if (ad_ck_enter(&c, AD_CK_META, 1, "summary")) {
        io_meta(&c, &m);
        ad_ck_leave(&c);
    }
    const ad_status st = c.status;
    if (st == AD_OK) {
        info->format_version = AD_CK_FORMAT_VERSION;
        info->library_version = c.lib_version;
        info->time_s = m.time_s;
        info->steps = m.steps;
        info->particles = m.particles;
        info->bonds = m.bonds;
        info->has_probe = m.has_probe;
        info->probe_bodies = m.probe_bodies;
        info->file_bytes = c.size;
    }
    ad_ck_free(&c);
    return st;
}
