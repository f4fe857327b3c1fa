/* libFuzzer harness: the checkpoint reader must refuse any malformed file image with a status
 * code — never crash, hang, read out of bounds or allocate beyond what the image can hold —
 * and any bed (and probe) it accepts must be usable: read out and stepped.
 * Checksums are not verified here (AD_CK_SKIP_CRC): otherwise nearly every mutation would
 * stop at the checksum, and the section parsers behind it would go untested. Seeds:
 * fuzz/seeds_checkpoint/ (make fuzz-seeds). Build: make fuzz (clang). */
#include <stdint.h>
#include <stdlib.h>

#include <anchordem/anchordem.h>

#include "record/checkpoint_io.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    ad_bed *b = NULL;
    ad_probe *p = NULL;
    const ad_status st = ad_checkpoint_read_mem(data, size, AD_CK_SKIP_CRC, &b, &p);
    if (st != AD_OK) {
        if (b || p || st != AD_ERR_FORMAT)
            abort(); /* the reader broke its contract (AD_ERR_NOMEM cannot come from a small image) */
        return 0;
    }
    if (!b)
        abort();
    /* read-outs walk every array the reader filled */
    uint64_t h;
    ad_bed_stats s;
    ad_energy e;
    ad_bond_counts bc;
    if (ad_bed_state_hash(b, &h) != AD_OK || ad_bed_stats_get(b, &s) != AD_OK || ad_bed_energy(b, &e) != AD_OK ||
        ad_bed_bond_counts(b, &bc) != AD_OK)
        abort();
    for (int k = 0; p && k < ad_probe_body_count(p); k++) {
        ad_body_state bs;
        if (ad_probe_body_state(p, k, &bs) != AD_OK)
            abort();
    }
    /* a few steps (errors such as a time step above the guard are fine; crashes are not), on
       one thread: the file's thread count (up to 1024) would otherwise start that many
       OpenMP threads per input, which costs the fuzzer its speed, not correctness */
    if (ad_bed_set_threads(b, 1) != AD_OK)
        abort();
    (void)ad_bed_step(b, 3);
    ad_probe_destroy(p);
    ad_bed_destroy(b);
    return 0;
}
