/* diagnose: when the rig's recordings and the simulation differ, locate the mismatch, name
 * the left-out physics from the catalogue, fit it, and show the fit improve — or prove all
 * that on recordings with planted, concealed effects. Every step is a library call:
 * ad_recording_set_read, ad_rig_def_from_recording, ad_rig_bank_make, ad_rig_diagnose,
 * ad_diagnosis_summary_get; ad_rig_prove and ad_rig_proof_print for --prove.
 *
 *   diagnose --recordings DIR [--scale test|demo|paper] [--out DIR] [--seeds N] [--threads N]
 *            [--materials FILE] [--material NAME] [--effects a,b,...] [--bank-runs K]
 *            [--strength-runs K] [--first-seed S]
 *     --strength-runs K: K DEM runs per seed at perturbed bond strengths, through which the
 *       null re-tunes the calibrated strength (0: by a force scale); default 4
 *     --first-seed S: the model's packing seeds are S, S + 1, ... (default 1); a recording
 *       whose packing_seed is one of them is compared with that cast alone
 *     --noise-scale K: the strength emulator's noise term × K (default 1; (0, 100]);
 *       --no-anchor-pooling: each anchor channel its own term (default: the two share one)
 *     --noise-calibration (--prove): the term's scale calibrated on the pilots (the
 *       default since 2026-12-23; --no-noise-calibration: the scale as given)
 *     --floor-pilots N (--prove): pilot casts the floors are the median over (default 3)
 *     --floor-dem (--prove): the simulator options' floors measured on pilots run in DEM with
 *       the option on, as the labs are made (the default since 2026-12-24); --floor-transform:
 *       through the fitter's transform of the pilot cast (the default before)
 *     --floor-named (--prove): a floor where the pilot's diagnosis names the effect (explained
 *       as it; the default since session 18); --floor-accepted: where its candidate is
 *       accepted, whatever the verdict (the default before)
 *     --no-null-run: no DEM run of the model without the effect at its fitted strength to
 *       judge a named effect by (the default since session 19: ad_diagnosis_judge_by_null_run)
 *     --null-strength-runs K: DEM runs per condition that search the null's strength for that
 *       judge (default 2; 0: the effect's strength alone, as in session 19)
 *     --at-rest-z Z: the limit of the sensor's check at rest (ad_diagnosis_check_at_rest)
 *       and of the null's run there (ad_diagnosis_judge_by_null_run); default 4; 0: neither,
 *       as in session 20
 *     --rope-bank: the rope's stiffness emulated over 6 DEM runs per seed, its slack through
 *       the transform (default: the transform alone; docs/diagnosis.md §3)
 *   diagnose --prove [--scale test|demo] [--cases N] [--seed S] [--out DIR] [--seeds N]
 *            [--bootstrap N] [--threads N] [--lab-casts own|model] [--theta-sd S] [--effects ...]
 *
 * Prints `key: value` lines: verdict, effect, parameters with CIs, RMS before and after; for
 * --prove the proof's headline (attribution_at_2x_floor_pct, null_false_positive_pct,
 * out_of_catalogue_flagged_pct, median_param_error_pct, ...).
 *
 * Built with `make MPI=1` and started with `mpirun -np R diagnose --prove …` (all ranks on
 * one --out folder, a shared file system across nodes), the proof's labs are spread over
 * the ranks: rank 0 makes the model's bank and answers.csv, every rank then runs the labs of
 * the cases i with i mod R = its rank and writes their case files, and rank 0 diagnoses
 * them all and scores, as the serial proof resumed on those files would: the same proof.md
 * (docs/cluster.md). A --recordings diagnosis runs on rank 0. */
#include <anchordem/anchordem.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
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
#else
    (void)g_ranks;
#endif
    return 1;
}

#define CHECK(call)                                                                          \
    do {                                                                                     \
        ad_status st_ = (call);                                                              \
        if (st_ != AD_OK) {                                                                  \
            fprintf(stderr, "diagnose: %s: %s\n  %s\n", #call, ad_status_name(st_),          \
                    ad_last_error());                                                        \
            return fail_exit();                                                              \
        }                                                                                    \
    } while (0)

