/* calibrate: calibrate a material's bond parameters with the uniaxial compression test
 * (φ50 × 100 mm specimen at the chosen scale), as the paper does (its Table 3 in spirit).
 * Every step is a library call: ad_ucs_calibrate_strength (GSL Brent on σ_c = τ_c), then
 * ad_ucs_run over three packing seeds, then the materials file.
 *
 *   calibrate --test compression --material regolith|gypsum [--scale test|demo|paper]
 *             [--out DIR] [--seeds N] [--target-Pa X] [--threads T]
 *
 *   calibrate --test repose --material regolith|gypsum [--target-deg 40.02]
 *             [--scale test|demo|large|paper] [--out DIR] [--seeds N] [--threads T]
 *   calibrate --all [--scale …] [--out DIR]     both tests, both materials, one file
 *   calibrate --test gravity --material M [--scale …] [--seeds N]   the angle at g and g/10
 *
 * Compression. Fixed (not fitted): particle G, ν, ρ; contact e, μ_s, μ_r (the material's
 * record in DIR/materials.txt if it has one — the repose calibration's — else the defaults);
 * bond S_n, S_t (their ratio 2.5), disk scale λ = 1, contact-radius ratio, bond damping; the
 * radius distribution. Fitted: the critical stresses σ_c = τ_c to the target UCS. --all runs
 * the repose test first, so that the bonds are fitted with the fitted contact.
 * Repose (fixed funnel): ad_repose_calibrate (GSL Brent on the rolling friction, angle
 * averaged over the seeds), then the heap of the first seed as a side-view PNG with the
 * fitted flank lines and as VTK. Fixed: e, μ_s (domain reference), the particle–steel and
 * plate contacts, the heap grains' reduced stiffness (G 1e6 Pa; the angle barely depends on
 * it, see docs/calibration.md). Fitted: μ_r to the target angle. The materials file
 * OUT/materials.txt is read if present and the material's record updated (others kept).
 *
 * --journal-dir DIR keeps journals of the calibrations' finished runs there
 * (DIR/MATERIAL_SCALE_compression.journal, …_repose.journal): killed and started again with
 * the same arguments, a calibration skips every journaled run and ends as an uninterrupted
 * one (docs/study.md, "Resuming").
 *
 * Built with `make MPI=1` and started with `mpirun -np R`, the compression test's seeds are
 * spread over the ranks (seed s on rank (s − 1) mod R): rank 0 fits σ_c (a sequential Brent
 * search) and sends the result, every rank runs its seeds, the seeds' figures go to every
 * rank, and rank 0 writes the outputs; the figures equal the serial run's (docs/cluster.md).
 * The repose and gravity tests run on rank 0. */
#include <anchordem/anchordem.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#ifdef AD_MPI
#include <mpi.h>
#endif

static int g_rank = 0, g_ranks = 1;

/* An error ends every rank (a rank alone would leave the others waiting). */
static int fail_exit(void)
{
#ifdef AD_MPI
    if (g_ranks > 1)
        MPI_Abort(MPI_COMM_WORLD, 1);
#endif
    return 1;
}

