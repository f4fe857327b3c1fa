/* stable_region: the paper's main study — the critical anchoring force of a three-leg probe
 * for the directions of its Table 4, the stable anchoring region, the histories of
 * (horizontal 0°, vertical 60°), and report.md with the paper's findings checked one by one.
 * Every step is a library call: ad_anchoring_study_def_init, ad_anchoring_prepare,
 * ad_stable_region_run, ad_stable_region_report.
 *
 *   stable_region [--scale test|demo|paper] [--out DIR] [--threads N]
 *                 [--materials FILE] [--material NAME] [--journal FILE]
 *                 [--directions K] [--no-report]
 *                 [--inclination-deg D] [--trial-time S] [--resolution F]
 *
 * --journal FILE keeps a journal of finished trials: killed and started again with the same
 * arguments, the run skips every journaled trial and ends with the same outputs
 * (docs/study.md, "Resuming"). --directions K runs the first K directions of Table 4 only;
 * --no-report writes the region without the report's re-runs (quick checks).
 * --inclination-deg D sets the anchors' axis angle below the horizontal (default 60, the
 * paper's "60°"; 30 reads it from the vertical, docs/study.md §9.3); --trial-time S sets each
 * trial's time limit (default by scale: test 0.25, demo 0.3, paper 1 s); --resolution F the
 * bracket width in newtons (default by scale: 5 at demo scale, whose forces are a quarter of
 * the paper's; 10, the paper's ranges, at test and paper scale).
 *
 * Built with `make MPI=1` (mpicc, AD_MPI) and started as `mpirun -np R stable_region …`, the
 * directions are spread over the R ranks (direction i on rank i mod R, each rank with its
 * OpenMP threads and its own journal, FILE.rankN, default OUT/journal.txt): every rank
 * prepares the same bed, runs its share, and sends its journal to rank 0, which appends them
 * to FILE and runs the whole study from the journal (no trial runs twice), then writes the
 * outputs, bit-identical to the serial run's (docs/cluster.md).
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
#include <unistd.h>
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
            fprintf(stderr, "\nstable_region%s: %s: %s\n  %s\n", g_ranks > 1 ? " (a rank)" : "",   \
                    #call, ad_status_name(st_), ad_last_error());                                   \
            return fail_exit();                                                                     \
        }                                                                                           \
    } while (0)

static struct timespec t_start;

/* A number option: the whole argument must be a finite number. */
static int parse_number(const char *opt, const char *text, double *out)
{
    char *end;
    errno = 0;
    const double x = strtod(text, &end);
    if (end == text || *end != '\0' || errno == ERANGE || !isfinite(x)) {
        fprintf(stderr, "stable_region: %s '%s': not a number\n", opt, text);
        return 0;
    }
    *out = x;
    return 1;
}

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

#ifdef AD_MPI
/* The whole of a file (NULL and *n = 0 if absent), cut after its last newline (a torn last
 * line stays behind: the journal cuts it off itself when opened). */
static char *slurp(const char *path, long *n)
{
    *n = 0;
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    char *buf = NULL;
    if (fseek(f, 0, SEEK_END) == 0 && (*n = ftell(f)) >= 0 && fseek(f, 0, SEEK_SET) == 0 &&
        (buf = malloc((size_t)*n + 1)) && fread(buf, 1, (size_t)*n, f) != (size_t)*n) {
        free(buf);
        buf = NULL;
    }
    fclose(f);
    if (!buf)
        *n = 0;
    while (*n > 0 && buf[*n - 1] != '\n')
        (*n)--;
    return buf;
}

/* Sends text (n bytes) from rank 0 to every rank; returns the receiver's copy (owned). */
static char *bcast_text(char *text, long *n)
{
    MPI_Bcast(n, 1, MPI_LONG, 0, MPI_COMM_WORLD);
    if (g_rank > 0) {
        free(text);
        text = malloc((size_t)*n + 1);
        if (!text)
            MPI_Abort(MPI_COMM_WORLD, 1);
    }
    if (*n > 0)
        MPI_Bcast(text, (int)*n, MPI_CHAR, 0, MPI_COMM_WORLD);
    return text;
}

