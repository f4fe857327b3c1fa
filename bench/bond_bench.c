/* bond_bench: the cost of bonds — the shared settled bed (bench_bed_io.h) stepped bare and
 * with every touching pair bonded (2000 timed steps each, same run), and the ratio. The
 * timed steps alternate between the two beds in ten segments, so that a change of load on
 * a shared machine falls on both alike; the CPU-time ratio is printed too (on one thread
 * the fairer clock under load).
 * Usage: bond_bench --bed FILE [--threads T] [--steps N]
 * The last lines are the state hashes of both beds after the run (bit-for-bit comparisons). */
#include "bench_bed_io.h"

/* Steps bed; adds the wall-clock and CPU seconds taken to *wall and *cpu. */
static void timed(ad_bed *bed, long steps, double *wall, double *cpu)
{
    double t0 = bench_now(), c0 = bench_cpu_now();
    if (ad_bed_step(bed, steps) != AD_OK) {
        fprintf(stderr, "bond_bench: step failed: %s\n", ad_bed_errmsg(bed));
        exit(1);
    }
    *wall += bench_now() - t0;
    *cpu += bench_cpu_now() - c0;
}

int main(int argc, char **argv)
{
    const char *bed_path = NULL;
    int threads = 1;
    long steps = 2000, n = 0;
    for (int k = 1; k < argc; k++) {
        if (!strcmp(argv[k], "--bed") && k + 1 < argc)
            bed_path = argv[++k];
        else if (!strcmp(argv[k], "--threads") && k + 1 < argc)
            threads = atoi(argv[++k]);
        else if (!strcmp(argv[k], "--steps") && k + 1 < argc)
            steps = atol(argv[++k]);
        else {
            fprintf(stderr, "usage: bond_bench --bed FILE [--threads T] [--steps N]\n");
            return !strcmp(argv[k], "--help") ? 0 : 2;
        }
    }
    if (!bed_path) {
        fprintf(stderr, "bond_bench: --bed FILE is required\n");
        return 2;
    }
    ad_bed *bare = bench_load_bed(bed_path, threads, 0.001, &n), *bonded = NULL;
    if (!bare)
        return 1;
    double w0 = 0, c0 = 0;
    timed(bare, 1000, &w0, &c0); /* warm-up: the settled state the peers time */
    if (ad_bed_clone(bare, &bonded) != AD_OK)
        return 1;
    /* weak-soil bonds stiff enough to matter, strong enough not to break (physics.md §8) */
    ad_bond_model_def d = ad_bond_model_def_default();
    d.normal_stiffness_N_m3 = 1e9;
    d.shear_stiffness_N_m3 = 4e8;
    d.critical_normal_stress_Pa = d.critical_shear_stress_Pa = 1e9;
    d.contact_radius_ratio = 1.0002;
    ad_bond_model *m = NULL;
    ad_bond_report rep;
    if (ad_bond_model_create(&d, &m) != AD_OK || ad_bed_form_bonds(bonded, m, &rep) != AD_OK) {
        fprintf(stderr, "bond_bench: %s\n", ad_last_error());
        return 1;
    }
    timed(bonded, 200, &w0, &c0);
    timed(bare, 200, &w0, &c0);
    double tb = 0, tk = 0, cb = 0, ck = 0;
    enum { SEGMENTS = 10 };
    for (int s = 0; s < SEGMENTS; s++) {
        const long m = steps * (s + 1) / SEGMENTS - steps * s / SEGMENTS;
        timed(bare, m, &tb, &cb);
        timed(bonded, m, &tk, &ck);
    }
    double us_b = tb / ((double)n * steps) * 1e6, us_k = tk / ((double)n * steps) * 1e6;
    printf("# code N steps seconds us_per_particle_step\n");
    printf("libanchordem-bare-j%d %ld %ld %.4f %.4f\n", threads, n, steps, tb, us_b);
    printf("libanchordem-bonded-j%d %ld %ld %.4f %.4f\n", threads, n, steps, tk, us_k);
    printf("bonds_per_particle: %.3f\n", rep.bonds_per_particle);
    printf("cpu_bonded_over_bare: %.3f\n", ck / cb);
    printf("bonded_over_bare: %.3f\n", tk / tb);
    uint64_t hb = 0, hk = 0;
    ad_bed_state_hash(bare, &hb);
    ad_bed_state_hash(bonded, &hk);
    printf("state_hash_bare: %016llx\nstate_hash_bonded: %016llx\n", (unsigned long long)hb,
           (unsigned long long)hk);
    ad_bond_model_destroy(m);
    ad_bed_destroy(bare);
    ad_bed_destroy(bonded);
    return 0;
}
