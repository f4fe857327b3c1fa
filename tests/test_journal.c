/* Journals of finished trials (docs/study.md, "Resuming"): values read back bit for bit; a
 * torn last line is ignored; a journal of another study is refused; a search killed with
 * SIGKILL half-way and started again runs only what is missing and ends bit-identical to an
 * uninterrupted one (a synthetic trial through the journaled critical-force search); then
 * real DEM: a test-scale sweep and critical-force search, and the repose and strength
 * calibrations, resumed from journals cut in the middle of a line. */
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <dirent.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <gsl/gsl_sort.h>

#include <anchordem/anchordem.h>
#include <anchordem/diagnose_rig.h>

#include "study/journal.h"
#include "study/study_internal.h"
#include "suites.h"

/* A fresh directory for a case's files. */
static void temp_dir(char *dir, size_t n)
{
    snprintf(dir, n, "/tmp/ad_journal_XXXXXX");
    ck_assert_msg(mkdtemp(dir) != NULL, "mkdtemp: %s", strerror(errno));
}

static void remove_dir(const char *dir, const char *const *files, int n)
{
    char p[512];
    for (int k = 0; k < n; k++) {
        snprintf(p, sizeof p, "%s/%s", dir, files[k]);
        remove(p);
    }
    rmdir(dir);
}

static int same_bits(double a, double b) { return memcmp(&a, &b, sizeof a) == 0; }

static long file_size(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 ? (long)st.st_size : -1;
}

static int count_lines(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return 0;
    int n = 0, c;
    while ((c = fgetc(f)) != EOF)
        n += c == '\n';
    fclose(f);
    return n;
}

static void append_bytes(const char *path, const char *bytes, size_t n)
{
    FILE *f = fopen(path, "ab");
    ck_assert_ptr_nonnull(f);
    ck_assert_uint_eq(fwrite(bytes, 1, n, f), n);
    fclose(f);
}

/* ---- the journal file ---- */

static const char *const NAMES[3] = {"a", "b", "c"};

START_TEST(values_read_back_bit_for_bit)
{
    char dir[64], path[128];
    temp_dir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/j.txt", dir);
    const double tricky[][3] = {{3.14159265358979323846, -0.0, 1e-310},          {NAN, -INFINITY, INFINITY},
                                {0.1 + 0.2, 1.0 / 3.0, -1e300}, {5e-324, 2.2250738585072014e-308, 123456789012345678.0},
                                {-NAN, 0.0, 1.0}};
    const int n = (int)(sizeof tricky / sizeof tricky[0]);
    ad_journal *j;
    ck_assert_int_eq(ad_journal_open(path, "test", 0x1234abcdULL, &j), AD_OK);
    char key[32];
    for (int k = 0; k < n; k++) {
        snprintf(key, sizeof key, "row k=%d", k);
        ck_assert_int_eq(ad_journal_put(j, key, NAMES, tricky[k], 3), AD_OK);
    }
    ad_journal_close(j);
    ck_assert_int_eq(count_lines(path), 1 + n);
    ck_assert_int_eq(ad_journal_open(path, "test", 0x1234abcdULL, &j), AD_OK);
    ad_journal_stats s;
    ad_journal_stats_get(j, &s);
    ck_assert_int_eq(s.entries, n);
    ck_assert_int_eq(s.ignored_lines, 0);
    for (int k = 0; k < n; k++) {
        double v[3];
        snprintf(key, sizeof key, "row k=%d", k);
        ck_assert_int_eq(ad_journal_get(j, key, NAMES, v, 3), 1);
        for (int c = 0; c < 3; c++) {
            if (isnan(tricky[k][c]))
                ck_assert_msg(isnan(v[c]) && !signbit(v[c]) == !signbit(tricky[k][c]), "NaN and its sign");
            else
                ck_assert_msg(same_bits(v[c], tricky[k][c]), "row %d value %d: %.17g read back as %.17g", k, c,
                              tricky[k][c], v[c]);
        }
    }
    double v[3];
    ck_assert_int_eq(ad_journal_get(j, "row k=99", NAMES, v, 3), 0);
    const char *other[1] = {"missing"};
    ck_assert_int_eq(ad_journal_get(j, "row k=0", other, v, 1), 0);
    ck_assert_int_eq(ad_journal_put(j, "bad | key", NAMES, tricky[0], 3), AD_ERR_INVALID);
    ad_journal_close(j);
    const char *files[] = {"j.txt"};
    remove_dir(dir, files, 1);
}
END_TEST

START_TEST(torn_last_line_is_ignored)
{
    char dir[64], path[128];
    temp_dir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/j.txt", dir);
    ad_journal *j;
    ck_assert_int_eq(ad_journal_open(path, "test", 7, &j), AD_OK);
    const double v0[3] = {1, 2, 3}, v1[3] = {4, 5, 6}, v2[3] = {7, 8, 9};
    ck_assert_int_eq(ad_journal_put(j, "t 0", NAMES, v0, 3), AD_OK);
    ck_assert_int_eq(ad_journal_put(j, "t 1", NAMES, v1, 3), AD_OK);
    const long before = file_size(path);
    ck_assert_int_eq(ad_journal_put(j, "t 2", NAMES, v2, 3), AD_OK);
    ad_journal_close(j);
    /* killed while writing "t 2": only part of its line reached the file */
    const long full = file_size(path);
    FILE *f = fopen(path, "rb");
    char *buf = malloc((size_t)full);
    ck_assert_uint_eq(fread(buf, 1, (size_t)full, f), (size_t)full);
    fclose(f);
    for (long cut = before + 1; cut < full; cut += 7) {
        ck_assert_int_eq(truncate(path, cut), 0);
        ck_assert_int_eq(ad_journal_open(path, "test", 7, &j), AD_OK);
        ad_journal_stats s;
        ad_journal_stats_get(j, &s);
        ck_assert_int_eq(s.entries, 2);
        ck_assert_int_eq(s.torn_tail, 1);
        ck_assert_int_eq(s.ignored_lines, 1);
        double v[3];
        ck_assert_int_eq(ad_journal_get(j, "t 2", NAMES, v, 3), 0);
        ck_assert_int_eq(ad_journal_get(j, "t 1", NAMES, v, 3), 1);
        ck_assert_msg(v[2] == 6, "an earlier line is intact");
        ad_journal_close(j);
        ck_assert_int_eq(file_size(path), before); /* the torn part is cut off */
        /* restore the whole file for the next cut */
        ck_assert_int_eq(truncate(path, 0), 0);
        append_bytes(path, buf, (size_t)full);
    }
    /* a torn tail then a new entry: the new line starts on a line of its own */
    ck_assert_int_eq(truncate(path, before + 12), 0);
    ck_assert_int_eq(ad_journal_open(path, "test", 7, &j), AD_OK);
    ck_assert_int_eq(ad_journal_put(j, "t 2", NAMES, v2, 3), AD_OK);
    ad_journal_close(j);
    ck_assert_int_eq(ad_journal_open(path, "test", 7, &j), AD_OK);
    ad_journal_stats s;
    ad_journal_stats_get(j, &s);
    ck_assert_int_eq(s.entries, 3);
    ck_assert_int_eq(s.ignored_lines, 0);
    ad_journal_close(j);
    /* a corrupt line inside (a flipped digit) fails its checksum and is skipped */
    f = fopen(path, "r+b");
    ck_assert_int_eq(fseek(f, before - 20, SEEK_SET), 0);
    const int c = fgetc(f);
    fseek(f, before - 20, SEEK_SET);
    fputc(c == '0' ? '1' : '0', f);
    fclose(f);
    ck_assert_int_eq(ad_journal_open(path, "test", 7, &j), AD_OK);
    ad_journal_stats_get(j, &s);
    ck_assert_int_eq(s.entries, 2);
    ck_assert_int_eq(s.ignored_lines, 1);
    ad_journal_close(j);
    /* concatenated journals of one study: the repeated header is accepted */
    char path2[160];
    snprintf(path2, sizeof path2, "%s/k.txt", dir);
    ck_assert_int_eq(ad_journal_open(path2, "test", 7, &j), AD_OK);
    const double v3[3] = {10, 11, 12};
    ck_assert_int_eq(ad_journal_put(j, "t 3", NAMES, v3, 3), AD_OK);
    ad_journal_close(j);
    f = fopen(path2, "rb");
    char more[512];
    const size_t nm = fread(more, 1, sizeof more, f);
    fclose(f);
    append_bytes(path, more, nm);
    ck_assert_int_eq(ad_journal_open(path, "test", 7, &j), AD_OK);
    ad_journal_stats_get(j, &s);
    ck_assert_int_eq(s.entries, 3);
    ad_journal_close(j);
    free(buf);
    const char *files[] = {"j.txt", "k.txt"};
    remove_dir(dir, files, 2);
}
END_TEST