/* Writes a + b to path through a temporary file and a rename (a crash leaves one or the
 * other). */
static int write_two(const char *path, const char *a, long na, const char *b, long nb)
{
    char tmp[4300];
    snprintf(tmp, sizeof tmp, "%.4200s.tmp", path);
    FILE *f = fopen(tmp, "wb");
    int ok = f && fwrite(a, 1, (size_t)na, f) == (size_t)na && fwrite(b, 1, (size_t)nb, f) == (size_t)nb &&
             fflush(f) == 0 && fsync(fileno(f)) == 0;
    if (f)
        ok &= fclose(f) == 0;
    return ok && rename(tmp, path) == 0;
}

/* Does the text hold this exact line? */
static int has_line(const char *text, long n, const char *line, size_t len)
{
    for (long i = 0; i + (long)len <= n;) {
        const char *nl = memchr(text + i, '\n', (size_t)(n - i));
        const long end = nl ? nl - text : n;
        if ((size_t)(end - i) == len && memcmp(text + i, line, len) == 0)
            return 1;
        i = end + 1;
    }
    return 0;
}

/* Runs this rank's share of the directions (direction i on rank i mod R) with journal
 * FILE.rankN (rank 0: FILE). Before, every rank gets what FILE holds (so that a restart, even
 * with another rank count, runs nothing twice); after, rank 0 appends to FILE the lines of the
 * ranks' journals it does not hold yet. */
static int run_share(const ad_anchoring_study_def *def, const ad_bed *bed, const ad_probe *probe,
                     const char *journal, phase *sweep, long *all_run, long *all_journaled)
{
    ad_anchoring_study_def share = *def;
    share.n_directions = 0;
    for (int i = 0; i < def->n_directions; i++)
        if (i % g_ranks == g_rank) {
            share.horizontal_deg[share.n_directions] = def->horizontal_deg[i];
            share.vertical_deg[share.n_directions++] = def->vertical_deg[i];
        }
    share.closure = 0; /* rank 0 does it, in the whole study */
    char mine[4200];
    if (strlen(journal) > 4096) {
        fprintf(stderr, "stable_region: --journal path too long\n");
        return fail_exit();
    }
    if (g_rank == 0)
        snprintf(mine, sizeof mine, "%s", journal);
    else
        snprintf(mine, sizeof mine, "%.4096s.rank%d", journal, g_rank);
    share.journal_path = mine;
    /* FILE's trials into every rank's journal */
    long nbase = 0;
    char *base = g_rank == 0 ? slurp(journal, &nbase) : NULL;
    base = bcast_text(base, &nbase);
    int ok = 1;
    if (g_rank > 0 && nbase > 0) {
        long nold;
        char *old = slurp(mine, &nold);
        ok = write_two(mine, old ? old : "", nold, base, nbase);
        free(old);
    }
    free(base);
    if (!ok) {
        fprintf(stderr, "stable_region: cannot write '%s': %s\n", mine, strerror(errno));
        return fail_exit();
    }
    long run = 0, journaled = 0;
    if (share.n_directions > 0) {
        ad_stable_region part;
        CHECK(ad_stable_region_run(&share, bed, probe, g_rank == 0 ? progress : NULL, sweep, &part));
        run = part.trials_run;
        journaled = part.trials_journaled;
        ad_stable_region_free(&part);
    }
    fprintf(stderr, "\rrank %d: %d directions, %ld trials run, %ld from the journal%30s\n", g_rank,
            share.n_directions, run, journaled, "");
    MPI_Reduce(&run, all_run, 1, MPI_LONG, MPI_SUM, 0, MPI_COMM_WORLD);
    MPI_Reduce(&journaled, all_journaled, 1, MPI_LONG, MPI_SUM, 0, MPI_COMM_WORLD);
    /* the ranks' journals to rank 0 (closed by now: whole lines) */
    long len = 0;
    char *text = g_rank > 0 ? slurp(mine, &len) : NULL;
    int n = (int)len, *lens = NULL, *offs = NULL;
    char *all = NULL;
    if (g_rank == 0 && !(lens = calloc((size_t)g_ranks, sizeof *lens)))
        return fail_exit();
    MPI_Gather(&n, 1, MPI_INT, lens, 1, MPI_INT, 0, MPI_COMM_WORLD);
    long total = 0;
    if (g_rank == 0) {
        if (!(offs = calloc((size_t)g_ranks, sizeof *offs)))
            return fail_exit();
        for (int r = 0; r < g_ranks; r++) {
            offs[r] = (int)total;
            total += lens[r];
        }
        if (!(all = malloc((size_t)total + 1)))
            return fail_exit();
    }
    MPI_Gatherv(text, n, MPI_CHAR, all, lens, offs, MPI_CHAR, 0, MPI_COMM_WORLD);
    if (g_rank == 0 && total > 0) {
        /* the entry lines FILE lacks (a journal line is its own identity: key, values, CRC) */
        long nhave;
        char *have = slurp(journal, &nhave);
        char *add = malloc((size_t)total + 1);
        long nadd = 0;
        ok = add != NULL;
        for (long i = 0; ok && i < total;) {
            const char *nl = memchr(all + i, '\n', (size_t)(total - i));
            const long end = nl ? nl - all : total;
            const size_t l = (size_t)(end - i);
            /* headers only into an empty FILE */
            const int header = all[i] == '#', want = !header || nhave + nadd == 0;
            if (nl && l > 0 && want && !has_line(have, nhave, all + i, l) && !has_line(add, nadd, all + i, l)) {
                memcpy(add + nadd, all + i, l + 1);
                nadd += (long)l + 1;
            }
            i = end + 1;
        }
        ok = ok && write_two(journal, have ? have : "", nhave, add, nadd);
        if (!ok)
            fprintf(stderr, "stable_region: cannot add the ranks' journals to '%s': %s\n", journal, strerror(errno));
        free(have);
        free(add);
    }
    MPI_Bcast(&ok, 1, MPI_INT, 0, MPI_COMM_WORLD);
    if (!ok)
        return fail_exit();
    if (g_rank > 0)
        remove(mine); /* all in FILE now */
    free(text);
    free(lens);
    free(offs);
    free(all);
    return 0;
}
#endif

