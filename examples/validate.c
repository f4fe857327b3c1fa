/* validate: the paper's validation — a two-leg probe on the air-floating platform pulled out
 * of a gypsum wall — simulated for each recorded test of a recording set and compared with
 * it. Every step is a library call: ad_recording_set_read, ad_rig_def_from_recording, ad_rig_validate,
 * ad_rig_validation_write; --make-recordings writes a synthetic sample set with
 * ad_rig_record_synthetic.
 *
 *   validate --recordings DIR [--scale test|demo|paper] [--out DIR] [--threads N]
 *            [--materials FILE] [--material NAME]
 *   validate --make-recordings DIR [--scale ...] [--depths-mm 10,20,30,40] [--seed S]
 *
 * Prints `critical_N[depth=10mm]: STABLE FAILED`, `recorded_N[depth=10mm]: X`,
 * `error_pct[depth=10mm]: E` per test, then `inside: K of N` and `max_error_pct: E`. */
#include <anchordem/anchordem.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#define CHECK(call)                                                                          \
    do {                                                                                     \
        ad_status st_ = (call);                                                              \
        if (st_ != AD_OK) {                                                                  \
            fprintf(stderr, "validate: %s: %s\n  %s\n", #call, ad_status_name(st_),          \
                    ad_last_error());                                                        \
            return 1;                                                                        \
        }                                                                                    \
    } while (0)

#define MAX_TESTS 32

static int make_dir(const char *d)
{
    if (mkdir(d, 0777) != 0 && errno != EEXIST) {
        fprintf(stderr, "validate: cannot create '%s': %s\n", d, strerror(errno));
        return 1;
    }
    return 0;
}

static void usage(void)
{
    fprintf(stderr, "usage: validate --recordings DIR [--scale test|demo|paper] [--out DIR] [--threads N]\n"
                    "                [--materials FILE] [--material NAME]\n"
                    "       validate --make-recordings DIR [--scale ...] [--depths-mm 10,20,30,40] [--seed S]\n");
}