START_TEST(another_study_is_refused)
{
    char dir[64], path[128], csv[128];
    temp_dir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/j.txt", dir);
    ad_journal *j;
    ck_assert_int_eq(ad_journal_open(path, "critical", 0x1111, &j), AD_OK);
    const double v[3] = {1, 2, 3};
    ck_assert_int_eq(ad_journal_put(j, "t 0", NAMES, v, 3), AD_OK);
    ad_journal_close(j);
    const long size = file_size(path);
    ck_assert_int_eq(ad_journal_open(path, "critical", 0x2222, &j), AD_ERR_INVALID);
    ck_assert_ptr_null(j);
    ck_assert_msg(strstr(ad_last_error(), "different") && strstr(ad_last_error(), "0000000000001111") &&
                      strstr(ad_last_error(), "0000000000002222"),
                  "the message gives both hashes: %s", ad_last_error());
    ck_assert_int_eq(ad_journal_open(path, "ucs-calibration", 0x1111, &j), AD_ERR_INVALID);
    ck_assert_int_eq(file_size(path), size); /* untouched */
    /* a line of another study inside a journal (two journals concatenated) */
    char path2[160];
    snprintf(path2, sizeof path2, "%s/k.txt", dir);
    ck_assert_int_eq(ad_journal_open(path2, "critical", 0x2222, &j), AD_OK);
    ck_assert_int_eq(ad_journal_put(j, "t 9", NAMES, v, 3), AD_OK);
    ad_journal_close(j);
    FILE *f = fopen(path2, "rb");
    char buf[512];
    const size_t n = fread(buf, 1, sizeof buf, f);
    fclose(f);
    const char *second = (const char *)memchr(buf, '\n', n) + 1; /* the entry line, without its header */
    append_bytes(path, second, n - (size_t)(second - buf));
    ck_assert_int_eq(ad_journal_open(path, "critical", 0x1111, &j), AD_ERR_INVALID);
    /* a short foreign line: the message quotes that line only, not what follows it (the
       quote once ran on into the next line, and past the end of the data: valgrind) */
    char path3[160];
    snprintf(path3, sizeof path3, "%s/short.txt", dir);
    ck_assert_int_eq(ad_journal_open(path3, "critical", 0x2222, &j), AD_OK);
    const char *one[1] = {"a"};
    const double v1[1] = {1};
    ck_assert_int_eq(ad_journal_put(j, "t", one, v1, 1), AD_OK);
    ad_journal_close(j);
    f = fopen(path3, "rb");
    const size_t n3 = fread(buf, 1, sizeof buf, f);
    fclose(f);
    const char *line3 = (const char *)memchr(buf, '\n', n3) + 1;
    ck_assert_msg(n3 - (size_t)(line3 - buf) < 60, "a line shorter than the quote (%zu bytes)", n3 - (size_t)(line3 - buf));
    char mixed[160];
    snprintf(mixed, sizeof mixed, "%s/mixed.txt", dir);
    ck_assert_int_eq(ad_journal_open(mixed, "critical", 0x1111, &j), AD_OK);
    ad_journal_close(j);
    append_bytes(mixed, line3, n3 - (size_t)(line3 - buf));
    append_bytes(mixed, "#MARKER after the foreign line\n", 31);
    ck_assert_int_eq(ad_journal_open(mixed, "critical", 0x1111, &j), AD_ERR_INVALID);
    ck_assert_msg(strstr(ad_last_error(), "MARKER") == NULL && strstr(ad_last_error(), "t | a=1") != NULL, "%s",
                  ad_last_error());
    remove(path3);
    remove(mixed);
    /* not a journal at all: refused, and left as it was */
    snprintf(csv, sizeof csv, "%s/data.csv", dir);
    f = fopen(csv, "w");
    fprintf(f, "time_s,force_N\n0,1\n0.1,2");
    fclose(f);
    ck_assert_int_eq(ad_journal_open(csv, "critical", 0x1111, &j), AD_ERR_FORMAT);
    ck_assert_int_eq(file_size(csv), 24);
    f = fopen(csv, "w");
    fprintf(f, "no newline at all");
    fclose(f);
    ck_assert_int_eq(ad_journal_open(csv, "critical", 0x1111, &j), AD_ERR_FORMAT);
    ck_assert_int_eq(file_size(csv), 17);
    const char *files[] = {"j.txt", "k.txt", "data.csv"};
    remove_dir(dir, files, 3);
}
END_TEST

/* ---- a synthetic trial through the journaled critical-force search ---- */

typedef struct synthetic {
    long runs;
    int sleep_ms;
} synthetic;

/* A probe that fails above 83.7 + h/2 + v/5 N; every result field depends on the load. */
static ad_status synthetic_trial(const ad_scenario_def *sd, const ad_bed *bed, const ad_probe *probe,
                                 ad_scenario_result *r, void *user)
{
    (void)bed;
    (void)probe;
    synthetic *s = user;
    s->runs++;
    if (s->sleep_ms > 0) {
        struct timespec t = {0, s->sleep_ms * 1000000L};
        nanosleep(&t, NULL);
    }
    const double thr = 83.7 + 0.5 * sd->load.horizontal_deg + 0.2 * sd->load.vertical_deg;
    memset(r, 0, sizeof *r);
    double F = sd->load.magnitude_N, t_fail = NAN;
    if (sd->load.profile == AD_LOAD_RAMP) {
        t_fail = thr / sd->load.rate_N_s;
        if (t_fail > sd->stop.max_time_s)
            t_fail = NAN;
        F = isnan(t_fail) ? sd->load.rate_N_s * sd->stop.max_time_s : thr;
    } else if (F > thr) {
        t_fail = 0.3 * thr / F;
    }
    const int failed = !isnan(t_fail);
    r->outcome = failed ? AD_OUTCOME_FAILED : (F < 0.9 * thr ? AD_OUTCOME_STABLE : AD_OUTCOME_TIME_LIMIT);
    r->end_time_s = failed ? t_fail : sd->stop.max_time_s * sqrt(F / (F + thr));
    r->failure_time_s = t_fail;
    r->anchors_out = failed ? 3 : 0;
    for (int k = 0; k < 3; k++) {
        r->anchor_out_time_s[k] = failed ? t_fail * (1 - 0.1 * k / 3.0) : NAN;
        r->pullout_order[k] = failed ? 2 - k : -1;
    }
    r->peak_anchoring_force_N = F * (1 + 1e-3 * sin(F));
    r->peak_time_s = 0.7 * r->end_time_s;
    r->max_displacement_m = failed ? 0.05 + 1e-4 * F : 1e-5 * F / 3;
    r->bonds_broken = (size_t)(7 * F);
    r->peak_rope_tension_N = -0.0;
    return AD_OK;
}

