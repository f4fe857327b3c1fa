/* Shared by the benchmarks: load a settled bed of the peer benchmark
 * (../shared/bench-peers/README.md, a LAMMPS data file) into a new ad_bed with the
 * benchmark's physics (E = 5e6 Pa, ν = 0.3, ρ = 2500, e = 0.5, μ = 0.5, open-top box,
 * g = 9.81, Δt = 1e-5 s, skin 1 mm). */
#ifndef AD_BENCH_BED_IO_H
#define AD_BENCH_BED_IO_H

#include <anchordem/anchordem.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static double bench_now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* CPU time of the whole process (all threads), s: on a loaded machine a fairer clock than
 * the wall for comparing two builds on one thread. */
static inline double bench_cpu_now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* Returns the bed (NULL on failure, with a message on stderr); *n_out = particle count.
 * skin_m: the Verlet skin (the benchmark's is 1 mm). */
static ad_bed *bench_load_bed(const char *path, int threads, double skin_m, long *n_out)
{
    FILE *f = fopen(path, "r");
    if (!f) {
        fprintf(stderr, "bench: cannot open %s\n", path);
        return NULL;
    }
    /* header with "N atoms" and box lines, then "Atoms" and "id type diameter density x y z" */
    char line[512];
    long natoms = -1;
    double L = 0, H = 0, lo, hi;
    while (fgets(line, sizeof line, f)) {
        if (strstr(line, " atoms"))
            natoms = atol(line);
        else if (strstr(line, "xlo xhi") && sscanf(line, "%lf %lf", &lo, &hi) == 2)
            L = hi - lo;
        else if (strstr(line, "zlo zhi") && sscanf(line, "%lf %lf", &lo, &hi) == 2)
            H = hi - lo;
        else if (!strncmp(line, "Atoms", 5))
            break;
    }
    ad_bed_def def = ad_bed_def_default();
    def.skin_m = skin_m;
    def.threads = threads;
    ad_bed *bed = NULL;
    ad_material_def mat = {.shear_modulus_Pa = 5e6 / 2.6, .poisson_ratio = 0.3, .density_kg_m3 = 2500};
    ad_contact_def c = ad_contact_def_default();
    ad_wall_def box = ad_wall_def_default();
    int m = 0;
    long got = 0;
    if (natoms <= 0 || L <= 0 || ad_bed_create(&def, &bed) != AD_OK || ad_bed_add_material(bed, &mat, &m) != AD_OK ||
        ad_bed_set_contact(bed, m, m, &c) != AD_OK)
        goto fail;
    box.type = AD_WALL_BOX;
    box.material = m;
    box.lo_m = (ad_vec3){0, 0, 0};
    box.hi_m = (ad_vec3){L, L, H > 0 ? H : 1.0};
    box.faces_mask = 0x1f; /* floor and four sides, open top */
    if (ad_bed_add_wall(bed, &box, NULL) != AD_OK)
        goto fail;
    while (fgets(line, sizeof line, f)) {
        long id, type;
        double dia, rho, x, y, z;
        if (sscanf(line, "%ld %ld %lf %lf %lf %lf %lf", &id, &type, &dia, &rho, &x, &y, &z) != 7)
            continue;
        ad_particle_def p = ad_particle_def_default();
        p.position_m = (ad_vec3){x, y, z};
        p.radius_m = 0.5 * dia;
        p.material = m;
        if (ad_bed_add_particle(bed, &p, NULL) != AD_OK)
            goto fail;
        got++;
    }
    if (got != natoms || ad_bed_set_time_step(bed, 1e-5) != AD_OK)
        goto fail;
    fclose(f);
    *n_out = got;
    return bed;
fail:
    fprintf(stderr, "bench: %s: could not load (%ld of %ld atoms): %s\n", path, got, natoms, ad_last_error());
    fclose(f);
    ad_bed_destroy(bed);
    return NULL;
}

#endif