#define CHECK(call)                                                                                 \
    do {                                                                                            \
        ad_status st_ = (call);                                                                     \
        if (st_ != AD_OK) {                                                                         \
            fprintf(stderr, "calibrate: %s: %s\n  %s\n", #call, ad_status_name(st_), ad_last_error()); \
            return fail_exit();                                                                     \
        }                                                                                           \
    } while (0)

#define MAX_SEEDS 8

static void usage(void)
{
    fprintf(stderr, "usage: calibrate --test compression|repose|gravity --material regolith|gypsum [--scale test|demo|large|paper]\n"
                    "                 [--out DIR] [--seeds N] [--target-Pa X] [--target-deg X] [--threads T]\n"
                    "                 [--fit-restitution] (repose: fit e instead of the rolling friction)\n"
                    "                 [--journal-dir DIR] (journals of finished runs: a restart skips them)\n"
                    "       calibrate --all [--scale test|demo|paper] [--out DIR] [--seeds N] [--threads T]\n");
}

typedef struct options {
    const char *material, *scale, *out, *journal_dir;
    int seeds, threads;
    double target_Pa, target_deg;
    int fit_restitution;
} options;

#define MAX_RECORDS 16
/* The materials file OUT/materials.txt: read if present. */
static int load_records(const char *path, ad_material_record *recs, int *n)
{
    *n = 0;
    FILE *probe = fopen(path, "r");
    if (!probe)
        return 0;
    fclose(probe);
    CHECK(ad_materials_read(path, recs, MAX_RECORDS, n));
    return 0;
}

/* The record named name (added with the material's solid if absent). */
static ad_material_record *record_for(ad_material_record *recs, int *n, const char *name, const ad_material_def *solid)
{
    for (int k = 0; k < *n; k++)
        if (!strcmp(recs[k].name, name))
            return &recs[k];
    if (*n >= MAX_RECORDS)
        return NULL;
    ad_material_record *r = &recs[(*n)++];
    *r = ad_material_record_default();
    snprintf(r->name, sizeof r->name, "%s", name);
    r->material = *solid;
    return r;
}

/* Appends text to a record's note ("; " between the tests' notes; a test's old note goes). */
static void note_set(ad_material_record *r, const char *test_tag, const char *text)
{
    char kept[2 * AD_MATERIAL_NOTE_MAX + 8] = "";
    /* keep the parts of the old note that belong to another test */
    char old[AD_MATERIAL_NOTE_MAX];
    snprintf(old, sizeof old, "%s", r->note);
    /* parts are separated by ';' outside brackets (a part may hold "(…; …)") */
    int depth = 0;
    char *part = old;
    for (char *c = old;; c++) {
        depth += *c == '(' ? 1 : *c == ')' && depth > 0 ? -1 : 0;
        if (*c && (*c != ';' || depth > 0))
            continue;
        const int end = !*c;
        *c = '\0';
        while (*part == ' ')
            part++;
        if (*part && !strstr(part, test_tag)) {
            size_t l = strlen(kept);
            snprintf(kept + l, sizeof kept - l, "%s%s", l ? "; " : "", part);
        }
        if (end)
            break;
        part = c + 1;
    }
    size_t l = strlen(kept);
    snprintf(kept + l, sizeof kept - l, "%s%s", l ? "; " : "", text);
    if (strlen(kept) >= sizeof r->note)
        fprintf(stderr, "calibrate: the note of '%s' is cut to %zu characters (the file's limit)\n",
                r->name, sizeof r->note - 1);
    memcpy(r->note, kept, sizeof r->note - 1);
    r->note[sizeof r->note - 1] = '\0';
}

/* Per material: particle solid, bond stiffness (domain.md §3.2 seeds) and the target. */
static int material_setup(const char *name, ad_ucs_def *d, double *target, ad_material_record *rec)
{
    if (!strcmp(name, "regolith")) {
        /* virtual regolith: lunar-soil-like grains, reduced G; 100 kPa (the paper) */
        d->particle = (ad_material_def){.shear_modulus_Pa = 1e8, .poisson_ratio = 0.3, .density_kg_m3 = 2600};
        d->bond.normal_stiffness_N_m3 = 5e9;
        d->bond.shear_stiffness_N_m3 = 2e9;
        d->bond.critical_normal_stress_Pa = d->bond.critical_shear_stress_Pa = 1e5;
        *target = 1e5;
    } else if (!strcmp(name, "gypsum")) {
        /* 10 MPa porous cast gypsum (the paper's validation medium); E ≈ 3–5 GPa, bonds carry
         * the stiffness: S_n ≈ 1e12 N/m³ at 2 mm (domain.md §3.2) */
        d->particle = (ad_material_def){.shear_modulus_Pa = 1e9, .poisson_ratio = 0.25, .density_kg_m3 = 2300};
        d->bond.normal_stiffness_N_m3 = 1e12;
        d->bond.shear_stiffness_N_m3 = 4e11;
        d->bond.critical_normal_stress_Pa = d->bond.critical_shear_stress_Pa = 1e7;
        *target = 1e7;
    } else {
        return -1;
    }
    *rec = ad_material_record_default();
    snprintf(rec->name, sizeof rec->name, "%s", name);
    return 0;
}

static int scale_setup(const char *name, ad_ucs_def *d)
{
    if (!strcmp(name, "test")) { /* seconds: φ20 × 40 mm of 1.5–2 mm grains */
        d->diameter_m = 0.02;
        d->height_m = 0.04;
        d->radius = ad_radius_uniform(0.0015, 0.002);
    } else if (!strcmp(name, "demo")) { /* the paper's specimen of coarser 2.5–3 mm grains */
        d->diameter_m = 0.05;
        d->height_m = 0.10;
        d->radius = ad_radius_uniform(0.0025, 0.003);
    } else if (!strcmp(name, "paper")) { /* φ50 × 100 mm at the study's 2 mm fine radius */
        d->diameter_m = 0.05;
        d->height_m = 0.10;
        d->radius = ad_radius_constant(0.002);
    } else {
        return -1;
    }
    d->platen_speed_m_s = 0.5 * d->height_m * 0.5; /* ε̇ = 0.25 /s; quasi-static, see the output */
    return 0;
}

/* The compression test: fits σ_c = τ_c, runs the seeds, updates the record. Returns the
 * process status (0 ok, 3 missed the target). */
/* The journal of a calibration in --journal-dir (NULL without). */
static const char *journal_for(const options *o, const char *test, char *buf, size_t len)
{
    if (!o->journal_dir)
        return NULL;
    snprintf(buf, len, "%s/%s_%s_%s.journal", o->journal_dir, o->material, o->scale, test);
    return buf;
}

/* A seed's figures, as every rank needs them. */
enum { FIG_UCS, FIG_E50, FIG_INERTIAL, FIG_IMBALANCE, FIG_BONDS, FIG_PARTICLES, FIGS };

static int run_compression(const options *o, ad_material_record *recs, int *nrec)
{
    ad_ucs_def d = ad_ucs_def_default();
    d.threads = o->threads;
    ad_material_record rec;
    double target = o->target_Pa, mat_target = 0;
    material_setup(o->material, &d, &mat_target, &rec);
    scale_setup(o->scale, &d);
    /* the contact the study will use: the record's (particle–particle, and particle–steel
       for the platens), when the file has one */
    for (int k = 0; k < *nrec; k++)
        if (!strcmp(recs[k].name, o->material)) {
            d.contact = recs[k].contact;
            d.platen_contact = recs[k].contact_wall;
            if (g_rank == 0)
                fprintf(stderr, "calibrate: contact of '%s' from the materials file: e %.4g, mu_s %.4g, "
                                "mu_r %.6g\n", o->material, d.contact.restitution,
                        d.contact.sliding_friction, d.contact.rolling_friction);
        }
    if (target <= 0)
        target = mat_target;
    char jpath[1200];
    d.journal_path = journal_for(o, "compression", jpath, sizeof jpath);
    const int seeds = o->seeds;
    ad_ucs_calibration cal;
    memset(&cal, 0, sizeof cal);
    if (g_rank == 0) { /* the fit is sequential: rank 0 */
        fprintf(stderr, "calibrate: %s, %s scale, target UCS %.4g Pa: fitting sigma_c = tau_c (seed 1)…\n",
                o->material, o->scale, target);
        ad_status st = ad_ucs_calibrate_strength(&d, target, 0.02, 16, &cal);
        if (st != AD_OK && st != AD_ERR_NOT_CONVERGED)
            CHECK(st);
        if (cal.journaled > 0)
            fprintf(stderr, "calibrate: %d of %d runs from the journal %s\n", cal.journaled, cal.runs, jpath);
    }
#ifdef AD_MPI
    /* the same binary on every rank: the def travels as bytes; its pointers stay behind */
    MPI_Bcast(&cal, (int)sizeof cal, MPI_BYTE, 0, MPI_COMM_WORLD);
    if (g_rank > 0) {
        cal.def.progress = NULL;
        cal.def.user = NULL;
        cal.def.journal_path = NULL;
    }
#endif
    ad_ucs_def best = cal.def;
    double ucs[MAX_SEEDS], e50[MAX_SEEDS], inertial = 0, imbalance = 0, mean = 0, sd = 0, mean_e = 0;
    size_t bonds = 0, particles = 0;
    /* all seeds at the fitted strengths; one proportional correction if the mean misses */
    for (int pass = 0; pass < 2; pass++) {
        mean = mean_e = 0;
        double fig[MAX_SEEDS][FIGS];
        for (int s = 0; s < seeds; s++) {
            if (s % g_ranks != g_rank) /* another rank's seed */
                continue;
            ad_ucs_def ds = best;
            ds.seed = (unsigned long)(s + 1);
            ad_ucs_result r;
            fprintf(stderr, "calibrate: seed %d (sigma_c = %.4g Pa)…\n", s + 1, ds.bond.critical_normal_stress_Pa);
            CHECK(ad_ucs_run(&ds, &r));
            fig[s][FIG_UCS] = r.ucs_Pa;
            fig[s][FIG_E50] = r.e50_Pa;
            fig[s][FIG_INERTIAL] = r.inertial_number;
            fig[s][FIG_IMBALANCE] = r.platen_imbalance;
            fig[s][FIG_BONDS] = (double)r.bonds_formed;
            fig[s][FIG_PARTICLES] = (double)r.particles;
            if (s == 0) {
                char path[1024], png[1024];
                snprintf(path, sizeof path, "%s/%s_ucs_seed1.csv", o->out, o->material);
                snprintf(png, sizeof png, "%s/%s_ucs_seed1.png", o->out, o->material);
                CHECK(ad_ucs_write_csv(&r, path));
                CHECK(ad_ucs_plot(path, png, NULL));
                char base[128];
                snprintf(base, sizeof base, "%s_failure", o->material);
                CHECK(ad_ucs_write_vtk(&r, o->out, base));
            }
            ad_ucs_result_free(&r);
        }
#ifdef AD_MPI
        for (int s = 0; s < seeds; s++) /* each seed's figures from the rank that ran it */
            MPI_Bcast(fig[s], FIGS, MPI_DOUBLE, s % g_ranks, MPI_COMM_WORLD);
#endif
        for (int s = 0; s < seeds; s++) { /* in seed order, as the serial run sums */
            ucs[s] = fig[s][FIG_UCS];
            e50[s] = fig[s][FIG_E50];
            mean += ucs[s] / seeds;
            mean_e += e50[s] / seeds;
            inertial = fmax(inertial, fig[s][FIG_INERTIAL]);
            imbalance = fmax(imbalance, fig[s][FIG_IMBALANCE]);
        }
        bonds = (size_t)fig[0][FIG_BONDS];
        particles = (size_t)fig[0][FIG_PARTICLES];
        if (fabs(mean / target - 1) <= 0.03 || pass == 1)
            break;
        /* UCS ∝ σ_c to first order (P&C 2004) */
        best.bond.critical_normal_stress_Pa *= target / mean;
        best.bond.critical_shear_stress_Pa *= target / mean;
    }
    for (int s = 0; s < seeds; s++)
        sd += (ucs[s] - mean) * (ucs[s] - mean);
    sd = seeds > 1 ? sqrt(sd / (seeds - 1)) : 0;
    if (g_rank > 0) /* rank 0 writes */
        return 0;

    ad_material_record *r = record_for(recs, nrec, o->material, &best.particle);
    if (!r) {
        fprintf(stderr, "calibrate: more than %d materials in the file\n", MAX_RECORDS);
        return 1;
    }
    r->material = best.particle;
    r->particle_radius_m = best.radius.type == AD_RADIUS_CONSTANT ? best.radius.radius_m : best.radius.max_m;
    r->has_bond = 1;
    r->bond = best.bond;
    char note[AD_MATERIAL_NOTE_MAX];
    snprintf(note, sizeof note, "calibrate --test compression --material %s --scale %s: UCS %.4g +- %.2g Pa "
             "over %d seeds (target %.4g) at mu_r %.4g", o->material, o->scale, mean, sd, seeds, target,
             best.contact.rolling_friction);
    note_set(r, "--test compression", note);

    fprintf(stderr, "\nBond parameters of %s (fixed | fitted)\n", o->material);
    fprintf(stderr, "  normal stiffness      %.4g N/m^3   fixed\n", best.bond.normal_stiffness_N_m3);
    fprintf(stderr, "  tangential stiffness  %.4g N/m^3   fixed\n", best.bond.shear_stiffness_N_m3);
    fprintf(stderr, "  critical normal       %.4g Pa      fitted\n", best.bond.critical_normal_stress_Pa);
    fprintf(stderr, "  critical tangential   %.4g Pa      fitted (= normal)\n", best.bond.critical_shear_stress_Pa);
    fprintf(stderr, "  contact radius ratio  %.6g          fixed\n", best.bond.contact_radius_ratio);
    fprintf(stderr, "  bond disk scale       %.3g           fixed\n", best.bond.disk_scale);
    for (int s = 0; s < seeds; s++)
        fprintf(stderr, "  seed %d: UCS %.4g Pa, E50 %.4g Pa\n", s + 1, ucs[s], e50[s]);
    printf("material: %s\n", o->material);
    printf("test: compression\n");
    printf("scale: %s\n", o->scale);
    printf("particles: %zu\n", particles);
    printf("bonds: %zu\n", bonds);
    printf("calibration_runs: %d\n", cal.runs);
    printf("critical_normal_stress_Pa: %.6g\n", best.bond.critical_normal_stress_Pa);
    printf("critical_shear_stress_Pa: %.6g\n", best.bond.critical_shear_stress_Pa);
    printf("normal_stiffness_N_m3: %.6g\n", best.bond.normal_stiffness_N_m3);
    printf("shear_stiffness_N_m3: %.6g\n", best.bond.shear_stiffness_N_m3);
    printf("inertial_number_max: %.3g\n", inertial);
    printf("platen_imbalance_max: %.3g\n", imbalance);
    printf("youngs_modulus_Pa: %.6g\n", mean_e);
    printf("strain_rate_per_s: %.6g\n", best.platen_speed_m_s / best.height_m);
    printf("seeds: %d\n", seeds);
    printf("ucs_seed_scatter_Pa: %.6g\n", sd);
    printf("target_ucs_Pa: %.6g\n", target);
    printf("ucs_Pa: %.6g\n", mean);
    printf("ucs_error_rel: %.4f\n", mean / target - 1);
    return fabs(mean / target - 1) <= 0.05 ? 0 : 3;
}

/* The fixed-funnel geometry per scale. All scales use the heap grains' reduced G (the
 * angle is insensitive to it: the g/10 check raises E/(ρgd) tenfold). */
static int repose_scale_setup(const char *name, ad_repose_def *d)
{
    d->particle.shear_modulus_Pa = 1e6;
    d->radius = ad_radius_uniform(0.0018, 0.0022);
    d->rayleigh_fraction = 0.3;
    if (!strcmp(name, "test")) { /* 1300 grains, outlet 7.5 diameters above the plate */
        d->count = 1300;
        d->orifice_radius_m = 0.015;
        d->orifice_height_m = 0.03;
        d->top_radius_m = 0.05;
        d->funnel_height_m = 0.05;
        d->max_flow_time_s = 4.0;
    } else if (!strcmp(name, "demo")) { /* 2500 grains, outlet 8 diameters above the plate */
        d->count = 2500;
        d->orifice_radius_m = 0.018;
        d->orifice_height_m = 0.032;
        d->top_radius_m = 0.055;
        d->funnel_height_m = 0.055;
        d->max_flow_time_s = 4.5;
    } else if (!strcmp(name, "large")) { /* 5000 grains, outlet 10.5 diameters above the plate */
        d->count = 5000;
        d->orifice_radius_m = 0.02;
        d->orifice_height_m = 0.042;
        d->top_radius_m = 0.07;
        d->funnel_height_m = 0.065;
        d->max_flow_time_s = 5.5;
    } else if (!strcmp(name, "paper")) { /* 20000 grains at the material's own G */
        d->count = 20000;
        d->orifice_radius_m = 0.025;
        d->orifice_height_m = 0.07;
        d->top_radius_m = 0.10;
        d->funnel_height_m = 0.09;
        d->max_flow_time_s = 8.0;
        d->rayleigh_fraction = 0.2;
        return 1; /* caller keeps the material's G */
    } else {
        return -1;
    }
    return 0;
}

typedef struct progress_ctx {
    const char *material;
} progress_ctx;

static int repose_progress(double fraction, const char *what, void *user)
{
    const progress_ctx *p = user;
    fprintf(stderr, "calibrate: %s: %s, %.0f%% of the evaluation budget used\n", p->material, what, 100 * fraction);
    return 0;
}

static int run_repose(const options *o, ad_material_record *recs, int *nrec)
{
    if (g_rank > 0) /* the repose calibration runs on rank 0 */
        return 0;
    ad_ucs_def ud = ad_ucs_def_default();
    ad_material_record unused;
    double unused_target;
    material_setup(o->material, &ud, &unused_target, &unused);
    ad_repose_def d = ad_repose_def_default();
    d.particle = ud.particle; /* ρ, ν of the material; G per scale */
    d.threads = o->threads;
    const double g_material = d.particle.shear_modulus_Pa;
    if (repose_scale_setup(o->scale, &d) == 1)
        d.particle.shear_modulus_Pa = g_material;
    ad_repose_calibration_def cd = ad_repose_calibration_def_default();
    /* both materials: the paper's one measured angle (its Table 2 is unavailable) */
    cd.target_deg = o->target_deg > 0 ? o->target_deg : 40.02;
    cd.seeds = o->seeds;
    cd.rolling_lo = 0.5; /* below it the heaps stand < 38° (test scale: 36.4° at 0.3) */
    cd.max_evaluations = 10;
    cd.fit_restitution = o->fit_restitution; /* e instead of μ_r, when asked */
    progress_ctx pc = {o->material};
    cd.progress = repose_progress;
    cd.user = &pc;
    char jpath[1200];
    cd.journal_path = journal_for(o, "repose", jpath, sizeof jpath);
    fprintf(stderr, "calibrate: %s, %s scale, target angle %.2f deg: fitting the rolling friction (%d seeds, %ld grains)…\n",
            o->material, o->scale, cd.target_deg, cd.seeds, d.count);
    ad_repose_calibration cal;
    ad_status st = ad_repose_calibrate(&d, &cd, &cal);
    if (st != AD_OK && st != AD_ERR_NOT_CONVERGED)
        CHECK(st);
    if (st == AD_ERR_NOT_CONVERGED)
        fprintf(stderr, "calibrate: %s\n", ad_last_error());
    if (cal.journaled_runs > 0)
        fprintf(stderr, "calibrate: %d heaps from the journal %s\n", cal.journaled_runs, jpath);
    /* the heap of the first seed at the fitted value, for the pictures */
    ad_repose_result r;
    CHECK(ad_repose_run(&cal.def, &r));
    char png[1024], base[128];
    snprintf(png, sizeof png, "%s/%s_repose_side.png", o->out, o->material);
    int rendered = 0;
    CHECK(ad_repose_plot(&r, png, &rendered));
    snprintf(base, sizeof base, "%s_heap", o->material);
    CHECK(ad_repose_write_vtk(&r, o->out, base));

    ad_material_record *rec = record_for(recs, nrec, o->material, &ud.particle);
    if (!rec) {
        fprintf(stderr, "calibrate: more than %d materials in the file\n", MAX_RECORDS);
        ad_repose_result_free(&r);
        return 1;
    }
    rec->contact = cal.def.contact;
    rec->contact_wall = cal.def.wall_contact;
    char note[AD_MATERIAL_NOTE_MAX];
    snprintf(note, sizeof note,
             "calibrate --test repose --material %s --scale %s --target-deg %.2f: %.2f +- %.2f deg over %d seeds", o->material,
             o->scale, cd.target_deg, cal.stats.angle_deg, cal.stats.angle_spread_deg, cal.stats.seeds);
    note_set(rec, "--test repose", note);

    const ad_contact_def *c = &cal.def.contact, *w = &cal.def.wall_contact, *p = &cal.def.plate_contact;
    fprintf(stderr, "\nContact parameters of %s (the paper's Table 2 in spirit)\n", o->material);
    fprintf(stderr, "  pair              restitution  sliding  rolling  model\n");
    fprintf(stderr, "  %-16s  %-11.3g  %-7.3g  %-7.4g  %s   (mu_r fitted, then mu_s if needed; e fixed)\n", o->material, c->restitution,
            c->sliding_friction, c->rolling_friction, c->rolling_model == AD_ROLLING_C ? "C" : "A");
    fprintf(stderr, "  %-16s  %-11.3g  %-7.3g  %-7.4g  %s   (fixed)\n", "-steel", w->restitution, w->sliding_friction,
            w->rolling_friction, w->rolling_model == AD_ROLLING_C ? "C" : "A");
    fprintf(stderr, "  %-16s  %-11.3g  %-7.3g  %-7.4g  %s   (test rig only)\n", "-base plate", p->restitution,
            p->sliding_friction, p->rolling_friction, p->rolling_model == AD_ROLLING_C ? "C" : "A");
    fprintf(stderr, "  search (rolling, sliding friction -> mean angle):");
    for (int k = 0; k < cal.evaluations; k++)
        fprintf(stderr, " (%.4g, %.4g)->%.2f", cal.eval_rolling[k], cal.eval_sliding[k], cal.eval_angle_deg[k]);
    fprintf(stderr, "\n");
    for (int k = 0; k < cal.stats.seeds; k++)
        fprintf(stderr, "  seed %lu: %.2f deg\n", d.seed + (unsigned long)k, cal.stats.seed_angle_deg[k]);
    printf("material: %s\n", o->material);
    printf("test: repose\n");
    printf("scale: %s\n", o->scale);
    printf("particles: %ld\n", d.count);
    printf("heap_particles: %.0f\n", cal.stats.heap_particles);
    printf("heap_height_m: %.4g\n", r.angle.heap_height_m);
    printf("heap_at_rest: %d\n", cal.stats.all_at_rest);
    printf("calibration_evaluations: %d\n", cal.evaluations);
    printf("seeds: %d\n", cal.stats.seeds);
    printf("height_fit_angle_deg: %.4f\n", cal.stats.height_fit_angle_deg);
    printf("azimuth_spread_deg: %.4f\n", cal.stats.azimuth_spread_deg);
    printf("side_view_png: %s%s\n", png, rendered ? "" : " (not rendered: no gnuplot)");
    printf("angle_error_rel: %.4f\n", cal.stats.angle_deg / cd.target_deg - 1);
    printf("angle_deg: %.4f\n", cal.stats.angle_deg);
    printf("target_deg: %.4f\n", cd.target_deg);
    printf("angle_spread_deg: %.4f\n", cal.stats.angle_spread_deg);
    printf("sliding_friction: %.6g\n", c->sliding_friction);
    printf("rolling_friction: %.6g\n", c->rolling_friction);
    printf("restitution: %.6g\n", c->restitution);
    ad_repose_result_free(&r);
    return fabs(cal.stats.angle_deg / cd.target_deg - 1) <= 0.015 ? 0 : 3;
}

/* The gravity check (physics.md §7.1; the paper relies on Nakashima et al.): the heap at g
 * and at g/10 with every time scaled by √10, over the seeds, at the material's contact
 * parameters from the materials file (or the defaults). */
static int run_gravity(const options *o, ad_material_record *recs, int n)
{
    if (g_rank > 0)
        return 0;
    ad_ucs_def ud = ad_ucs_def_default();
    ad_material_record unused;
    double unused_target;
    material_setup(o->material, &ud, &unused_target, &unused);
    ad_repose_def d = ad_repose_def_default();
    d.particle = ud.particle;
    d.threads = o->threads;
    const double g_material = d.particle.shear_modulus_Pa;
    if (repose_scale_setup(o->scale, &d) == 1)
        d.particle.shear_modulus_Pa = g_material;
    const ad_material_record *rec = ad_materials_find(recs, n, o->material);
    if (rec) {
        d.contact = rec->contact;
        d.wall_contact = rec->contact_wall;
    }
    ad_repose_stats s1, s10;
    fprintf(stderr, "calibrate: %s gravity check at g = %.3g m/s^2 (%d seeds, rolling friction %.4g)…\n", o->material,
            d.gravity_m_s2, o->seeds, d.contact.rolling_friction);
    CHECK(ad_repose_run_seeds(&d, o->seeds, &s1, NULL));
    CHECK(ad_repose_def_set_gravity(&d, d.gravity_m_s2 / 10));
    fprintf(stderr, "calibrate: … and at g/10 = %.3g m/s^2, times x sqrt(10)…\n", d.gravity_m_s2);
    CHECK(ad_repose_run_seeds(&d, o->seeds, &s10, NULL));
    for (int k = 0; k < o->seeds; k++)
        fprintf(stderr, "  seed %lu: %.2f deg at g, %.2f deg at g/10\n", d.seed + (unsigned long)k, s1.seed_angle_deg[k],
                s10.seed_angle_deg[k]);
    printf("material: %s\n", o->material);
    printf("test: gravity\n");
    printf("scale: %s\n", o->scale);
    printf("seeds: %d\n", o->seeds);
    printf("rolling_friction: %.6g\n", d.contact.rolling_friction);
    printf("sliding_friction: %.6g\n", d.contact.sliding_friction);
    printf("angle_g_deg: %.4f\n", s1.angle_deg);
    printf("angle_g_spread_deg: %.4f\n", s1.angle_spread_deg);
    printf("angle_g10_deg: %.4f\n", s10.angle_deg);
    printf("angle_g10_spread_deg: %.4f\n", s10.angle_spread_deg);
    printf("angle_difference_deg: %.4f\n", s10.angle_deg - s1.angle_deg);
    return fabs(s10.angle_deg - s1.angle_deg) <= 1.0 ? 0 : 3;
}

static int calibrate_main(int argc, char **argv)
{
    const char *test = NULL;
    int all = 0;
    options o = {NULL, "test", "calib_out", NULL, 3, 0, 0, 0, 0};
    for (int k = 1; k < argc; k++) {
        if (!strcmp(argv[k], "--test") && k + 1 < argc)
            test = argv[++k];
        else if (!strcmp(argv[k], "--all"))
            all = 1;
        else if (!strcmp(argv[k], "--material") && k + 1 < argc)
            o.material = argv[++k];
        else if (!strcmp(argv[k], "--scale") && k + 1 < argc)
            o.scale = argv[++k];
        else if (!strcmp(argv[k], "--out") && k + 1 < argc)
            o.out = argv[++k];
        else if (!strcmp(argv[k], "--seeds") && k + 1 < argc)
            o.seeds = atoi(argv[++k]);
        else if (!strcmp(argv[k], "--target-Pa") && k + 1 < argc)
            o.target_Pa = atof(argv[++k]);
        else if (!strcmp(argv[k], "--target-deg") && k + 1 < argc)
            o.target_deg = atof(argv[++k]);
        else if (!strcmp(argv[k], "--threads") && k + 1 < argc)
            o.threads = atoi(argv[++k]);
        else if (!strcmp(argv[k], "--fit-restitution"))
            o.fit_restitution = 1;
        else if (!strcmp(argv[k], "--journal-dir") && k + 1 < argc)
            o.journal_dir = argv[++k];
        else {
            usage();
            return strcmp(argv[k], "--help") ? 2 : 0;
        }
    }
    if (!all && (!test || (strcmp(test, "compression") && strcmp(test, "repose") && strcmp(test, "gravity")))) {
        fprintf(stderr, "calibrate: --test %s; must be compression, repose or gravity (or give --all)\n",
                test ? test : "(missing)");
        usage();
        return 2;
    }
    if (o.seeds < 1 || o.seeds > MAX_SEEDS) {
        fprintf(stderr, "calibrate: --seeds %d; must be in 1..%d\n", o.seeds, MAX_SEEDS);
        return 2;
    }
    {
        ad_ucs_def d = ad_ucs_def_default();
        ad_repose_def rd = ad_repose_def_default();
        ad_material_record rec;
        double t;
        if (!all && (!o.material || material_setup(o.material, &d, &t, &rec))) {
            fprintf(stderr, "calibrate: --material %s; must be regolith or gypsum\n", o.material ? o.material : "(missing)");
            return 2;
        }
        if ((strcmp(o.scale, "large") && scale_setup(o.scale, &d)) || repose_scale_setup(o.scale, &rd) < 0 ||
            (!strcmp(o.scale, "large") && (all || !strcmp(test, "compression")))) {
            fprintf(stderr, "calibrate: --scale %s; must be test, demo or paper (large: repose and gravity only)\n", o.scale);
            return 2;
        }
    }
    if (mkdir(o.out, 0777) != 0 && errno != EEXIST) {
        fprintf(stderr, "calibrate: cannot create %s: %s\n", o.out, strerror(errno));
        return 1;
    }
    if (o.journal_dir && mkdir(o.journal_dir, 0777) != 0 && errno != EEXIST) {
        fprintf(stderr, "calibrate: cannot create --journal-dir %s: %s\n", o.journal_dir, strerror(errno));
        return fail_exit();
    }
    char mpath[1024];
    snprintf(mpath, sizeof mpath, "%s/materials.txt", o.out);
    ad_material_record recs[MAX_RECORDS];
    int n = 0;
    if (load_records(mpath, recs, &n))
        return 1;
    if (g_rank == 0)
        printf("materials_file: %s\n", mpath);
    if (!all && !strcmp(test, "gravity"))
        return run_gravity(&o, recs, n);
    int rc = 0;
    static const char *const materials[2] = {"regolith", "gypsum"};
    for (int m = 0; m < (all ? 2 : 1); m++) {
        options om = o;
        if (all)
            om.material = materials[m];
        /* the contact first (repose), then the bonds with it (compression) */
        int r2 = 0;
        if (all || !strcmp(test, "repose"))
            r2 = run_repose(&om, recs, &n);
        if (r2 == 1)
            return 1;
        int r1 = 0;
        if (all || !strcmp(test, "compression"))
            r1 = run_compression(&om, recs, &n);
        if (r1 == 1)
            return 1;
        rc = rc ? rc : (r1 ? r1 : r2);
        if (g_rank == 0) /* after each material: a partial run keeps its results */
            CHECK(ad_materials_write(mpath, recs, n));
    }
    return rc;
}

int main(int argc, char **argv)
{
#ifdef AD_MPI
    int provided;
    MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided);
    MPI_Comm_rank(MPI_COMM_WORLD, &g_rank);
    MPI_Comm_size(MPI_COMM_WORLD, &g_ranks);
#endif
    const int rc = calibrate_main(argc, argv);
#ifdef AD_MPI
    MPI_Finalize();
#endif
    return rc;
}