#define SWEEP 4
static const double SWEEP_H[SWEEP] = {0, 30, 60, 0}, SWEEP_V[SWEEP] = {0, 30, 60, 90};

static ad_critical_def synthetic_def(void)
{
    ad_critical_def d = ad_critical_def_default();
    d.trial.stop.max_time_s = 0.5;
    return d;
}

static ad_status synthetic_sweep(ad_journal *j, synthetic *s, ad_critical_result *out)
{
    const ad_critical_def d = synthetic_def();
    for (int i = 0; i < SWEEP; i++) {
        const ad_status st =
            ad_critical_force_journaled(&d, NULL, NULL, SWEEP_H[i], SWEEP_V[i], j, synthetic_trial, s, &out[i]);
        if (st != AD_OK)
            return st;
    }
    return AD_OK;
}

static void assert_same_result(const ad_scenario_result *a, const ad_scenario_result *b, const char *what)
{
    ck_assert_msg(a->outcome == b->outcome && a->anchors_out == b->anchors_out && a->bonds_broken == b->bonds_broken,
                  "%s: outcome, anchors out, bonds", what);
    const double x[] = {a->end_time_s,
                        a->failure_time_s,
                        a->anchor_out_time_s[0],
                        a->anchor_out_time_s[1],
                        a->anchor_out_time_s[2],
                        a->peak_anchoring_force_N,
                        a->peak_time_s,
                        a->max_displacement_m,
                        a->peak_rope_tension_N};
    const double y[] = {b->end_time_s,
                        b->failure_time_s,
                        b->anchor_out_time_s[0],
                        b->anchor_out_time_s[1],
                        b->anchor_out_time_s[2],
                        b->peak_anchoring_force_N,
                        b->peak_time_s,
                        b->max_displacement_m,
                        b->peak_rope_tension_N};
    for (int k = 0; k < (int)(sizeof x / sizeof x[0]); k++)
        ck_assert_msg(same_bits(x[k], y[k]) || (isnan(x[k]) && isnan(y[k])), "%s: field %d: %.17g vs %.17g", what,
                      k, x[k], y[k]);
    for (int k = 0; k < 3; k++)
        ck_assert_int_eq(a->pullout_order[k], b->pullout_order[k]);
}

static void assert_same_critical(const ad_critical_result *a, const ad_critical_result *b)
{
    ck_assert_msg(same_bits(a->bracket.stable_N, b->bracket.stable_N) &&
                      same_bits(a->bracket.failed_N, b->bracket.failed_N) && a->bracket.trials == b->bracket.trials,
                  "bracket %g–%g (%d trials) vs %g–%g (%d)", a->bracket.stable_N, a->bracket.failed_N, a->bracket.trials,
                  b->bracket.stable_N, b->bracket.failed_N, b->bracket.trials);
    ck_assert_msg(same_bits(a->ramp_estimate_N, b->ramp_estimate_N) || (isnan(a->ramp_estimate_N) && isnan(b->ramp_estimate_N)),
                  "ramp estimate %.17g vs %.17g", a->ramp_estimate_N, b->ramp_estimate_N);
    assert_same_result(&a->stable, &b->stable, "stable trial");
    assert_same_result(&a->failed, &b->failed, "failed trial");
}

START_TEST(killed_search_resumes_bit_identical)
{
    char dir[64], path[128];
    temp_dir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/sweep.journal", dir);
    /* the uninterrupted run, without a journal */
    synthetic ref_count = {0, 0};
    ad_critical_result ref[SWEEP];
    ck_assert_int_eq(synthetic_sweep(NULL, &ref_count, ref), AD_OK);
    /* enough trials that a kill half-way leaves some done and some to do in each run (the
       bracket search needs only two or three per direction from a good first guess) */
    ck_assert_msg(ref_count.runs >= 2 * SWEEP, "a few trials per direction (%ld)", ref_count.runs);
    /* a child runs the same sweep with the journal, slowly; it is killed half-way */
    const int kill_after = (int)(ref_count.runs / 2);
    fflush(NULL);
    const pid_t child = fork();
    ck_assert_int_ge(child, 0);
    if (child == 0) {
        synthetic s = {0, 20};
        ad_journal *j;
        if (ad_journal_open(path, "critical", 0xfeed, &j) != AD_OK)
            _exit(3);
        ad_critical_result out[SWEEP];
        synthetic_sweep(j, &s, out);
        _exit(4); /* not reached in time */
    }
    const struct timespec tick = {0, 1000000L};
    for (int waited = 0; count_lines(path) < 1 + kill_after && waited < 20000; waited++)
        nanosleep(&tick, NULL);
    kill(child, SIGKILL);
    int status;
    ck_assert_int_eq(waitpid(child, &status, 0), child);
    ck_assert_msg(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL, "the child was killed (status %d)", status);
    /* started again with the same arguments and journal */
    ad_journal *j;
    ck_assert_int_eq(ad_journal_open(path, "critical", 0xfeed, &j), AD_OK);
    ad_journal_stats js;
    ad_journal_stats_get(j, &js);
    ck_assert_msg(js.entries >= kill_after && js.entries < ref_count.runs, "killed mid-way: %ld of %ld trials journaled",
                  js.entries, ref_count.runs);
    synthetic again = {0, 0};
    ad_critical_result res[SWEEP];
    ck_assert_int_eq(synthetic_sweep(j, &again, res), AD_OK);
    ad_journal_close(j);
    ck_assert_msg(again.runs == ref_count.runs - js.entries, "runs only what is missing: %ld run, %ld journaled, %ld in all",
                  again.runs, js.entries, ref_count.runs);
    long journaled = 0;
    for (int i = 0; i < SWEEP; i++) {
        assert_same_critical(&res[i], &ref[i]);
        journaled += res[i].journaled;
    }
    ck_assert_int_eq(journaled, js.entries);
    /* a third start has nothing left to run */
    ck_assert_int_eq(ad_journal_open(path, "critical", 0xfeed, &j), AD_OK);
    synthetic none = {0, 0};
    ck_assert_int_eq(synthetic_sweep(j, &none, res), AD_OK);
    ad_journal_close(j);
    ck_assert_int_eq(none.runs, 0);
    for (int i = 0; i < SWEEP; i++)
        assert_same_critical(&res[i], &ref[i]);
    const char *files[] = {"sweep.journal"};
    remove_dir(dir, files, 1);
}
END_TEST

/* ---- a real DEM critical-force search at test scale ---- */

static ad_bed *g_bed;
static ad_probe *g_probe;
static ad_anchoring_study_def g_def;
static ad_status g_prep = AD_ERR_STATE;
static char g_prep_msg[400];

static void dem_setup(void)
{
    ad_material_record r = ad_material_record_default();
    snprintf(r.name, sizeof r.name, "soil");
    r.material = (ad_material_def){.shear_modulus_Pa = 1e8, .poisson_ratio = 0.3, .density_kg_m3 = 2600};
    r.contact = ad_contact_def_default();
    r.contact.restitution = 0.4;
    r.contact.sliding_friction = 0.6;
    r.contact_wall = r.contact;
    r.has_bond = 1;
    r.bond = ad_bond_model_def_default();
    r.bond.normal_stiffness_N_m3 = 5e9;
    r.bond.shear_stiffness_N_m3 = 2e9;
    r.bond.critical_normal_stress_Pa = r.bond.critical_shear_stress_Pa = 3e5;
    r.bond.damping_ratio = 0.1;
    g_prep = ad_anchoring_study_def_init(&g_def, AD_SCALE_TEST, &r);
    g_def.bed.prep_gravity_m_s2 = (ad_vec3){0, 0, -9.81};
    g_def.bed.settle_time_s = 0.05; /* the suite's budget: the journal, not the mechanics, is tested */
    if (g_prep == AD_OK)
        g_prep = ad_anchoring_prepare(&g_def, &g_bed, &g_probe, NULL);
    snprintf(g_prep_msg, sizeof g_prep_msg, "%s", ad_last_error());
}

