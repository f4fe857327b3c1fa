/* bed_bench: the shared peer benchmark (../shared/bench-peers/README.md) — a settled bed of
 * Hertz–Mindlin spheres, 1000 warm-up steps, 2000 timed steps — run with libanchordem.
 * Usage: bed_bench --bed FILE [--threads T] [--warm N] [--steps N] [--skin M] [--order morton|file]
 * Prints "code N steps seconds us_per_particle_step", then key: value lines, the last the
 * state hash after the run (ad_bed_state_hash), so that two builds can be compared bit for
 * bit. --skin overrides the benchmark's 1 mm Verlet skin (results do not depend on it);
 * --order file adds the spheres in the file's order instead of the spatial one (the peers
 * sort their atoms spatially when a run is set up). */
#include "bench_bed_io.h"

int main(int argc, char **argv)
{
    const char *bed_path = NULL;
    int threads = 1;
    long warm = 1000, steps = 2000, n = 0;
    double skin = 0.001;
    int order = BENCH_ORDER_MORTON;
    for (int k = 1; k < argc; k++) {
        if (!strcmp(argv[k], "--bed") && k + 1 < argc)
            bed_path = argv[++k];
        else if (!strcmp(argv[k], "--threads") && k + 1 < argc)
            threads = atoi(argv[++k]);
        else if (!strcmp(argv[k], "--warm") && k + 1 < argc)
            warm = atol(argv[++k]);
        else if (!strcmp(argv[k], "--steps") && k + 1 < argc)
            steps = atol(argv[++k]);
        else if (!strcmp(argv[k], "--skin") && k + 1 < argc)
            skin = atof(argv[++k]);
        else if (!strcmp(argv[k], "--order") && k + 1 < argc)
            order = !strcmp(argv[++k], "file") ? BENCH_ORDER_FILE : BENCH_ORDER_MORTON;
        else {
            fprintf(stderr, "usage: bed_bench --bed FILE [--threads T] [--warm N] [--steps N] [--skin M] "
                            "[--order morton|file]\n");
            return !strcmp(argv[k], "--help") ? 0 : 2;
        }
    }
    if (!bed_path) {
        fprintf(stderr, "bed_bench: --bed FILE is required\n");
        return 2;
    }
    ad_bed *bed = bench_load_bed_order(bed_path, threads, skin, order, &n);
    if (!bed)
        return 1;
    double t0 = bench_now();
    if (ad_bed_step(bed, warm) != AD_OK)
        goto fail;
    double t1 = bench_now(), c1 = bench_cpu_now();
    if (ad_bed_step(bed, steps) != AD_OK)
        goto fail;
    double t2 = bench_now(), c2 = bench_cpu_now();
    ad_bed_stats s;
    ad_bed_stats_get(bed, &s);
    double secs = t2 - t1, us = secs / ((double)n * (double)steps) * 1e6;
    printf("# code N steps seconds us_per_particle_step\n");
    printf("libanchordem-j%d %ld %ld %.4f %.4f\n", threads, n, steps, secs, us);
    printf("us_per_particle_step: %.4f\n", us);
    printf("cpu_us_per_particle_step: %.4f\n", (c2 - c1) / ((double)n * (double)steps) * 1e6);
    printf("warmup_seconds: %.4f\n", t1 - t0);
    printf("mean_contacts_per_particle: %.4f\n", s.coordination);
    printf("list_pairs_per_particle: %.4f\n", (double)s.list_pairs / (double)n);
    printf("rebuilds: %ld\n", s.rebuilds);
    uint64_t hash = 0;
    ad_bed_state_hash(bed, &hash);
    printf("state_hash: %016llx\n", (unsigned long long)hash);
    ad_bed_destroy(bed);
    return 0;
fail:
    fprintf(stderr, "bed_bench: step failed: %s\n", ad_bed_errmsg(bed));
    ad_bed_destroy(bed);
    return 1;
}
