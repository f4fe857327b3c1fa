/* stable_region: the paper's main study — the critical anchoring force of a three-leg probe
 * for the directions of its Table 4, the stable anchoring region, the histories of
 * (horizontal 0°, vertical 60°), and report.md with the paper's findings checked one by one.
 * Every step is a library call: ad_anchoring_study_def_init, ad_anchoring_prepare,
 * ad_stable_region_run, ad_stable_region_report.
 *
 *   stable_region [--scale test|demo|paper] [--out DIR] [--threads N]
 *                 [--materials FILE] [--material NAME]
 *
 * Prints `critical_N[h=H,v=V]: STABLE FAILED` per direction and
 * `findings_reproduced: K of M`; progress (percent, simulated time, ETA) on stderr. */
#include <anchordem/anchordem.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#define CHECK(call)                                                                                 \
    do {                                                                                            \
        ad_status st_ = (call);                                                                     \
        if (st_ != AD_OK) {                                                                         \
            fprintf(stderr, "\nstable_region: %s: %s\n  %s\n", #call, ad_status_name(st_),          \
                    ad_last_error());                                                               \
            return 1;                                                                               \
        }                                                                                           \
    } while (0)

static struct timespec t_start;

static double elapsed(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)(t.tv_sec - t_start.tv_sec) + 1e-9 * (double)(t.tv_nsec - t_start.tv_nsec);
}

/* The progress line: phase share of the whole run, simulated time so far, ETA. */
typedef struct phase {
    double lo, hi;
} phase;

static int progress(double f, const char *what, void *user)
{
    const phase *p = user;
    const double g = p->lo + (p->hi - p->lo) * f;
    const double t = elapsed();
    if (g > 0.02)
        fprintf(stderr, "\r%5.1f %%  %-44s elapsed %5.0f s  ETA %5.0f s ", 100 * g, what, t,
                t * (1 - g) / g);
    else
        fprintf(stderr, "\r%5.1f %%  %-44s elapsed %5.0f s  ETA   ... ", 100 * g, what, t);
    fflush(stderr);
    return 0;
}

int main(int argc, char **argv)
{
    const char *scale_name = "demo", *out = "stable_region_out", *materials = "data/materials.txt";
    const char *material = "regolith";
    int threads = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "--scale") && v)
            scale_name = argv[++i];
        else if (!strcmp(a, "--out") && v)
            out = argv[++i];
        else if (!strcmp(a, "--threads") && v)
            threads = atoi(argv[++i]);
        else if (!strcmp(a, "--materials") && v)
            materials = argv[++i];
        else if (!strcmp(a, "--material") && v)
            material = argv[++i];
        else {
            fprintf(stderr, "usage: stable_region [--scale test|demo|paper] [--out DIR] [--threads N]\n"
                            "                     [--materials FILE] [--material NAME]\n");
            return 2;
        }
    }
    clock_gettime(CLOCK_MONOTONIC, &t_start);
    ad_scale scale;
    CHECK(ad_scale_parse(scale_name, &scale));
    if (mkdir(out, 0777) != 0 && errno != EEXIST) {
        fprintf(stderr, "stable_region: cannot create --out '%s': %s\n", out, strerror(errno));
        return 1;
    }
    ad_material_record recs[16];
    int n_rec;
    CHECK(ad_materials_read(materials, recs, 16, &n_rec));
    const ad_material_record *soil = ad_materials_find(recs, n_rec, material);
    if (!soil) {
        fprintf(stderr, "stable_region: --material '%s' is not in '%s'\n", material, materials);
        return 1;
    }
    ad_anchoring_study_def def;
    CHECK(ad_anchoring_study_def_init(&def, scale, soil));
    def.threads = threads;
    phase prep = {0.0, 0.1};
    def.bed.progress = progress;
    def.bed.user = &prep;
    ad_bed *bed;
    ad_probe *probe;
    ad_insert_report ins;
    CHECK(ad_anchoring_prepare(&def, &bed, &probe, &ins));
    fprintf(stderr, "\rprepared: %zu particles (%zu fine, %zu coarse, %zu carved), %zu bonds, surface "
                    "z %.4f m, footpads carry %.3g N, anchors %.3g N          \n",
            ins.particles, ins.fine_particles, ins.coarse_particles, ins.removed, ins.bonds,
            ins.surface_z_m, ins.footpad_force_N.z, ins.anchor_force_N.z);
    phase sweep = {0.1, 0.9};
    ad_stable_region region;
    CHECK(ad_stable_region_run(&def, bed, probe, progress, &sweep, &region));
    phase rep_phase = {0.9, 1.0};
    progress(0.0, "histories and report", &rep_phase);
    ad_study_report rep;
    CHECK(ad_stable_region_report(&def, &region, bed, probe, out, &rep));
    fprintf(stderr, "\rdone in %.0f s%60s\n", elapsed(), "");
    printf("scale: %s\nparticles: %zu\n", ad_scale_name(scale), ins.particles);
    for (int i = 0; i < region.n; i++) {
        const ad_region_point *p = &region.point[i];
        printf("critical_N[h=%g,v=%g]: %g %g\n", p->horizontal_deg, p->vertical_deg,
               p->critical.bracket.stable_N, p->critical.bracket.failed_N);
    }
    for (int i = 0; i < region.n; i++)
        if (region.has_closure)
            printf("closure_N[h=%g,v=%g]: %.1f\n", region.point[i].horizontal_deg,
                   region.point[i].vertical_deg, region.point[i].closure_N);
    for (int i = 0; i < rep.n_findings; i++)
        printf("finding: %s: %s\n", rep.finding[i].reproduced ? "yes" : "no", rep.finding[i].name);
    printf("findings_reproduced: %d of %d\nreport: %s/report.md\nwall_time_s: %.0f\n", rep.reproduced,
           rep.n_findings, out, elapsed());
    ad_stable_region_free(&region);
    ad_probe_destroy(probe);
    ad_bed_destroy(bed);
    return 0;
}