static void dem_teardown(void)
{
    ad_probe_destroy(g_probe);
    ad_bed_destroy(g_bed);
    g_probe = NULL;
    g_bed = NULL;
}

static void count_trial(double force, const ad_scenario_result *r, void *user)
{
    (void)force;
    (void)r;
    ++*(long *)user;
}

/* Short trials (a ramp, then steps of a coarse grid) so that the search costs seconds. */
static ad_critical_def dem_def(long *runs)
{
    ad_critical_def d = g_def.critical;
    d.trial.stop.max_time_s = 0.02;
    d.trial.stop.stable_after_s = 0.005;
    d.trial.stop.stable_hold_s = 0.01;
    d.ramp_rate_N_s = 2e5;
    d.resolution_N = 400;
    d.max_N = 1e4;
    d.trial.threads = 1;
    d.on_trial = count_trial;
    d.on_trial_user = runs;
    return d;
}

/* Copies the header and the first n entry lines of a journal, then a torn part of the next. */
static void cut_journal(const char *from, const char *to, int n)
{
    FILE *f = fopen(from, "rb"), *g = fopen(to, "wb");
    ck_assert_msg(f && g, "cut_journal");
    int lines = 0, c;
    long torn = 0;
    while ((c = fgetc(f)) != EOF && torn < 40) {
        fputc(c, g);
        if (lines == 1 + n)
            torn++;
        lines += c == '\n';
    }
    fclose(f);
    fclose(g);
}

START_TEST(dem_search_resumes_bit_identical)
{
    ck_assert_msg(g_prep == AD_OK, "prepare: %s", g_prep_msg);
    char dir[64], path[128], part[128], crit[128];
    temp_dir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/sweep.journal", dir);
    snprintf(part, sizeof part, "%s/part.journal", dir);
    snprintf(crit, sizeof crit, "%s/critical.journal", dir);
    /* the sweep (one direction: a pull straight up), uninterrupted, journaled */
    long unused = 0;
    ad_anchoring_study_def sd = g_def;
    sd.critical = dem_def(&unused);
    sd.critical.on_trial = NULL;
    sd.n_directions = 1;
    sd.closure = 0;
    sd.threads = 1;
    sd.journal_path = path;
    ad_stable_region ref;
    ck_assert_msg(ad_stable_region_run(&sd, g_bed, g_probe, NULL, NULL, &ref) == AD_OK, "%s", ad_last_error());
    const long runs = ref.trials_run;
    ck_assert_int_eq(runs, ref.point[0].critical.bracket.trials + 1); /* the ramp and the steps */
    ck_assert_int_eq(ref.trials_journaled, 0);
    ck_assert_int_eq(count_lines(path), 1 + runs);
    ck_assert_msg(runs >= 3, "a ramp and at least two steps (%ld)", runs);
    /* killed after two trials, while writing the third line */
    cut_journal(path, part, 2);
    sd.journal_path = part;
    ad_stable_region res;
    ck_assert_msg(ad_stable_region_run(&sd, g_bed, g_probe, NULL, NULL, &res) == AD_OK, "%s", ad_last_error());
    ck_assert_int_eq(res.trials_journaled, 2);
    ck_assert_int_eq(res.trials_run, runs - 2);
    assert_same_critical(&res.point[0].critical, &ref.point[0].critical);
    ad_stable_region_free(&res);
    /* the same search alone (ad_critical_force, its own journal): the same trials */
    long runs2 = 0;
    ad_critical_def d = dem_def(&runs2);
    d.journal_path = crit;
    ad_critical_result one;
    ck_assert_msg(ad_critical_force(&d, g_bed, g_probe, 0, 0, &one) == AD_OK, "%s", ad_last_error());
    ck_assert_int_eq(runs2, runs);
    assert_same_critical(&one, &ref.point[0].critical);
    /* again: everything from the journal */
    long runs3 = 0;
    d = dem_def(&runs3);
    d.journal_path = crit;
    ck_assert_int_eq(ad_critical_force(&d, g_bed, g_probe, 0, 0, &one), AD_OK);
    ck_assert_int_eq(runs3, 0);
    ck_assert_int_eq(one.journaled, runs);
    assert_same_critical(&one, &ref.point[0].critical);
    /* another trial template: the journal is refused, not mixed */
    d.trial.stop.max_time_s = 0.03;
    ck_assert_int_eq(ad_critical_force(&d, g_bed, g_probe, 0, 0, &one), AD_ERR_INVALID);
    ck_assert_msg(strstr(ad_last_error(), "different") != NULL, "%s", ad_last_error());
    ck_assert_int_eq(runs3, 0);
    /* a sweep journal is not a critical-force journal */
    d = dem_def(&runs3);
    d.journal_path = path;
    ck_assert_int_eq(ad_critical_force(&d, g_bed, g_probe, 0, 0, &one), AD_ERR_INVALID);
    ad_stable_region_free(&ref);
    const char *files[] = {"sweep.journal", "part.journal", "critical.journal"};
    remove_dir(dir, files, 3);
}
END_TEST

/* ---- the calibrations ---- */

/* A tiny, short funnel (as tests/test_repose.c's API cases: not a meaningful angle). */
static ad_repose_def tiny_funnel(void)
{
    ad_repose_def d = ad_repose_def_default();
    d.particle.shear_modulus_Pa = 1e6;
    d.rayleigh_fraction = 0.3;
    d.count = 300;
    d.orifice_radius_m = 0.012;
    d.orifice_height_m = 0.02;
    d.top_radius_m = 0.03;
    d.funnel_height_m = 0.03;
    d.fill_time_s = 0.05;
    d.max_flow_time_s = 0.4;
    d.min_flow_time_s = 0.1;
    return d;
}

static void assert_same_repose(const ad_repose_calibration *a, const ad_repose_calibration *b)
{
    ck_assert_int_eq(a->evaluations, b->evaluations);
    for (int k = 0; k < a->evaluations; k++)
        ck_assert_msg(same_bits(a->eval_rolling[k], b->eval_rolling[k]) &&
                          same_bits(a->eval_sliding[k], b->eval_sliding[k]) &&
                          same_bits(a->eval_angle_deg[k], b->eval_angle_deg[k]),
                      "evaluation %d: (%.17g, %.17g) %.17g deg vs (%.17g, %.17g) %.17g deg", k, a->eval_rolling[k],
                      a->eval_sliding[k], a->eval_angle_deg[k], b->eval_rolling[k], b->eval_sliding[k],
                      b->eval_angle_deg[k]);
    const double x[] = {a->rolling_friction, a->sliding_friction, a->restitution, a->stats.angle_deg,
                        a->stats.angle_spread_deg, a->stats.azimuth_spread_deg, a->stats.height_fit_angle_deg,
                        a->stats.heap_particles};
    const double y[] = {b->rolling_friction, b->sliding_friction, b->restitution, b->stats.angle_deg,
                        b->stats.angle_spread_deg, b->stats.azimuth_spread_deg, b->stats.height_fit_angle_deg,
                        b->stats.heap_particles};
    for (int k = 0; k < (int)(sizeof x / sizeof x[0]); k++)
        ck_assert_msg(same_bits(x[k], y[k]), "figure %d: %.17g vs %.17g", k, x[k], y[k]);
    ck_assert_int_eq(a->stats.all_at_rest, b->stats.all_at_rest);
}