int main(int argc, char **argv)
{
#ifdef AD_MPI
    int provided;
    MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided);
    MPI_Comm_rank(MPI_COMM_WORLD, &g_rank);
    MPI_Comm_size(MPI_COMM_WORLD, &g_ranks);
#endif
    const char *scale_name = "demo", *out = "stable_region_out", *materials = "data/materials.txt";
    const char *material = "regolith", *journal = NULL;
    int threads = 0, n_dirs = 0, report = 1;
    double inclination_deg = NAN, trial_time_s = NAN, resolution_N = NAN;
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
        else if (!strcmp(a, "--journal") && v)
            journal = argv[++i];
        else if (!strcmp(a, "--directions") && v)
            n_dirs = atoi(argv[++i]);
        else if (!strcmp(a, "--no-report"))
            report = 0;
        else if (!strcmp(a, "--inclination-deg") && v) {
            if (!parse_number(a, argv[++i], &inclination_deg))
                return fail_exit();
        } else if (!strcmp(a, "--trial-time") && v) {
            if (!parse_number(a, argv[++i], &trial_time_s))
                return fail_exit();
        } else if (!strcmp(a, "--resolution") && v) {
            if (!parse_number(a, argv[++i], &resolution_N))
                return fail_exit();
        } else {
            if (g_rank == 0)
                fprintf(stderr, "usage: stable_region [--scale test|demo|paper] [--out DIR] [--threads N]\n"
                                "                     [--materials FILE] [--material NAME] [--journal FILE]\n"
                                "                     [--directions K] [--no-report]\n"
                                "                     [--inclination-deg D] [--trial-time S] [--resolution F]\n");
#ifdef AD_MPI
            MPI_Finalize();
#endif
            return strcmp(a, "--help") ? 2 : 0;
        }
    }
    clock_gettime(CLOCK_MONOTONIC, &t_start);
    ad_scale scale;
    CHECK(ad_scale_parse(scale_name, &scale));
    if (mkdir(out, 0777) != 0 && errno != EEXIST) {
        fprintf(stderr, "stable_region: cannot create --out '%s': %s\n", out, strerror(errno));
        return 1;
    }
    ad_material_record soil_rec;
    CHECK(ad_materials_load(materials, material, &soil_rec));
    const ad_material_record *soil = &soil_rec;
    ad_anchoring_study_def def;
    CHECK(ad_anchoring_study_def_init(&def, scale, soil));
    def.threads = threads;
    if (!isnan(inclination_deg)) /* checked with the probe def: (0, 90] */
        def.probe.anchor_inclination_deg = inclination_deg;
    if (!isnan(trial_time_s)) {
        if (!(trial_time_s > 0 && trial_time_s <= 100)) {
            fprintf(stderr, "stable_region: --trial-time %g; must be in (0, 100] s\n", trial_time_s);
            return fail_exit();
        }
        def.critical.trial.stop.max_time_s = trial_time_s;
    }
    if (!isnan(resolution_N)) {
        if (!(resolution_N >= 0.01 && resolution_N <= 1000)) {
            fprintf(stderr, "stable_region: --resolution %g; must be in [0.01, 1000] N\n", resolution_N);
            return fail_exit();
        }
        def.critical.resolution_N = resolution_N;
    }
    if (n_dirs < 0 || n_dirs > def.n_directions) {
        fprintf(stderr, "stable_region: --directions %d; must be in 1..%d\n", n_dirs, def.n_directions);
        return fail_exit();
    }
    if (n_dirs > 0)
        def.n_directions = n_dirs;
    char journal_default[4096];
    if (!journal && g_ranks > 1) { /* the ranks' results travel through journals */
        snprintf(journal_default, sizeof journal_default, "%s/journal.txt", out);
        journal = journal_default;
    }
    def.journal_path = journal;
    phase prep = {0.0, 0.1};
    def.bed.progress = g_rank == 0 ? progress : NULL;
    def.bed.user = &prep;
    ad_bed *bed;
    ad_probe *probe;
    ad_insert_report ins;
    CHECK(ad_anchoring_prepare(&def, &bed, &probe, &ins));
    if (g_rank == 0)
        fprintf(stderr, "\rprepared: %zu particles (%zu fine, %zu coarse, %zu carved), %zu bonds, surface "
                    "z %.4f m, footpads carry %.3g N, anchors %.3g N          \n",
            ins.particles, ins.fine_particles, ins.coarse_particles, ins.removed, ins.bonds,
            ins.surface_z_m, ins.footpad_force_N.z, ins.anchor_force_N.z);
    phase sweep = {0.1, 0.9};
    long share_run = 0, share_journaled = 0; /* over the ranks' shares (MPI) */