#define MAX_TESTS 16

static void log_line(const char *line, void *user)
{
    (void)user;
    fprintf(stderr, "diagnose: %s\n", line);
}

static void usage(void)
{
    fprintf(stderr, "usage: diagnose --recordings DIR [--scale test|demo|paper] [--out DIR] [--seeds N] [--threads N]\n"
                    "                [--materials FILE] [--material NAME] [--effects a,b,...] [--bank-runs K]\n"
                    "                [--strength-runs K] [--first-seed S] [--noise-scale K] [--no-anchor-pooling]\n"
                    "                [--rope-bank] [--no-null-run] [--null-strength-runs K] [--at-rest-z Z]\n"
                    "       diagnose --prove [--scale test|demo] [--cases N] [--seed S] [--out DIR] [--seeds N]\n"
                    "                [--bootstrap N] [--threads N] [--lab-casts own|model] [--theta-sd S] [--effects a,b,...]\n"
                    "                [--bank-runs K] [--strength-runs K] [--noise-scale K] [--no-anchor-pooling]\n"
                    "                [--noise-calibration | --no-noise-calibration] [--floor-pilots N] [--floor-dem | --floor-transform]\n"
                    "                [--floor-named | --floor-accepted]\n"
                    "                [--rope-bank] [--no-null-run] [--null-strength-runs K] [--at-rest-z Z]\n");
}