START_TEST(repose_calibration_resumes_bit_identical)
{
    char dir[64], path[128], part[128];
    temp_dir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/repose.journal", dir);
    snprintf(part, sizeof part, "%s/part.journal", dir);
    const ad_repose_def d = tiny_funnel();
    ad_repose_calibration_def c = ad_repose_calibration_def_default();
    c.seeds = 2;
    c.max_evaluations = 3;
    c.tolerance_deg = 4.9;
    c.target_deg = 20;
    c.journal_path = path;
    ad_repose_calibration ref, res;
    const ad_status st = ad_repose_calibrate(&d, &c, &ref);
    ck_assert_msg(st == AD_OK || st == AD_ERR_NOT_CONVERGED || st == AD_ERR_INVALID, "%s", ad_last_error());
    ck_assert_int_eq(ref.journaled_runs, 0);
    const int heaps = ref.evaluations * c.seeds;
    ck_assert_msg(heaps >= 2, "at least one evaluation (%d heaps)", heaps);
    ck_assert_int_eq(count_lines(path), 1 + heaps);
    /* a child runs the same calibration with its own journal, one heap after the other; it
       is killed with SIGKILL once the first heap is journaled */
    char killed[128];
    snprintf(killed, sizeof killed, "%s/killed.journal", dir);
    fflush(NULL);
    const pid_t child = fork();
    ck_assert_int_ge(child, 0);
    if (child == 0) {
        ad_repose_def d1 = d;
        d1.threads = 1; /* results do not depend on it, nor does the journal's def hash */
        ad_repose_calibration_def c1 = c;
        c1.journal_path = killed;
        ad_repose_calibration r;
        ad_repose_calibrate(&d1, &c1, &r);
        _exit(4); /* not reached in time */
    }
    const struct timespec tick = {0, 1000000L};
    for (int waited = 0; count_lines(killed) < 2 && waited < 200000; waited++)
        nanosleep(&tick, NULL);
    kill(child, SIGKILL);
    int status;
    ck_assert_int_eq(waitpid(child, &status, 0), child);
    ck_assert_msg(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL, "the child was killed (status %d)", status);
    const int kept = count_lines(killed) - 1;
    ck_assert_msg(kept >= 1 && kept < heaps, "killed mid-way: %d of %d heaps journaled", kept, heaps);
    /* started again on that journal: only the missing heaps run, the same calibration */
    c.journal_path = killed;
    ck_assert_int_eq(ad_repose_calibrate(&d, &c, &res), st);
    ck_assert_int_eq(res.journaled_runs, kept);
    assert_same_repose(&res, &ref);
    /* killed while writing the last heap's line */
    cut_journal(path, part, heaps - 1);
    c.journal_path = part;
    ck_assert_int_eq(ad_repose_calibrate(&d, &c, &res), st);
    ck_assert_int_eq(res.journaled_runs, heaps - 1);
    assert_same_repose(&res, &ref);
    /* everything from the journal */
    ck_assert_int_eq(ad_repose_calibrate(&d, &c, &res), st);
    ck_assert_int_eq(res.journaled_runs, heaps);
    assert_same_repose(&res, &ref);
    /* another funnel: refused */
    ad_repose_def other = d;
    other.count = 301;
    ck_assert_int_eq(ad_repose_calibrate(&other, &c, &res), AD_ERR_INVALID);
    ck_assert_msg(strstr(ad_last_error(), "different") != NULL, "%s", ad_last_error());
    const char *files[] = {"repose.journal", "part.journal", "killed.journal"};
    remove_dir(dir, files, 3);
}
END_TEST

START_TEST(ucs_calibration_resumes_bit_identical)
{
    char dir[64], path[128];
    temp_dir(dir, sizeof dir);
    snprintf(path, sizeof path, "%s/ucs.journal", dir);
    /* examples/calibrate's test-scale specimen: φ20 × 40 mm of 1.5–2 mm grains */
    ad_ucs_def d = ad_ucs_def_default();
    d.diameter_m = 0.02;
    d.height_m = 0.04;
    d.radius = ad_radius_uniform(0.0015, 0.002);
    d.platen_speed_m_s = 0.25 * d.height_m;
    d.journal_path = path;
    ad_ucs_calibration ref, res;
    /* a loose tolerance: one or two runs (the journal, not the fit, is tested) */
    const ad_status st = ad_ucs_calibrate_strength(&d, 1e5, 0.2, 3, &ref);
    ck_assert_msg(st == AD_OK || st == AD_ERR_NOT_CONVERGED, "%s", ad_last_error());
    ck_assert_int_eq(ref.journaled, 0);
    ck_assert_int_eq(count_lines(path), 1 + ref.runs);
    ck_assert_int_eq(ad_ucs_calibrate_strength(&d, 1e5, 0.2, 3, &res), st);
    ck_assert_int_eq(res.journaled, ref.runs); /* nothing run, not even the packing */
    ck_assert_int_eq(res.runs, ref.runs);
    ck_assert_msg(same_bits(res.critical_stress_Pa, ref.critical_stress_Pa) && same_bits(res.ucs_Pa, ref.ucs_Pa),
                  "sigma_c %.17g vs %.17g, UCS %.17g vs %.17g", res.critical_stress_Pa, ref.critical_stress_Pa,
                  res.ucs_Pa, ref.ucs_Pa);
    ad_ucs_def other = d;
    other.solid_fraction = 0.57;
    ck_assert_int_eq(ad_ucs_calibrate_strength(&other, 1e5, 0.2, 3, &res), AD_ERR_INVALID);
    const char *files[] = {"ucs.journal"};
    remove_dir(dir, files, 1);
}
END_TEST

/* ---- the diagnosis proof (ad_rig_prove): killed while its labs run, started again ---- */

/* the proof's log: labs started, and whether the bank was read back */
typedef struct proof_log {
    int labs, bank_read, pilot_read, floors_read;
} proof_log;

static void proof_logged(const char *line, void *user)
{
    proof_log *l = user;
    l->labs += strncmp(line, "proof: lab ", 11) == 0;
    l->bank_read += strstr(line, "bank read back") != NULL;
    l->pilot_read += strstr(line, "read back from bank/pilot_cast") != NULL;
    l->floors_read += strstr(line, "floors read back from bank/floors.txt") != NULL;
}

/* A tiny, short rig (coarse 12 mm grains, 5 ms of settling, a pull of at most 30 ms at 0.2 m/s; the
   regolith of data/materials.txt, whose soft bonds allow a longer time step than gypsum's):
   about 2 s of CPU a DEM run. One model seed and the two T effects sensor and rope keep the
   bank to one run, so a proof of 4 cases is 5 DEM runs. Not a meaningful proof: its resuming
   is tested. */
void test_tiny_rig(ad_rig_def *rig)
{
    ad_material_record recs[8];
    int n = 0;
    ck_assert_int_eq(ad_materials_read("data/materials.txt", recs, 8, &n), AD_OK);
    const ad_material_record *soil = ad_materials_find(recs, n, "regolith");
    ck_assert_ptr_nonnull(soil);
    ck_assert_int_eq(ad_rig_def_init(rig, AD_SCALE_TEST, soil, 0.01), AD_OK);
    rig->bed.coarse = ad_radius_constant(0.012);
    rig->bed.half_width_m = 0.075;
    rig->bed.settle_time_s = 0.005;
    rig->max_time_s = 0.03;
    rig->rope_speed_m_s = 0.2;
    rig->sample_rate_Hz = 10000; /* enough points in the ~10 ms until the anchors are out */
}

