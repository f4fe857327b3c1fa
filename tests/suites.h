/* One Check suite per module; check_main.c runs them all. */
#ifndef AD_TEST_SUITES_H
#define AD_TEST_SUITES_H
#include <check.h>
#include <stdlib.h>

Suite *suite_common(void);
Suite *suite_contact(void);
Suite *suite_bed(void);
Suite *suite_physics(void);
Suite *suite_record(void);
Suite *suite_bond(void);
Suite *suite_calib(void);
Suite *suite_materials(void);
Suite *suite_shapes(void);
Suite *suite_probe(void);
Suite *suite_study(void);
Suite *suite_scenario(void);
Suite *suite_validate(void);
Suite *suite_recording(void);
Suite *suite_checkpoint(void);
Suite *suite_journal(void);
Suite *suite_diagnose(void);
TCase *tcase_repose(void); /* added to the calib suite */

/* A tiny, short validation rig (test_journal.c): the regolith of data/materials.txt at 10 mm,
 * coarse 12 mm grains, a 75 mm half-width, 5 ms of settling, a pull of at most 30 ms at
 * 0.2 m/s sampled at 10 kHz; about 2 s of CPU a DEM run. */
struct ad_rig_def;
void test_tiny_rig(struct ad_rig_def *rig);

/* Per-case timeout in seconds (Check's default of 4 s is too short for physics cases);
 * CK_TIMEOUT_MULTIPLIER stretches it under sanitizers. */
#define AD_TEST_TIMEOUT_S 300

/* Assert |a − b| ≤ tol, with a message naming the quantity. */
#define ck_assert_close(a, b, tol, what)                                                      \
    do {                                                                                      \
        double ck_a_ = (a), ck_b_ = (b), ck_t_ = (tol);                                       \
        ck_assert_msg(fabs(ck_a_ - ck_b_) <= ck_t_, "%s: got %.9g, expected %.9g ± %.3g",     \
                      (what), ck_a_, ck_b_, ck_t_);                                           \
    } while (0)
/* Assert |a/b − 1| ≤ rel. */
#define ck_assert_rel(a, b, rel, what)                                                        \
    do {                                                                                      \
        double ck_a_ = (a), ck_b_ = (b), ck_r_ = (rel);                                       \
        ck_assert_msg(fabs(ck_a_ / ck_b_ - 1.0) <= ck_r_,                                      \
                      "%s: got %.9g, expected %.9g (rel. error %.3g > %.3g)", (what), ck_a_,   \
                      ck_b_, fabs(ck_a_ / ck_b_ - 1.0), ck_r_);                                \
    } while (0)
#endif