static int diagnose_main(int argc, char **argv)
{
    const char *recordings = NULL, *out = "diagnosis_out", *scale_name = "test";
    const char *materials = "data/materials.txt", *material = "gypsum";
    const char *effects = NULL;
    int lab_casts_from_model = 0;
    double theta_sd = -1;
    int prove = 0, cases = 40, seeds = 0, threads = 0, bootstrap = 0, bank_runs = 0, strength_runs = -1;
    unsigned long seed = 1, first_seed = 0;
    double noise_scale = 1.0;
    int noise_calibration = -1, anchor_pooling = 1, floor_pilots = -1, floor_dem = -1, floor_named = -1, rope_bank = 0, null_run = 1,
        null_strength_runs = 0, null_strength_given = 0;
    double at_rest_z = 0;
    int at_rest_given = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "--recordings") && v)
            recordings = argv[++i];
        else if (!strcmp(a, "--prove"))
            prove = 1;
        else if (!strcmp(a, "--scale") && v)
            scale_name = argv[++i];
        else if (!strcmp(a, "--out") && v)
            out = argv[++i];
        else if (!strcmp(a, "--cases") && v)
            cases = atoi(argv[++i]);
        else if (!strcmp(a, "--seed") && v)
            seed = strtoul(argv[++i], NULL, 10);
        else if (!strcmp(a, "--seeds") && v)
            seeds = atoi(argv[++i]);
        else if (!strcmp(a, "--first-seed") && v)
            first_seed = strtoul(argv[++i], NULL, 10);
        else if (!strcmp(a, "--lab-casts") && v) {
            const char *c = argv[++i];
            if (strcmp(c, "own") && strcmp(c, "model")) {
                fprintf(stderr, "diagnose: --lab-casts '%s'; must be own or model\n", c);
                return 2;
            }
            lab_casts_from_model = !strcmp(c, "model");
        } else if (!strcmp(a, "--theta-sd") && v)
            theta_sd = atof(argv[++i]);
        else if (!strcmp(a, "--bank-runs") && v)
            bank_runs = atoi(argv[++i]);
        else if (!strcmp(a, "--strength-runs") && v)
            strength_runs = atoi(argv[++i]);
        else if (!strcmp(a, "--noise-scale") && v)
            noise_scale = atof(argv[++i]);
        else if (!strcmp(a, "--noise-calibration"))
            noise_calibration = 1;
        else if (!strcmp(a, "--no-noise-calibration"))
            noise_calibration = 0;
        else if (!strcmp(a, "--floor-pilots") && v)
            floor_pilots = atoi(argv[++i]);
        else if (!strcmp(a, "--floor-dem"))
            floor_dem = 1;
        else if (!strcmp(a, "--floor-transform"))
            floor_dem = 0;
        else if (!strcmp(a, "--floor-named"))
            floor_named = 1;
        else if (!strcmp(a, "--floor-accepted"))
            floor_named = 0;
        else if (!strcmp(a, "--no-anchor-pooling"))
            anchor_pooling = 0;
        else if (!strcmp(a, "--rope-bank"))
            rope_bank = 1;
        else if (!strcmp(a, "--no-null-run"))
            null_run = 0;
        else if (!strcmp(a, "--null-strength-runs") && v)
            null_strength_runs = atoi(argv[++i]), null_strength_given = 1;
        else if (!strcmp(a, "--at-rest-z") && v)
            at_rest_z = atof(argv[++i]), at_rest_given = 1;
        else if (!strcmp(a, "--effects") && v)
            effects = argv[++i];
        else if (!strcmp(a, "--bootstrap") && v)
            bootstrap = atoi(argv[++i]);
        else if (!strcmp(a, "--threads") && v)
            threads = atoi(argv[++i]);
        else if (!strcmp(a, "--materials") && v)
            materials = argv[++i];
        else if (!strcmp(a, "--material") && v)
            material = argv[++i];
        else {
            usage();
            return strcmp(a, "--help") == 0 ? 0 : 2;
        }
    }
    if (!recordings == !prove) {
        usage();
        return 2;
    }
    ad_scale scale;
    CHECK(ad_scale_parse(scale_name, &scale));
    ad_material_record soil_rec;
    CHECK(ad_materials_load(materials, material, &soil_rec));
    const ad_material_record *soil = &soil_rec;
    ad_rig_diagnosis_def dd = ad_rig_diagnosis_def_default();
    dd.threads = threads;
    dd.log = log_line;
    if (seeds > 0)
        dd.seeds = seeds;
    if (first_seed > 0)
        dd.first_seed = first_seed;
    if (bootstrap > 0)
        dd.diagnosis.bootstrap_sets = bootstrap;
    if (bank_runs > 0)
        dd.bank_runs = bank_runs;
    if (strength_runs >= 0)
        dd.strength_runs = strength_runs;
    dd.rope_bank = rope_bank;
    dd.null_run = null_run;
    if (null_strength_given) /* checked by the library */
        dd.null_strength_runs = null_strength_runs;
    if (at_rest_given) /* checked by the library */
        dd.at_rest_z = at_rest_z;
    dd.diagnosis.emulator_noise_scale = noise_scale; /* checked by the library */
    dd.diagnosis.emulator_noise_pool_anchors = anchor_pooling;
    if (effects) {
        /* a comma-separated list of catalogue names */
        dd.diagnosis.effects = 0;
        char buf[512];
        snprintf(buf, sizeof buf, "%s", effects);
        for (char *tok = strtok(buf, ","); tok; tok = strtok(NULL, ",")) {
            int found = -1;
            for (int e = 0; e < AD_EFFECT_COUNT; e++)
                if (!strcmp(tok, ad_effect_name(e)))
                    found = e;
            if (found < 0) {
                fprintf(stderr, "diagnose: --effects: '%s' is not in the catalogue\n", tok);
                return 2;
            }
            dd.diagnosis.effects |= 1u << found;
        }
    }

    if (prove) {
        ad_rig_proof_def pd = ad_rig_proof_def_default();
        pd.diagnose = dd;
        pd.scale = scale;
        pd.cases = cases;
        pd.seed = seed;
        pd.lab_casts_from_model = lab_casts_from_model;
        if (noise_calibration != -1)
            pd.calibrate_emulator_noise = noise_calibration;
        if (floor_pilots != -1)
            pd.floor_pilots = floor_pilots; /* out of range: ad_rig_prove says so */
        if (floor_dem >= 0)
            pd.floor_dem = floor_dem;
        if (floor_named >= 0)
            pd.floor_named = floor_named;
        if (theta_sd >= 0)
            pd.theta_sd = theta_sd;
        ad_rig_proof_report rep;
#ifdef AD_MPI
        if (g_ranks > 1) {
            /* the bank and the answers on rank 0, then the labs over the ranks */
            if (g_rank == 0) {
                pd.stop_after_bank = 1;
                CHECK(ad_rig_prove(&pd, soil, out, &rep));
                pd.stop_after_bank = 0;
            }
            MPI_Barrier(MPI_COMM_WORLD);
            pd.lab_share_index = g_rank;
            pd.lab_share_count = g_ranks;
            CHECK(ad_rig_prove(&pd, soil, out, &rep));
            MPI_Barrier(MPI_COMM_WORLD);
            if (g_rank > 0)
                return 0;
            /* every lab kept: the diagnoses and the score */
            pd.lab_share_index = pd.lab_share_count = 0;
        }
#endif
        CHECK(ad_rig_prove(&pd, soil, out, &rep));
        ad_rig_proof_print(&rep, stdout);
        printf("report: %s/proof.md\n", out);
        return 0;
    }

    ad_read_error re;
    ad_recording_set *set;
    if (g_rank > 0) /* a diagnosis of recordings: rank 0 alone */
        return 0;
    CHECK(ad_recording_set_read(recordings, &set, &re));
    const int n = (int)ad_recording_set_count(set);
    if (n > MAX_TESTS) {
        fprintf(stderr, "diagnose: %d recordings; at most %d\n", n, MAX_TESTS);
        return 2;
    }
    static ad_rig_def rigs[MAX_TESTS];
    static ad_rig_bank banks[MAX_TESTS];
    const ad_recording *rp[MAX_TESTS];
    const char *names[MAX_TESTS];
    for (int i = 0; i < n; i++) {
        rp[i] = ad_recording_set_get(set, (size_t)i);
        names[i] = ad_recording_set_name(set, (size_t)i);
        CHECK(ad_rig_def_from_recording(&rigs[i], scale, soil, rp[i]));
        rigs[i].threads = threads;
        CHECK(ad_rig_bank_make(&dd, &rigs[i], &banks[i]));
    }
    ad_diagnosis *g;
    ad_rescore fin;
    CHECK(ad_rig_diagnose(&dd, rigs, banks, rp, names, n, out, &g, &fin));
    ad_diagnosis_summary s;
    CHECK(ad_diagnosis_summary_get(g, &s));
    printf("verdict: %s\n", ad_verdict_name(s.verdict));
    printf("effect: %s\n", ad_effect_name(s.effect));
    for (int k = 0; k < s.n_params; k++) {
        ad_effect_param p;
        CHECK(ad_effect_param_info(s.effect, k, &p));
        printf("%s: %.6g [%.6g, %.6g]\n", p.name, s.params[k], s.ci_lo[k], s.ci_hi[k]);
    }
    printf("threshold_delta_bic: %.3g\n", s.threshold);
    printf("rms_before_N: %.4g\nrms_null_N: %.4g\nrms_after_N: %.4g\n", s.rms_before_N, s.rms_null_N, s.rms_after_N);
    if (fin.effect >= 0)
        printf("rms_dem_rerun_N: %.4g\nconfirmed_by_rerun: %d\nrefuted_by_rerun: %d\n", fin.rms_rerun_N,
               s.confirmed_by_rerun, s.refuted_by_rerun);
    printf("message: %s\n", s.message);
    if (s.advice[0])
        printf("advice: %s\n", s.advice);
    printf("report: %s/diagnosis.md\n", out);
    ad_diagnosis_destroy(g);
    for (int i = 0; i < n; i++)
        ad_rig_bank_free(&banks[i]);
    ad_recording_set_destroy(set);
    return 0;
}

int main(int argc, char **argv)
{
#ifdef AD_MPI
    int provided;
    MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided);
    MPI_Comm_rank(MPI_COMM_WORLD, &g_rank);
    MPI_Comm_size(MPI_COMM_WORLD, &g_ranks);
#endif
    const int rc = diagnose_main(argc, argv);
#ifdef AD_MPI
    MPI_Finalize();
#endif
    return rc;
}