static ad_rig_proof_def tiny_proof(ad_rig_def *rig, proof_log *log)
{
    test_tiny_rig(rig);
    ad_rig_proof_def d = ad_rig_proof_def_default();
    d.model = rig;
    d.cases = 4;
    d.sensor.sample_rate_Hz = 10000;
    d.diagnose.seeds = 1;
    d.diagnose.final_run = 0;
    d.diagnose.threads = 1; /* the labs one after the other: the kill finds some done */
    d.diagnose.diagnosis.effects = (1u << AD_EFFECT_SENSOR) | (1u << AD_EFFECT_ROPE);
    d.diagnose.diagnosis.bootstrap_sets = 10;
    d.calibrate_emulator_noise = 1; /* the noise term's scale from the pilot cast, resumed alike */
    d.floor_dem = 0; /* the transforms' floors: a DEM run per step is dem_planted_floors_kept's */
    d.diagnose.log = proof_logged;
    d.diagnose.user = log;
    return d;
}

/* Every planted parameter in answers.csv within the report's plant_max (the catalogue's bounds):
 * returns the number of planted parameters checked. */
static int planted_within_cap(const char *dir, const ad_rig_proof_report *rep)
{
    char path[200], line[1024];
    snprintf(path, sizeof path, "%s/answers.csv", dir);
    FILE *f = fopen(path, "r");
    ck_assert_ptr_nonnull(f);
    int checked = 0;
    while (fgets(line, sizeof line, f)) {
        if (line[0] == '#' || !strncmp(line, "case,", 5))
            continue;
        char *fld[20] = {0};
        int nf = 0;
        for (char *t = strtok(line, ",\n"); t && nf < 20; t = strtok(NULL, ",\n"))
            fld[nf++] = t;
        ck_assert_int_ge(nf, 12);
        for (int slot = 0; slot < 2; slot++) {
            const char *name = fld[2 + 5 * slot];
            int e = -1;
            for (int q = 0; q < AD_EFFECT_COUNT; q++)
                if (!strcmp(name, ad_effect_name(q)))
                    e = q;
            if (e < 0)
                continue; /* none */
            const int k = atoi(fld[3 + 5 * slot]);
            const double v = atof(fld[4 + 5 * slot + k]);
            ad_effect_param p;
            ck_assert_int_eq(ad_effect_param_info(e, k, &p), AD_OK);
            const double dist = p.log_scale ? fabs(log(v / p.null_value)) : fabs(v - p.null_value);
            ck_assert_msg(isfinite(rep->floor[e][k]) && rep->plant_max[e][k] >= rep->floor[e][k],
                          "%s.%s planted with floor %g, cap %g", name, p.name, rep->floor[e][k], rep->plant_max[e][k]);
            ck_assert_msg(dist <= rep->plant_max[e][k] * (1 + 1e-9), "%s.%s planted at %.6g from its null value, cap %.6g",
                          name, p.name, dist, rep->plant_max[e][k]);
            checked++;
        }
    }
    fclose(f);
    return checked;
}

/* case files written (complete: ad_recording_write renames them into place) */
static int count_cases(const char *dir)
{
    char sub[160];
    snprintf(sub, sizeof sub, "%s/cases", dir);
    DIR *dd = opendir(sub);
    int n = 0;
    struct dirent *e;
    while (dd && (e = readdir(dd)))
        n += strlen(e->d_name) == 12 && !strncmp(e->d_name, "case_", 5) && !strcmp(e->d_name + 8, ".csv");
    if (dd)
        closedir(dd);
    return n;
}

static void remove_tree(const char *path)
{
    struct stat sb;
    if (lstat(path, &sb) != 0)
        return;
    if (S_ISDIR(sb.st_mode)) {
        DIR *dd = opendir(path);
        struct dirent *e;
        char sub[600];
        while (dd && (e = readdir(dd))) {
            if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, ".."))
                continue;
            snprintf(sub, sizeof sub, "%s/%s", path, e->d_name);
            remove_tree(sub);
        }
        if (dd)
            closedir(dd);
        rmdir(path);
    } else
        remove(path);
}

static int timing_line(const char *line, int skip)
{
    return skip && (!strncmp(line, "proof_seconds:", 14) || !strncmp(line, "Wall time:", 10));
}

/* the two files agree byte for byte, but for the wall-time lines if skip */
static void assert_same_file(const char *a, const char *b, int skip)
{
    FILE *fa = fopen(a, "r"), *fb = fopen(b, "r");
    ck_assert_msg(fa && fb, "open %s and %s", a, b);
    char la[4096], lb[4096];
    int line = 0;
    for (;;) {
        char *ra, *rb;
        do
            ra = fgets(la, sizeof la, fa);
        while (ra && timing_line(la, skip));
        do
            rb = fgets(lb, sizeof lb, fb);
        while (rb && timing_line(lb, skip));
        line++;
        ck_assert_msg(!ra == !rb, "%s and %s: different lengths (line %d)", a, b, line);
        if (!ra)
            break;
        ck_assert_msg(!strcmp(la, lb), "%s line %d: '%s' vs '%s'", b, line, lb, la);
    }
    fclose(fa);
    fclose(fb);
}

