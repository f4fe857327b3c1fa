/* libFuzzer harness: the journal reader (lib/study/journal.c, what a resumed study reads
 * first) must refuse any malformed file with a status code or skip its bad lines — never
 * crash, hang or read out of bounds — and an accepted journal must answer lookups and take
 * a new line. The file is written to /dev/shm (else /tmp): the reader works on a path (it
 * locks, cuts a torn tail and appends). Seeds: fuzz/seeds_journal/ (valid journals of kind "critical" with the
 * harness's def hash, so that mutations reach the entry lines). Build: make fuzz (clang). */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>

#include <anchordem/anchordem.h>

#include "study/journal.h"

#define FUZZ_DEF_HASH 0x4a227bc012f2e5cbull

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    /* tmpfs where there is one: the reader and ad_journal_put fsync, a no-op there */
    static const char *where;
    if (!where)
        where = access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp";
    char path[64];
    snprintf(path, sizeof path, "%s/ad_fuzz_journal_%d.txt", where, (int)getpid());
    FILE *f = fopen(path, "wb");
    if (!f)
        return 0;
    fwrite(data, 1, size, f);
    fclose(f);
    ad_journal *j = NULL;
    const ad_status st = ad_journal_open(path, "critical", FUZZ_DEF_HASH, &j);
    if (st == AD_OK) {
        if (!j)
            abort(); /* the reader broke its contract */
        ad_journal_stats s;
        ad_journal_stats_get(j, &s);
        if (s.entries < 0 || s.ignored_lines < 0 || s.hits != 0 || s.appended != 0)
            abort();
        static const char *const names[3] = {"outcome", "end_time_s", "peak_force_N"};
        double v[3];
        (void)ad_journal_get(j, "ramp h=0 v=0 rate=200 tmax=1", names, v, 3);
        (void)ad_journal_get(j, "step h=0 v=0 F=70", names, v, 2);
        const double w[3] = {2, 0.25, 70};
        if (ad_journal_put(j, "step h=0 v=0 F=71", names, w, 3) != AD_OK)
            abort();
        ad_journal_stats s1;
        ad_journal_stats_get(j, &s1);
        double r[3];
        if (s1.entries == s.entries + 1 &&
            (ad_journal_get(j, "step h=0 v=0 F=71", names, r, 3) != 1 || r[0] != 2 || r[1] != 0.25 || r[2] != 70))
            abort(); /* a new key just put reads back, bit for bit */
        ad_journal_close(j);
    } else if (j) {
        abort();
    }
    remove(path);
    return 0;
}
