/* Test runner: all suites in one SRunner. */
#include <math.h>
#include <stdio.h>

#include "suites.h"

int main(void)
{
    SRunner *sr = srunner_create(suite_common());
    srunner_add_suite(sr, suite_contact());
    srunner_add_suite(sr, suite_bed());
    srunner_add_suite(sr, suite_physics());
    srunner_add_suite(sr, suite_record());
    srunner_add_suite(sr, suite_bond());
    srunner_add_suite(sr, suite_calib());
    srunner_add_suite(sr, suite_materials());
    srunner_add_suite(sr, suite_shapes());
    srunner_add_suite(sr, suite_probe());
    srunner_add_suite(sr, suite_study());
    srunner_add_suite(sr, suite_scenario());
    srunner_add_suite(sr, suite_validate());
    srunner_add_suite(sr, suite_recording());
    srunner_add_suite(sr, suite_checkpoint());
    srunner_add_suite(sr, suite_journal());
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed == 0 ? EXIT_SUCCESS : EXIT_FAILURE;
}