START_TEST(killed_proof_resumes_bit_identical)
{
    char dir[64], ref_dir[128], run_dir[128], a[300], b[300];
    temp_dir(dir, sizeof dir);
    snprintf(ref_dir, sizeof ref_dir, "%s/ref", dir);
    snprintf(run_dir, sizeof run_dir, "%s/run", dir);
    ad_rig_def rig;
    proof_log log = {0, 0, 0, 0};
    const ad_rig_proof_def d = tiny_proof(&rig, &log);
    /* the uninterrupted proof */
    ad_rig_proof_report ref, res;
    ck_assert_msg(ad_rig_prove(&d, NULL, ref_dir, &ref) == AD_OK, "%s", ad_last_error());
    ck_assert_int_eq(log.labs, d.cases);
    ck_assert_int_eq(log.bank_read, 0);
    ck_assert_int_eq(log.pilot_read, 0);
    /* no parameter planted beyond its cap, the catalogue's bound; the gain's cap 0.8 ln 1.25 (log1p: `log` is the proof log here) */
    ck_assert_int_ge(planted_within_cap(ref_dir, &ref), 1);
    if (isfinite(ref.floor[AD_EFFECT_SENSOR][1]))
        ck_assert_msg(fabs(ref.plant_max[AD_EFFECT_SENSOR][1] - 0.8 * log1p(0.25)) < 1e-12, "gain cap %.17g",
                      ref.plant_max[AD_EFFECT_SENSOR][1]);
    /* every case recording declares the model's rig and a sensor as calibrated: the planted
       rope, sensor settings and disturbances are in answers.csv only */
    for (int i = 0; i < d.cases; i++) {
        snprintf(a, sizeof a, "%s/cases/case_%03d.csv", ref_dir, i);
        ad_recording *cr = NULL;
        ad_read_error re;
        ck_assert_msg(ad_recording_read(a, &cr, &re) == AD_OK, "%s", ad_last_error());
        double k = 0, slack = -1;
        ck_assert_int_eq(ad_recording_meta_double(cr, "rope_stiffness_N_m", &k), AD_OK);
        ck_assert_int_eq(ad_recording_meta_double(cr, "rope_slack_m", &slack), AD_OK);
        ck_assert_msg(k == rig.rope_stiffness_N_m && slack == rig.rope_slack_m, "case %d declares rope %.17g N/m, "
                      "slack %.17g m; the model's %.17g, %.17g", i, k, slack, rig.rope_stiffness_N_m, rig.rope_slack_m);
        const char *sensor = ad_recording_meta(cr, "sensor");
        ck_assert_msg(sensor && !strncmp(sensor, "as calibrated: gain 1, offset 0 N, delay 0 s;", 45) &&
                      !strstr(sensor, "disturbance"), "case %d: sensor '%s'", i, sensor ? sensor : "(none)");
        ad_recording_destroy(cr);
    }
    /* the term's scale: the pilot's excess over the term where that is above 1, else 1 */
    ck_assert_msg(ref.pilot_term_N > 0, "the tiny rig's strength bank gives an emulator term");
    const double want = ref.pilot_excess_N > ref.pilot_term_N ? ref.pilot_excess_N / ref.pilot_term_N : 1.0;
    ck_assert_msg(fabs(ref.emulator_noise_scale - fmin(100.0, want)) <= 1e-12 * want,
                  "scale %.17g for excess %.6g N over term %.6g N", ref.emulator_noise_scale, ref.pilot_excess_N,
                  ref.pilot_term_N);
    /* the floors' pilot casts: labs without effects, of casts no case has (lab_seed0 - 1 - j),
       their bonds exp(±strength_prior_sd) = exp(±0.05) off the model's (+ for even j) */
    ck_assert_int_eq(ref.floor_pilots, d.floor_pilots);
    for (int j = 0; j < d.floor_pilots; j++) {
        char name[40];
        if (j)
            snprintf(name, sizeof name, "pilot_cast_%d.csv", j);
        else
            snprintf(name, sizeof name, "pilot_cast.csv");
        snprintf(a, sizeof a, "%s/bank/%s", ref_dir, name);
        ad_recording *pc = NULL;
        ad_read_error re;
        ck_assert_msg(ad_recording_read(a, &pc, &re) == AD_OK, "%s", ad_last_error());
        long seed = 0;
        ck_assert_int_eq(ad_recording_meta_int(pc, "packing_seed", &seed), AD_OK);
        ck_assert_int_eq(seed, (long)d.lab_seed0 - 1 - j);
        ck_assert_int_eq((long)ref.pilot_seed[j], seed);
        const char *key = ad_recording_meta(pc, "pilot_key");
        ck_assert_ptr_nonnull(key);
        double f = 0;
        ck_assert_int_eq(sscanf(strstr(key, "strength ") + 9, "%lf", &f), 1);
        const double want_f = exp((j % 2 ? -1 : 1) * d.diagnose.diagnosis.strength_prior_sd);
        ck_assert_msg(fabs(f - want_f) < 1e-12 && fabs(ref.pilot_strength[j] - want_f) < 1e-12,
                      "pilot %d strength x %.17g (report %.17g), want %.17g", j, f, ref.pilot_strength[j], want_f);
        ad_recording_destroy(pc);
    }
    /* each floor the median of the pilots' own (those whose null is not taken for the effect,
       at least half of them; the upper median), and the threshold the pilots' median */
    for (int e = 0; e < AD_EFFECT_COUNT; e++)
        for (int k = 0; k < ad_effect_param_count(e); k++) {
            double v[AD_RIG_PROOF_MAX_PILOTS];
            int m = 0;
            for (int j = 0; j < ref.floor_pilots; j++)
                if (!isnan(ref.floor_pilot[j][e][k]))
                    v[m++] = ref.floor_pilot[j][e][k];
            gsl_sort(v, 1, (size_t)m);
            const double want = m > 0 && 2 * m >= ref.floor_pilots && isfinite(v[m / 2]) ? v[m / 2] : NAN;
            ck_assert_msg(same_bits(ref.floor[e][k], want) || (isnan(want) && isnan(ref.floor[e][k])),
                          "%s.%d: floor %.17g, the pilots' median %.17g", ad_effect_name(e), k, ref.floor[e][k], want);
        }
    /* a floor_pilots or floor_dem out of range is refused with a message, before anything is run */
    {
        ad_rig_proof_def bad = d;
        bad.floor_pilots = 0;
        ad_rig_proof_report r;
        ck_assert_int_eq(ad_rig_prove(&bad, NULL, ref_dir, &r), AD_ERR_INVALID);
        ck_assert_ptr_nonnull(strstr(ad_last_error(), "floor_pilots = 0; must be in 1..8"));
        bad.floor_pilots = AD_RIG_PROOF_MAX_PILOTS + 1;
        ck_assert_int_eq(ad_rig_prove(&bad, NULL, ref_dir, &r), AD_ERR_INVALID);
        ck_assert_ptr_nonnull(strstr(ad_last_error(), "floor_pilots = 9; must be in 1..8"));
        bad = d;
        bad.floor_dem = 2;
        ck_assert_int_eq(ad_rig_prove(&bad, NULL, ref_dir, &r), AD_ERR_INVALID);
        ck_assert_ptr_nonnull(strstr(ad_last_error(), "floor_dem = 2; must be 0 or 1"));
    }
    /* a child runs the same proof; it is killed once two labs are written */
    fflush(NULL);
    const pid_t child = fork();
    ck_assert_int_ge(child, 0);
    if (child == 0) {
        ad_rig_proof_report r;
        ad_rig_prove(&d, NULL, run_dir, &r);
        _exit(4); /* not reached in time */
    }
    /* polled every millisecond until two labs are written, for up to an hour: under
       valgrind (make check-valgrind) the child runs some 40x slower, and the 200 s this wait
       allowed before ran out before its first lab (0 of 4 case files, session 8) */
    const struct timespec tick = {0, 1000000L};
    for (long waited = 0; count_cases(run_dir) < 2 && waited < 3600000L; waited++)
        nanosleep(&tick, NULL);
    kill(child, SIGKILL);
    int status;
    ck_assert_int_eq(waitpid(child, &status, 0), child);
    ck_assert_msg(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL, "the child was killed (status %d)", status);
    const int kept = count_cases(run_dir);
    ck_assert_msg(kept >= 2 && kept < d.cases, "killed while its labs ran: %d of %d case files", kept, d.cases);
    /* started again with the same arguments: the bank read back, only the missing labs run */
    log = (proof_log){0, 0, 0, 0};
    ck_assert_msg(ad_rig_prove(&d, NULL, run_dir, &res) == AD_OK, "%s", ad_last_error());
    ck_assert_int_eq(log.bank_read, 1);
    ck_assert_int_eq(log.pilot_read, d.floor_pilots);
    ck_assert_int_eq(log.floors_read, 1); /* written before the first lab ran */
    ck_assert_int_eq(log.labs, d.cases - kept);
    /* the same result as the uninterrupted proof: the report (but its wall time), the
       answers, every case file and every case's diagnosis */
    ck_assert_str_eq(res.answers_hash, ref.answers_hash);
    ck_assert_int_eq(memcmp(res.floor, ref.floor, sizeof ref.floor), 0);
    ck_assert_int_eq(memcmp(res.floor_pilot, ref.floor_pilot, sizeof ref.floor_pilot), 0);
    ck_assert_int_eq(memcmp(res.plant_max, ref.plant_max, sizeof ref.plant_max), 0);
    ck_assert_msg(same_bits(res.floor_threshold, ref.floor_threshold), "the resumed proof's threshold");
    ck_assert_msg(same_bits(res.emulator_noise_scale, ref.emulator_noise_scale), "the resumed proof's term scale");
    ck_assert_msg(same_bits(res.rms_before_median_N, ref.rms_before_median_N) &&
                      same_bits(res.rms_after_median_N, ref.rms_after_median_N),
                  "median RMS %.17g, %.17g vs %.17g, %.17g", res.rms_before_median_N, res.rms_after_median_N,
                  ref.rms_before_median_N, ref.rms_after_median_N);
    snprintf(a, sizeof a, "%s/proof.md", ref_dir);
    snprintf(b, sizeof b, "%s/proof.md", run_dir);
    assert_same_file(a, b, 1);
    snprintf(a, sizeof a, "%s/answers.csv", ref_dir);
    snprintf(b, sizeof b, "%s/answers.csv", run_dir);
    assert_same_file(a, b, 0);
    for (int i = 0; i < d.cases; i++) {
        snprintf(a, sizeof a, "%s/cases/case_%03d.csv", ref_dir, i);
        snprintf(b, sizeof b, "%s/cases/case_%03d.csv", run_dir, i);
        assert_same_file(a, b, 0);
        snprintf(a, sizeof a, "%s/cases/case_%03d/diagnosis.md", ref_dir, i);
        snprintf(b, sizeof b, "%s/cases/case_%03d/diagnosis.md", run_dir, i);
        assert_same_file(a, b, 0);
    }
    /* a third start runs no lab */
    log = (proof_log){0, 0, 0, 0};
    ck_assert_int_eq(ad_rig_prove(&d, NULL, run_dir, &res), AD_OK);
    ck_assert_int_eq(log.labs, 0);
    ck_assert_str_eq(res.answers_hash, ref.answers_hash);
    remove_tree(dir);
}
END_TEST

