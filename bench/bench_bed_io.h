/* Shared by the benchmarks: load a settled bed of the peer benchmark
 * (../shared/bench-peers/README.md, a LAMMPS data file) into a new ad_bed with the
 * benchmark's physics (E = 5e6 Pa, ν = 0.3, ρ = 2500, e = 0.5, μ = 0.5, open-top box,
 * g = 9.81, Δt = 1e-5 s, skin 1 mm), the spheres added in spatial (Morton) order unless the
 * file's order is asked for. */
#ifndef AD_BENCH_BED_IO_H
#define AD_BENCH_BED_IO_H

#include <anchordem/anchordem.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "common/morton.h" /* the library's own Morton code (ad_bed_sort_spatial) */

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

/* One sphere of the file. */
typedef struct bench_sphere {
    double x, y, z, r;
    uint64_t key;
    long line;
} bench_sphere;

static int bench_cmp_sphere(const void *a, const void *b)
{
    const bench_sphere *p = a, *q = b;
    if (p->key != q->key)
        return p->key < q->key ? -1 : 1;
    return (p->line > q->line) - (p->line < q->line);
}

/* Load orders: the file's, or along the Morton curve of the library's own re-sort (cells of
 * one smallest diameter), as LIGGGHTS and LAMMPS sort their atoms spatially when a run is
 * set up (atom_modify sort, on by default). */
enum { BENCH_ORDER_FILE = 0, BENCH_ORDER_MORTON = 1 };

/* Returns the bed (NULL on failure, with a message on stderr); *n_out = particle count.
 * skin_m: the Verlet skin (the benchmark's is 1 mm); order: BENCH_ORDER_*. */
static ad_bed *bench_load_bed_order(const char *path, int threads, double skin_m, int order, long *n_out)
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
    long got = 0, ns = 0;
    bench_sphere *sp = NULL;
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
    sp = malloc((size_t)natoms * sizeof *sp);
    if (!sp)
        goto fail;
    while (fgets(line, sizeof line, f)) {
        long id, type;
        double dia, rho, x, y, z;
        if (sscanf(line, "%ld %ld %lf %lf %lf %lf %lf", &id, &type, &dia, &rho, &x, &y, &z) != 7)
            continue;
        if (ns == natoms) {
            ns++;
            break;
        }
        sp[ns] = (bench_sphere){x, y, z, 0.5 * dia, 0, ns};
        ns++;
    }
    if (ns != natoms)
        goto fail;
    if (order == BENCH_ORDER_MORTON && ns > 1) {
        double lo[3] = {sp[0].x, sp[0].y, sp[0].z}, rmin = sp[0].r;
        for (long q = 1; q < ns; q++) {
            lo[0] = sp[q].x < lo[0] ? sp[q].x : lo[0];
            lo[1] = sp[q].y < lo[1] ? sp[q].y : lo[1];
            lo[2] = sp[q].z < lo[2] ? sp[q].z : lo[2];
            rmin = sp[q].r < rmin ? sp[q].r : rmin;
        }
        const double inv = 1.0 / (2.0 * rmin);
        for (long q = 0; q < ns; q++)
            sp[q].key = ad_morton_spread3((uint64_t)((sp[q].x - lo[0]) * inv)) |
                        ad_morton_spread3((uint64_t)((sp[q].y - lo[1]) * inv)) << 1 |
                        ad_morton_spread3((uint64_t)((sp[q].z - lo[2]) * inv)) << 2;
        qsort(sp, (size_t)ns, sizeof *sp, bench_cmp_sphere);
    }
    for (long q = 0; q < ns; q++) {
        ad_particle_def p = ad_particle_def_default();
        p.position_m = (ad_vec3){sp[q].x, sp[q].y, sp[q].z};
        p.radius_m = sp[q].r;
        p.material = m;
        if (ad_bed_add_particle(bed, &p, NULL) != AD_OK)
            goto fail;
        got++;
    }
    if (got != natoms || ad_bed_set_time_step(bed, 1e-5) != AD_OK)
        goto fail;
    free(sp);
    fclose(f);
    *n_out = got;
    return bed;
fail:
    fprintf(stderr, "bench: %s: could not load (%ld of %ld atoms): %s\n", path, got, natoms, ad_last_error());
    free(sp);
    fclose(f);
    ad_bed_destroy(bed);
    return NULL;
}

/* The benchmark's load: spatial order. */
static inline ad_bed *bench_load_bed(const char *path, int threads, double skin_m, long *n_out)
{
    return bench_load_bed_order(path, threads, skin_m, BENCH_ORDER_MORTON, n_out);
}

#endif
