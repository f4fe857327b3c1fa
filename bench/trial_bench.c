/* trial_bench: the cost of one trial of the anchoring study at a scale — the bed and probe
 * prepared as the study prepares them (ad_anchoring_study_def_init, ad_anchoring_prepare),
 * then one step-load trial of the study's template run for a fixed simulated time (the
 * stability rule held off, so that the trial runs to its limit), and the cost of one second
 * of simulated time projected from it (docs/cluster.md §5).
 * Usage: trial_bench [--scale test|demo|paper] [--materials FILE] [--material NAME]
 *                    [--sim-time S] [--load-N F] [--threads T]
 * Prints `key: value` lines: particles, bonds, time_step_s, prepare_wall_s, trial_sim_s,
 * trial_wall_s, trial_cpu_s, us_per_particle_step, one_second_wall_s, one_second_cpu_s. */
#include <anchordem/anchordem.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static double now(clockid_t c)
{
    struct timespec t;
    clock_gettime(c, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int fail(const char *what)
{
    fprintf(stderr, "trial_bench: %s: %s\n", what, ad_last_error());
    return 1;
}

int main(int argc, char **argv)
{
    const char *scale_name = "demo", *materials = "data/materials.txt", *material = "regolith";
    double sim_time = 0.02, load_N = 10.0;
    int threads = 0;
    for (int k = 1; k < argc; k++) {
        const char *a = argv[k], *v = k + 1 < argc ? argv[k + 1] : NULL;
        if (!strcmp(a, "--scale") && v)
            scale_name = argv[++k];
        else if (!strcmp(a, "--materials") && v)
            materials = argv[++k];
        else if (!strcmp(a, "--material") && v)
            material = argv[++k];
        else if (!strcmp(a, "--sim-time") && v)
            sim_time = atof(argv[++k]);
        else if (!strcmp(a, "--load-N") && v)
            load_N = atof(argv[++k]);
        else if (!strcmp(a, "--threads") && v)
            threads = atoi(argv[++k]);
        else {
            fprintf(stderr, "usage: trial_bench [--scale test|demo|paper] [--materials FILE] [--material NAME]\n"
                            "                   [--sim-time S] [--load-N F] [--threads T]\n");
            return !strcmp(a, "--help") ? 0 : 2;
        }
    }
    if (!(sim_time > 0 && sim_time <= 10)) {
        fprintf(stderr, "trial_bench: --sim-time %g; must be in (0, 10] s\n", sim_time);
        return 2;
    }
    if (!(load_N >= 0 && load_N <= 1e5)) {
        fprintf(stderr, "trial_bench: --load-N %g; must be in [0, 1e5] N\n", load_N);
        return 2;
    }
    ad_scale scale;
    ad_material_record soil;
    if (ad_scale_parse(scale_name, &scale) != AD_OK)
        return fail("--scale");
    if (ad_materials_load(materials, material, &soil) != AD_OK)
        return fail("--materials");
    ad_anchoring_study_def def;
    if (ad_anchoring_study_def_init(&def, scale, &soil) != AD_OK)
        return fail("study");
    def.threads = threads;
    ad_bed *bed = NULL;
    ad_probe *probe = NULL;
    ad_insert_report ins;
    const double w0 = now(CLOCK_MONOTONIC);
    if (ad_anchoring_prepare(&def, &bed, &probe, &ins) != AD_OK)
        return fail("prepare");
    const double prepare_wall = now(CLOCK_MONOTONIC) - w0;
    /* the study's trial template: a step load at (h 0°, v 60°), the paper's Figs 10–14 */
    ad_scenario_def sd = def.critical.trial;
    sd.load.profile = AD_LOAD_STEP;
    sd.load.magnitude_N = load_N;
    sd.load.horizontal_deg = 0.0;
    sd.load.vertical_deg = 60.0;
    sd.record_trace = 0;
    sd.stop.max_time_s = sim_time;
    sd.stop.stable_after_s = 10.0 * sim_time; /* never stable before the limit */
    ad_scenario_result r;
    const double w1 = now(CLOCK_MONOTONIC), c1 = now(CLOCK_PROCESS_CPUTIME_ID);
    if (ad_scenario_run(&sd, bed, probe, &r) != AD_OK)
        return fail("trial");
    const double wall = now(CLOCK_MONOTONIC) - w1, cpu = now(CLOCK_PROCESS_CPUTIME_ID) - c1;
    const double dt = ad_bed_time_step(bed), n = (double)ad_bed_count(bed);
    const double steps = r.end_time_s / dt;
    printf("scale: %s\n", scale_name);
    printf("particles: %.0f\n", n);
    ad_bond_counts bc;
    if (ad_bed_bond_counts(bed, &bc) != AD_OK)
        return fail("bond counts");
    printf("bonds: %zu\n", bc.intact);
    printf("time_step_s: %.6g\n", dt);
    printf("prepare_wall_s: %.1f\n", prepare_wall);
    printf("trial_outcome: %s\n", ad_outcome_name(r.outcome));
    printf("trial_sim_s: %.6g\n", r.end_time_s);
    printf("trial_wall_s: %.2f\n", wall);
    printf("trial_cpu_s: %.2f\n", cpu);
    printf("us_per_particle_step: %.4g\n", 1e6 * wall / (steps * n));
    printf("one_second_wall_s: %.0f\n", wall / r.end_time_s);
    printf("one_second_cpu_s: %.0f\n", cpu / r.end_time_s);
    ad_probe_destroy(probe);
    ad_bed_destroy(bed);
    return 0;
}