int main(int argc, char **argv)
{
    const char *recordings = NULL, *make = NULL, *out = "validation_out", *scale_name = "demo";
    const char *materials = "data/materials.txt", *material = "gypsum", *depths_arg = "10,20,30,40";
    int threads = 0;
    unsigned long seed = 2;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "--recordings") && v)
            recordings = argv[++i];
        else if (!strcmp(a, "--make-recordings") && v)
            make = argv[++i];
        else if (!strcmp(a, "--scale") && v)
            scale_name = argv[++i];
        else if (!strcmp(a, "--out") && v)
            out = argv[++i];
        else if (!strcmp(a, "--threads") && v)
            threads = atoi(argv[++i]);
        else if (!strcmp(a, "--materials") && v)
            materials = argv[++i];
        else if (!strcmp(a, "--material") && v)
            material = argv[++i];
        else if (!strcmp(a, "--depths-mm") && v)
            depths_arg = argv[++i];
        else if (!strcmp(a, "--seed") && v)
            seed = strtoul(argv[++i], NULL, 10);
        else {
            usage();
            return strcmp(a, "--help") == 0 ? 0 : 2;
        }
    }
    if (!recordings == !make) {
        usage();
        return 2;
    }
    ad_scale scale;
    CHECK(ad_scale_parse(scale_name, &scale));
    ad_material_record soil_rec;
    CHECK(ad_materials_load(materials, material, &soil_rec));
    const ad_material_record *soil = &soil_rec;

    if (make) {
        /* the "laboratory": another cast of the wall (packing seed), anchors on drill
           connections half as stiff as the model's (the paper's anchor deformation), a sensor
           with noise; labelled synthetic in every file */
        if (make_dir(make))
            return 1;
        char buf[256];
        snprintf(buf, sizeof buf, "%s", depths_arg);
        for (char *tok = strtok(buf, ","); tok; tok = strtok(NULL, ",")) {
            const double depth_mm = atof(tok);
            ad_rig_def lab;
            CHECK(ad_rig_def_init(&lab, scale, soil, 1e-3 * depth_mm));
            lab.threads = threads;
            lab.bed.seed = seed;
            /* flexible drill connections: the builder's compliant defaults (2e5 N/m, 50 N m/rad,
               damped) in place of the model's rigid mounts */
            const ad_probe_def flex = ad_probe_def_default();
            lab.probe.anchor_joint_stiffness_N_m = flex.anchor_joint_stiffness_N_m;
            lab.probe.anchor_joint_damping_N_s_m = flex.anchor_joint_damping_N_s_m;
            lab.probe.anchor_joint_rot_stiffness_Nm_rad = flex.anchor_joint_rot_stiffness_Nm_rad;
            lab.probe.anchor_joint_rot_damping_Nm_s_rad = flex.anchor_joint_rot_damping_Nm_s_rad;
            ad_sensor_def sn = ad_sensor_def_default();
            sn.seed = seed * 1000 + (unsigned long)depth_mm;
            char note[256];
            snprintf(note, sizeof note, "made by: validate --make-recordings DIR --scale %s --seed %lu; "
                     "lab = the model with packing seed %lu and flexible drill connections (2e5 N/m, 50 N m/rad)", scale_name,
                     seed, seed);
            ad_recording *r;
            fprintf(stderr, "validate: recording depth %g mm ...\n", depth_mm);
            CHECK(ad_rig_record_synthetic(&lab, &sn, note, &r));
            char path[1024];
            snprintf(path, sizeof path, "%s/depth_%02.0fmm.csv", make, depth_mm);
            CHECK(ad_recording_write(r, path));
            ad_recording_destroy(r);
            printf("wrote: %s\n", path);
        }
        return 0;
    }

    ad_read_error re;
    ad_recording_set *set;
    CHECK(ad_recording_set_read(recordings, &set, &re));
    const int n = (int)ad_recording_set_count(set);
    if (n > MAX_TESTS) {
        fprintf(stderr, "validate: %d recordings; at most %d\n", n, MAX_TESTS);
        return 2;
    }
    if (make_dir(out))
        return 1;
    static ad_rig_validation v[MAX_TESTS];
    char tags[MAX_TESTS][32];
    const char *tagp[MAX_TESTS];
    for (int i = 0; i < n; i++) {
        const ad_recording *r = ad_recording_set_get(set, (size_t)i);
        ad_rig_def d;
        CHECK(ad_rig_def_from_recording(&d, scale, soil, r));
        d.threads = threads;
        const double depth = d.probe.anchor_depth_m;
        snprintf(tags[i], sizeof tags[i], "test%02d_depth_%.0fmm", i + 1, 1e3 * depth);
        tagp[i] = tags[i];
        fprintf(stderr, "validate: %s (depth %.0f mm) ...\n", ad_recording_set_name(set, (size_t)i), 1e3 * depth);
        CHECK(ad_rig_validate(&d, r, ad_recording_set_name(set, (size_t)i), out, tags[i], &v[i]));
    }
    CHECK(ad_rig_validation_write(v, tagp, n, scale_name, out));
    double maxerr = 0;
    int inside = 0;
    for (int i = 0; i < n; i++) {
        const double mm = 1e3 * v[i].depth_m;
        printf("critical_N[depth=%.0fmm]: %g %g\n", mm, v[i].bracket.stable_N, v[i].bracket.failed_N);
        printf("recorded_N[depth=%.0fmm]: %.3f\n", mm, v[i].recorded_N);
        printf("error_pct[depth=%.0fmm]: %.2f\n", mm, v[i].error_pct);
        maxerr = fmax(maxerr, fabs(v[i].error_pct));
        inside += v[i].inside;
    }
    printf("report: %s/validation.md\n", out);
    printf("inside: %d of %d\n", inside, n);
    printf("max_error_pct: %.2f\n", maxerr);
    ad_recording_set_destroy(set);
    return 0;
}