/* The simulator options' floors measured on pilots run in DEM with the option on (floor_dem,
 * the default) and through the fitter's transform of the pilot cast (0), on the tiny rig's
 * one pilot. A rope's slack delays the loading by slack / rope speed, which the transform (a
 * shift in time) has exactly, so the two slack floors agree within a factor 2 (here 2.26 µm
 * in DEM against 2.52 µm; at test scale 21.4 against 19.2 µm and 4.67 against 4.5 µm, and
 * 163 against 79.4 µm on the third pilot, a cast 1.05 as strong: docs/diagnosis.md §13). The rope stiffness's floors differ fivefold here (0.084
 * against 0.016, log) and are not compared: DEM changes the break sequence. The floors are
 * kept in bank/floors.txt: read back bit for bit by a proof with the same settings, measured
 * again when a setting they depend on changes (floor_dem, floor_named here). The figures above
 * are the floors where the candidate is accepted; named (the default since session 18), the
 * slack's are the same in DEM. */
START_TEST(dem_planted_floors_kept)
{
    char dir[64];
    temp_dir(dir, sizeof dir);
    ad_rig_def rig;
    proof_log log = {0, 0, 0, 0};
    ad_rig_proof_def d = tiny_proof(&rig, &log);
    d.floor_pilots = 1;
    d.stop_after_bank = 1; /* the floors and the answers; no lab */
    d.diagnose.diagnosis.effects = 1u << AD_EFFECT_ROPE;
    d.diagnose.threads = 2; /* the stiffness's and the slack's searches side by side */
    ad_rig_proof_report tr, dem, again;
    d.floor_dem = 0;
    ck_assert_msg(ad_rig_prove(&d, NULL, dir, &tr) == AD_OK, "%s", ad_last_error());
    ck_assert_int_eq(log.floors_read, 0);
    d.floor_dem = 1;
    ck_assert_msg(ad_rig_prove(&d, NULL, dir, &dem) == AD_OK, "%s", ad_last_error());
    ck_assert_int_eq(log.floors_read, 0); /* another setting: measured again */
    ck_assert_int_eq(log.bank_read, 1);
    const double st = tr.floor[AD_EFFECT_ROPE][1], sd = dem.floor[AD_EFFECT_ROPE][1];
    ck_assert_msg(isfinite(st) && isfinite(sd) && sd >= 0.5 * st && sd <= 2.0 * st,
                  "slack floor %.4g m in DEM, %.4g m through the transform", sd, st);
    ck_assert_msg(ad_rig_prove(&d, NULL, dir, &again) == AD_OK, "%s", ad_last_error());
    ck_assert_int_eq(log.floors_read, 1);
    ck_assert_int_eq(memcmp(again.floor, dem.floor, sizeof dem.floor), 0);
    ck_assert_int_eq(memcmp(again.floor_pilot, dem.floor_pilot, sizeof dem.floor_pilot), 0);
    ck_assert_int_eq(memcmp(again.plant_max, dem.plant_max, sizeof dem.plant_max), 0);
    ck_assert_msg(same_bits(again.floor_threshold, dem.floor_threshold) &&
                      same_bits(again.emulator_noise_scale, dem.emulator_noise_scale) &&
                      same_bits(again.pilot_excess_N, dem.pilot_excess_N),
                  "the kept floors' threshold and noise scale");
    ck_assert_str_eq(again.answers_hash, dem.answers_hash);
    /* the floors where the candidate is only accepted (floor_named = 0): named implies
       accepted at every step of the same bisection, so a named floor is never below it. The
       slack's transform (a shift in time) is exact: named where accepted, 2.26 µm both. The
       stiffness's spring leaves DEM's break sequence in the residual: accepted at 0.084 (log),
       never named within its bounds */
    d.floor_named = 0;
    ad_rig_proof_report acc;
    ck_assert_msg(ad_rig_prove(&d, NULL, dir, &acc) == AD_OK, "%s", ad_last_error());
    ck_assert_int_eq(log.floors_read, 1); /* another setting: measured again */
    const double *fn = dem.floor_pilot[0][AD_EFFECT_ROPE], *fa = acc.floor_pilot[0][AD_EFFECT_ROPE];
    ck_assert_msg(isfinite(fa[0]) && fn[0] > fa[0], "stiffness floor %.4g named, %.4g accepted", fn[0], fa[0]);
    ck_assert_msg(isfinite(fn[1]) && fn[1] >= fa[1], "slack floor %.4g m named, %.4g m accepted", fn[1], fa[1]);
    remove_tree(dir);
}
END_TEST

Suite *suite_journal(void)
{
    Suite *s = suite_create("journal");
    TCase *t = tcase_create("journal file");
    tcase_add_test(t, values_read_back_bit_for_bit);
    tcase_add_test(t, torn_last_line_is_ignored);
    tcase_add_test(t, another_study_is_refused);
    tcase_add_test(t, killed_search_resumes_bit_identical);
    suite_add_tcase(s, t);
    TCase *dem = tcase_create("DEM search");
    tcase_set_timeout(dem, AD_TEST_TIMEOUT_S);
    tcase_add_unchecked_fixture(dem, dem_setup, dem_teardown);
    tcase_add_test(dem, dem_search_resumes_bit_identical);
    suite_add_tcase(s, dem);
    TCase *cal = tcase_create("calibrations");
    tcase_set_timeout(cal, AD_TEST_TIMEOUT_S);
    tcase_add_test(cal, repose_calibration_resumes_bit_identical);
    tcase_add_test(cal, ucs_calibration_resumes_bit_identical);
    suite_add_tcase(s, cal);
    TCase *pr = tcase_create("diagnosis proof");
    tcase_set_timeout(pr, AD_TEST_TIMEOUT_S);
    tcase_add_test(pr, killed_proof_resumes_bit_identical);
    suite_add_tcase(s, pr);
    TCase *fl = tcase_create("proof floors");
    tcase_set_timeout(fl, AD_TEST_TIMEOUT_S);
    tcase_add_test(fl, dem_planted_floors_kept);
    suite_add_tcase(s, fl);
    return s;
}
