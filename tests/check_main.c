/* Test runner: every suite in one SRunner, or one shard of them.
 *
 *   check_anchordem              all suites
 *   check_anchordem SHARD N      the suites of shard SHARD (0 ≤ SHARD < N) only
 *
 * make check runs N shards side by side (tests/run_shards.sh), one per core: most test-scale
 * beds are below the bed's parallel threshold and run on one thread, so two shards halve the
 * wall time on two cores. Suites go to shards by longest-first greedy balancing of their
 * measured cost (seconds per suite run alone, December 2026); a suite's cases stay
 * together, so its shared fixture is prepared once. CK_RUN_SUITE / CK_RUN_CASE still select. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "suites.h"

typedef struct {
    Suite *(*make)(void);
    double cost_s;
} suite_entry;

static const suite_entry k_suites[] = {
    {suite_common, 0.1},     {suite_contact, 0.1},  {suite_bed, 16},      {suite_physics, 5},
    {suite_record, 0.4},     {suite_bond, 5},       {suite_calib, 88},    {suite_materials, 0.1},
    {suite_shapes, 0.2},     {suite_probe, 0.5},    {suite_study, 0.1},   {suite_scenario, 50},
    {suite_validate, 85},    {suite_recording, 0.2}, {suite_checkpoint, 4.4}, {suite_journal, 50},
    {suite_diagnose, 14},
};
enum { N_SUITES = sizeof k_suites / sizeof k_suites[0], MAX_SHARDS = 1000 };

static int parse_int(const char *s, int *out)
{
    char *end;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (errno || end == s || *end || v < 0 || v > MAX_SHARDS)
        return -1;
    *out = (int)v;
    return 0;
}

/* shard[i] of suite i: longest first, each to the shard with the least cost so far */
static void assign_shards(int n, int shard[N_SUITES])
{
    int order[N_SUITES];
    for (int i = 0; i < N_SUITES; i++)
        order[i] = i;
    for (int i = 1; i < N_SUITES; i++) /* insertion sort by cost, descending, stable */
        for (int j = i; j > 0 && k_suites[order[j]].cost_s > k_suites[order[j - 1]].cost_s; j--) {
            int t = order[j];
            order[j] = order[j - 1];
            order[j - 1] = t;
        }
    double load[MAX_SHARDS] = {0};
    for (int i = 0; i < N_SUITES; i++) {
        int best = 0;
        for (int s = 1; s < n; s++)
            if (load[s] < load[best])
                best = s;
        shard[order[i]] = best;
        load[best] += k_suites[order[i]].cost_s;
    }
}

int main(int argc, char **argv)
{
    int shard = 0, n = 1;
    if (argc == 3) {
        if (parse_int(argv[1], &shard) || parse_int(argv[2], &n) || n < 1 || shard >= n) {
            fprintf(stderr, "check_anchordem: SHARD N must satisfy 0 ≤ SHARD < N ≤ %d "
                            "(got '%s' '%s')\n", MAX_SHARDS, argv[1], argv[2]);
            return 2;
        }
    } else if (argc != 1) {
        fprintf(stderr, "usage: check_anchordem [SHARD N]\n");
        return 2;
    }
    int where[N_SUITES];
    assign_shards(n, where);
    SRunner *sr = NULL;
    for (int i = 0; i < N_SUITES; i++) {
        if (where[i] != shard)
            continue;
        if (!sr)
            sr = srunner_create(k_suites[i].make());
        else
            srunner_add_suite(sr, k_suites[i].make());
    }
    if (!sr) { /* more shards than suites: this one has nothing to run */
        printf("shard %d of %d: no suite\n", shard, n);
        return EXIT_SUCCESS;
    }
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed == 0 ? EXIT_SUCCESS : EXIT_FAILURE;
}
