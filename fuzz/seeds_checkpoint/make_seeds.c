/* Writes the seed checkpoints of the checkpoint fuzz harness into the folder given (default
 * fuzz/seeds_checkpoint): small beds covering every section — a fresh bed (no list yet), a
 * stepped bed with rolling springs, walls of every kind and a mesh shape, and a bonded bed
 * with a probe attached. Run by `make fuzz-seeds`; only public API calls. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include <anchordem/anchordem.h>

#define CHECK(x)                                                                               \
    do {                                                                                       \
        ad_status st_ = (x);                                                                   \
        if (st_ != AD_OK) {                                                                    \
            fprintf(stderr, "%s:%d: %s: %s\n", __FILE__, __LINE__, ad_status_name(st_),        \
                    ad_last_error());                                                          \
            exit(1);                                                                           \
        }                                                                                      \
    } while (0)

static ad_bed *small_bed(int *soil, int *steel, int n)
{
    ad_bed_def d = ad_bed_def_default();
    d.sort_every_rebuilds = 2;
    ad_bed *b = NULL;
    CHECK(ad_bed_create(&d, &b));
    ad_material_def ms = {.shear_modulus_Pa = 1e8, .poisson_ratio = 0.3, .density_kg_m3 = 2500};
    ad_material_def mt = {.shear_modulus_Pa = 8e10, .poisson_ratio = 0.3, .density_kg_m3 = 7850};
    CHECK(ad_bed_add_material(b, &ms, soil));
    CHECK(ad_bed_add_material(b, &mt, steel));
    ad_contact_def c = ad_contact_def_default();
    c.rolling_model = AD_ROLLING_C;
    c.rolling_friction = 0.1;
    CHECK(ad_bed_set_contact(b, *soil, *soil, &c));
    ad_wall_def w = ad_wall_def_default();
    w.type = AD_WALL_BOX;
    w.material = *steel;
    w.lo_m = (ad_vec3){0, 0, 0};
    w.hi_m = (ad_vec3){0.01, 0.01, 0.02};
    w.faces_mask = 0x1f;
    CHECK(ad_bed_add_wall(b, &w, NULL));
    for (int k = 0; k < n; k++) {
        ad_particle_def p = ad_particle_def_default();
        p.radius_m = 0.0011 + 0.0001 * (k % 3);
        p.material = *soil;
        p.position_m = (ad_vec3){0.0015 + 0.0023 * (k % 4), 0.0015 + 0.0023 * ((k / 4) % 4),
                                 0.0012 + 0.0021 * (k / 16)};
        p.velocity_m_s = (ad_vec3){0.01 * (k % 5 - 2), 0.01 * (k % 3 - 1), -0.02};
        CHECK(ad_bed_add_particle(b, &p, NULL));
    }
    CHECK(ad_bed_set_time_step(b, 2e-6));
    return b;
}

int main(int argc, char **argv)
{
    const char *dir = argc > 1 ? argv[1] : "fuzz/seeds_checkpoint";
    char path[512];
    int soil, steel;
    /* 1: a fresh bed, never stepped (no neighbour list in the file) */
    ad_bed *b = small_bed(&soil, &steel, 8);
    snprintf(path, sizeof path, "%s/fresh.adck", dir);
    CHECK(ad_checkpoint_write(path, b, NULL));
    ad_bed_destroy(b);
    /* 2: stepped, with every wall kind and a mesh shape */
    b = small_bed(&soil, &steel, 24);
    ad_wall_def w = ad_wall_def_default();
    w.material = steel;
    w.point_m = (ad_vec3){0, 0, 0.015};
    w.normal = (ad_vec3){0, 0, -1};
    w.velocity_m_s = (ad_vec3){0, 0, -0.1};
    CHECK(ad_bed_add_wall(b, &w, NULL));
    w.type = AD_WALL_CYLINDER;
    w.point_m = (ad_vec3){0.005, 0.005, 0};
    w.normal = (ad_vec3){0, 0, 1};
    w.radius_m = 0.02;
    w.height_m = 0.02;
    w.spin_rad_s = 1;
    CHECK(ad_bed_add_wall(b, &w, NULL));
    w.type = AD_WALL_CONE;
    w.radius2_m = 0.03;
    CHECK(ad_bed_add_wall(b, &w, NULL));
    w.type = AD_WALL_DISK;
    w.point_m = (ad_vec3){0.005, 0.005, -0.001};
    CHECK(ad_bed_add_wall(b, &w, NULL));
    static const uint32_t tri[12] = {0, 2, 1, 0, 1, 3, 1, 2, 3, 0, 3, 2};
    const double v[12] = {0, 0, 0, 0.002, 0, 0, 0, 0.002, 0, 0, 0, 0.002};
    ad_mesh *m = NULL;
    CHECK(ad_mesh_create(v, 4, tri, 4, &m));
    ad_shape_def sd = ad_shape_def_default();
    sd.type = AD_SHAPE_MESH;
    sd.material = steel;
    sd.mesh = m;
    const ad_quat qi = {1, 0, 0, 0};
    CHECK(ad_bed_add_shape(b, &sd, (ad_vec3){0.004, 0.004, 0.011}, qi, NULL));
    ad_mesh_destroy(m);
    CHECK(ad_bed_step(b, 200));
    snprintf(path, sizeof path, "%s/walls.adck", dir);
    CHECK(ad_checkpoint_write(path, b, NULL));
    ad_bed_destroy(b);
    /* 3: bonded, with a probe (two bodies on a compliant fixed joint, a rod and a box) */
    b = small_bed(&soil, &steel, 16);
    CHECK(ad_bed_step(b, 100));
    ad_bond_model_def bm = ad_bond_model_def_default();
    bm.normal_stiffness_N_m3 = 5e9;
    bm.shear_stiffness_N_m3 = 2e9;
    bm.critical_normal_stress_Pa = bm.critical_shear_stress_Pa = 1e4;
    bm.contact_radius_ratio = 1.2;
    bm.weibull_modulus = 3;
    ad_bond_model *model = NULL;
    CHECK(ad_bond_model_create(&bm, &model));
    ad_bond_report rep;
    CHECK(ad_bed_form_bonds(b, model, &rep));
    ad_bond_model_destroy(model);
    CHECK(ad_bed_set_time_step(b, 0.2 * rep.critical_step_s));
    ad_probe *p = NULL;
    CHECK(ad_probe_create(&p));
    ad_body_def bd = ad_body_def_default();
    bd.mass_kg = 0.01;
    for (int k = 0; k < 9; k++)
        bd.inertia_kg_m2[k] = k % 4 == 0 ? 1e-7 : 0.0;
    bd.position_m = (ad_vec3){0.005, 0.005, 0.014};
    int body, rod;
    CHECK(ad_probe_add_body(p, &bd, &body));
    bd.mass_kg = 0.001;
    bd.position_m = (ad_vec3){0.005, 0.005, 0.009};
    CHECK(ad_probe_add_body(p, &bd, &rod));
    ad_joint_def j = ad_joint_def_default();
    j.type = AD_JOINT_FIXED;
    j.body_a = rod;
    j.body_b = body;
    j.anchor_m = (ad_vec3){0.005, 0.005, 0.012};
    j.stiffness_N_m = 1e4;
    j.damping_N_s_m = 1;
    j.rot_stiffness_Nm_rad = 1;
    CHECK(ad_probe_add_joint(p, &j, NULL));
    ad_shape_def sb = ad_shape_def_default();
    sb.type = AD_SHAPE_BOX;
    sb.material = steel;
    sb.half_extent_m = (ad_vec3){0.002, 0.002, 0.002};
    CHECK(ad_probe_add_shape(p, body, &sb, (ad_vec3){0, 0, 0}, qi, NULL));
    ad_shape_def sr = ad_shape_def_default();
    sr.material = steel;
    sr.radius_m = 0.0005;
    sr.length_m = 0.006;
    sr.tip = AD_TIP_CONE;
    sr.tip_length_m = 0.001;
    const ad_quat down = {0, 1, 0, 0};
    CHECK(ad_probe_add_shape(p, rod, &sr, (ad_vec3){0, 0, 0.003}, down, NULL));
    CHECK(ad_probe_set_gravity(p, (ad_vec3){0, 0, -9.81}));
    CHECK(ad_probe_attach(p, b));
    CHECK(ad_bed_step(b, 100));
    snprintf(path, sizeof path, "%s/probe.adck", dir);
    CHECK(ad_checkpoint_write(path, b, p));
    ad_probe_destroy(p);
    ad_bed_destroy(b);
    return 0;
}
