/* Suite materials: the materials file (record module): exact round trip, strict reader. */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include <anchordem/anchordem.h>
#include <anchordem/materials.h>

#include "suites.h"

static const char *tmp_path(void) { return "/tmp/ad_test_materials.txt"; }

static void write_text(const char *text)
{
    FILE *f = fopen(tmp_path(), "w");
    ck_assert_ptr_nonnull(f);
    fputs(text, f);
    fclose(f);
}

static ad_material_record regolith(void)
{
    ad_material_record r = ad_material_record_default();
    snprintf(r.name, sizeof r.name, "regolith");
    r.material = (ad_material_def){.shear_modulus_Pa = 1e8, .poisson_ratio = 0.3, .density_kg_m3 = 2600};
    r.contact.restitution = 0.4;
    r.contact.sliding_friction = 0.6;
    r.contact.rolling_friction = 1.0 / 3.0;
    r.contact.rolling_model = AD_ROLLING_C;
    r.contact_wall = r.contact;
    r.contact_wall.sliding_friction = 0.5;
    r.particle_radius_m = 0.002;
    r.has_bond = 1;
    r.bond.normal_stiffness_N_m3 = 2.5e9;
    r.bond.shear_stiffness_N_m3 = 1e9;
    r.bond.critical_normal_stress_Pa = 1.234567890123e5;
    r.bond.critical_shear_stress_Pa = 1.1e5;
    snprintf(r.note, sizeof r.note, "made by: examples/calibrate --all # a comment-like note");
    return r;
}

START_TEST(load_finds_a_material_by_name)
{
    ad_material_record r;
    ck_assert_int_eq(ad_materials_load("data/materials.txt", "gypsum", &r), AD_OK);
    ck_assert_str_eq(r.name, "gypsum");
    ck_assert_msg(r.has_bond && r.bond.critical_normal_stress_Pa > 1e6, "gypsum is bonded, sigma_c > 1 MPa");
    ck_assert_int_eq(ad_materials_load("data/materials.txt", "basalt", &r), AD_ERR_INVALID);
    ck_assert_ptr_nonnull(strstr(ad_last_error(), "'basalt'"));
    ck_assert_ptr_nonnull(strstr(ad_last_error(), "regolith"));
    ck_assert_int_eq(ad_materials_load("no/such/file.txt", "gypsum", &r), AD_ERR_IO);
    ck_assert_int_eq(ad_materials_load(NULL, "gypsum", &r), AD_ERR_NULL);
}
END_TEST

START_TEST(round_trip_is_exact)
{
    ad_material_record w[2] = {regolith(), regolith()};
    snprintf(w[1].name, sizeof w[1].name, "gypsum");
    w[1].has_bond = 0;
    w[1].material.poisson_ratio = 0.25;
    ck_assert_int_eq(ad_materials_write(tmp_path(), w, 2), AD_OK);
    ad_material_record r[4];
    int n = 0;
    ck_assert_int_eq(ad_materials_read(tmp_path(), r, 4, &n), AD_OK);
    ck_assert_int_eq(n, 2);
    const ad_material_record *a = ad_materials_find(r, n, "regolith");
    ck_assert_ptr_nonnull(a);
    ck_assert(memcmp(&a->material, &w[0].material, sizeof a->material) == 0);
    ck_assert(a->contact.rolling_friction == 1.0 / 3.0); /* 17 digits: the same bits */
    ck_assert_int_eq(a->contact.rolling_model, AD_ROLLING_C);
    ck_assert(a->contact_wall.sliding_friction == 0.5);
    ck_assert(a->bond.critical_normal_stress_Pa == 1.234567890123e5);
    ck_assert_str_eq(a->note, w[0].note);
    const ad_material_record *g = ad_materials_find(r, n, "gypsum");
    ck_assert_ptr_nonnull(g);
    ck_assert_int_eq(g->has_bond, 0);
    ck_assert_ptr_null(ad_materials_find(r, n, "basalt"));
    unlink(tmp_path());
}
END_TEST

static void expect_error(const char *text, ad_status code, const char *needle)
{
    write_text(text);
    ad_material_record r[2];
    int n = 7;
    ck_assert_int_eq(ad_materials_read(tmp_path(), r, 2, &n), code);
    ck_assert_int_eq(n, 0);
    ck_assert_msg(strstr(ad_last_error(), needle) != NULL, "message '%s' lacks '%s'", ad_last_error(), needle);
    unlink(tmp_path());
}

#define BASE "[soil]\ndensity_kg_m3 = 2600\nshear_modulus_Pa = 1e8\npoisson_ratio = 0.3\n" \
             "restitution = 0.4\nsliding_friction = 0.6\nrolling_friction = 0.3\nrolling_model = C\n"

START_TEST(reader_is_strict)
{
    write_text(BASE);
    ad_material_record r[2];
    int n;
    ck_assert_int_eq(ad_materials_read(tmp_path(), r, 2, &n), AD_OK);
    ck_assert(r[0].contact_wall.sliding_friction == 0.6); /* wall defaults to particle value */
    expect_error(BASE "colour = red\n", AD_ERR_FORMAT, ":9: unknown key 'colour'");
    expect_error(BASE "restitution = 0.5\n", AD_ERR_FORMAT, "given twice");
    expect_error("[soil]\ndensity_kg_m3 = 2600\n", AD_ERR_FORMAT, "required key 'shear_modulus_Pa'");
    expect_error(BASE "particle_radius_m = 2 mm\n", AD_ERR_FORMAT, "not a finite number");
    expect_error(BASE "particle_radius_m = nan\n", AD_ERR_FORMAT, "not a finite number");
    expect_error("[soil]\ndensity_kg_m3 = 2600\nshear_modulus_Pa = 1e8\npoisson_ratio = 0.6\n"
                 "restitution = 0.4\nsliding_friction = 0.6\nrolling_friction = 0.3\nrolling_model = C\n",
                 AD_ERR_INVALID, "poisson_ratio");
    expect_error(BASE "rolling_damping_ratio = -1\n", AD_ERR_INVALID, "rolling_damping_ratio");
    expect_error(BASE "bond_normal_stiffness_N_m3 = 1e9\n", AD_ERR_FORMAT, "'bond_shear_stiffness_N_m3'");
    expect_error(BASE BASE, AD_ERR_FORMAT, "appears twice");
    expect_error("density_kg_m3 = 2600\n", AD_ERR_FORMAT, "outside a [material] section");
    expect_error("[so il]\n", AD_ERR_FORMAT, "section name");
    expect_error(BASE "rolling_model = B\n", AD_ERR_FORMAT, "given twice");
    expect_error("[x]\nrolling_model = B\n", AD_ERR_FORMAT, "must be none, A or C");
    ck_assert_int_eq(ad_materials_read("/nonexistent/m.txt", r, 2, &n), AD_ERR_IO);
    ad_material_record bad = regolith();
    snprintf(bad.name, sizeof bad.name, "bad name");
    ck_assert_int_eq(ad_materials_write(tmp_path(), &bad, 1), AD_ERR_INVALID);
}
END_TEST

Suite *suite_materials(void)
{
    Suite *s = suite_create("materials");
    TCase *tc = tcase_create("file");
    tcase_set_timeout(tc, AD_TEST_TIMEOUT_S);
    tcase_add_test(tc, round_trip_is_exact);
    tcase_add_test(tc, load_finds_a_material_by_name);
    tcase_add_test(tc, reader_is_strict);
    suite_add_tcase(s, tc);
    return s;
}
