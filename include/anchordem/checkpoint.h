/* libanchordem — checkpoints: save a bed (with its bonds and, if given, the probe attached to
 * it) to one file and continue from it later, bit-identically (docs/checkpoints.md).
 *
 * A checkpoint holds everything the step reads: particles (every state array), contact
 * history (tangential and rolling springs, wall contacts), the Verlet list as it stands,
 * walls and shapes with their motion state and meshes, materials and contact parameters,
 * bonds (constants with their strength factors, state, broken-bond log), the probe (bodies,
 * joints, constraint rows, shapes, held state; its CHOLMOD factor is analysed again on the
 * first step), and the clock (time, step counter, time step). Stepping the bed read back
 * gives the same bits as stepping the bed that was written, with 1, 2 or any number of
 * threads. No handle stores a random generator (packing and bond formation seed their own
 * from their defs), so there is no generator state to save.
 *
 * Not saved — function pointers and what they point to: the bed's step hook
 * (ad_bed_set_step_hook), the probe's load function (ad_probe_set_load_fn), progress
 * callbacks. After reading, the bed has no hook unless the file holds a probe (then the
 * probe's own coupling hook is installed, as ad_probe_attach does), and the probe has no load
 * function: install them again before stepping. Error messages are not saved either.
 *
 * The file: a versioned binary (magic bytes, format version, byte-order and floating-point
 * checks, a section table) with CRC-32 checksums of the header and of the whole body. It is
 * written for the machine it was made on: a file from a machine of the other byte order is
 * refused, not converted.
 *
 * Lifetime rules:
 *  1. ad_checkpoint_write never changes bed or probe.
 *  2. ad_checkpoint_read creates new handles; the caller destroys them (the probe before or
 *     with the bed: the bed must outlive the probe attached to it).
 *
 * Copyright (C) 2026 the libanchordem authors. GPL-3.0-or-later. */
#ifndef ANCHORDEM_CHECKPOINT_H
#define ANCHORDEM_CHECKPOINT_H

#include "base.h"
#include "bed.h"
#include "probe.h"
#include "types.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Writes bed (its bonds included) and probe to path. probe may be NULL; otherwise it must be
 * attached to bed (AD_ERR_INVALID). The write is atomic: the data go to a temporary file in
 * path's folder, which is flushed, fsync'ed and renamed over path, so a failure or a crash
 * at any moment leaves the previous file at path as it was (a crash may leave a stale
 * "<path>.tmpXXXXXX" beside it). Returns AD_ERR_IO if the file cannot be written (message
 * with the reason), AD_ERR_STATE when called from inside a step hook (the particle arrays are
 * current only between ad_bed_step calls), AD_ERR_DIVERGED for a bed whose state is not
 * finite (it is not written out). The message is also on the bed (ad_bed_errmsg). */
ad_status ad_checkpoint_write(const char *path, const ad_bed *bed, const ad_probe *probe);

/* Reads a checkpoint into new handles: *bed, and *probe attached to *bed if the file holds a
 * probe (else *probe = NULL). probe may be NULL only for a file without a probe
 * (AD_ERR_INVALID otherwise). On failure both outputs are NULL. AD_ERR_IO if the file cannot
 * be read; AD_ERR_FORMAT for anything malformed — wrong magic, another format version or
 * byte order, a truncated file, a checksum mismatch (a flipped byte anywhere), a count larger
 * than the file could hold, a value out of its range — with a message (ad_last_error())
 * naming the file and what is wrong. A corrupt file never makes the reader allocate more
 * than the file's size allows. */
ad_status ad_checkpoint_read(const char *path, ad_bed **bed, ad_probe **probe);

/* What a checkpoint holds, without loading it (its header, checksums and section table are
 * checked as by the reader, not the sections' contents). */
typedef struct ad_checkpoint_info {
    unsigned format_version;   /* of the file */
    unsigned library_version;  /* AD_VERSION_NUMBER of the library that wrote it */
    double time_s;             /* bed time */
    long steps;                /* bed step counter */
    size_t particles;
    size_t bonds;              /* formed (intact and broken) */
    int has_probe;
    int probe_bodies;
    unsigned long long file_bytes;
} ad_checkpoint_info;
/* Fills *info. AD_ERR_IO, AD_ERR_FORMAT as ad_checkpoint_read. */
ad_status ad_checkpoint_inspect(const char *path, ad_checkpoint_info *info);

#ifdef __cplusplus
}
#endif
#endif