#ifdef AD_MPI
    if (g_ranks > 1) {
        if (run_share(&def, bed, probe, journal, &sweep, &share_run, &share_journaled))
            return 1;
        if (g_rank > 0) { /* rank 0 writes the outputs */
            ad_probe_destroy(probe);
            ad_bed_destroy(bed);
            MPI_Finalize();
            return 0;
        }
    }
#endif
    ad_stable_region region;
    CHECK(ad_stable_region_run(&def, bed, probe, progress, &sweep, &region));
    ad_study_report rep = {0};
    if (report) {
        phase rep_phase = {0.9, 1.0};
        progress(0.0, "histories and report", &rep_phase);
        CHECK(ad_stable_region_report(&def, &region, bed, probe, out, &rep));
    } else {
        CHECK(ad_stable_region_write(&region, out));
    }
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
    /* with ranks, the whole study on rank 0 reads every trial from the journal: count the shares */
    printf("ranks: %d\ntrials_run: %ld\ntrials_journaled: %ld\n", g_ranks, region.trials_run + share_run,
           g_ranks > 1 ? share_journaled : region.trials_journaled);
    if (report)
        printf("findings_reproduced: %d of %d\nreport: %s/report.md\n", rep.reproduced, rep.n_findings, out);
    printf("wall_time_s: %.0f\n", elapsed());
    ad_stable_region_free(&region);
    ad_probe_destroy(probe);
    ad_bed_destroy(bed);
#ifdef AD_MPI
    MPI_Finalize();
#endif
    return 0;
}
